"""Nothing silently wrong (the physics side).

Time limits that follow the env's own ``time_limit`` [s] for any ``control_hz``;
pickle and deepcopy that resume the same trajectory bit for bit; the runtime guard
that ends an episode whose state leaves physical bounds (``info["out_of_bounds"]``);
and the constructor's refusals are tested in tests/test_spec.py.
"""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import softsoil_env
from softsoil_env.params import ParameterError
from softsoil_env.physics.contact import out_of_bounds

from helpers import same_bits

IDLE = {"stuck_min_time": 100.0, "course_length": 100.0}  # no torque, never immobilised: runs to the limit


def _steps_to_end(env: gym.Env, limit: int) -> tuple[int, bool, bool, dict]:
    idle = np.full(env.action_space.shape, -1.0, np.float32)  # no torque on the default drive-only range
    for k in range(1, limit + 1):
        _, _, term, trunc, info = env.step(idle)
        if term or trunc:
            return k, term, trunc, info
    return limit, False, False, info


# ---------------------------------------------------------------------- 1. time limits


@pytest.mark.parametrize(("hz", "limit_s", "steps"), [(100.0, 40.0, 4000), (40.0, 40.0, 1600), (20.0, 5.0, 100)])
def test_registered_ids_truncate_at_the_env_time_limit(hz: float, limit_s: float, steps: int) -> None:
    """No registry step limit: an episode is truncated at time_limit s of env time, whatever control_hz."""
    assert gym.spec("SoftSoil/LAV8x8-DrySand-v1").max_episode_steps is None
    kw = {} if limit_s == 40.0 else {"time_limit": limit_s}
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", control_hz=hz, **kw, **IDLE)
    env.reset(seed=0)
    k, term, trunc, info = _steps_to_end(env, steps + 10)
    assert (k, term, trunc) == (steps, False, True)
    assert info["time_s"] == pytest.approx(limit_s)


def test_every_id_has_no_step_limit() -> None:
    for env_id in (*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID):
        assert gym.spec(env_id).max_episode_steps is None, env_id


@pytest.mark.parametrize(("hz", "limit_s", "steps"), [(40.0, 40.0, 1600), (100.0, 5.0, 500)])
def test_vector_env_truncates_at_the_env_time_limit(hz: float, limit_s: float, steps: int) -> None:
    kw = {} if limit_s == 40.0 else {"time_limit": limit_s}
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        control_hz=hz, **kw, **IDLE)
    venv.reset(seed=0)
    idle = np.full((2, 8), -1.0, np.float32)
    for k in range(1, steps + 1):
        _, _, term, trunc, info = venv.step(idle)
        assert not term.any()
        if k < steps:
            assert not trunc.any(), k
    assert trunc.all()
    np.testing.assert_allclose(info["time_s"], limit_s)


# ---------------------------------------------------------------------- 2. pickle and deepcopy


def _copies(env: object) -> list[object]:
    return [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]


def _strip_wall_time(infos: list[dict]) -> list[dict]:
    """SB3's episode record carries a wall-clock time ``t``: the one thing a copy cannot share."""
    out = []
    for d in infos:
        d = dict(d)
        if "episode" in d:
            d["episode"] = {k: v for k, v in d["episode"].items() if k != "t"}
        out.append(d)
    return out


def test_single_env_pickle_and_deepcopy_resume_bit_for_bit() -> None:
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", time_limit=1.0)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(7):
        env.step(rng.uniform(-1, 1, 8).astype(np.float32))
    copies = _copies(env)
    actions = rng.uniform(-1, 1, (20, 8)).astype(np.float32)
    ends = 0
    for a in actions:
        ref = env.step(a)
        for c in copies:
            assert same_bits(c.step(a), ref)
        if ref[2] or ref[3]:  # the next episode too: the generator was copied
            ends += 1
            ref_reset = env.reset()
            for c in copies:
                assert same_bits(c.reset(), ref_reset)
    assert ends == 1  # 7 + 13 steps: the 1-s episode ended and the next one was compared


def test_single_env_pickles_before_reset_and_keeps_its_arguments() -> None:
    env = gym.make("SoftSoil/LAV8x8-LeanClay-v1", control_hz=40.0, gvw_klb=(24.0, 32.0))
    for c in _copies(env):
        assert c.unwrapped.sim_params == env.unwrapped.sim_params
        assert same_bits(c.reset(seed=1), env.reset(seed=1))


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_pickle_and_deepcopy_resume_bit_for_bit(mode: AutoresetMode) -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-Mixed-v1", num_envs=3, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, time_limit=1.0)
    venv.reset(seed=5)
    rng = np.random.default_rng(1)
    for k in range(15):
        a = rng.uniform(-1, 1, (3, 8)).astype(np.float32)
        if k == 3:
            a[1] = 1.0
        venv.step(a)
    copies = _copies(venv)
    for _ in range(20):  # through the episode ends at step 20 and the autoresets
        a = rng.uniform(-1, 1, (3, 8)).astype(np.float32)
        ref = venv.step(a)
        for c in copies:
            assert same_bits(c.step(a), ref)
    assert venv.unwrapped._steps.tolist() == copies[0].unwrapped._steps.tolist()


def test_sb3_vec_env_pickle_and_deepcopy_resume_bit_for_bit() -> None:
    from softsoil_env.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv("SoftSoil/LAV8x8-DrySand-v1", n_envs=3, seed=0, time_limit=1.0)
    venv.reset()
    rng = np.random.default_rng(2)
    for _ in range(12):
        venv.step(rng.uniform(-1, 1, (3, 8)).astype(np.float32))
    copies = _copies(venv)
    n_done = 0
    for _ in range(20):
        a = rng.uniform(-1, 1, (3, 8)).astype(np.float32)
        obs, rew, done, infos = venv.step(a)
        n_done += int(done.sum())
        for c in copies:
            o2, r2, d2, i2 = c.step(a)
            assert same_bits((o2, r2, d2), (obs, rew, done))
            assert same_bits(_strip_wall_time(i2), _strip_wall_time(infos))
    assert n_done == 3


# ---------------------------------------------------------------------- 3. the runtime guard


def test_out_of_bounds_rule() -> None:
    """The rule itself: finite, speeds and rim speeds up to 100 m/s, centres above -radius."""
    ok = np.zeros((9, 7))
    ok[:, 1] = 0.4
    ok[0, 1] = 1.5
    assert not out_of_bounds(ok, 0.5)
    for body, col, value in [(3, 2, 101.0), (0, 3, -101.0), (2, 1, -0.51), (0, 1, -0.6), (5, 5, 201.0),
                             (4, 0, np.nan), (0, 4, np.inf), (8, 3, -np.inf)]:
        bad = ok.copy()
        bad[body, col] = value
        assert out_of_bounds(bad, 0.5), (body, col, value)
    fast_hull_pitch = ok.copy()
    fast_hull_pitch[0, 5] = 300.0  # the hull's pitch rate is no rim speed (the pitch limit ends such episodes)
    assert not out_of_bounds(fast_hull_pitch, 0.5)


@pytest.mark.parametrize(("row", "col", "value"), [(slice(None), 2, 1e3), (1, 1, -2.0), (0, 3, -1e22),
                                                   (5, 5, 1e4), (2, 0, np.nan)])
def test_guard_ends_a_runaway_episode(row: int | slice, col: int, value: float) -> None:
    """A state forced out of bounds (the vehicle at 1e3 m/s, a wheel 2 m underground, a 1e22 m/s hull, a
    wheel spun to 1e4 rad/s, a NaN position): the step ends the episode, terminated with out_of_bounds.

    (One wheel alone at 1e3 m/s is not enough: its groove joint shares the momentum with the
    hull within the step, and the vehicle ends at a reachable speed.)"""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1")
    env.reset(seed=0)
    for _ in range(3):
        _, _, term, _, info = env.step(np.full(8, 0.5, np.float32))
        assert not term and not info["out_of_bounds"]
    vehicle = env.unwrapped.sim.vehicle
    state = vehicle.read_state().copy()
    state[row, col] = value
    vehicle.write_state(state)
    _, _, term, trunc, info = env.step(np.full(8, 0.5, np.float32))
    assert term and not trunc and info["out_of_bounds"]


def test_guard_in_the_vector_env() -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v1", num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    vehicle = venv.unwrapped.sims[1].vehicle
    state = vehicle.read_state().copy()
    state[:, 2] = 1e3  # the whole vehicle at 1e3 m/s
    vehicle.write_state(state)
    _, _, term, trunc, info = venv.step(np.zeros((3, 8), np.float32))
    assert term.tolist() == [False, True, False] and not trunc.any()
    assert info["out_of_bounds"].tolist() == [False, True, False]


def test_guard_in_the_single_wheel_env() -> None:
    env = gym.make(softsoil_env.SINGLE_WHEEL_ID)
    _, info = env.reset(seed=0)
    assert info["out_of_bounds"].shape == () and not info["out_of_bounds"]
    _, _, term, _, info = env.step(np.array([0.5], np.float32))
    assert not term and not info["out_of_bounds"]
    env.unwrapped._wheel.velocity = (1e3, 0.0)
    _, _, term, trunc, info = env.step(np.array([0.5], np.float32))
    assert term and not trunc and info["out_of_bounds"]


@pytest.mark.parametrize("env_id", [*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID])
def test_guard_never_fires_in_normal_episodes(env_id: str) -> None:
    """300 random-action steps (episodes of 10 s, so several starts) of every registered id."""
    env = gym.make(env_id, time_limit=10.0)
    env.action_space.seed(0)
    _, info = env.reset(seed=0)
    for _ in range(300):
        _, _, term, trunc, info = env.step(env.action_space.sample())
        assert not info["out_of_bounds"], info
        if term or trunc:
            env.reset()


@pytest.mark.parametrize("env_id", ["SoftSoil/LAV8x8-LeanClay-v1", "SoftSoil/LAV8x8-Mixed-v1"])
def test_guard_never_fires_at_the_edges_of_the_valid_ranges(env_id: str) -> None:
    """The coarsest physics step, the largest torque and start speed, light and heavy vehicles."""
    env = gym.make(env_id, physics_dt=0.005, max_torque=20000.0, initial_speed=(-30.0, 30.0), gvw_klb=(16.0, 40.0),
                   time_limit=5.0)
    env.action_space.seed(1)
    env.reset(seed=1)
    for _ in range(300):
        _, _, term, trunc, info = env.step(env.action_space.sample())
        assert not info["out_of_bounds"], info
        if term or trunc:
            env.reset()


# ---------------------------------------------------------------------- 4. reset options at the door


def test_reset_options_are_checked_as_the_constructor_arguments() -> None:
    """(The constructor's refusals: tests/test_spec.py::test_bad_constructor_arguments_raise_clear_errors.)"""
    env = gym.make("SoftSoil/LAV8x8-v1")
    with pytest.raises(ParameterError, match=r"initial_speed = 50\.0: expected -30\.\.30 m/s"):
        env.reset(seed=0, options={"initial_speed": 50.0})
    with pytest.raises(ParameterError, match=r"gvw_klb = \(24\.0, 500\.0\): expected .* klb"):
        env.reset(seed=0, options={"gvw_klb": (24.0, 500.0)})
    _, info = env.reset(seed=0, options={"initial_speed": (-30.0, 30.0), "gvw_klb": 32.0})
    assert info["gvw_klb"] == pytest.approx(32.0)


def test_a_reversing_vehicle_is_not_immobilised() -> None:
    """Moving backwards at 11 m/s past stuck_min_time is motion, not being stuck (it was flagged
    immobilised: the stuck rule measured forward progress only); a vehicle at rest still is."""
    env = gym.make("SoftSoil/LAV8x8-LeanClay-v1", initial_speed=-11.0, stuck_min_time=0.2, stuck_time=0.2,
                   time_limit=3.0, course_length=300.0)
    env.reset(seed=0)
    for _ in range(9):  # 0.45 s at 20 Hz coasting backwards, within the 10-m lead-in behind the start
        _, _, term, _, info = env.step(np.zeros(8, np.float32))
        assert not info["immobilised"], info["speed_mps"]
        assert not term
    assert info["speed_mps"] < -5.0
    still = gym.make("SoftSoil/LAV8x8-LeanClay-v1", stuck_min_time=0.2, stuck_time=0.2, time_limit=3.0)
    still.reset(seed=0)
    flagged = False
    for _ in range(40):
        _, _, term, _, info = still.step(np.zeros(8, np.float32))
        flagged |= bool(info["immobilised"])
        if term:
            break
    assert flagged
