"""``info`` that every library can read: numeric values only (numpy scalars in the single envs, arrays
in the vector env), the terrain as an id into ``terrain_names``, and one name per depth."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env

NUMERIC_SCALARS = (np.float64, np.int64)
BOOL_KEYS = ("excess_slip", "reached_goal", "immobilised", "pitched_over", "left_course", "out_of_bounds")


def _numeric_arrays(info: dict[str, Any], n: int) -> None:
    for key, v in info.items():
        if key in ("final_obs", "final_info"):
            continue
        assert isinstance(v, np.ndarray) and v.dtype != object and v.shape[0] == n, (key, type(v))
        assert v.dtype.kind in "fib", (key, v.dtype)


@pytest.mark.parametrize("env_id", list(softsoil_env.ENV_IDS))
def test_single_env_info_is_numpy_scalars_and_arrays(env_id: str) -> None:
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    _, _, _, _, step_info = env.step(env.action_space.sample())
    names = env.unwrapped.terrain_names
    for inf in (info, step_info):
        for key, v in inf.items():
            if key in BOOL_KEYS:  # 0-d: what both Gymnasium's SyncVectorEnv and TorchRL stack as bool
                assert isinstance(v, np.ndarray) and v.shape == () and v.dtype == np.bool_, (key, v)
            elif isinstance(v, np.ndarray):
                assert v.dtype.kind in "fi" and v.ndim == 1, (key, v.dtype)
            else:
                assert isinstance(v, NUMERIC_SCALARS), (key, type(v))
        assert isinstance(inf["terrain_id"], np.int64) and 0 <= inf["terrain_id"] < len(names)
    assert all(isinstance(n, str) for n in names) and len(names) >= 1
    env.close()


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_vector_info_is_numeric_arrays(mode: str) -> None:
    """The native batch and Gymnasium's own SyncVectorEnv (which stacks the single env's info)."""
    venv = gym.make_vec("SoftSoil/LAV8x8-MixedEval-v1", num_envs=3, vectorization_mode=mode)
    _, info = venv.reset(seed=0)
    _numeric_arrays({k: v for k, v in info.items() if not k.startswith("_")}, 3)
    _, _, _, _, info = venv.step(venv.action_space.sample())
    _numeric_arrays({k: v for k, v in info.items() if not k.startswith("_")}, 3)
    assert info["terrain_id"].dtype == np.int64 and info["segment_terrain_ids"].shape[0] == 3
    venv.close()


def test_same_step_final_info_is_numeric() -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v1", num_envs=2, autoreset_mode="SameStep", time_limit=0.1)
    venv.reset(seed=0)
    info: dict[str, Any] = {}
    for _ in range(3):
        *_, info = venv.step(venv.action_space.sample())
        if "final_info" in info:
            break
    assert "final_info" in info
    _numeric_arrays({k: v for k, v in info["final_info"].items() if not k.startswith("_")}, 2)
    venv.close()


def test_single_wheel_info_is_numpy_scalars() -> None:
    env = gym.make(softsoil_env.SINGLE_WHEEL_ID)
    _, info = env.reset(seed=0)
    _, _, _, _, step_info = env.step(env.action_space.sample())
    for inf in (info, step_info):
        for key, v in inf.items():
            if key in BOOL_KEYS:
                assert isinstance(v, np.ndarray) and v.shape == () and v.dtype == np.bool_, (key, v)
            else:
                assert isinstance(v, np.float64), (key, type(v))
        assert inf["depth_m"] >= inf["sinkage_m"] > 0.0
    env.close()


def test_terrain_id_follows_the_first_axle_over_a_mixed_course() -> None:
    env = gym.make("SoftSoil/LAV8x8-MixedEval-v1")
    _, info = env.reset(seed=0)
    starts, ids = info["segment_starts_m"], info["segment_terrain_ids"]
    for _ in range(40):
        _, _, _, _, info = env.step(np.ones(8, np.float32))
    k = int(np.searchsorted(starts, info["position_m"], side="right")) - 1
    assert info["terrain_id"] == ids[max(k, 0)]
    assert env.unwrapped.terrain_names == ("dry_sand", "lean_clay", "sandy_loam", "clayey_soil")


def test_depth_and_sinkage_are_two_quantities_under_two_names() -> None:
    """``mean_depth_m`` is the mean of the wheels' ``depth_m`` (below the original ground); ``sinkage_m``
    is below the surface met, so a rear wheel running in the front wheels' rut sinks less into it than
    its depth; the old ambiguous ``mean_sinkage_m`` is gone."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1")
    env.reset(seed=0)
    for _ in range(120):
        _, _, _, _, info = env.step(np.full(8, 0.6, np.float32))
    assert "mean_sinkage_m" not in info
    assert info["mean_depth_m"] == pytest.approx(float(np.mean(info["depth_m"])), rel=1e-12)
    rear = slice(2, 8)  # axles 2-4 in the ruts of the ones ahead
    assert np.all(info["sinkage_m"][rear] < info["depth_m"][rear])
    env.close()


@pytest.mark.parametrize("env_id", ["SoftSoil/LAV8x8-Randomised-v1", "SoftSoil/LAV8x8-MixedEval-v1"])
def test_batched_terrain_ids_are_the_single_envs_along_mixed_courses(env_id: str) -> None:
    """``info["terrain_id"]`` of each sub-env of a batch (read for all slots at once) is the single env's
    (read for its one slot), step by step, over courses whose soil changes under the first axle; and some
    sub-env does cross a segment boundary, so the lookup is exercised, not only its first segment."""
    n, seed, steps = 3, 21, 500
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=seed)
    action = np.ones((n, venv.single_action_space.shape[0]), dtype=np.float32)
    batched = [venv.step(action)[4]["terrain_id"].copy() for _ in range(steps)]
    venv.close()
    changed = False
    for i in range(n):
        env = gym.make(env_id)
        env.reset(seed=seed + i)
        for t in range(steps):
            _, _, term, trunc, info = env.step(action[i])
            assert info["terrain_id"] == batched[t][i], (i, t)
            changed |= info["terrain_id"] != batched[0][i]
            if term or trunc:
                break
        env.close()
    assert changed
