"""Behaviour cloning of a baseline controller, as the starting point of PPO (``softsoil.pretrain``).

Why: on the mixed course a wheel on clayey soil spins at launch from about 60 % of full
torque on; a PPO policy that has learned to launch at 85 % sits on a flat stretch of
its reward (every nearby torque spins the wheel too), and per-step Gaussian noise
does not find the gentle launch 40 points below (measured: fine-tuning 0.4-1 M steps,
with more exploration and with gSDE, left 2.7-2.9 s of excess slip in every
clayey-soil start). Starting from a copy of the slip controller puts PPO on the far
side of that cliff; the learned policy stays a plain network from observation to
torque (the controller is only its teacher, not part of it), and PPO then improves
on it with the env's reward.

What it does, before the first PPO update:

1. runs the teacher (:mod:`agents.baselines`, e.g. ``slip_control``) for ``steps``
   env steps on single envs of the training id and keyword arguments, seeded
   ``seed + 2000, seed + 2001, ...`` (below :mod:`agents.evaluate`'s seeds);
2. adds those observations to the ``VecNormalize`` observation statistics, and their
   discounted returns to its return statistics;
3. fits the policy's action mean to the teacher's actions and its value to the
   normalised discounted returns (mean squared errors, Adam, ``epochs`` passes in
   minibatches of ``batch_size``), the log standard deviation left as configured.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from agents.baselines import BASELINES, make_baseline
from agents.common import AgentError, make_env

PRETRAIN_DEFAULTS: dict[str, Any] = {"teacher": "slip_control", "steps": 100_000, "epochs": 30, "batch_size": 256,
                                     "learning_rate": 1e-3}
"""Keys of ``softsoil.pretrain`` and their defaults."""
PRETRAIN_SEED_OFFSET = 2000
"""The teacher's episodes are seeded from ``seed + PRETRAIN_SEED_OFFSET`` on."""
TARGET_LIMIT = 0.98
"""Teacher actions are clipped to +-this for the fit: a tanh-bounded mean reaches +-1 only at infinity."""


@dataclass(frozen=True)
class PretrainConfig:
    """A checked ``softsoil.pretrain`` block."""

    teacher: str
    steps: int
    epochs: int
    batch_size: int
    learning_rate: float


def pretrain_config(where: str, value: Any) -> PretrainConfig | None:
    """``softsoil.pretrain`` (``None``, or a mapping of :data:`PRETRAIN_DEFAULTS` keys), checked.

    Raises:
        AgentError: not a mapping, an unknown key, an unknown teacher or a bad number (named).
    """
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise AgentError(f"{where}: softsoil.pretrain = {value!r}: expected a mapping with keys "
                         f"{sorted(PRETRAIN_DEFAULTS)}, or null")
    unknown = sorted(set(value) - set(PRETRAIN_DEFAULTS))
    if unknown:
        raise AgentError(f"{where}: softsoil.pretrain.{unknown[0]}: unknown key; expected any of "
                         f"{sorted(PRETRAIN_DEFAULTS)}")
    v = {**PRETRAIN_DEFAULTS, **value}
    teacher = str(v["teacher"])
    if teacher.partition(":")[0] not in BASELINES:
        raise AgentError(f"{where}: softsoil.pretrain.teacher = {teacher!r}: expected one of {sorted(BASELINES)}")
    for key in ("steps", "epochs", "batch_size"):
        x = v[key]
        if isinstance(x, bool) or not isinstance(x, int) or x < 1:
            raise AgentError(f"{where}: softsoil.pretrain.{key} = {x!r}: expected a whole number >= 1")
    lr = v["learning_rate"]
    if isinstance(lr, bool) or not isinstance(lr, (int, float)) or not (math.isfinite(lr) and 0.0 < lr <= 1.0):
        raise AgentError(f"{where}: softsoil.pretrain.learning_rate = {lr!r}: expected a number in (0, 1]")
    return PretrainConfig(teacher, int(v["steps"]), int(v["epochs"]), int(v["batch_size"]), float(lr))


def collect(cfg: PretrainConfig, env_id: str, env_kwargs: Mapping[str, Any], seed: int, gamma: float
            ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.float64], int]:
    """The teacher's observations, actions and discounted returns-to-go over ``cfg.steps`` env steps.

    Returns-to-go stop at the episode's end (a time-limit truncation is not
    bootstrapped: the value fit is a starting point, PPO corrects it).

    Returns:
        ``(obs, actions, returns, episodes)``.
    """
    env = make_env(env_id, env_kwargs)
    try:
        teacher = make_baseline(cfg.teacher, env)
        obs_l: list[npt.NDArray[np.float32]] = []
        act_l: list[npt.NDArray[np.float32]] = []
        ret_l: list[npt.NDArray[np.float64]] = []
        n, ep = 0, 0
        while n < cfg.steps:
            s = seed + PRETRAIN_SEED_OFFSET + ep
            obs, info = env.reset(seed=s)
            teacher.reset(s)
            rewards: list[float] = []
            while True:
                a = np.asarray(teacher.act(obs, info), dtype=np.float32)
                obs_l.append(np.asarray(obs, dtype=np.float32))
                act_l.append(a)
                obs, r, terminated, truncated, info = env.step(a)
                rewards.append(float(r))
                if terminated or truncated:
                    break
            g, ret = 0.0, np.empty(len(rewards))
            for t in range(len(rewards) - 1, -1, -1):
                g = rewards[t] + gamma * g
                ret[t] = g
            ret_l.append(ret)
            n += len(rewards)
            ep += 1
    finally:
        env.close()
    obs_a = np.stack(obs_l)[:cfg.steps]
    act_a = np.stack(act_l)[:cfg.steps]
    return obs_a, act_a, np.concatenate(ret_l)[:cfg.steps], ep


def behaviour_clone(model: Any, venv: Any, cfg: PretrainConfig, env_id: str, env_kwargs: Mapping[str, Any],
                    seed: int, gamma: float) -> dict[str, Any]:
    """Fit ``model``'s policy (SB3 PPO) to the teacher; update ``venv``'s ``VecNormalize`` statistics.

    Returns:
        What was done, for ``meta.json``: teacher, steps, episodes, the final action and
        value losses (mean squared error; actions in the env's ``[-1, 1]`` units).
    """
    import torch

    obs, act, ret, episodes = collect(cfg, env_id, env_kwargs, seed, gamma)
    norm = getattr(venv, "obs_rms", None) is not None
    if norm:
        venv.obs_rms.update(obs.astype(np.float64))
        venv.ret_rms.update(ret)
        obs_n = venv.normalize_obs(obs)
        ret_n = ret / np.sqrt(venv.ret_rms.var + venv.epsilon)
    else:
        obs_n, ret_n = obs, ret
    policy = model.policy
    x = torch.as_tensor(np.asarray(obs_n, dtype=np.float32))
    y = torch.as_tensor(np.clip(act, -TARGET_LIMIT, TARGET_LIMIT), dtype=torch.float32)
    v = torch.as_tensor(np.asarray(ret_n, dtype=np.float32))
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    opt = torch.optim.Adam(params, lr=cfg.learning_rate)
    gen = torch.Generator().manual_seed(seed)
    n = x.shape[0]
    pi_loss = vf_loss = torch.zeros(())
    policy.set_training_mode(True)
    for _ in range(cfg.epochs):
        order = torch.randperm(n, generator=gen)
        for start in range(0, n, cfg.batch_size):
            idx = order[start:start + cfg.batch_size]
            latent_pi, latent_vf = policy.mlp_extractor(policy.extract_features(x[idx]))
            pi_loss = ((policy.action_net(latent_pi) - y[idx]) ** 2).mean()
            vf_loss = ((policy.value_net(latent_vf).squeeze(-1) - v[idx]) ** 2).mean()
            opt.zero_grad()
            (pi_loss + 0.5 * vf_loss).backward()
            opt.step()
    policy.set_training_mode(False)
    with torch.no_grad():
        latent_pi, latent_vf = policy.mlp_extractor(policy.extract_features(x))
        pi_final = float(((policy.action_net(latent_pi) - y) ** 2).mean())
        vf_final = float(((policy.value_net(latent_vf).squeeze(-1) - v) ** 2).mean())
    return {"teacher": cfg.teacher, "steps": int(n), "episodes": episodes, "epochs": cfg.epochs,
            "action_mse": pi_final, "value_mse": vf_final}
