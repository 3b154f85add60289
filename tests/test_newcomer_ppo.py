"""The default action space learns: plain stable-baselines3 PPO, as a newcomer writes it, drives."""

from __future__ import annotations

import gymnasium as gym
import pytest

import softsoil_env  # noqa: F401


@pytest.mark.slow
def test_plain_sb3_ppo_on_the_default_action_space_learns_to_drive() -> None:
    """``make_vec_env`` + ``VecNormalize`` + ``PPO("MlpPolicy")`` with SB3's defaults, 50,000 steps on
    ``SoftSoil/LAV8x8-DrySand-v1`` with the env's default arguments: the deterministic policy drives
    on an unseen episode (with signed torques, ``torque_range=(-1, 1)``, the same script stays at a standstill)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize(make_vec_env("SoftSoil/LAV8x8-DrySand-v1", n_envs=4, seed=0))
    model = PPO("MlpPolicy", venv, seed=0, device="cpu").learn(total_timesteps=50_000)
    venv.training = False
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1")
    obs, info = env.reset(seed=10000)
    done = False
    while not done:
        action, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    print(f"distance {info['position_m']:.1f} m, immobilised {bool(info['immobilised'])}")
    assert info["position_m"] > 100.0 and not info["immobilised"]
