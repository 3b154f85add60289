"""Copies are exact for every id, the single wheel included; a pickle carries its terrain's contents,
not its path; what a pickle keeps is bounded by the episode's time limit."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env
from softsoil_env import config
from softsoil_env.params import TerrainParams

WHEEL = softsoil_env.SINGLE_WHEEL_ID


def _drive(env: gym.Env, steps: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))


@pytest.mark.parametrize("kwargs", [{}, {"terrain": "lean_clay", "load_kn": (5.0, 15.0)},
                                    {"inflation_control": True}])
def test_single_wheel_copies_give_the_same_next_steps(kwargs: dict) -> None:
    env = gym.make(WHEEL, **kwargs).unwrapped
    env.reset(seed=3)
    _drive(env, 40)
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    a = np.full(env.action_space.shape, 0.7, np.float32)
    for _ in range(5):
        ref = env.step(a)
        for c in copies:
            got = c.step(a)
            assert got[1] == ref[1] and np.array_equal(got[0], ref[0]) and got[4] == ref[4]


def test_every_id_copies_exactly() -> None:
    for env_id in softsoil_env.ENV_IDS:
        env = gym.make(env_id).unwrapped
        env.reset(seed=1)
        _drive(env, 20)
        twin = pickle.loads(pickle.dumps(env))
        a = np.full(env.action_space.shape, 0.5, np.float32)
        assert env.step(a)[1] == twin.step(a)[1], env_id


def test_a_pickled_env_carries_its_terrains_contents_not_its_path(tmp_path: Path) -> None:
    path = tmp_path / "my_sand.yaml"
    path.write_text((config.preset_dir("terrains") / "dry_sand.yaml").read_text().replace("name: dry_sand",
                                                                                         "name: my_sand"))
    for make in (lambda: gym.make(WHEEL, terrain=str(path)), lambda: gym.make("SoftSoil/LAV8x8-v1",
                                                                              terrain=str(path))):
        env = make().unwrapped
        env.reset(seed=0)
        _drive(env, 10)
        blob = pickle.dumps(env)
        path.unlink()  # the file is gone: the copy needs none of it
        twin = pickle.loads(blob)
        a = np.full(env.action_space.shape, 0.4, np.float32)
        assert env.step(a)[1] == twin.step(a)[1]
        assert pickle.loads(pickle.dumps(twin)).step(a)[1] == twin.step(a)[1]  # a copy of the copy, file still gone
        carried = twin.spec.kwargs["terrain"]  # what gym.make(copy.spec) rebuilds from: the soil, not the file
        assert isinstance(carried, TerrainParams) and carried.name == "my_sand"
        path.write_text((config.preset_dir("terrains") / "dry_sand.yaml").read_text()
                        .replace("name: dry_sand", "name: my_sand"))


def test_what_a_pickle_keeps_is_bounded_by_the_time_limit() -> None:
    """20,000 steps of the rig kept 1.9 MB of torques; now a step past the time limit is refused and the
    record holds at most the limit's steps."""
    env = gym.make(WHEEL, time_limit=5.0).unwrapped
    env.reset(seed=0)
    a = np.zeros(1, np.float32)
    steps, trunc = 0, False
    while not trunc:
        _, _, term, trunc, _ = env.step(a)
        steps += 1
        assert not term
    assert steps == 100
    with pytest.raises(gym.error.ResetNeeded, match="time limit"):
        env.step(a)
    assert len(pickle.dumps(env)) < 8 * 100 + 20_000
    lav = gym.make("SoftSoil/LAV8x8-v1", time_limit=1.0, stuck_min_time=100.0).unwrapped
    lav.reset(seed=0)
    for _ in range(20):
        lav.step(np.zeros(8, np.float32))
    with pytest.raises(gym.error.ResetNeeded, match="time limit"):
        lav.step(np.zeros(8, np.float32))
