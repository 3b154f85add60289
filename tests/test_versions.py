"""Every id is -v1, drive-only by default; every -v0 name is refused, single and batched, with what changed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env
from softsoil_env.envs.retired import RetiredEnvError

ALL_IDS = [*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID]


def test_every_id_is_v1_and_every_v0_name_is_retired() -> None:
    assert all(i.endswith("-v1") for i in ALL_IDS)
    assert sorted(softsoil_env.RETIRED_IDS.values()) == sorted(ALL_IDS)


@pytest.mark.parametrize("old_id", sorted(softsoil_env.RETIRED_IDS))
def test_a_v0_id_is_refused_with_its_successor_and_the_changes(old_id: str) -> None:
    new_id = softsoil_env.RETIRED_IDS[old_id]
    for make in (lambda: gym.make(old_id), lambda: gym.make(f"softsoil_env:{old_id}", gvw_klb=30.0)):
        with pytest.raises(RetiredEnvError, match=rf"{old_id} is retired: use {new_id}\..*torque_range=\(0, 1\)"):
            make()
    if old_id != "SoftSoil/SingleWheel-v0":
        with pytest.raises(RetiredEnvError, match="drive only by default"):
            gym.make_vec(old_id, num_envs=2, vectorization_mode="vector_entry_point")


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_the_default_drives_only_and_the_zero_action_asks_for_half_torque(env_id: str) -> None:
    env = gym.make(env_id)
    assert env.unwrapped.torque_range == (0.0, 1.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    torque = np.atleast_1d(info["torque_Nm"])
    np.testing.assert_allclose(torque, 0.5 * env.unwrapped.max_torque, rtol=1e-6)
    _, _, _, _, info = env.step(np.full(env.action_space.shape, -1.0, np.float32))
    assert np.all(np.atleast_1d(info["torque_Nm"]) == 0.0)  # the low end: no torque, never a brake
