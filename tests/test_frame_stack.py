"""An observation history (rl-zoo3's ``frame_stack``): agents.training.train stacks with SB3's
VecFrameStack, agents.evaluation.evaluate's FrameStackPolicy rebuilds the same stack for one env, bit for
bit, a trained policy records and reloads it, and bad settings are named."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env  # noqa: F401  (registers the ids)
from agents.common import AgentError
from agents.controllers.residual import ResidualPolicy
from agents.evaluation.evaluate import FrameStackPolicy, TrainedPolicy, load_trained, stacked_space
from agents.evaluation.metrics import run_episode
from agents.training.train import train
from agents.training.train_config import MAX_FRAME_STACK, algo_kwargs, config_from_dict

ENV = "SoftSoil/LAV8x8-DrySand-v1"
SHORT = {"time_limit": 2.0}


class _Recorder:
    """A stand-in network: records what it sees, acts by a fixed rule of the step count."""

    name = "recorder"

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Any, info: Any) -> np.ndarray:
        self.seen.append(np.array(obs, dtype=np.float32))
        return np.full(8, 0.2 + 0.1 * np.sin(len(self.seen)), dtype=np.float32)


def test_the_frame_stack_policy_sees_what_vec_frame_stack_gives_in_training() -> None:
    """Over two episodes (the first ends at the time limit, the next starts from zeros), the
    stacks FrameStackPolicy builds from one env's observations are VecFrameStack's, bit for bit."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack

    n = 3
    venv = VecFrameStack(DummyVecEnv([lambda: gym.make(ENV, **SHORT)]), n)
    venv.seed(4)
    stacked = [venv.reset()[0]]
    rule = _Recorder()
    for _ in range(55):  # 40 steps an episode: the second starts inside
        obs, _, _, _ = venv.step(rule.act(None, None)[None, :])
        stacked.append(obs[0])
    venv.close()

    env = gym.make(ENV, **SHORT)
    d = int(env.observation_space.shape[0])
    inner = _Recorder()
    policy = FrameStackPolicy(inner, n, d)
    seed: int | None = 4
    obs, info = env.reset(seed=seed)
    policy.reset(seed)
    for _ in range(56):
        action = policy.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            obs, info = env.reset()
            policy.reset(None)
    env.close()
    assert stacked[0].shape == (n * d,) and stacked_space(env.observation_space, n).shape == (n * d,)
    assert np.all(stacked[0][: (n - 1) * d] == 0.0)  # zeros before the first observation
    assert len(inner.seen) == 56
    for k, (ours, theirs) in enumerate(zip(inner.seen, stacked)):
        assert np.array_equal(ours, theirs), k


def _tiny(frame_stack: Any, **softsoil: Any) -> dict[str, Any]:
    return {ENV: {"n_envs": 2, "n_timesteps": 128, "policy": "MlpPolicy", "n_steps": 64, "batch_size": 64,
                  "n_epochs": 1, "env_kwargs": SHORT, "frame_stack": frame_stack},
            "softsoil": {"algo": "ppo", "seed": 7, "eval_freq": 64, "eval_episodes": 1, "checkpoint_freq": 0,
                         **softsoil}}


def test_a_policy_trained_on_a_history_records_it_and_evaluates_on_it(tmp_path: Path) -> None:
    cfg = config_from_dict(_tiny(4), source=None)
    assert cfg.frame_stack == 4 and "frame_stack" not in algo_kwargs(cfg)
    train(cfg, tmp_path / "run", progress_bar=False)
    assert json.loads((tmp_path / "run" / "meta.json").read_text())["frame_stack"] == 4
    env = gym.make(ENV, **SHORT)
    for folder in (tmp_path / "run", tmp_path / "run" / "eval" / "best"):
        policy = load_trained(folder, env)
        assert isinstance(policy, FrameStackPolicy) and isinstance(policy.inner, TrainedPolicy)
        assert policy.inner.model.observation_space.shape == (4 * env.observation_space.shape[0],)
        first = run_episode(env, policy, 5, "history")
        again = run_episode(env, load_trained(folder, env), 5, "history")
        assert first.distance_m == again.distance_m and np.isfinite(first.distance_m)
    env.close()


def test_a_history_under_a_residual_reloads_as_the_sum_of_the_two(tmp_path: Path) -> None:
    cfg = config_from_dict(_tiny(2, eval_freq=0, residual={"base": "slip_control", "scale": 0.25}), source=None)
    train(cfg, tmp_path / "run", progress_bar=False)
    policy = load_trained(tmp_path / "run", gym.make(ENV, **SHORT))
    assert isinstance(policy, ResidualPolicy) and isinstance(policy.inner, FrameStackPolicy)


@pytest.mark.parametrize("value", [0, 1, MAX_FRAME_STACK + 1, True, "4", 2.5])
def test_a_bad_frame_stack_is_named(value: Any) -> None:
    with pytest.raises(AgentError, match=rf"frame_stack = {value!r}: expected a whole number from 2 to"):
        config_from_dict(_tiny(value), source=None)


def test_a_frame_stack_with_behaviour_cloning_is_refused() -> None:
    with pytest.raises(AgentError, match=r"frame_stack = 3 with softsoil\.pretrain"):
        config_from_dict(_tiny(3, pretrain={"teacher": "slip_control"}), source=None)
