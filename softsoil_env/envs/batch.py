"""Episodes of an :class:`~softsoil_env.envs.spec.EpisodeSpec` advanced together: the engine of both 8x8 envs.

:class:`EpisodeBatch` holds ``n`` episodes of one spec in the rows of one
:class:`~softsoil_env.physics.simulation.SimStorage`. A control step of any subset of them
runs, per physics substep, the compiled contact kernel for all their wheels between
pymunk's read and write-and-step of each vehicle; then the compiled task
(:func:`softsoil_env.envs.task.step`) computes every observation, reward term and
episode-end flag, and :func:`readings_slots` the physical readings of ``info``.
:class:`~softsoil_env.envs.env.SoftSoilEnv` is a batch of one;
:class:`~softsoil_env.envs.vector_env.SoftSoilVectorEnv` a batch of many. Each episode's
arithmetic does not depend on the others, so an episode in a batch is bit-identical
to the same episode on its own. :meth:`EpisodeBatch.info` is the one builder of the
envs' ``info``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numba as nb
import numpy as np
import numpy.typing as npt

from ..layout import (
    B_ANGLE,
    B_VX,
    B_X,
    FIRST_WHEEL,
    HULL,
    N_AXLES,
    N_WHEELS,
    SC_BELLY_LOAD,
    SC_CELL,
    SC_ENERGY,
    SC_ORIGIN,
    SC_TOP_SPEED,
    SC_TOW_FORCE,
    SC_TOW_WORK,
    W_DRIVE,
    W_FX,
    W_SLIP,
    W_SLIP_UNLOADED,
    W_SPEED,
    W_SPIN,
)
from ..params import P_SLIP_THR, G, ParameterError
from ..physics import soil_tire as st
from ..physics.backend import SimStorage, queue_ranges, specialised
from ..physics.simulation import POWER_FLOOR, Simulation
from . import privileged as pv
from . import task
from .spec import CTIS_SPEED_TABLE, EpisodeDraw, EpisodeSpec, action_of_wheel, inflation_target, torque_action_map

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Batches of at least this many stepping episodes are split among threads (one per
#: core by default, :attr:`EpisodeBatch.threads`); the results are the same.
PARALLEL_MIN_SLOTS = 8
#: A new episode to begin: its slot, the generator it is drawn from and its reset options.
Begin = tuple[int, np.random.Generator, "dict[str, Any] | None"]
#: Per-wheel readings of ``info``, by key, in the row order of :attr:`EpisodeBatch.wheel_readings`.
WHEEL_READINGS = ("slip", "slip_unloaded", "sinkage_m", "depth_m", "tire_deflection_m", "load_N", "drawbar_pull_N",
                  "motion_resistance_N", "torque_Nm", "tractive_efficiency")
#: Per-vehicle readings of ``info``, by key, in the column order of :attr:`EpisodeBatch.vehicle_readings`.
VEHICLE_READINGS = ("tractive_efficiency_vehicle", "mean_slip", "mean_depth_m", "drive_energy_J", "belly_load_N",
                    "dp_over_w")
REWARD_KEYS = tuple(key for key, _, _ in task.REWARD_TERMS)
#: The boolean keys of ``info``: 0-d bool arrays in a single env's (:meth:`EpisodeBatch.info`).
BOOL_KEYS = ("excess_slip", *task.FLAG_KEYS)
# Rows of EpisodeBatch.wheel_readings and columns of .vehicle_readings, in the order of the keys above.
(WR_SLIP, WR_SLIP_UNLOADED, WR_SINKAGE, WR_DEPTH, WR_DEFLECTION, WR_LOAD, WR_DRAWBAR, WR_RESISTANCE, WR_TORQUE,
 WR_TE) = range(len(WHEEL_READINGS))
VR_TE, VR_MEAN_SLIP, VR_MEAN_DEPTH, VR_ENERGY, VR_BELLY_LOAD, VR_DP_W = range(len(VEHICLE_READINGS))
#: Column of EpisodeBatch.vehicle_readings past the info's floats: 1 where a wheel's |slip| passed the threshold.
VR_EXCESS = len(VEHICLE_READINGS)


def action_array(actions: npt.ArrayLike) -> FloatArray:
    """``actions`` as a float64 array: real numbers only (Python or numpy floats and integers).

    Raises:
        ValueError: a masked array (its masked entries would be taken as numbers), or entries that
            are not real numbers: complex, boolean, string or object values (named by their dtype).
    """
    if isinstance(actions, np.ma.MaskedArray):
        raise ValueError(f"actions = {actions!r}: a masked array; expected plain real numbers (no mask)")
    a = np.asarray(actions)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"actions = {actions!r} (dtype {a.dtype}): expected real numbers (floats or integers), not "
                         f"{_DTYPE_KINDS.get(a.dtype.kind, 'values of dtype ' + str(a.dtype))}")
    return a.astype(np.float64, copy=False)


#: What a refused action array holds, by numpy dtype kind.
_DTYPE_KINDS = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "O": "objects",
                "M": "dates", "m": "time spans", "V": "raw records"}


class StepRecord:
    """An episode's controls since its start, one row per step (what a copy of the env replays).

    At most ``cap`` rows (the steps of the episode's time limit), grown as needed: what a pickle
    of the env keeps is bounded by its ``time_limit`` and ``control_hz``.
    """

    def __init__(self, width: int, cap: int) -> None:
        self.width = width
        self.cap = max(1, int(cap))
        self._rows = np.zeros((0, width))
        self.n = 0

    @property
    def full(self) -> bool:
        """Whether ``cap`` rows are held (the episode reached its time limit)."""
        return self.n >= self.cap

    def clear(self) -> None:
        """A new episode: no rows."""
        self.n = 0

    def append(self, row: npt.ArrayLike) -> None:
        """Add one step's controls (refused past ``cap``: the caller refuses the step first)."""
        if self.full:
            raise ValueError(f"step record full: {self.cap} steps, the episode's time limit")
        if self.n == len(self._rows):
            grown = np.zeros((min(max(2 * self.n, 64), self.cap), self.width))
            grown[:self.n] = self._rows[:self.n]
            self._rows = grown
        self._rows[self.n] = row
        self.n += 1

    def rows(self) -> FloatArray:
        """The rows held, a copy."""
        return self._rows[:self.n].copy()

    def extend(self, rows: npt.ArrayLike) -> None:
        """Add several rows (an unpickled record)."""
        for row in np.asarray(rows, dtype=np.float64).reshape(-1, self.width):
            self.append(row)


class EpisodeBatch:
    """``n`` episodes of ``spec``, one storage slot each.

    Args:
        spec: What every episode is drawn from (time step, action mode, course, rewards).
        n: Number of slots (>= 1).
        threads: Threads for batches of :data:`PARALLEL_MIN_SLOTS` or more (default:
            one per core; 1 = all in the calling thread).
    """

    def __init__(self, spec: EpisodeSpec, n: int = 1, threads: int | None = None) -> None:
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ParameterError(f"batch of n = {n!r} episodes: expected an integer >= 1")
        self.spec = spec
        n = int(n)
        #: Threads that share a large batch's substeps (default: one per core).
        self.threads = max(1, int(threads if threads is not None else (os.cpu_count() or 1)))
        self._pool: ThreadPoolExecutor | None = None
        #: Episodes begun since the batch was built, and the CPU time [s] of the thread that began
        #: them (drawn, built, placed, settled and observed: what a reset costs; of the first
        #: episodes of a batch, begun together, only that thread's share of the settling).
        self.begun = 0
        self.begin_seconds = 0.0
        self.n = n
        self.params = spec.sim
        self.substeps = self.params.substeps
        self.storage = SimStorage(n, spec.n_cells, spec.max_segments)
        self.sims: list[Simulation | None] = [None] * n
        self.inflation = spec.inflation_mode is not None
        self.layout = task.vehicle_layout(self.inflation)
        self.task = task.task_state(n, spec.reward, self.params.control_dt, self.layout, task.VEHICLE_BODY)
        self._times = np.zeros(n)
        self._slope_grade = np.zeros(n)
        self._gvw_klb = np.zeros(n)  # each episode's weight [klb], for info
        s = self.storage
        self.inputs = task.TaskInputs(s.state, s.extra, s.out, s.wheel_state, s.scalars, self._times, s.tire_table)
        #: Inflation control: each slot's tire pressure per axle [Pa] and its top speed without the tire's cap [m/s].
        self.pressure = np.zeros((n, N_AXLES))
        self._base_top_speed = np.zeros(n)
        self._speed_limits = CTIS_SPEED_TABLE
        #: The physical readings of ``info`` after each slot's last step (:func:`readings_slots`).
        self.wheel_readings = np.zeros((n, len(WHEEL_READINGS), N_WHEELS))
        self.vehicle_readings = np.zeros((n, len(VEHICLE_READINGS) + 1))
        # What the info's keys depend on, decided once.
        self._tow_info = spec.tow.active
        self._slope_info = spec.slope is not None or spec.randomisation is not None
        self._layout_info = spec.layout_seed is not None or spec.fixed_course is not None
        #: The episodes' hidden parameters for ``info`` (``privileged=True``), else ``None``.
        self.privileged = pv.PrivilegedTable(n, spec.max_segments) if spec.privileged else None
        #: The names ``info["terrain_id"]`` indexes (:attr:`EpisodeSpec.terrain_names
        #: <softsoil_env.envs.spec.EpisodeSpec.terrain_names>`), and each name's id (its first place).
        self.terrain_names = spec.terrain_names
        self._terrain_id = {name: i for i, name in reversed(list(enumerate(self.terrain_names)))}
        # Each slot's course: the terrain id of each segment, set per episode in begin.
        self._segment_ids: list[IntArray] = [np.zeros(1, dtype=np.int64)] * n
        # The same as a table over the slots (row: a slot's segments' terrain ids), for the info's lookup.
        self._segment_id_table = np.zeros((n, spec.max_segments), dtype=np.int64)
        self.all_slots = np.arange(n, dtype=np.int64)
        self.max_torque = spec.max_torque
        self.n_actions = spec.n_actions
        self._action_of_wheel = action_of_wheel(spec.action_mode)
        self._torque_centre, self._torque_half = torque_action_map(spec.torque_range)
        s = self.storage
        self._after = specialised(_after, self.all_slots, s.count, self.params.physics_dt, self.inputs, self.task,
                                  self.wheel_readings, self.vehicle_readings, True)

    @property
    def obs(self) -> npt.NDArray[np.float32]:
        """Observation of each slot after its last reset or step."""
        return self.task.obs

    @property
    def terms(self) -> FloatArray:
        """Reward terms of each slot's last step (:data:`~softsoil_env.envs.task.REWARD_TERMS` order)."""
        return self.task.terms

    @property
    def flags(self) -> npt.NDArray[np.bool_]:
        """Episode-end flags of each slot's last step (:data:`~softsoil_env.envs.task.FLAG_KEYS` order)."""
        return self.task.flags

    def begin(self, slot: int, rng: np.random.Generator, options: dict[str, Any] | None = None) -> Simulation:
        """Draw an episode of the spec from ``rng``, build it in ``slot`` and compute its observation."""
        t0 = time.thread_time()
        sim, draw = self._prepare(slot, rng, options)
        if sim.settle_substeps > 0:
            self.storage.advance(sim.slots, sim.settle_substeps, self.params)
        sim = self._finish(sim, draw)
        self._count_begun(1, t0)
        return sim

    def begin_many(self, begins: Sequence[Begin]) -> list[Simulation]:
        """:meth:`begin` of each ``(slot, generator, options)`` of ``begins`` (distinct slots), the
        settling of all of them shared among the threads: the same episodes, bit for bit."""
        t0 = time.thread_time()
        pending = [self._prepare(*b) for b in begins]
        for n in sorted({sim.settle_substeps for sim, _ in pending} - {0}):  # one count: the spec's
            self._run(np.array([sim.slot for sim, _ in pending if sim.settle_substeps == n], dtype=np.int64), n, None)
        sims = [self._finish(sim, draw) for sim, draw in pending]
        self._count_begun(len(sims), t0)
        return sims

    def _count_begun(self, n: int, t0: float) -> None:
        self.begun += n
        self.begin_seconds += time.thread_time() - t0

    def _prepare(self, slot: int, rng: np.random.Generator, options: dict[str, Any] | None
                 ) -> tuple[Simulation, EpisodeDraw]:
        """The first part of :meth:`begin`: the episode drawn and its vehicle placed in ``slot``, not
        yet settled (its ``settle_substeps`` left to run)."""
        draw = self.spec.draw(rng, options)
        return self.spec.start(draw, self.storage, slot, settle=False), draw

    def _finish(self, sim: Simulation, draw: EpisodeDraw) -> Simulation:
        """The last part of :meth:`begin`, after the settling substeps: the episode's readings,
        task state and first observation."""
        sim.finish_reset(draw.initial_speed)
        slot = sim.slot
        self._slope_grade[slot] = draw.slope_grade or 0.0
        self._gvw_klb[slot] = sim.vehicle_params.gross_weight_klb
        self.sims[slot] = sim
        self._segment_ids[slot] = np.array([self._terrain_id[g.terrain.name] for g in sim.course.segments],
                                           dtype=np.int64)
        self._segment_id_table[slot, :len(self._segment_ids[slot])] = self._segment_ids[slot]
        vp = sim.vehicle_params
        if self.privileged is not None:
            self.privileged.begin(slot, sim.course.segments, vp.gross_mass * G, self.params.grade)
        ts = self.task
        ts.weight[slot] = vp.gross_mass * G
        ts.static_load[slot] = ts.weight[slot] / N_WHEELS
        ts.course_end[slot] = sim.course.end
        ts.radius[slot] = vp.tire.radius
        one = sim.slots
        if self.inflation:
            self.pressure[slot] = sim.inflation_pressure
            self._base_top_speed[slot] = self.storage.scalars[slot, SC_TOP_SPEED]
            _inflate(one, np.full((1, N_AXLES), sim.inflation_pressure), 0.0,
                     self.pressure, self.storage.tire_table, self.storage.scalars, self._base_top_speed,
                     self._speed_limits)
        self._after(one, self.storage.count, self.params.physics_dt, self.inputs, ts,
                    self.wheel_readings, self.vehicle_readings, False)
        return sim

    def torques(self, actions: npt.ArrayLike, n: int) -> FloatArray:
        """The controls of ``n`` actions in [-1, 1] (clipped): drive torques [N m] per wheel, shape (n, 8),
        and with inflation control the target pressure [Pa] of each axle after them, shape (n, 12).

        Raises:
            ValueError: a wrong shape, or NaN or infinite actions.
        """
        a = action_array(actions)
        k = self.n_actions
        if a.shape != (n, k) and not (n == 1 and a.shape == (k,)):
            raise ValueError(f"actions of shape {a.shape}: expected {(n, k) if n > 1 else (k,)}")
        a = a.reshape(n, k)
        if not self.inflation:
            out = np.empty((n, N_WHEELS))
            if not scale_actions(a, self._action_of_wheel, self.max_torque, self._torque_centre, self._torque_half,
                                  out):
                raise ValueError(f"actions = {a!r}: expected finite values in [-1, 1]")
            return out
        kt = self.spec.n_torque_actions
        out = np.empty((n, N_WHEELS + N_AXLES))
        if not scale_actions(a[:, :kt], self._action_of_wheel, self.max_torque, self._torque_centre,
                              self._torque_half, out[:, :N_WHEELS]) \
                or not np.all(np.isfinite(a[:, kt:])):
            raise ValueError(f"actions = {a!r}: expected finite values in [-1, 1]")
        if self.inflation:
            targets = inflation_target(a[:, kt:], self.spec.inflation_range)
            out[:, N_WHEELS:] = targets if targets.shape[1] == N_AXLES else np.repeat(targets, N_AXLES, axis=1)
        return out

    def advance(self, slots: IntArray, torques: FloatArray, begins: Sequence[Begin] = ()) -> list[Simulation]:
        """One control step of the episodes in ``slots`` with ``torques`` [N m] (rows in slot order),
        and a new episode (:meth:`begin`) in each ``(slot, generator, options)`` of ``begins``
        (other slots), in the same pass; returns the new episodes' simulations.

        The slots' substeps are a queue of work that :attr:`threads` threads share
        (:meth:`SimStorage.run_queue <softsoil_env.physics.backend.SimStorage.run_queue>`,
        from :data:`PARALLEL_MIN_SLOTS` slots up), this one among them: it first begins the
        new episodes (drawn and placed in Python, settled in compiled code, while the other
        threads step the others), then takes from the queue what is left. pymunk's C step and the compiled kernel
        release the GIL, and the episodes never interact, so the results are those of one thread.
        """
        s = self.storage
        slots = np.ascontiguousarray(slots, dtype=np.int64)  # as the compiled calls take them
        s.drive_torque[slots] = torques[:, :N_WHEELS]
        if self.inflation:
            _inflate(slots, torques[:, N_WHEELS:],
                     self.spec.inflation_rate * self.params.control_dt, self.pressure, s.tire_table, s.scalars,
                     self._base_top_speed, self._speed_limits)
        begun: list[Simulation] = []

        def begin_all() -> None:  # in this thread, while the others step the slots
            t0 = time.thread_time()
            for b in begins:
                sim, draw = self._prepare(*b)
                if sim.settle_substeps > 0:
                    s.advance(sim.slots, sim.settle_substeps, self.params)
                begun.append(self._finish(sim, draw))
            self._count_begun(len(begun), t0)

        self._run(slots, self.substeps, begin_all if begins else None, stepped=True)
        return begun

    def _run(self, items: IntArray, n_substeps: int, during: Callable[[], None] | None,
             stepped: bool = False) -> None:
        """Run ``n_substeps`` substeps of each slot of ``items``, shared among up to :attr:`threads`
        threads as a queue (this one included, thread 0: :func:`~softsoil_env.physics.backend.queue_ranges`);
        ``during`` runs in this thread first, while the others take items (its exception, if any,
        raised once the queue is done). With ``stepped`` (a control step) each thread then computes
        the task of the slots it took."""
        s = self.storage
        n_threads = min(self.threads, len(items) // (PARALLEL_MIN_SLOTS // 2))
        if n_threads < 2 or not s.compiled(items):  # all in this thread, in one call
            try:
                if during is not None:
                    during()
            finally:
                if len(items):
                    s.advance(items, n_substeps, self.params)
                    if stepped:
                        self._after(items, s.count, self.params.physics_dt, self.inputs, self.task,
                                    self.wheel_readings, self.vehicle_readings, True)
            return
        substeps = np.full(len(items), n_substeps, dtype=np.int64)
        if self._pool is None:
            self._work(items[:0], substeps[:0], queue_ranges(0, 1), 0, stepped)  # compiled here, first
            self._pool = ThreadPoolExecutor(max_workers=self.threads - 1, thread_name_prefix="softsoil")
        ranges = queue_ranges(len(items), n_threads)
        futures = [self._pool.submit(self._work, items, substeps, ranges, k, stepped) for k in range(1, n_threads)]
        try:
            if during is not None:
                # One item first, with the GIL released: the other threads need it to start.
                self._work(items, substeps, ranges, 0, stepped, limit=1)
                during()
        finally:
            self._work(items, substeps, ranges, 0, stepped)
            for f in futures:
                f.result()

    def _work(self, items: IntArray, substeps: IntArray, ranges: IntArray, thread: int, stepped: bool,
              limit: int = -1) -> None:
        """Thread ``thread``'s share of :meth:`_run`: items taken from the queue until none is left (or
        ``limit`` taken), then (``stepped``) the task and readings of the slots taken."""
        s = self.storage
        taken = np.empty(len(items), dtype=np.int64)
        k = s.run_queue(items, substeps, ranges, thread, self.params, taken, limit)
        if stepped and k:
            self._after(taken[:k], s.count, self.params.physics_dt, self.inputs, self.task, self.wheel_readings,
                        self.vehicle_readings, True)

    def close(self) -> None:
        """Stop the worker threads (if any)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def rewards(self, slots: IntArray) -> FloatArray:
        """Reward of the last step of each slot: the sum of its terms."""
        return self.task.reward[slots]

    def times(self, slots: IntArray) -> FloatArray:
        """Time into each episode [s]."""
        return self.storage.count[slots].astype(np.float64) * self.params.physics_dt

    def _layout(self, slot: int | None) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """A fixed-layout course's segment starts [m] and terrain ids (indices into
        :attr:`terrain_names`), for one slot or stacked over all."""
        rows = []
        for i in (range(self.n) if slot is None else [slot]):
            sim = self.sims[i]
            segs = sim.course.segments if sim is not None else ()
            rows.append((np.array([g.start for g in segs]), self._segment_ids[i].copy()))
        if slot is not None:
            return rows[0]
        return np.stack([r[0] for r in rows]), np.stack([r[1] for r in rows])

    def _terrain_ids(self, slot: int | None, x: FloatArray) -> Any:
        """The terrain id (:attr:`terrain_names`) under each slot's first axle at ``x`` [m] (a scalar
        for one slot, an array over all; 0 for a slot never begun): the segment of the memory cell
        under it (``Course.segment_at``), read from the storage's cell-segment rows for all slots at once."""
        s = self.storage
        if slot is not None:  # one slot (the single env's every step): scalar arithmetic, as Course.segment_at
            if self.sims[slot] is None or len(self._segment_ids[slot]) == 1:
                return np.int64(self._segment_id_table[slot, 0])
            sc = s.scalars[slot]
            cell = min(max(math.floor((float(x) - sc[SC_ORIGIN]) / sc[SC_CELL]), 0), s.n_cells - 1)
            return np.int64(self._segment_id_table[slot, s.cell_segment[slot, cell]])
        # All slots: a one-segment course's row of cell segments is zeros (``storage.uniform``; a slot never
        # begun too), so its id is its first segment's; only the others are looked up, cell by cell.
        ids = self._segment_id_table[:, 0].copy()
        if not s.uniform.all():
            sel = np.flatnonzero(~s.uniform)  # begun slots: their grids are set
            cells = np.floor((x[sel] - s.scalars[sel, SC_ORIGIN]) / s.scalars[sel, SC_CELL])
            cells = np.clip(cells, 0, s.n_cells - 1).astype(np.int64)
            ids[sel] = self._segment_id_table[sel, s.cell_segment[sel, cells]]
        return ids

    def info(self, stepped: npt.NDArray[np.bool_] | bool | None = None, slot: int | None = None
             ) -> dict[str, Any]:
        """``info`` of every slot, as arrays over the slots, or of ``slot`` alone, as numpy scalars
        (and arrays of 8 per wheel): the one builder of both envs' ``info``.

        Reward terms (zero for a slot not ``stepped``: just reset; ``None`` = all
        stepped), time [s], first axle's position [m], hull speed [m/s] and pitch [rad],
        weight [klb], the terrain under the first axle (``terrain_id``, an index into
        :attr:`terrain_names`); with a towed load its force [N] and
        the work done against it [J] (``tow_force_N``, ``tow_work_J``), with a slope its
        grade [rad] (``slope_grade_rad``), on a fixed-layout course (MixedEval's, or ``course=``)
        its segments' starts [m] and terrain ids (``segment_starts_m``, ``segment_terrain_ids``);
        the physical readings
        (:data:`WHEEL_READINGS`, :data:`VEHICLE_READINGS`), the step's mobility readings
        (``dp_over_w``: the wheels' net drawbar pull over the weight [-]; ``excess_slip``: a
        wheel's ``|slip|`` beyond the reward's threshold) and the episode-end flags
        (:data:`~softsoil_env.envs.task.FLAG_KEYS`). Every value is numeric (no strings, for every RL
        library's info handling: TorchRL's specs, Gymnasium's vector info) and a copy. For one
        slot the floats are ``np.float64`` (a ``float``), the ids ``np.int64`` and the booleans
        (:data:`BOOL_KEYS`) 0-d ``bool`` arrays: Gymnasium's ``SyncVectorEnv`` stacks ``np.bool_``
        scalars into object arrays and TorchRL refuses Python bools, while both take 0-d arrays.
        """
        if slot is not None and isinstance(stepped, bool):
            return self._slot_info(stepped, slot)
        sel: Any = slice(None) if slot is None else slot
        s = self.storage
        terms = self.task.terms[sel].copy()
        flags = self.task.flags[sel].copy()
        if stepped is False:
            terms[...] = 0.0
            flags[...] = False
        elif stepped is not None and stepped is not True:
            keep = np.asarray(stepped)
            terms[~keep] = 0.0
            flags[~keep] = False
        # Copies with the quantity first: row k of each is a scalar for one slot, an array over the slots for all.
        terms, flags = terms.T, flags.T
        hull = s.state[sel, HULL].T.copy()
        axle = s.state[sel, FIRST_WHEEL].T.copy()
        wheel = self.wheel_readings[sel].copy().swapaxes(0, -2)
        vehicle = self.vehicle_readings[sel].T.copy()
        info: dict[str, Any] = dict(zip(REWARD_KEYS, terms))
        info["time_s"] = s.count[sel] * self.params.physics_dt
        info["position_m"] = axle[B_X]
        info["speed_mps"] = hull[B_VX]
        info["pitch_rad"] = hull[B_ANGLE]
        info["gvw_klb"] = self._gvw_klb[sel].copy()  # set per episode in begin
        info["terrain_id"] = self._terrain_ids(slot, axle[B_X])
        if self._tow_info:
            info["tow_force_N"] = s.scalars[sel, SC_TOW_FORCE].copy()
            info["tow_work_J"] = s.scalars[sel, SC_TOW_WORK].copy()
        if self._slope_info:
            info["slope_grade_rad"] = self._slope_grade[sel].copy()
        if self.inflation:
            info["inflation_Pa"] = s.tire_table[sel, :, st.R_INFLATION].copy()
        if self._layout_info:  # a fixed layout: listed, the same for every slot
            info["segment_starts_m"], info["segment_terrain_ids"] = self._layout(slot)
        if self.privileged is not None:
            info[pv.INFO_KEY] = self.privileged.values(
                self.all_slots if slot is None else slot, s.state, s.cell_segment, s.scalars,
                s.tire_table[:, 0::2, st.R_INFLATION])
        info.update(zip(WHEEL_READINGS, wheel))
        info.update(zip(VEHICLE_READINGS, vehicle))
        info["excess_slip"] = vehicle[VR_EXCESS] > 0.0
        info.update(zip(task.FLAG_KEYS, flags))
        if slot is not None:  # the flags as 0-d bool arrays (see the docstring)
            for key in BOOL_KEYS:
                info[key] = np.asarray(info[key])
        return info


    def _slot_info(self, stepped: bool, slot: int) -> dict[str, Any]:
        """:meth:`info` of one slot (the single env's every step), the same values with fewer
        arrays: its scalars taken straight from the storage (a numpy scalar is a copy), its
        arrays fresh copies, its booleans 0-d views of one fresh array."""
        s = self.storage
        terms = self.task.terms[slot].copy()
        bools = np.empty(1 + len(task.FLAG_KEYS), dtype=np.bool_)
        bools[1:] = self.task.flags[slot]
        if not stepped:
            terms[...] = 0.0
            bools[1:] = False
        state = s.state
        info: dict[str, Any] = dict(zip(REWARD_KEYS, terms))
        info["time_s"] = s.count[slot] * self.params.physics_dt
        info["position_m"] = x = state[slot, FIRST_WHEEL, B_X]
        info["speed_mps"] = state[slot, HULL, B_VX]
        info["pitch_rad"] = state[slot, HULL, B_ANGLE]
        info["gvw_klb"] = self._gvw_klb[slot]
        info["terrain_id"] = self._terrain_ids(slot, x)
        if self._tow_info:
            info["tow_force_N"] = s.scalars[slot, SC_TOW_FORCE]
            info["tow_work_J"] = s.scalars[slot, SC_TOW_WORK]
        if self._slope_info:
            info["slope_grade_rad"] = self._slope_grade[slot]
        if self.inflation:
            info["inflation_Pa"] = s.tire_table[slot, :, st.R_INFLATION].copy()
        if self._layout_info:
            info["segment_starts_m"], info["segment_terrain_ids"] = self._layout(slot)
        if self.privileged is not None:
            info[pv.INFO_KEY] = self.privileged.values(slot, s.state, s.cell_segment, s.scalars,
                                                       s.tire_table[:, 0::2, st.R_INFLATION])
        info.update(zip(WHEEL_READINGS, self.wheel_readings[slot].copy()))
        vehicle = self.vehicle_readings[slot]
        info.update(zip(VEHICLE_READINGS, vehicle))
        bools[0] = vehicle[VR_EXCESS] > 0.0
        info["excess_slip"] = bools[0, ...]
        for k, key in enumerate(task.FLAG_KEYS):
            info[key] = bools[1 + k, ...]
        return info


@nb.njit(cache=True, nogil=True)
def _after(slots: IntArray, count: IntArray, physics_dt: float, sim: task.TaskInputs, ts: task.TaskState,
           wheel_readings: FloatArray, vehicle_readings: FloatArray, stepped: bool) -> None:
    """After a reset (``stepped`` False) or a control step of ``slots``: their times, the task and the readings."""
    for j in range(slots.shape[0]):
        e = slots[j]
        sim.time[e] = count[e] * physics_dt
    if stepped:
        task.step(slots, sim, ts)
    else:
        task.begin(slots, sim, ts)
    readings_slots(slots, sim.extra, sim.out, sim.scalars, ts, wheel_readings, vehicle_readings)


@nb.njit(cache=True)
def pressure_step(p: float, target: float, max_step: float) -> float:
    """A tire pressure [Pa] moved toward ``target`` [Pa] by at most ``max_step`` [Pa] (the CTIS's rate over a
    control step; 0 keeps it): the one pressure step of both envs."""
    if max_step > 0.0:
        p += min(max(target - p, -max_step), max_step)
    return p


@nb.njit(cache=True)
def _inflate(slots: IntArray, targets: FloatArray, max_step: float, pressure: FloatArray, tire: FloatArray,
             scalars: FloatArray, base_top_speed: FloatArray, speed_limits: FloatArray) -> None:
    """Move each axle's pressure [Pa] toward its target by at most ``max_step`` [Pa] (the CTIS's rate
    over a control step; 0 sets the present pressure), write it into both wheels' tire rows, and cap
    the slot's top speed at the tire's allowed speed at its lowest pressure (``speed_limits``: rows of
    pressures [Pa] and speeds [m/s], linear between them), below the vehicle's own (0: none)."""
    for j in range(slots.shape[0]):
        e = slots[j]
        lowest = np.inf
        for a in range(pressure.shape[1]):
            p = pressure_step(pressure[e, a], targets[j, a], max_step)
            pressure[e, a] = p
            tire[e, 2 * a, st.R_INFLATION] = p
            tire[e, 2 * a + 1, st.R_INFLATION] = p
            lowest = min(lowest, p)
        cap = np.interp(lowest, speed_limits[0], speed_limits[1])
        base = base_top_speed[e]
        scalars[e, SC_TOP_SPEED] = cap if base <= 0.0 else min(cap, base)


@nb.njit(cache=True)
def scale_actions(a: FloatArray, action_of_wheel: IntArray, max_torque: float, centre: float, half: float,
                  out: FloatArray) -> bool:
    """Clip actions to [-1, 1] and map them to per-wheel torques ``(centre + half * a) * max_torque`` (the one
    torque scaling of both envs)
    (:func:`~softsoil_env.envs.spec.torque_action_map`); False on NaN/inf.

    Wheel ``w`` takes action ``action_of_wheel[w]`` (:data:`~softsoil_env.envs.spec.ACTION_GROUPS`). The
    default range, ``centre`` 0 and ``half`` 1, is ``a * max_torque`` bit for bit.
    """
    full = centre == 0.0 and half == 1.0
    for e in range(a.shape[0]):
        for i in range(a.shape[1]):
            if not math.isfinite(a[e, i]):
                return False
        for w in range(out.shape[1]):
            x = min(max(a[e, action_of_wheel[w]], -1.0), 1.0)
            out[e, w] = x * max_torque if full else (centre + half * x) * max_torque
    return True


@nb.njit(cache=True)
def readings_slots(slots: IntArray, extra: FloatArray, out: FloatArray, scalars: FloatArray, ts: task.TaskState,
                   wheel: FloatArray, vehicle: FloatArray) -> None:
    """The physical readings of ``info`` (:data:`WHEEL_READINGS`, :data:`VEHICLE_READINGS`) of ``slots``.

    Per wheel: slip against the effective radius and against the unloaded radius [-],
    sinkage below the surface met [m], depth of the lowest tire point below the
    original surface [m], tire deflection [m], load [N], drawbar pull (thrust less
    compaction and bulldozing) [N], motion resistance (compaction plus bulldozing) [N],
    drive torque after the engine's limits [N m], tractive efficiency ``DP V / (T w)``
    [-] (0 where the drive power is below ``POWER_FLOOR`` or no drawbar power is
    delivered). Per vehicle: ``sum DP V / sum T w`` [-], mean slip [-], mean depth below the original surface [m],
    drive energy since the episode began [J], soil load on the belly [N], the net drawbar
    pull over the weight [-] and (``VR_EXCESS``) 1 where a wheel's ``|slip|`` passed the
    reward's slip threshold.
    """
    threshold = ts.params[P_SLIP_THR]
    for j in range(slots.shape[0]):
        e = slots[j]
        wr = wheel[e]
        slip_sum = 0.0
        dp_sum = 0.0
        excess = 0.0
        depth_sum = 0.0
        power_sum = 0.0
        useful_sum = 0.0
        for w in range(N_WHEELS):
            x = extra[e, w]
            o = out[e, w]
            wr[WR_SLIP, w] = x[W_SLIP]
            wr[WR_SLIP_UNLOADED, w] = x[W_SLIP_UNLOADED]
            wr[WR_SINKAGE, w] = o[st.O_SINKAGE]
            wr[WR_DEPTH, w] = o[st.O_DEPTH]
            wr[WR_DEFLECTION, w] = o[st.O_DEFLECTION]
            wr[WR_LOAD, w] = o[st.O_LOAD]
            wr[WR_DRAWBAR, w] = o[st.O_DRAWBAR]
            wr[WR_RESISTANCE, w] = o[st.O_RESISTANCE] + o[st.O_BULLDOZING]
            wr[WR_TORQUE, w] = x[W_DRIVE]
            power = x[W_DRIVE] * x[W_SPIN]
            useful = x[W_FX] * x[W_SPEED]
            wr[WR_TE, w] = max(useful, 0.0) / power if power > POWER_FLOOR else 0.0
            slip_sum += x[W_SLIP]
            dp_sum += o[st.O_DRAWBAR]
            if abs(x[W_SLIP]) > threshold:
                excess = 1.0
            depth_sum += o[st.O_DEPTH]
            power_sum += power
            useful_sum += useful
        v = vehicle[e]
        v[VR_TE] = max(useful_sum, 0.0) / power_sum if power_sum > POWER_FLOOR else 0.0
        v[VR_MEAN_SLIP] = slip_sum / N_WHEELS
        v[VR_MEAN_DEPTH] = depth_sum / N_WHEELS
        v[VR_ENERGY] = scalars[e, SC_ENERGY]
        v[VR_BELLY_LOAD] = scalars[e, SC_BELLY_LOAD]
        v[VR_DP_W] = dp_sum / ts.weight[e]
        v[VR_EXCESS] = excess
