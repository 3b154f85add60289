"""The compiled task (``softsoil_env.envs.task``): observation, reward terms and episode-end flags.

Unit checks of :func:`softsoil_env.envs.task.step` on hand-built inputs (two slots of two
wheels, every value chosen so that the expected term or flag is known); the tables
generated from the observation layout; and the task run by an env against the
docstring's formulas evaluated on the simulation's readings.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env
import softsoil_env.envs.task
from softsoil_env.envs import task
from softsoil_env.layout import (
    B_ANGLE,
    B_OMEGA,
    B_VX,
    B_X,
    BODY_COLUMNS,
    HULL,
    SC_ENERGY,
    SC_OFF_COURSE,
    SCALARS,
    W_SLIP,
    W_SPIN,
    WHEEL_EXTRA,
    WHEEL_STATE,
    WS_RADIUS,
)
from softsoil_env.params import ParameterError, RewardParams
from softsoil_env.physics import soil_tire as st

N_SLOTS, N_W = 2, 2
SLOTS = np.arange(N_SLOTS, dtype=np.int64)
DT = 0.1  # control step [s] of the hand-built task
RADIUS = 0.5
WEIGHT = 1000.0  # [N]
COURSE_END = 100.0


def hand_built(**reward: Any) -> tuple[task.TaskInputs, task.TaskState]:
    """Zeroed inputs of two slots of two wheels at x = 0 and the task's state for ``RewardParams(**reward)``."""
    sim = task.TaskInputs(bodies=np.zeros((N_SLOTS, 1 + N_W, BODY_COLUMNS)),
                          extra=np.zeros((N_SLOTS, N_W, WHEEL_EXTRA)), out=np.zeros((N_SLOTS, N_W, st.OUT_COLUMNS)),
                          wheel_state=np.zeros((N_SLOTS, N_W, WHEEL_STATE)), scalars=np.zeros((N_SLOTS, SCALARS)),
                          time=np.zeros(N_SLOTS), tire=np.zeros((N_SLOTS, N_W, st.TIRE_COLUMNS)))
    sim.wheel_state[:, :, WS_RADIUS] = RADIUS
    ts = task.task_state(N_SLOTS, RewardParams(**reward), DT, task.observation_layout(N_W), task.VEHICLE_BODY)
    ts.weight[:] = WEIGHT
    ts.static_load[:] = WEIGHT / N_W
    ts.course_end[:] = COURSE_END
    ts.radius[:] = RADIUS
    task.begin(SLOTS, sim, ts)
    return sim, ts


def move(sim: task.TaskInputs, x: Any, t: float) -> None:
    """Put each slot's first axle (wheel body 1) at ``x`` [m] at time ``t`` [s]."""
    sim.bodies[:, 1, B_X] = x
    sim.time[:] = t


def test_progress_term_is_the_weight_times_the_advance() -> None:
    """``progress_weight * dx`` with dx the first axle's advance over the step, negative backwards."""
    sim, ts = hand_built(progress_weight=2.5)
    move(sim, [1.0, -0.4], DT)
    task.step(SLOTS, sim, ts)
    np.testing.assert_allclose(ts.terms[:, task.T_PROGRESS], [2.5, -1.0], rtol=1e-15)
    move(sim, [1.5, -0.4], 2 * DT)
    task.step(SLOTS, sim, ts)  # the advance since the last step, not since the start
    np.testing.assert_allclose(ts.terms[:, task.T_PROGRESS], [1.25, 0.0], rtol=1e-15)
    np.testing.assert_array_equal(ts.reward, ts.terms.sum(axis=1))


@pytest.mark.parametrize(("penalty", "expected"), [("mean", 0.4), ("max", 0.5), ("any", 1.0)])
def test_slip_term_of_each_penalty(penalty: str, expected: float) -> None:
    """Slips (0.5, -0.7) over a 0.2 threshold: excesses 0.3 and 0.5 (of |slip|), so the mean 0.4, the
    max 0.5, any 1; slips (0.1, -0.15), under it: no penalty. Times ``-slip_weight``."""
    sim, ts = hand_built(slip_penalty=penalty, slip_threshold=0.2, slip_weight=2.0)
    sim.extra[0, :, W_SLIP] = (0.5, -0.7)
    sim.extra[1, :, W_SLIP] = (0.1, -0.15)
    task.step(SLOTS, sim, ts)
    assert ts.terms[0, task.T_SLIP] == pytest.approx(-2.0 * expected, rel=1e-12)
    assert ts.terms[1, task.T_SLIP] == 0.0


def test_energy_term_counts_only_drive_work() -> None:
    """``-energy_weight * max(dE, 0) / W``: 300 J of drive work cost 0.5 * 300 / 1000; energy given back
    (dE < 0) is not a reward."""
    sim, ts = hand_built(energy_weight=0.5)
    sim.scalars[:, SC_ENERGY] = (300.0, -200.0)
    task.step(SLOTS, sim, ts)
    assert ts.terms[0, task.T_ENERGY] == pytest.approx(-0.15, rel=1e-12)
    assert ts.terms[1, task.T_ENERGY] == 0.0
    sim.scalars[:, SC_ENERGY] = (400.0, -100.0)  # the change since the last step
    task.step(SLOTS, sim, ts)
    np.testing.assert_allclose(ts.terms[:, task.T_ENERGY], [-0.05, -0.05], rtol=1e-12)


def test_immobilised_after_the_min_time_when_crawling_not_when_reversing() -> None:
    """stuck_time 0.3 s (3 steps), stuck_distance 0.1 m, stuck_min_time 0.5 s: slot 0 crawls 0.01 m a
    step and is immobilised from 0.5 s on, not before; slot 1 reverses 0.2 m a step and never is."""
    sim, ts = hand_built(stuck_time=0.3, stuck_distance=0.1, stuck_min_time=0.5)
    for k in range(1, 11):
        t = k * DT
        move(sim, [0.01 * k, -0.2 * k], t)
        task.step(SLOTS, sim, ts)
        assert ts.flags[0, task.F_STUCK] == (t >= 0.5), t
        assert not ts.flags[1, task.F_STUCK], t


def test_immobilised_measures_the_distance_over_the_window() -> None:
    """A slot that drove 1 m in its first step and then stood still is immobilised only once the
    window of stuck_time (3 steps) holds no motion, even past stuck_min_time."""
    sim, ts = hand_built(stuck_time=0.3, stuck_distance=0.1, stuck_min_time=0.0)
    flagged = []
    for k in range(1, 7):
        move(sim, [1.0, 0.0], k * DT)
        task.step(SLOTS, sim, ts)
        flagged.append(bool(ts.flags[0, task.F_STUCK]))
        assert ts.flags[1, task.F_STUCK] == (k >= 3), k  # never moved: stuck once the window is full
    assert flagged == [False, False, False, True, True, True]


def test_sunk_when_the_mean_depth_passes_stuck_depth_radii() -> None:
    """Mean wheel depth above ``stuck_depth`` radii (0.9 * 0.5 m) is immobilised at once, before
    stuck_min_time: depths (0.5, 0.42) m (mean 0.46) are, (0.5, 0.38) (mean 0.44, one wheel deeper) not."""
    sim, ts = hand_built(stuck_depth=0.9, stuck_min_time=20.0)
    sim.out[0, :, st.O_DEPTH] = (0.5, 0.42)
    sim.out[1, :, st.O_DEPTH] = (0.5, 0.38)
    move(sim, [0.0, 0.0], DT)
    task.step(SLOTS, sim, ts)
    assert ts.flags[:, task.F_STUCK].tolist() == [True, False]


def test_stuck_penalty_is_paid_once_on_the_immobilising_step() -> None:
    """``-stuck_penalty`` on the step whose flag ends the episode immobilised, 0 on the steps before;
    slot 1, which crawls to the course end on the same step, reached the goal and pays nothing.
    The reward is the sum of the four terms."""
    sim, ts = hand_built(stuck_time=0.3, stuck_distance=0.1, stuck_min_time=0.5, stuck_penalty=7.5)
    for k in range(1, 6):
        move(sim, [0.01 * k, COURSE_END - 0.05 + 0.01 * k], k * DT)
        task.step(SLOTS, sim, ts)
        np.testing.assert_array_equal(ts.reward, ts.terms.sum(axis=1))
        assert ts.terms[0, task.T_STUCK] == (-7.5 if k == 5 else 0.0), k
        assert ts.flags[0, task.F_STUCK] == (k == 5), k
        assert ts.terms[1, task.T_STUCK] == 0.0, k
    assert ts.flags[1, task.F_STUCK] and ts.flags[1, task.F_REACHED]


def test_stuck_penalty_applies_to_the_sunk_flag_and_defaults_to_none() -> None:
    """High-centred (mean depth past ``stuck_depth`` radii) is immobilised too and pays the penalty;
    without ``stuck_penalty`` the same step's term is 0."""
    for penalty, expected in ((3.0, -3.0), (None, 0.0)):
        sim, ts = hand_built(**({} if penalty is None else {"stuck_penalty": penalty}))
        sim.out[0, :, st.O_DEPTH] = (0.5, 0.42)
        move(sim, [0.0, 0.0], DT)
        task.step(SLOTS, sim, ts)
        assert ts.flags[:, task.F_STUCK].tolist() == [True, False]
        assert ts.terms[:, task.T_STUCK].tolist() == [expected, 0.0]


@pytest.mark.parametrize("bad", [-1.0, float("nan"), 2e4])
def test_stuck_penalty_out_of_range_is_an_error_naming_it(bad: float) -> None:
    with pytest.raises(ParameterError, match="stuck_penalty"):
        RewardParams(stuck_penalty=bad)
    with pytest.raises(ParameterError, match="stuck_penalty"):
        gym.make("SoftSoil/LAV8x8-v1", stuck_penalty=bad)


def test_env_pays_the_stuck_penalty_when_it_ends_immobilised() -> None:
    """An 8x8 that never drives (zero torque) on dry sand is immobilised at ``stuck_min_time`` + the
    window; the last step's ``reward_stuck`` is ``-stuck_penalty`` and only the last step's, and the
    same seed without the penalty gives the same rewards less that term, bit for bit."""
    runs = []
    for penalty in (12.0, 0.0):
        env = gym.make("SoftSoil/LAV8x8-v1", stuck_penalty=penalty, stuck_min_time=1.0, stuck_time=0.5)
        env.reset(seed=4)
        rows = []
        for _ in range(200):
            _, r, term, trunc, info = env.step(np.zeros(8, dtype=np.float32))
            rows.append((r, info["reward_stuck"]))
            if term or trunc:
                break
        assert term and info["immobilised"] and not trunc
        runs.append(np.array(rows))
        env.close()
    pen, free = runs
    assert pen.shape == free.shape
    np.testing.assert_array_equal(pen[:-1, 1], 0.0)
    assert pen[-1, 1] == -12.0 and free[-1, 1] == 0.0
    np.testing.assert_array_equal(pen[:-1, 0], free[:-1, 0])
    assert pen[-1, 0] == free[-1, 0] - 12.0


def test_pitched_off_course_reached_and_out_of_bounds_flags() -> None:
    """|pitch| past the limit either way; the off-course scalar; the first axle at the course end
    (>=); the runtime guard on a hull at 150 m/s. Each flag on one slot only."""
    sim, ts = hand_built(pitch_limit=0.5)
    sim.bodies[:, HULL, B_ANGLE] = (-0.6, 0.4)
    move(sim, [COURSE_END, COURSE_END - 0.1], DT)
    sim.scalars[:, SC_OFF_COURSE] = (0.0, 1.0)
    sim.bodies[:, HULL, B_VX] = (1.0, 150.0)
    task.step(SLOTS, sim, ts)
    assert ts.flags[:, task.F_PITCHED].tolist() == [True, False]
    assert ts.flags[:, task.F_REACHED].tolist() == [True, False]
    assert ts.flags[:, task.F_OFF_COURSE].tolist() == [False, True]
    assert ts.flags[:, task.F_OUT_OF_BOUNDS].tolist() == [False, True]


def test_a_step_of_some_slots_leaves_the_others() -> None:
    """Stepping slot 1 alone writes its terms and flags and nothing of slot 0's."""
    sim, ts = hand_built()
    move(sim, [5.0, 5.0], DT)
    sim.bodies[:, HULL, B_ANGLE] = 1.0
    task.step(np.array([1], dtype=np.int64), sim, ts)
    assert ts.terms[0].tolist() == [0.0, 0.0, 0.0, 0.0] and not ts.flags[0].any()
    assert ts.terms[1, task.T_PROGRESS] == 5.0 and ts.flags[1, task.F_PITCHED]


def test_observation_follows_the_layout_clipped_to_its_bounds() -> None:
    """Per-wheel blocks (slip, sinkage, spin times rolling radius, deflection, load / static load), then
    hull speed, pitch and pitch rate, each clipped to the layout's bounds, as float32."""
    sim, ts = hand_built()
    sim.extra[0, :, W_SLIP] = (0.3, -5.0)
    sim.out[0, :, st.O_SINKAGE] = (0.1, 2.0)
    sim.extra[0, :, W_SPIN] = (4.0, 300.0)
    sim.out[0, :, st.O_DEFLECTION] = (0.02, 0.03)
    sim.out[0, :, st.O_LOAD] = (250.0, 1e5)
    sim.bodies[0, HULL, [B_VX, B_ANGLE, B_OMEGA]] = (3.0, -0.1, 25.0)
    task.step(SLOTS, sim, ts)
    expected = np.array([0.3, -1.0, 0.1, 1.0, 2.0, 50.0, 0.02, 0.03, 0.5, 10.0, 3.0, -0.1, 20.0], dtype=np.float32)
    assert ts.obs.dtype == np.float32
    np.testing.assert_array_equal(ts.obs[0], expected)
    lo, hi = task.observation_bounds(task.observation_layout(N_W))
    assert np.all(ts.obs >= lo) and np.all(ts.obs <= hi)


@pytest.mark.parametrize(("layout", "size"), [(task.VEHICLE_LAYOUT, 43),
                                              (task.observation_layout(1, ("carriage_speed",)), 6)])
def test_observation_table_rows_match_the_layout(layout: tuple[task.ObservationEntry, ...], size: int) -> None:
    """One table row per block, its index range the block's place in the vector, the ranges
    contiguous and covering the whole vector (43 for the 8x8, 6 for the single-wheel rig)."""
    rows = task.observation_table(layout).split("\n")[2:]
    assert len(rows) == len(layout)
    i = 0
    for row, entry in zip(rows, layout):
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        lo, _, hi = cells[0].partition("-")
        assert (int(lo), int(hi or lo)) == (i, i + entry.size - 1), row
        assert cells[1] == entry.description and cells[2] == entry.unit
        i += entry.size
    assert i == size == sum(e.size for e in layout) == task.observation_bounds(layout)[0].shape[0]
    if layout is task.VEHICLE_LAYOUT:
        assert task.OBS_SIZE == 43


def _reference_terms(rp: Any, slip: np.ndarray, weight: float, progress: float, energy: float) -> dict[str, float]:
    """The env docstring's reward formulas, written out with numpy (an independent reference)."""
    excess = np.maximum(np.abs(slip) - rp.slip_threshold, 0.0)
    measure = {"mean": np.mean(excess), "max": np.max(excess), "any": float(np.any(excess > 0.0))}[rp.slip_penalty]
    return {"reward_progress": rp.progress_weight * progress, "reward_slip": -rp.slip_weight * float(measure),
            "reward_energy": -rp.energy_weight * max(energy, 0.0) / weight}


def _reference_obs(sim: Any) -> np.ndarray:
    """The env docstring's observation table, written out from the simulation's readings."""
    from softsoil_env.layout import WS_RADIUS

    static = sim.vehicle_params.gross_mass * 9.80665 / 8
    obs = np.concatenate((sim.wheel_slip, sim.wheel_sinkage, sim.wheel_spin * sim.wheel_state[:, WS_RADIUS],
                          sim.tire_deflection, sim.wheel_load / static, (sim.speed, sim.pitch, sim.pitch_rate)))
    lo, hi = softsoil_env.envs.task.observation_bounds(softsoil_env.envs.task.VEHICLE_LAYOUT)
    return np.clip(obs.astype(np.float32), lo, hi)


@pytest.mark.parametrize("penalty", ["mean", "max", "any"])
def test_compiled_observation_and_reward_agree_with_their_formulas(penalty: str) -> None:
    """The compiled task's observation and reward terms equal the docstring's formulas
    evaluated on the simulation's readings, for each slip penalty; full torque on sand
    makes the slip exceed a 5 % threshold, so the penalty is not trivially zero."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", slip_penalty=penalty, slip_threshold=0.05).unwrapped
    env.reset(seed=2)
    sim = env.sim
    a = np.full(8, 1.0, dtype=np.float32)
    penalised = 0
    for _ in range(30):
        x0, e0 = sim.position, sim.energy_drive
        obs, reward, *_, info = env.step(a)
        np.testing.assert_allclose(obs, _reference_obs(sim), rtol=1e-6, atol=1e-7)
        ref = _reference_terms(env.reward_params, sim.wheel_slip, sim.vehicle_params.gross_mass * 9.80665,
                               sim.position - x0, sim.energy_drive - e0)
        for k, v in ref.items():
            assert info[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
        assert reward == pytest.approx(sum(ref.values()), rel=1e-12, abs=1e-15)
        penalised += ref["reward_slip"] < 0.0
    assert penalised > 0, "the slip penalty never applied"

