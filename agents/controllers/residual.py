"""Residual policies: a learned correction on top of a classical traction controller.

A residual policy (Silver et al. 2018, *Residual policy learning*, arXiv:1812.06298; Johannink
et al. 2019, *Residual reinforcement learning for robot control*, ICRA) acts as

    a = clip(a_base(obs, info) + scale * a_res, -1, 1)

where ``a_base`` is a baseline of :mod:`agents.controllers.baselines` (``slip_control`` by default) built
for the env, and ``a_res`` in ``[-1, 1]^n`` is the network's output. A residual of zero is the
baseline itself, so training starts from the classical controller and learns where to depart
from it. ``softsoil.residual`` in an :mod:`agents.training.train` config (``{base: slip_control, scale:
0.5}``) trains one: every training and evaluation env is wrapped in :class:`ResidualEnv`, the
network sees the env's own observation, and ``meta.json`` records the setting, from which
:func:`agents.evaluation.evaluate.load_trained` rebuilds the same sum (:class:`ResidualPolicy`) for
evaluation. The baseline keeps its own state (the slip controller's integrator) across the
episode exactly as in training, and its anti-windup reads the torque applied (``info``), the
residual included.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from ..common import AgentError
from .baselines import BASELINES, EnvSpec, Policy, make_baseline, parse_spec

Action = npt.NDArray[np.float32]

#: The residual's largest scale [action units]: 2 lets the residual reach any action from any base.
MAX_SCALE = 2.0


@dataclass(frozen=True)
class ResidualSettings:
    """What a residual policy adds its output to."""

    base: str = "slip_control"
    """The baseline spec (``name`` or ``name:key=value,...``, :func:`agents.controllers.baselines.make_baseline`)."""
    scale: float = 0.5
    """The residual's scale [action units]: output ``a_res`` in [-1, 1] adds ``scale * a_res``."""

    def as_dict(self) -> dict[str, Any]:
        """The settings as ``meta.json`` records them."""
        return {"base": self.base, "scale": self.scale}


def residual_settings(where: str, value: Any) -> ResidualSettings | None:
    """``softsoil.residual`` of a config (``None``, or a mapping with ``base`` and ``scale``), checked.

    Raises:
        AgentError: not a mapping, an unknown key, an unknown baseline or parameter, or a scale
            outside ``(0, MAX_SCALE]``; the message names the value.
    """
    if value is None:
        return None
    key = f"{where}: softsoil.residual"
    if not isinstance(value, Mapping):
        raise AgentError(f"{key} = {value!r}: expected a mapping such as {{base: slip_control, scale: 0.5}}")
    unknown = sorted(set(value) - {"base", "scale"})
    if unknown:
        raise AgentError(f"{key}: unknown key(s) {unknown}; expected base and scale")
    base = value.get("base", ResidualSettings.base)
    scale = value.get("scale", ResidualSettings.scale)
    if not isinstance(base, str):
        raise AgentError(f"{key}.base = {base!r}: expected a baseline name, one of {sorted(BASELINES)}")
    name, _ = parse_spec(base)  # an unknown name: AgentError listing the names
    if name == "random":
        raise AgentError(f"{key}.base = {base!r}: expected a controller, not the random policy")
    if not (isinstance(scale, (int, float)) and not isinstance(scale, bool) and math.isfinite(scale)
            and 0.0 < scale <= MAX_SCALE):
        raise AgentError(f"{key}.scale = {scale!r}: expected 0 < scale <= {MAX_SCALE:g} [action units]")
    return ResidualSettings(base=base, scale=float(scale))


def settings_from_meta(meta: Mapping[str, Any]) -> ResidualSettings | None:
    """The residual settings a trained policy's ``meta.json`` records (``None``: not a residual policy).

    Raises:
        AgentError: a bad record.
    """
    return residual_settings("meta.json", meta.get("residual"))


def combine(base_action: npt.ArrayLike, residual: npt.ArrayLike, scale: float) -> Action:
    """``clip(base + scale * residual, -1, 1)``: the action a residual policy sends to the env.

    Raises:
        AgentError: the two have different shapes.
    """
    b = np.asarray(base_action, dtype=np.float64).reshape(-1)
    r = np.clip(np.asarray(residual, dtype=np.float64).reshape(-1), -1.0, 1.0)
    if b.shape != r.shape:
        raise AgentError(f"residual of shape {r.shape} for a base action of shape {b.shape}")
    return np.clip(b + scale * r, -1.0, 1.0).astype(np.float32)


class ResidualEnv(gym.Wrapper[Any, Any, Any, Any]):
    """An env whose actions are residuals on a baseline (:func:`combine`); spaces unchanged.

    The baseline is reset with each episode's seed and acts on the observation and ``info`` of the
    last reset or step, as it does in :func:`agents.evaluation.evaluate.run_episode`.
    """

    def __init__(self, env: gym.Env[Any, Any], settings: ResidualSettings) -> None:
        super().__init__(env)
        self.settings = settings
        self.base: Policy = make_baseline(settings.base, env)
        self._obs: Any = None
        self._info: Mapping[str, Any] = {}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.base.reset(seed)
        self._obs, self._info = obs, info
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise gym.error.ResetNeeded("ResidualEnv: call reset() before step()")
        a = combine(self.base.act(self._obs, self._info), action, self.settings.scale)
        obs, reward, term, trunc, info = self.env.step(a)
        self._obs, self._info = obs, info
        return obs, reward, term, trunc, info


class ResidualPolicy:
    """A trained residual network (``inner``, acting in ``[-1, 1]^n``) on its baseline: the
    evaluation side of :class:`ResidualEnv`."""

    def __init__(self, inner: Policy, settings: ResidualSettings, spec: EnvSpec) -> None:
        self.inner = inner
        self.name = getattr(inner, "name", "residual")
        self.settings = settings
        self.base: Policy = make_baseline(settings.base, spec)
        self.last_departure: Action | None = None
        """The last action minus the baseline's own (clipped to [-1, 1]) [action units]; ``None`` before one."""

    def reset(self, seed: int | None = None) -> None:
        self.base.reset(seed)
        self.inner.reset(seed)
        self.last_departure = None

    def act(self, obs: npt.ArrayLike, info: Mapping[str, Any]) -> Action:
        base = self.base.act(obs, info)
        action = combine(base, self.inner.act(obs, info), self.settings.scale)  # as ResidualEnv does
        applied_base = np.clip(np.asarray(base, dtype=np.float64).reshape(-1), -1.0, 1.0)
        self.last_departure = (action.astype(np.float64) - applied_base).astype(np.float32)
        return action
