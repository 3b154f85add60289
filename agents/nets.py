"""Policy networks for :mod:`agents.training.train`: a PPO policy whose action mean is bounded.

Why: SB3's ``MlpPolicy`` has an unbounded Gaussian mean, and the env clips actions to
``[-1, 1]``. On soft soil the distance reward pushes the drive torque of some wheels to
the limit; their mean then runs past +1, every sample is clipped to +1, all samples
give the same outcome, and the slip penalty has no gradient left to pull the mean
back below the limit (measured: the shipped ``ppo_dry_sand`` had means of 1.7 on the
wheel that slipped at launch, with a standard deviation of 0.16).
:class:`TanhMeanPolicy` passes the mean through ``tanh``, so it stays inside
``(-1, 1)``: at least about half the samples fall below the limit, and their
outcome tells the policy whether less torque would have paid. The Gaussian, its
log-probability and PPO's update are SB3's own; only the mean's range changes.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

SAVED_MODULES = ("agents.nets", "softsoil_agents.nets")
"""This module's import names: ``agents.nets`` in the repository, ``softsoil_agents.nets`` installed."""
ACTION_NET_KEYS = ("action_net.weight", "action_net.bias")
"""The mean layer's parameters in a plain ``MlpPolicy`` state dict."""


class TanhMeanPolicy(ActorCriticPolicy):
    """``MlpPolicy`` with ``tanh`` on the Gaussian mean (see the module docstring).

    The state dict names the mean layer ``action_net.0.*`` (``action_net.*`` in a
    plain ``MlpPolicy``); :func:`adapt_state_dict` converts one into the other.
    """

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        # The same Linear (already initialised, already in the optimizer) followed by tanh.
        self.action_net = nn.Sequential(self.action_net, nn.Tanh())


def adapt_state_dict(state: Mapping[str, torch.Tensor], target: nn.Module) -> dict[str, torch.Tensor]:
    """A policy state dict renamed for ``target``: a plain ``MlpPolicy``'s mean layer into a
    :class:`TanhMeanPolicy` (``action_net.*`` -> ``action_net.0.*``), and back.

    Warm-starting a bounded-mean policy from a plain one keeps every weight; the
    mean becomes ``tanh`` of the old one (which was clipped to ``[-1, 1]`` anyway).
    Between a plain Gaussian and gSDE (``use_sde``), whose ``log_std`` shapes differ,
    the target keeps its own ``log_std`` (its ``log_std_init``).
    """
    out = dict(state)
    own = target.state_dict()
    if "log_std" in out and "log_std" in own and out["log_std"].shape != own["log_std"].shape:
        # A plain Gaussian's log_std (one per action) and gSDE's (per latent feature and action)
        # do not convert: a warm start across the two keeps the target's initial exploration.
        out["log_std"] = own["log_std"]
    bounded = isinstance(target, TanhMeanPolicy)
    for key in ACTION_NET_KEYS:
        bounded_key = key.replace("action_net.", "action_net.0.")
        if bounded and key in out:
            out[bounded_key] = out.pop(key)
        elif not bounded and bounded_key in out:
            out[key] = out.pop(bounded_key)
    return out


def saved_policy_objects(model_zip: str | Path) -> dict[str, Any]:
    """SB3 ``custom_objects`` that load ``model_zip`` (``PPO.load(..., custom_objects=...)``).

    A model saves its policy class pickled by module name. A :class:`TanhMeanPolicy` saved
    under one import name of this package (:data:`SAVED_MODULES`: the shipped policies were
    trained in the repository, as ``agents.nets``) would not unpickle under the other, so it
    is given by this module's class instead. Empty for any other policy class, and for a
    file that is not a model (SB3's ``load`` then reports it).
    """
    try:
        with zipfile.ZipFile(model_zip) as zf:
            data = json.loads(zf.read("data"))
        module = data["policy_class"]["__module__"]
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return {}
    return {"policy_class": TanhMeanPolicy} if module in SAVED_MODULES else {}
