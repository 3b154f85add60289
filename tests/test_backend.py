"""The storage and the pymunk C-stepping backend (``softsoil_env.physics.backend``): the compiled control
step equals the one driven from Python, the storage is of fixed size and refuses a course or slot
that does not fit."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from softsoil_env import config
from softsoil_env.layout import N_WHEELS
from softsoil_env.params import ParameterError
from softsoil_env.physics.backend import SimStorage, c_functions
from softsoil_env.physics.contact import KernelState, unmanaged
from softsoil_env.physics.simulation import Simulation
from softsoil_env.physics.terrain import Course

from helpers import make_sim


def test_compiled_stepping_equals_stepping_from_python() -> None:
    """The whole control step in compiled code (pymunk's C step called from the kernel)
    and the same step driven from Python through pymunk.batch give bit-identical
    states: they make the same C calls in the same order."""
    assert c_functions() is not None, "pymunk's C entry points were not found: only the Python path runs"
    rng = np.random.default_rng(11)
    torques = rng.uniform(-500.0, 3000.0, size=(40, N_WHEELS))
    a, b = make_sim("lean_clay"), make_sim("lean_clay")
    assert a.storage.space_ptr[0] != 0
    b.storage.space_ptr[:] = 0  # no C handles: the Python path
    for tq in torques:
        a.step(tq)
        b.step(tq)
        assert np.array_equal(a.vehicle.state, b.vehicle.state)
    assert np.array_equal(a.out, b.out) and np.array_equal(a.memory.compaction, b.memory.compaction)
    assert a.time == b.time and a.energy_drive == b.energy_drive


def test_step_cost_does_not_depend_on_course_length_or_progress() -> None:
    """Fixed-size storage: the soil memory is allocated once per course, and neither it,
    the position history nor any other array grows as an episode goes on, so step
    10,000 costs what step 10 costs (``python -m softsoil_env.studies.benchmark --scaling``
    times it)."""
    from softsoil_env.envs.env import SoftSoilEnv

    env = SoftSoilEnv(course_length=1000.0, time_limit=600.0, stuck_min_time=1e3)
    env.reset(seed=0)
    batch = env._batch
    sizes0 = {k: v.nbytes for k, v in vars(batch.storage).items() if isinstance(v, np.ndarray)}
    hist0 = batch.task.history.nbytes
    a = np.full(8, 0.1, dtype=np.float32)
    for _ in range(2000):
        env.step(a)
    sizes = {k: v.nbytes for k, v in vars(batch.storage).items() if isinstance(v, np.ndarray)}
    assert sizes == sizes0 and batch.task.history.nbytes == hist0
    assert env.sim.time == pytest.approx(100.0)



def test_storage_mismatches_raise() -> None:
    """A course that does not fit a storage slot, or a slot out of range, is refused with its sizes named."""
    course = Course.uniform(config.load_terrain("dry_sand"), 100.0)
    vehicle = config.load_vehicle()
    with pytest.raises(ParameterError, match="cells"):
        Simulation(vehicle, course, storage=SimStorage(1, course.n_cells + 1, 1))
    with pytest.raises(ParameterError, match="slot = 3"):
        Simulation(vehicle, course, storage=SimStorage(2, course.n_cells, 1), slot=3)


@nb.njit(cache=False)
def _same_array(a: np.ndarray, b: np.ndarray) -> bool:
    return a.ctypes.data == b.ctypes.data and a.shape == b.shape and a.strides == b.strides


@nb.njit(cache=False)
def _through_unmanaged(ks: KernelState) -> tuple[bool, bool]:
    u = unmanaged(ks)
    same = (_same_array(u.state, ks.state) and _same_array(u.memory, ks.memory)
            and _same_array(u.scalars, ks.scalars) and _same_array(u.raw_out, ks.raw_out))
    u.state[0, 0, 1] = 123.25  # a write through the view reaches the storage
    u.memory[0, 1, 2, 0] += 1.0
    return same, ks.state[0, 0, 1] == 123.25


def test_unmanaged_kernel_state_is_the_storage_itself() -> None:
    """The kernels' reference-count-free view (``contact.unmanaged``) shares every array's data, shape
    and strides, and writes through it land in the storage."""
    sim = make_sim("dry_sand")
    ks = sim.storage.kernel_state(sim.params)
    before = ks.memory[0, 1, 2, 0]
    same, written = _through_unmanaged(ks)
    assert same and written
    assert ks.memory[0, 1, 2, 0] == before + 1.0
