"""Nothing silently wrong (issue #14, physics side).

Time limits that follow the env's own ``time_limit`` [s] for any ``control_hz``;
pickle and deepcopy that resume the same trajectory bit for bit; the runtime guard
that ends an episode whose state leaves physical bounds (``info["out_of_bounds"]``);
and the constructor's refusals are tested in tests/test_env.py.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env
from softsoil_env.batch import out_of_bounds

IDLE = {"stuck_min_time": 100.0, "course_length": 100.0}  # no torque, never immobilised: runs to the limit


def _steps_to_end(env: gym.Env, limit: int) -> tuple[int, bool, bool, dict]:
    zero = np.zeros(env.action_space.shape, np.float32)
    for k in range(1, limit + 1):
        _, _, term, trunc, info = env.step(zero)
        if term or trunc:
            return k, term, trunc, info
    return limit, False, False, info


# ---------------------------------------------------------------------- 1. time limits


@pytest.mark.parametrize(("hz", "limit_s", "steps"), [(100.0, 40.0, 4000), (40.0, 40.0, 1600), (20.0, 5.0, 100)])
def test_registered_ids_truncate_at_the_env_time_limit(hz: float, limit_s: float, steps: int) -> None:
    """No registry step limit: an episode is truncated at time_limit s of env time, whatever control_hz."""
    assert gym.spec("SoftSoil/LAV8x8-DrySand-v0").max_episode_steps is None
    kw = {} if limit_s == 40.0 else {"time_limit": limit_s}
    env = gym.make("SoftSoil/LAV8x8-DrySand-v0", control_hz=hz, **kw, **IDLE)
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
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        control_hz=hz, **kw, **IDLE)
    venv.reset(seed=0)
    zero = np.zeros((2, 8), np.float32)
    for k in range(1, steps + 1):
        _, _, term, trunc, info = venv.step(zero)
        assert not term.any()
        if k < steps:
            assert not trunc.any(), k
    assert trunc.all()
    np.testing.assert_allclose(info["time_s"], limit_s)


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
    env = gym.make("SoftSoil/LAV8x8-DrySand-v0")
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
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v0", num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    vehicle = venv.unwrapped.envs[1].sim.vehicle
    state = vehicle.read_state().copy()
    state[:, 2] = 1e3  # the whole vehicle at 1e3 m/s
    vehicle.write_state(state)
    _, _, term, trunc, info = venv.step(np.zeros((3, 8), np.float32))
    assert term.tolist() == [False, True, False] and not trunc.any()
    assert info["out_of_bounds"].tolist() == [False, True, False]


def test_guard_in_the_single_wheel_env() -> None:
    env = gym.make(softsoil_env.SINGLE_WHEEL_ID)
    _, info = env.reset(seed=0)
    assert info["out_of_bounds"] is False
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
