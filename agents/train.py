"""Train a PPO or SAC policy on a LAV env with stable-baselines3, from a YAML in the rl-zoo3 layout.

::

    python -m agents.train --config configs/agents/ppo_dry_sand.yaml --out runs/ppo_dry_sand
    python -m agents.train --config configs/agents/ppo_dry_sand.yaml --out DIR --timesteps 20000 --seed 3
    python -m agents.train --config configs/agents/sac_dry_sand.yaml --out DIR --tensorboard
    python -m agents.train --config ppo_mixed --out DIR       # a shipped config by name

The YAML (``configs/agents/*.yaml``) is read strictly: a key given twice in a mapping
is an error (PyYAML would keep the last), and every key is used or refused. It has
two kinds of top-level key (any other, a misspelt ``softsoil`` say, is refused):

* an env id (e.g. ``SoftSoil/LAV8x8-DrySand-v0``; several blocks need ``--env``) with
  rl-zoo3's hyperparameter keys: ``n_timesteps`` (or ``--timesteps``), ``n_envs``
  (default 1), ``policy`` (default ``MlpPolicy``), ``normalize`` (default ``false``, as
  in rl-zoo3; ``true``, or a string/mapping of ``VecNormalize`` arguments among
  ``norm_obs``, ``norm_reward`` (default ``true`` both), ``clip_obs``, ``clip_reward``,
  ``epsilon``, ``gamma``, e.g. ``"dict(norm_obs=True, norm_reward=False)"``; the
  return statistics use the algorithm's ``gamma``, so a different ``gamma`` here is
  refused), ``policy_kwargs`` (a string evaluated with ``nn`` = ``torch.nn``, as
  rl-zoo3 does), schedules ``lin_<value>`` for ``learning_rate``/``clip_range``/
  ``clip_range_vf``; every other key goes to the algorithm's constructor, with SB3's
  defaults for those not given, and must be of the kind of SB3's default (a
  boolean, a whole number, a number; a whole number written ``!!float 1e5`` is passed
  as an integer). Refused: keys the algorithm does not take, rl-zoo3's
  ``env_wrapper``, ``frame_stack``, ``callback``, ``monitor_kwargs``, ..., and those
  set here (``seed``, ``device``, ``tensorboard_log``, ``verbose``). The same file
  therefore works with rl-zoo3, which ignores the other top-level keys::

      python -m rl_zoo3.train --algo ppo --env SoftSoil/LAV8x8-DrySand-v0 --gym-packages softsoil_env \\
          -conf configs/agents/ppo_dry_sand.yaml --seed 1 --env-kwargs course_length:1000.0

  (rl-zoo3 reads env keyword arguments from its command line, ``--env-kwargs key:value``,
  not from the YAML: repeat the ``softsoil.env_kwargs`` there.)
* ``softsoil:`` our settings (:data:`SOFTSOIL_DEFAULTS`), each with its default:
  ``algo`` (``ppo``; or ``sac``), ``seed`` (1), ``eval_freq`` (20 000) and
  ``checkpoint_freq`` (100 000; env steps, summed over the envs; 0 switches them off),
  ``eval_episodes`` (5), ``eval_seed`` (``seed + 1000``), ``env_kwargs`` (none; passed to
  ``gym.make``), ``vec_env`` (``native``; or ``dummy``, ``subproc``), ``device`` (``cpu``;
  or ``cuda``, ``cuda:N``, ``mps``, ``auto``: checked against the machine, where SB3
  would fall back to the CPU without a word), ``torch_threads`` (1), ``init_from``
  (none; a policy directory written by this tool, relative to the working directory:
  training starts from its network weights and normalisation statistics; the
  algorithm, network and observation layout must match),
  ``init_log_std`` (none; with ``init_from``: restart the actions' log standard
  deviation there, so that a policy whose actions sit at the limits explores back
  below them), ``bounded_mean`` (``false``; PPO with ``policy: MlpPolicy``: use
  :class:`agents.nets.TanhMeanPolicy`, whose action mean is ``tanh``-bounded inside
  the action limits, so that a torque at its limit still gets a gradient back below
  it; rl-zoo3 trains the plain ``MlpPolicy``), ``pretrain`` (none; PPO, not with
  ``init_from``: a mapping with the defaults ``{teacher: slip_control, steps: 100000,
  epochs: 30, batch_size: 256, learning_rate: 1e-3, dagger_iterations: 0,
  dagger_steps: 50000}``: before PPO, fit the policy to a baseline's actions, then
  DAgger rounds, see :mod:`agents.pretrain`; the cloned policy is saved in
  ``DIR/pretrained/``).

Seeds: the training envs are seeded ``seed, seed + 1, ... seed + n_envs - 1`` at their
first reset (later episodes draw from those generators), the evaluation env during
training ``eval_seed`` (default ``seed + 1000``). Keep both below 9000:
``agents.evaluate`` uses seeds from 10 000 on (a warning is printed otherwise).

Outputs in ``DIR``:

* ``model.zip``, ``vecnormalize.pkl``: the final policy and its observation/reward
  normalisation statistics (also written on Ctrl-C); ``meta.json``: algo, env id,
  env kwargs, seed, steps done, interrupted or not, throughput, versions;
  ``config.yaml``: the YAML as given. ``python -m agents.evaluate --policy DIR`` loads it.
* ``eval/evaluations.npz`` (SB3's EvalCallback log) and ``eval/best/`` (model,
  statistics and meta of the best evaluation so far: also a policy directory).
* ``checkpoints/model_<steps>_steps.zip`` with ``model_vecnormalize_<steps>_steps.pkl``.
* ``monitor/<i>.monitor.csv`` (per-episode return, length, time, and the env's
  ``position_m``, ``immobilised``, ``reached_goal``), ``progress.csv`` (SB3's logger),
  ``tb/`` with ``--tensorboard`` (needs the tensorboard package).

A progress bar goes to stderr: SB3's rich bar when ``rich`` is installed, otherwise a
plain tqdm bar. Ctrl-C stops training, saves the model and statistics and exits with
code 130. Bad input (a missing or malformed YAML, an unknown key, algo or env id, a
non-positive step count) prints one ``train: error: ...`` line and exits with code 2.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import platform
import shutil
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.common import (
    META_FILE,
    MODEL_FILE,
    VECNORM_FILE,
    AgentError,
    CliParser,
    cli_error,
    gym_make_kwargs,
    make_env,
    read_yaml_file,
)
from agents.pretrain import DAGGER_SEED_STRIDE, PRETRAIN_SEED_OFFSET, PretrainConfig, behaviour_clone, pretrain_config

PROG = "train"
ALGOS = ("ppo", "sac")
SOFTSOIL_KEY = "softsoil"
"""Top-level YAML key of our own settings (rl-zoo3 ignores it)."""
EVALUATION_SEED = 10_000
"""First seed of :mod:`agents.evaluate` (its default ``--seed``): training stays below it."""
SOFTSOIL_DEFAULTS: dict[str, Any] = {
    "algo": "ppo",
    "seed": 1,
    "eval_freq": 20_000,
    "eval_episodes": 5,
    "eval_seed": None,        # None: seed + 1000
    "checkpoint_freq": 100_000,
    "env_kwargs": {},
    "vec_env": "native",
    "device": "cpu",          # a small MLP trains faster on the CPU than on a GPU
    "torch_threads": 1,       # one thread per process: faster for small MLPs, and leaves cores to the envs
    "init_from": None,        # a policy directory (model.zip + vecnormalize.pkl) to start from, or None
    "init_log_std": None,     # with init_from: reset the policy's log standard deviation to this (more exploration)
    "bounded_mean": False,    # PPO: tanh on the action mean (agents.nets.TanhMeanPolicy), so it cannot sit past a limit
    "pretrain": None,         # PPO: behaviour-clone a baseline first (agents.pretrain), e.g. {teacher: slip_control}
}
"""Settings under ``softsoil:`` and their defaults. ``eval_freq``/``checkpoint_freq`` are env steps over all
envs (0 switches them off)."""
RL_ZOO_KEYS = ("n_timesteps", "n_envs", "policy", "normalize", "policy_kwargs")
"""rl-zoo3 keys handled here; every other key of the env block goes to the algorithm."""
UNSUPPORTED_RL_ZOO_KEYS = ("env_wrapper", "vec_env_wrapper", "frame_stack", "callback", "noise_type", "noise_std",
                           "replay_buffer_class", "replay_buffer_kwargs", "monitor_kwargs")
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
MONITOR_INFO_KEYWORDS = ("position_m", "immobilised", "reached_goal")
"""``info`` keys written to the monitor files at the end of each episode."""
RESERVED_KEYS = {"seed": "softsoil.seed or --seed", "device": "softsoil.device",
                 "tensorboard_log": "--tensorboard: DIR/tb", "verbose": "--verbose", "env": "the env id",
                 "_init_setup_model": "always true"}
"""Algorithm arguments that agents.train sets itself: refused in the env block."""
CONFIG_FILE = "config.yaml"
INTERRUPTED_EXIT_CODE = 130


@dataclass(frozen=True)
class TrainConfig:
    """A validated training configuration."""

    env_id: str
    algo: str
    """``ppo`` or ``sac``."""
    hyperparams: dict[str, Any]
    """The env block of the YAML, rl-zoo3 layout, as written."""
    n_timesteps: int
    """Env steps to train for, summed over the envs."""
    n_envs: int
    seed: int
    eval_freq: int
    """Env steps between evaluations, summed over the envs (0: none)."""
    eval_episodes: int
    eval_seed: int
    checkpoint_freq: int
    """Env steps between checkpoints, summed over the envs (0: none)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    vec_env: str = "native"
    device: str = "cpu"
    torch_threads: int = 1
    source: Path | None = None
    """The YAML file it came from."""
    normalize: bool = True
    normalize_kwargs: dict[str, Any] = field(default_factory=dict)
    """``VecNormalize`` arguments (``gamma`` included)."""
    init_from: Path | None = None
    """Policy directory to start from (its weights and normalisation statistics)."""
    init_log_std: float | None = None
    """With ``init_from``: the log standard deviation of the actions to restart exploration from."""
    bounded_mean: bool = False
    """PPO: train :class:`agents.nets.TanhMeanPolicy` instead of ``MlpPolicy``."""
    pretrain: PretrainConfig | None = None
    """PPO: behaviour cloning of a baseline before training (:mod:`agents.pretrain`)."""
    softsoil: dict[str, Any] = field(default_factory=dict)
    """The ``softsoil`` block as written (for the ``config.yaml`` of a config that came from no file)."""


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` did."""

    out: Path
    timesteps: int
    """Env steps done, summed over the envs."""
    interrupted: bool
    wall_s: float
    steps_per_s: float
    """Env steps per second of wall time, updates included."""


# --------------------------------------------------------------------------- config


def _safe_eval(text: str, key: str) -> Any:
    """Evaluate rl-zoo3's Python-expression strings (``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``).

    Only ``dict``, ``list``, ``tuple``, ``True``/``False``/``None`` and ``nn`` (torch.nn) are in
    scope: configs are trusted files, but a typo should fail with the key named.
    """
    from torch import nn

    scope = {"dict": dict, "list": list, "tuple": tuple, "nn": nn, "True": True, "False": False, "None": None}
    try:
        return eval(text, {"__builtins__": {}}, scope)
    except Exception as err:
        raise AgentError(f"{key} = {text!r}: cannot evaluate ({type(err).__name__}: {err})") from None


def _positive_int(owner: str, key: str, value: Any, allow_zero: bool = False, where: str = "config") -> int:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value) \
        and float(value) == int(value) and (int(value) >= 0 if allow_zero else int(value) > 0)
    if not ok:
        raise AgentError(f"{where}: {owner}.{key} = {value!r}: expected a whole number "
                         f"{'>= 0' if allow_zero else '> 0'}")
    return int(value)


def read_yaml(path: Path) -> dict[str, Any]:
    """The YAML mapping in ``path``, read strictly (a key given twice in a mapping is refused).

    Raises:
        AgentError: no such file, not YAML or a repeated key (the file and line named), or not a mapping.
    """
    if not path.is_file():
        raise AgentError(f"--config {str(path)!r}: no such file")
    data = read_yaml_file(path, f"--config {str(path)!r}")
    if not isinstance(data, dict):
        raise AgentError(f"--config {str(path)!r}: expected a YAML mapping, got {type(data).__name__}")
    return data


def config_from_dict(data: Mapping[str, Any], env_id: str | None = None, timesteps: int | None = None,
                     seed: int | None = None, source: Path | None = None, *,
                     check_init_from: bool = True) -> TrainConfig:
    """Check a YAML-style mapping (see the module docstring) and apply command-line overrides.

    Every key is used or refused: a top-level key is ``softsoil`` or a registered env
    id, the ``softsoil`` block has only :data:`SOFTSOIL_DEFAULTS` keys, and the env
    block's keys go to the algorithm (refused there by :func:`algo_kwargs` when it
    does not take them).

    Args:
        data: The whole YAML: ``{env_id: {rl-zoo3 keys}, "softsoil": {...}}``.
        env_id: Which env block to use; needed only when there are several.
        timesteps: Overrides ``n_timesteps``.
        seed: Overrides ``softsoil.seed``.
        source: The file, for messages.
        check_init_from: Check that ``softsoil.init_from`` holds a policy (``--resume`` does not need it).

    Raises:
        AgentError: the file, the offending key and its value named.
    """
    import gymnasium as gym

    where = str(source) if source is not None else "config"
    env_ids = [k for k in data if k != SOFTSOIL_KEY]
    for k in env_ids:
        if not isinstance(k, str) or k not in gym.registry:
            ours_ids = sorted(i for i in gym.registry if i.startswith("SoftSoil/"))
            raise AgentError(f"{where}: top-level key {k!r}: neither {SOFTSOIL_KEY!r} nor a registered env id "
                             f"(registered SoftSoil ids: {ours_ids})")
    if env_id is None:
        if len(env_ids) != 1:
            raise AgentError(f"{where}: {len(env_ids)} env blocks {env_ids}: expected one, or choose with --env")
        env_id = str(env_ids[0])
    elif env_id not in data:
        raise AgentError(f"--env {env_id!r}: not in {where} (env blocks: {env_ids})")
    block = data[env_id]
    if not isinstance(block, dict):
        raise AgentError(f"{where}: {env_id!r}: expected a mapping of hyperparameters, got {block!r}")
    hp = dict(block)
    ours = data.get(SOFTSOIL_KEY)
    if ours is None:
        ours = {}
    if not isinstance(ours, dict):
        raise AgentError(f"{where}: {SOFTSOIL_KEY!r}: expected a mapping, got {ours!r}")
    unknown = sorted(set(ours) - set(SOFTSOIL_DEFAULTS), key=str)
    if unknown:
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.{unknown[0]} (value {ours[unknown[0]]!r}): unknown key; expected "
                         f"any of {sorted(SOFTSOIL_DEFAULTS)}")
    s = {**SOFTSOIL_DEFAULTS, **ours}
    bad = [k for k in UNSUPPORTED_RL_ZOO_KEYS if k in hp]
    if bad:
        raise AgentError(f"{where}: {env_id}.{bad[0]} (value {hp[bad[0]]!r}): an rl-zoo3 key that agents.train "
                         "does not support")
    for k, instead in RESERVED_KEYS.items():
        if k in hp:
            raise AgentError(f"{where}: {env_id}.{k} (value {hp[k]!r}): set by agents.train ({instead}), not in the "
                             "env block")

    algo = str(s["algo"]).lower()
    if not isinstance(s["algo"], str) or algo not in ALGOS:
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.algo = {s['algo']!r}: expected one of {list(ALGOS)}")
    if "n_timesteps" not in hp and timesteps is None:
        raise AgentError(f"{where}: {env_id}.n_timesteps missing (or give --timesteps)")
    if timesteps is not None and (isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps <= 0):
        raise AgentError(f"--timesteps {timesteps!r}: expected a whole number > 0")
    if "n_timesteps" in hp:
        _positive_int(env_id, "n_timesteps", hp["n_timesteps"], where=where)
    n_timesteps = timesteps if timesteps is not None else int(hp["n_timesteps"])
    n_envs = _positive_int(env_id, "n_envs", hp.get("n_envs", 1), where=where)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise AgentError(f"--seed {seed!r}: expected a whole number >= 0")
    seed_v = seed if seed is not None else _positive_int(SOFTSOIL_KEY, "seed", s["seed"], True, where)
    eval_seed = seed_v + 1000 if s["eval_seed"] is None else _positive_int(SOFTSOIL_KEY, "eval_seed", s["eval_seed"],
                                                                           True, where)
    env_kwargs = {} if s["env_kwargs"] is None else s["env_kwargs"]
    if not isinstance(env_kwargs, dict):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.env_kwargs = {env_kwargs!r}: expected a mapping")
    if s["vec_env"] not in ("native", "dummy", "subproc"):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.vec_env = {s['vec_env']!r}: expected 'native', 'dummy' or "
                         "'subproc'")
    normalize, norm_kwargs = _normalize(where, env_id, hp)
    init_from = _init_dir(where, s["init_from"], algo) if check_init_from else \
        (None if s["init_from"] is None else Path(str(s["init_from"])))

    return TrainConfig(env_id=env_id, algo=algo, hyperparams=hp, n_timesteps=n_timesteps, n_envs=n_envs,
                       seed=seed_v, eval_freq=_positive_int(SOFTSOIL_KEY, "eval_freq", s["eval_freq"], True, where),
                       eval_episodes=_positive_int(SOFTSOIL_KEY, "eval_episodes", s["eval_episodes"], where=where),
                       eval_seed=eval_seed,
                       checkpoint_freq=_positive_int(SOFTSOIL_KEY, "checkpoint_freq", s["checkpoint_freq"], True,
                                                     where),
                       env_kwargs=dict(env_kwargs), vec_env=str(s["vec_env"]), device=_device(where, s["device"]),
                       torch_threads=_positive_int(SOFTSOIL_KEY, "torch_threads", s["torch_threads"], where=where),
                       source=source, normalize=normalize, normalize_kwargs=norm_kwargs,
                       init_from=init_from,
                       init_log_std=_init_log_std(where, s["init_log_std"], s["init_from"]),
                       bounded_mean=_bounded_mean(where, s["bounded_mean"], algo, hp.get("policy", "MlpPolicy")),
                       pretrain=_pretrain(where, s["pretrain"], algo, s["init_from"]), softsoil=dict(ours))


NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
"""``VecNormalize`` arguments a config's ``normalize`` mapping may set."""


def _normalize(where: str, env_id: str, hp: Mapping[str, Any]) -> tuple[bool, dict[str, Any]]:
    """``normalize`` (absent: false, rl-zoo3's default) -> (normalise or not, ``VecNormalize`` arguments)."""
    if "normalize" not in hp:
        return False, {}
    raw = hp["normalize"]
    nv = _safe_eval(raw, f"{where}: {env_id}.normalize") if isinstance(raw, str) else raw
    if isinstance(nv, bool):
        normalize, kw = nv, {}
    elif isinstance(nv, dict):
        normalize, kw = True, dict(nv)
    else:
        raise AgentError(f"{where}: {env_id}.normalize = {raw!r}: expected true/false or a mapping of "
                         f"VecNormalize arguments {list(NORMALIZE_KEYS)}")
    for k, v in kw.items():
        if k not in NORMALIZE_KEYS:
            raise AgentError(f"{where}: {env_id}.normalize = {raw!r}: unknown key {k!r} (value {v!r}); expected "
                             f"any of {list(NORMALIZE_KEYS)}")
        if k in ("norm_obs", "norm_reward"):
            ok = isinstance(v, bool)
        elif k == "gamma":
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and 0.0 < v <= 1.0
        else:
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and v > 0
        if not ok:
            want = "true or false" if k in ("norm_obs", "norm_reward") else \
                "a number in (0, 1]" if k == "gamma" else "a finite number > 0"
            raise AgentError(f"{where}: {env_id}.normalize = {raw!r}: {k} = {v!r}: expected {want}")
    if "gamma" in hp:
        if "gamma" in kw and kw["gamma"] != hp["gamma"]:
            raise AgentError(f"{where}: {env_id}.normalize = {raw!r}: gamma = {kw['gamma']!r} differs from the "
                             f"algorithm's gamma = {hp['gamma']!r} (the return statistics use the algorithm's; "
                             "leave it out of normalize)")
        kw["gamma"] = hp["gamma"]
    return normalize, kw


def _device(where: str, value: Any) -> str:
    """``softsoil.device``: ``cpu``, ``cuda``, ``cuda:N``, ``mps`` or ``auto`` (SB3's: a GPU if there is one), checked
    against this machine (SB3 would fall back to the CPU without a word)."""
    import torch

    want = "'cpu', 'cuda', 'cuda:N', 'mps' or 'auto'"
    if not isinstance(value, str):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.device = {value!r}: expected {want}")
    if value == "auto":
        return value
    try:
        dev = torch.device(value)
    except (RuntimeError, TypeError, ValueError):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.device = {value!r}: not a device; expected {want}") from None
    if dev.type == "cuda":
        n = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if n == 0 or (dev.index is not None and dev.index >= n):
            raise AgentError(f"{where}: {SOFTSOIL_KEY}.device = {value!r}: this machine has {n} CUDA device(s) "
                             f"(torch {torch.__version__}); use 'cpu', or 'auto' for a GPU where there is one")
    elif dev.type == "mps":
        if not torch.backends.mps.is_available():
            raise AgentError(f"{where}: {SOFTSOIL_KEY}.device = {value!r}: MPS is not available on this machine")
    elif dev.type != "cpu":
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.device = {value!r}: expected {want}")
    return value


def _pretrain(where: str, value: Any, algo: str, init_from: Any) -> PretrainConfig | None:
    cfg = pretrain_config(where, value)
    if cfg is not None and (algo != "ppo" or init_from is not None):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.pretrain needs algo ppo and no init_from (got algo {algo!r}, "
                         f"init_from {init_from!r})")
    return cfg


def _bounded_mean(where: str, value: Any, algo: str, policy: Any) -> bool:
    if not isinstance(value, bool):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.bounded_mean = {value!r}: expected true or false")
    if value and (algo != "ppo" or policy != "MlpPolicy"):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.bounded_mean = true needs algo ppo with policy 'MlpPolicy' "
                         f"(got algo {algo!r}, policy {policy!r}; SAC's actions are tanh-squashed already)")
    return value


def _init_log_std(where: str, value: Any, init_from: Any) -> float | None:
    if value is None:
        return None
    if init_from is None or isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not -5.0 <= value <= 1.0:
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.init_log_std = {value!r}: expected a number in [-5, 1], "
                         "with init_from")
    return float(value)


def _init_dir(where: str, value: Any, algo: str) -> Path | None:
    """``softsoil.init_from``: a policy directory of this algorithm (its files there; contents checked when loaded)."""
    if value is None:
        return None
    if not isinstance(value, str):
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.init_from = {value!r}: expected a policy directory's path")
    d = Path(value)
    missing = [f for f in (MODEL_FILE, VECNORM_FILE) if not (d / f).is_file()]
    if missing:
        raise AgentError(f"{where}: {SOFTSOIL_KEY}.init_from = {str(value)!r}: missing {', '.join(missing)} "
                         "(expected a policy directory written by agents.train)")
    if (d / META_FILE).is_file():
        try:
            theirs = json.loads((d / META_FILE).read_text(encoding="utf-8")).get("algo")
        except (OSError, ValueError, AttributeError) as err:
            raise AgentError(f"{where}: {SOFTSOIL_KEY}.init_from = {str(value)!r}: cannot read its {META_FILE} "
                             f"({err})") from None
        if str(theirs).lower() != algo:
            raise AgentError(f"{where}: {SOFTSOIL_KEY}.init_from = {str(value)!r}: a {theirs!r} policy; this config "
                             f"trains {algo!r}")
    return d


def config_path(name_or_path: str | Path) -> Path:
    """A YAML path, or the name of a shipped config (``ppo_dry_sand`` -> ``configs/agents/ppo_dry_sand.yaml``)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    from softsoil_env import config

    return config.preset_dir("agents") / f"{name_or_path}.yaml"


def load_config(path: str | Path, env_id: str | None = None, timesteps: int | None = None,
                seed: int | None = None) -> TrainConfig:
    """Read and check a training YAML, by path or shipped name (see :func:`config_from_dict`)."""
    p = config_path(path)
    if not p.is_file():
        from softsoil_env import config

        raise AgentError(f"--config {str(path)!r}: no such file or shipped config (shipped: "
                         f"{config.list_presets('agents')})")
    return config_from_dict(read_yaml(p), env_id=env_id, timesteps=timesteps, seed=seed, source=p)


def algo_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """The algorithm's constructor arguments from the rl-zoo3 block (schedules and strings resolved).

    A value whose SB3 default is a boolean, a whole number or a number must be one (a
    whole number written as a float, ``!!float 1e5``, is passed as an integer).

    Raises:
        AgentError: an argument the algorithm does not take, a value of the wrong kind, or a bad schedule
            string: the file, the key and the value named.
    """
    import inspect

    from stable_baselines3.common.utils import LinearSchedule

    where = str(cfg.source) if cfg.source is not None else "config"
    hp = {k: v for k, v in cfg.hyperparams.items() if k not in RL_ZOO_KEYS}
    cls = _algo_class(cfg.algo)
    params = inspect.signature(cls.__init__).parameters
    allowed = set(params) - {"self", "policy", "env"}
    unknown = sorted(set(hp) - allowed, key=str)
    if unknown:
        raise AgentError(f"{where}: {cfg.env_id}.{unknown[0]} (value {hp[unknown[0]]!r}): not an argument of "
                         f"{cls.__name__} (nor an rl-zoo3 key {list(RL_ZOO_KEYS)})")
    for key, v in list(hp.items()):
        if key in SCHEDULE_KEYS and isinstance(v, str):
            kind, _, value = v.partition("_")
            try:
                start = float(value)
            except ValueError:
                start = math.nan
            if kind != "lin" or not math.isfinite(start):
                raise AgentError(f"{where}: {cfg.env_id}.{key} = {v!r}: expected a number or "
                                 "'lin_<initial value>'")
            hp[key] = LinearSchedule(start, 0.0, 1.0)  # rl-zoo3's linear_schedule: value * progress_remaining
            continue
        if key == "train_freq" and isinstance(v, list):
            hp[key] = tuple(v)
            continue
        hp[key] = _checked_kind(where, f"{cfg.env_id}.{key}", v, params[key].default, cls.__name__)
    pk = cfg.hyperparams.get("policy_kwargs")
    if pk is not None:
        pk_v = _safe_eval(pk, f"{where}: {cfg.env_id}.policy_kwargs") if isinstance(pk, str) else pk
        if not isinstance(pk_v, dict):
            raise AgentError(f"{where}: {cfg.env_id}.policy_kwargs = {pk!r}: expected a mapping (dict(...))")
        hp["policy_kwargs"] = dict(pk_v)
    return hp


def _checked_kind(where: str, key: str, value: Any, default: Any, algo: str) -> Any:
    """``value`` checked against the kind of SB3's default for it (bool, whole number, number); others as given."""
    number = not isinstance(value, bool) and isinstance(value, (int, float))
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise AgentError(f"{where}: {key} = {value!r}: expected true or false ({algo}'s default: {default})")
    elif isinstance(default, int):
        if not (number and math.isfinite(value) and float(value) == int(value)):
            raise AgentError(f"{where}: {key} = {value!r}: expected a whole number ({algo}'s default: {default})")
        return int(value)
    elif isinstance(default, float) and not (number and math.isfinite(value)):
        raise AgentError(f"{where}: {key} = {value!r}: expected a finite number ({algo}'s default: {default})")
    return value


def _algo_class(algo: str) -> Any:
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


# --------------------------------------------------------------------------- envs


def _importable_id(env_id: str) -> str:
    """``SoftSoil/...`` as ``softsoil_env:SoftSoil/...``: found in subprocesses that never imported the package."""
    return f"softsoil_env:{env_id}" if env_id.startswith("SoftSoil/") and ":" not in env_id else env_id


def make_training_env(env_id: str, n_envs: int, seed: int, env_kwargs: Mapping[str, Any] | None = None, *,
                      monitor_dir: str | Path | None = None, vec_env: str = "native") -> Any:
    """The vectorised training (or evaluation) env: ``n_envs`` copies of ``env_id``, each in a Monitor.

    The one place where training envs are made, so that it can switch to the
    project's native batched env. Env ``i`` is seeded ``seed + i`` at its first reset.

    Args:
        env_id: A registered id.
        n_envs: Number of envs.
        seed: Seed of the first env.
        env_kwargs: Keyword arguments of each env (``time_limit`` also sets the step limit).
        monitor_dir: Folder of the monitor files (``None``: not written).
        vec_env: ``native`` (the project's batched env: all envs stepped together by
            one kernel, :class:`softsoil_env.sb3.SB3VecEnv`), ``dummy`` (SB3's
            DummyVecEnv of single envs) or ``subproc`` (one process each). The three
            give the same episodes for the same seed.

    Returns:
        An SB3 ``VecEnv``.

    Raises:
        AgentError: the env cannot be made with these arguments.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    kw = gym_make_kwargs(env_kwargs)
    make_env(env_id, env_kwargs).close()  # fail here, with a clear message, rather than inside a subprocess
    import gymnasium as gym

    if vec_env == "native" and gym.spec(env_id).vector_entry_point is not None:
        from stable_baselines3.common.vec_env import VecMonitor

        from softsoil_env.sb3 import SB3VecEnv

        venv = SB3VecEnv(env_id, n_envs=n_envs, seed=seed, **kw)
        filename = None
        if monitor_dir is not None:
            Path(monitor_dir).mkdir(parents=True, exist_ok=True)
            filename = str(Path(monitor_dir) / "train")  # -> train.monitor.csv, all envs
        return VecMonitor(venv, filename, info_keywords=MONITOR_INFO_KEYWORDS)
    return make_vec_env(_importable_id(env_id), n_envs=n_envs, seed=seed, env_kwargs=kw,
                        monitor_dir=None if monitor_dir is None else str(monitor_dir),
                        monitor_kwargs={"info_keywords": MONITOR_INFO_KEYWORDS},
                        vec_env_cls=SubprocVecEnv if vec_env == "subproc" else DummyVecEnv)


# --------------------------------------------------------------------------- callbacks


def _rich_available() -> bool:
    return importlib.util.find_spec("rich") is not None and importlib.util.find_spec("tqdm") is not None


def _tensorboard_available() -> bool:
    return importlib.util.find_spec("tensorboard") is not None


def _callbacks() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class TqdmProgress(BaseCallback):
        """A plain tqdm progress bar over env steps (SB3's own bar needs rich)."""

        def __init__(self, total: int) -> None:
            super().__init__()
            self.total = total
            self.bar: Any = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc=PROG, unit="step", file=sys.stderr, dynamic_ncols=True)

        def _on_step(self) -> bool:
            if self.bar is not None:
                self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.close()
                self.bar = None

    class SavePolicyDir(BaseCallback):
        """Write a loadable policy directory (model, statistics, meta); called on each new best evaluation."""

        def __init__(self, folder: Path, meta: dict[str, Any]) -> None:
            super().__init__()
            self.folder = folder
            self.meta = meta

        def _on_step(self) -> bool:
            save_policy_dir(self.model, self.folder, {**self.meta, "timesteps": int(self.num_timesteps),
                                                      "best_mean_reward": float(getattr(self.parent,
                                                                                        "best_mean_reward", 0.0))})
            return True

    return TqdmProgress, SavePolicyDir


def save_policy_dir(model: Any, folder: Path, meta: Mapping[str, Any]) -> list[Path]:
    """``model.zip``, ``vecnormalize.pkl`` (when the model's env normalises) and ``meta.json`` in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / MODEL_FILE]
    model.save(folder / MODEL_FILE)
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(folder / VECNORM_FILE))
        written.append(folder / VECNORM_FILE)
    with open(folder / META_FILE, "w", encoding="utf-8") as fh:
        json.dump({**meta, "normalize": vn is not None}, fh, indent=2, sort_keys=True, default=str)
    written.append(folder / META_FILE)
    return written


# --------------------------------------------------------------------------- training


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    import softsoil_env

    return {"python": platform.python_version(), "softsoil_env": softsoil_env.__version__,
            "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
            "gymnasium": gymnasium.__version__, "numpy": np.__version__}


def _seed_warning(cfg: TrainConfig) -> str | None:
    used = [(cfg.seed, cfg.seed + cfg.n_envs - 1, "training envs"), (cfg.eval_seed, cfg.eval_seed, "evaluation env")]
    if cfg.pretrain is not None:  # the cloning's episodes: at most DAGGER_SEED_STRIDE seeds per round
        lo = cfg.seed + PRETRAIN_SEED_OFFSET
        used.append((lo, lo + (cfg.pretrain.dagger_iterations + 1) * DAGGER_SEED_STRIDE - 1, "cloning episodes"))
    for lo, hi, what in used:
        if hi >= EVALUATION_SEED - 1000:
            return (f"the {what} use seeds {lo}..{hi}: agents.evaluate starts at {EVALUATION_SEED}; keep training "
                    f"seeds below {EVALUATION_SEED - 1000} so that evaluation episodes stay unseen")
    return None


def build_model(cfg: TrainConfig, venv: Any, tensorboard_log: str | None = None, verbose: int = 0) -> Any:
    """The SB3 algorithm of ``cfg`` on ``venv``."""
    cls = _algo_class(cfg.algo)
    policy: Any = cfg.hyperparams.get("policy", "MlpPolicy")
    if cfg.bounded_mean:
        from agents.nets import TanhMeanPolicy

        policy = TanhMeanPolicy
    try:
        return cls(policy, venv, seed=cfg.seed, device=cfg.device, tensorboard_log=tensorboard_log,
                   verbose=verbose, **algo_kwargs(cfg))
    except (TypeError, ValueError, AssertionError) as err:
        raise AgentError(f"{cfg.algo} with {cfg.source or 'config'}: {err}") from None


def train(cfg: TrainConfig, out: str | Path, *, tensorboard: bool = False, progress_bar: bool = True,
          extra_callbacks: Sequence[Any] = (), verbose: int = 0, log: Any = None,
          command: str | None = None) -> TrainResult:
    """Train ``cfg`` and write everything into ``out`` (see the module docstring for the layout).

    A ``KeyboardInterrupt`` during training (Ctrl-C, or raised by one of
    ``extra_callbacks``) stops it; the model, statistics and ``meta.json`` (with
    ``"interrupted": true``) are saved and the result says so.

    Args:
        cfg: The configuration.
        out: Output folder (created).
        tensorboard: Write TensorBoard logs to ``out/tb`` (skipped, with a note, without tensorboard).
        progress_bar: Show a progress bar on stderr.
        extra_callbacks: More SB3 callbacks (tests use one that raises ``KeyboardInterrupt``).
        verbose: SB3 verbosity.
        log: Where notes go (default stderr).
        command: The command line, recorded in ``meta.json``.

    Raises:
        AgentError: bad configuration or output folder.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.nets import adapt_state_dict

    log = log or sys.stderr
    out = Path(out)
    try:
        for sub in ("checkpoints", "eval", "monitor"):
            (out / sub).mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise AgentError(f"--out {str(out)!r}: cannot create the folder ({err})") from None
    if (out / MODEL_FILE).exists():
        print(f"{PROG}: note: {out} already holds a run: its files are overwritten", file=log)
    warning = _seed_warning(cfg)
    if warning:
        print(f"{PROG}: warning: {warning}", file=log)
    torch.set_num_threads(cfg.torch_threads)

    if cfg.source is not None:
        shutil.copyfile(cfg.source, out / CONFIG_FILE)
    else:
        with open(out / CONFIG_FILE, "w", encoding="utf-8") as fh:
            yaml.safe_dump({cfg.env_id: cfg.hyperparams, SOFTSOIL_KEY: {"algo": cfg.algo, "seed": cfg.seed,
                                                                        "env_kwargs": cfg.env_kwargs}}, fh)
    meta: dict[str, Any] = {"algo": cfg.algo, "env_id": cfg.env_id, "env_kwargs": cfg.env_kwargs, "seed": cfg.seed,
                            "eval_seed": cfg.eval_seed, "n_envs": cfg.n_envs, "n_timesteps": cfg.n_timesteps,
                            "config": str(cfg.source) if cfg.source else None, "versions": _versions(),
                            "command": command}

    venv = make_training_env(cfg.env_id, cfg.n_envs, cfg.seed, cfg.env_kwargs, monitor_dir=out / "monitor",
                             vec_env=cfg.vec_env)
    if cfg.normalize:
        if cfg.init_from is not None:
            venv = VecNormalize.load(str(cfg.init_from / VECNORM_FILE), venv)
            venv.training, venv.norm_reward = True, True
        else:
            venv = VecNormalize(venv, **{"norm_obs": True, "norm_reward": True, **cfg.normalize_kwargs})
    tb_dir = None
    if tensorboard:
        if _tensorboard_available():
            tb_dir = str(out / "tb")
        else:
            print(f"{PROG}: note: --tensorboard: the tensorboard package is not installed; no TensorBoard logs "
                  "(pip install tensorboard)", file=log)
    model = build_model(cfg, venv, tensorboard_log=tb_dir, verbose=verbose)
    if cfg.init_from is not None:
        start = _algo_class(cfg.algo).load(str(cfg.init_from / MODEL_FILE), device=cfg.device)
        try:
            model.policy.load_state_dict(adapt_state_dict(start.policy.state_dict(), model.policy))
        except RuntimeError as err:
            raise AgentError(f"init_from {str(cfg.init_from)!r}: its network does not fit this config "
                             f"({err})") from None
        meta["init_from"] = str(cfg.init_from)
        if cfg.init_log_std is not None:
            log_std = getattr(model.policy, "log_std", None)
            if log_std is None:
                raise AgentError(f"init_log_std: the {cfg.algo} policy has no log_std parameter")
            with torch.no_grad():
                log_std.fill_(cfg.init_log_std)
            meta["init_log_std"] = cfg.init_log_std
    meta["bounded_mean"] = cfg.bounded_mean
    if cfg.pretrain is not None:
        print(f"{PROG}: pretraining: cloning {cfg.pretrain.teacher!r} over {cfg.pretrain.steps} steps", file=log)
        meta["pretrain"] = behaviour_clone(model, venv, cfg.pretrain, cfg.env_id, cfg.env_kwargs, cfg.seed,
                                           float(cfg.hyperparams.get("gamma", 0.99)))
        save_policy_dir(model, out / "pretrained", {**meta, "timesteps": 0, "interrupted": False})
        print(f"{PROG}: pretrained: action MSE {meta['pretrain']['action_mse']:.4f}, value MSE "
              f"{meta['pretrain']['value_mse']:.4f} -> {out / 'pretrained'}", file=log)
    model.set_logger(configure(str(out), ["csv"] + (["tensorboard"] if tb_dir else [])))

    TqdmProgress, SavePolicyDir = _callbacks()
    callbacks: list[Any] = []
    use_rich = progress_bar and _rich_available()
    if progress_bar and not use_rich:
        print(f"{PROG}: note: rich is not installed: plain tqdm progress bar (pip install rich for SB3's)", file=log)
        callbacks.append(TqdmProgress(cfg.n_timesteps))
    if cfg.checkpoint_freq > 0:
        callbacks.append(CheckpointCallback(save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
                                            save_path=str(out / "checkpoints"), name_prefix="model",
                                            save_vecnormalize=cfg.normalize))
    eval_venv = None
    if cfg.eval_freq > 0:
        eval_venv = make_training_env(cfg.env_id, 1, cfg.eval_seed, cfg.env_kwargs)
        if cfg.normalize:
            eval_kw = {k: v for k, v in cfg.normalize_kwargs.items() if k not in ("norm_reward", "training")}
            eval_venv = VecNormalize(eval_venv, training=False, norm_reward=False, **eval_kw)
        callbacks.append(EvalCallback(eval_venv, n_eval_episodes=cfg.eval_episodes,
                                      eval_freq=max(cfg.eval_freq // cfg.n_envs, 1), log_path=str(out / "eval"),
                                      best_model_save_path=None, deterministic=True, verbose=verbose,
                                      callback_on_new_best=SavePolicyDir(out / "eval" / "best", meta)))
    callbacks.extend(extra_callbacks)

    interrupted = False
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=cfg.n_timesteps, callback=CallbackList(callbacks), progress_bar=use_rich)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for cb in callbacks:
            if isinstance(cb, TqdmProgress):
                cb.on_training_end()
    wall = time.perf_counter() - t0
    steps = int(model.num_timesteps)
    rate = steps / wall if wall > 0 else math.nan
    save_policy_dir(model, out, {**meta, "timesteps": steps, "interrupted": interrupted, "wall_s": round(wall, 2),
                                 "steps_per_s": round(rate, 1)})
    venv.close()
    if eval_venv is not None:
        eval_venv.close()
    return TrainResult(out=out, timesteps=steps, interrupted=interrupted, wall_s=wall, steps_per_s=rate)


# --------------------------------------------------------------------------- command line


def _parser() -> argparse.ArgumentParser:
    p = CliParser(prog=f"python -m agents.{PROG}",
                description="Train PPO or SAC (stable-baselines3) on a LAV env from a YAML in the rl-zoo3 layout; "
                            "writes model.zip, vecnormalize.pkl, checkpoints, evaluations and logs.")
    p.add_argument("--config", required=True, metavar="PATH_OR_NAME",
                   help="training YAML, e.g. configs/agents/ppo_dry_sand.yaml, or a shipped name (ppo_dry_sand)")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--env", default=None, metavar="ID", help="env block of the YAML (needed only when it has several)")
    p.add_argument("--timesteps", type=int, default=None, metavar="N",
                   help="env steps to train for, over all envs (default: the YAML's n_timesteps)")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help=f"training seed (default: the YAML's softsoil.seed); keep below {EVALUATION_SEED - 1000}")
    p.add_argument("--tensorboard", action="store_true", help="TensorBoard logs in OUT/tb (needs tensorboard)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--verbose", type=int, default=0, choices=(0, 1, 2), help="SB3 verbosity (default 0)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code (0 done, 2 bad input, 130 interrupted and saved)."""
    try:
        args = _parser().parse_args(argv)
    except AgentError as err:
        return cli_error(PROG, str(err))
    except SystemExit as ex:  # --help
        return int(ex.code) if isinstance(ex.code, int) else 0
    try:
        cfg = load_config(args.config, env_id=args.env, timesteps=args.timesteps, seed=args.seed)
        algo_kwargs(cfg)  # refuse unknown keys before any env is built
        print(f"{cfg.algo.upper()} on {cfg.env_id}: {cfg.n_timesteps} steps over {cfg.n_envs} envs, seed {cfg.seed}"
              f"{', env_kwargs ' + str(cfg.env_kwargs) if cfg.env_kwargs else ''} -> {args.out}")
        command = " ".join(["python -m agents.train", *(argv if argv is not None else sys.argv[1:])])
        result = train(cfg, args.out, tensorboard=args.tensorboard, progress_bar=not args.no_progress,
                       verbose=args.verbose, command=command)
    except AgentError as err:
        return cli_error(PROG, str(err))
    state = "interrupted" if result.interrupted else "done"
    print(f"{state}: {result.timesteps} steps in {result.wall_s:.1f} s ({result.steps_per_s:.0f} steps/s)")
    print(f"wrote: {result.out / MODEL_FILE}, {result.out / VECNORM_FILE}, {result.out / META_FILE}")
    print(f"evaluate: python -m agents.evaluate --policy stepped slip_control {result.out} --env {cfg.env_id} "
          f"--out {result.out / 'evaluation'}")
    return INTERRUPTED_EXIT_CODE if result.interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
