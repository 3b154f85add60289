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
