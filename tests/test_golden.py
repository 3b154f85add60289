"""Golden trajectories: seeded episodes on every registered id, hashed.

A guard against any unintended change of a trajectory: every observation,
reward, end flag and numeric ``info`` entry of a handful of seeded episodes, single
and batched, is hashed and compared with ``tests/golden_hashes.json``.

A change that is meant to alter trajectories (new physics, a new ``info`` key)
regenerates the file on purpose, and says so in its commit::

    python tests/test_golden.py --write
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env  # noqa: F401  (registers the ids)
from softsoil_env import ENV_IDS, SINGLE_WHEEL_ID

GOLDEN = Path(__file__).with_name("golden_hashes.json")

#: (case name, id, env kwargs): every id on its defaults, plus the code paths that the
#: defaults do not take (other action modes, weight and speed ranges, the paper model,
#: a grade, a fixed pressure, other control and physics steps).
CASES: list[tuple[str, str, dict[str, Any]]] = [
    *[(env_id, env_id, {}) for env_id in ENV_IDS],
    ("per_axle_ranges", "SoftSoil/LAV8x8-DrySand-v1",
     {"action_mode": "per_axle", "gvw_klb": (20.0, 36.0), "initial_speed": (0.0, 4.0), "soil_scatter": 0.1}),
    ("shared_paper_grade", "SoftSoil/LAV8x8-LeanClay-v1",
     {"action_mode": "shared", "model": "paper", "grade_deg": 5.0, "inflation_kpa": 250.0}),
    ("mixed_fast_control", "SoftSoil/LAV8x8-Mixed-v1",
     {"control_hz": 50.0, "physics_dt": 0.004, "slip_penalty": "any", "stuck_min_time": 2.0}),
    ("max_penalty_reverse", "SoftSoil/LAV8x8-v1", {"slip_penalty": "max", "initial_speed": -2.0}),
]
SINGLE_WHEEL_CASES: list[tuple[str, dict[str, Any]]] = [
    ("single_wheel", {}),
    ("single_wheel_clay", {"terrain": "lean_clay", "load_kn": (10.0, 20.0)}),
]
#: A batch large enough to be split among threads (batch.PARALLEL_MIN_SLOTS).
THREADED = ("SoftSoil/LAV8x8-Mixed-v1", {"gvw_klb": (24.0, 32.0)}, 10)
STEPS = 60  # control steps per episode (3 s at 20 Hz)
EPISODES = 2
VEC_ENVS = 3
VEC_STEPS = 90


def _feed(h: Any, value: Any) -> None:
    """Hash one value: arrays by dtype, shape and bytes; dicts by sorted key."""
    if isinstance(value, dict):
        for key in sorted(value):
            h.update(key.encode())
            _feed(h, value[key])
    elif isinstance(value, (str, bytes)):
        h.update(value.encode() if isinstance(value, str) else value)
    elif isinstance(value, (list, tuple)):
        for v in value:
            _feed(h, v)
    else:
        a = np.asarray(value)
        if a.dtype == object:
            for v in a.ravel():
                _feed(h, v)
        else:
            h.update(str(a.dtype).encode() + str(a.shape).encode() + np.ascontiguousarray(a).tobytes())


def _actions(n: int, shape: tuple[int, ...], seed: int) -> np.ndarray:
    """Seeded actions: a positive bias (so the vehicle drives and digs) plus noise."""
    rng = np.random.default_rng(seed)
    return np.clip(0.5 + 0.6 * rng.standard_normal((n, *shape)), -1.0, 1.0).astype(np.float32)


def single_hash(env_id: str, kwargs: dict[str, Any]) -> str:
    """Hash of :data:`EPISODES` seeded episodes of :data:`STEPS` steps (or to their end)."""
    h = hashlib.sha256()
    env = gym.make(env_id, **kwargs)
    try:
        for ep in range(EPISODES):
            obs, info = env.reset(seed=100 + ep)
            _feed(h, [obs, info])
            acts = _actions(STEPS, env.action_space.shape, 200 + ep)
            for a in acts:
                obs, r, term, trunc, info = env.step(a)
                _feed(h, [obs, r, term, trunc, info])
                if term or trunc:
                    break
    finally:
        env.close()
    return h.hexdigest()


def vector_hash(env_id: str, kwargs: dict[str, Any], num_envs: int = VEC_ENVS) -> str:
    """Hash of the native batched env of ``num_envs`` envs over :data:`VEC_STEPS` steps (autoreset)."""
    h = hashlib.sha256()
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
    try:
        obs, info = envs.reset(seed=300)
        _feed(h, [obs, info])
        acts = _actions(VEC_STEPS, envs.action_space.shape, 400)
        for a in acts:
            _feed(h, list(envs.step(a)))
    finally:
        envs.close()
    return h.hexdigest()


def compute() -> dict[str, str]:
    """Every golden hash, by case."""
    out: dict[str, str] = {}
    for name, env_id, kwargs in CASES:
        out[f"{name}/single"] = single_hash(env_id, kwargs)
        out[f"{name}/vector"] = vector_hash(env_id, kwargs)
    out["threaded/vector"] = vector_hash(*THREADED)
    for name, kwargs in SINGLE_WHEEL_CASES:
        out[f"{name}/single"] = single_hash(SINGLE_WHEEL_ID, kwargs)
    return out


def _expected() -> dict[str, str]:
    return dict(json.loads(GOLDEN.read_text()))


@pytest.mark.parametrize("name,env_id,kwargs", CASES, ids=[c[0] for c in CASES])
def test_golden_single(name: str, env_id: str, kwargs: dict[str, Any]) -> None:
    assert single_hash(env_id, kwargs) == _expected()[f"{name}/single"]


@pytest.mark.parametrize("name,env_id,kwargs", CASES, ids=[c[0] for c in CASES])
def test_golden_vector(name: str, env_id: str, kwargs: dict[str, Any]) -> None:
    assert vector_hash(env_id, kwargs) == _expected()[f"{name}/vector"]


def test_golden_threaded_batch() -> None:
    assert vector_hash(*THREADED) == _expected()["threaded/vector"]


@pytest.mark.parametrize("name,kwargs", SINGLE_WHEEL_CASES, ids=[c[0] for c in SINGLE_WHEEL_CASES])
def test_golden_single_wheel(name: str, kwargs: dict[str, Any]) -> None:
    assert single_hash(SINGLE_WHEEL_ID, kwargs) == _expected()[f"{name}/single"]


def test_golden_file_covers_every_id() -> None:
    """Every registered id has a golden case, so a new id cannot slip past this guard."""
    ids = {env_id for _, env_id, _ in CASES} | {SINGLE_WHEEL_ID}
    assert set(ENV_IDS) | {SINGLE_WHEEL_ID} <= ids
    assert set(_expected()) == {f"{n}/single" for n, _, _ in CASES} | {f"{n}/vector" for n, _, _ in CASES} \
        | {f"{n}/single" for n, _ in SINGLE_WHEEL_CASES} | {"threaded/vector"}


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_golden.py --write   (regenerates tests/golden_hashes.json)")
    GOLDEN.write_text(json.dumps(compute(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
