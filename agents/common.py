"""What the agent tools share: making an env from an id and keyword arguments, and ``KEY=VALUE`` parsing.

The one place where an env id plus keyword arguments becomes an env, so that the
baselines, :mod:`agents.train` and :mod:`agents.evaluate` all see the same env.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

import gymnasium as gym
import yaml

import softsoil_env  # noqa: F401  (registers the ids)
from softsoil_env.config import DuplicateKeyError, UniqueKeyLoader

DEFAULT_ENV_ID = "SoftSoil/LAV8x8-DrySand-v0"
MODEL_FILE, VECNORM_FILE, META_FILE = "model.zip", "vecnormalize.pkl", "meta.json"
"""A trained-policy directory's files: the SB3 model, its VecNormalize statistics, what made it."""
CLEANRL_ALGO = "cleanrl_ppo"
"""``meta.json``'s ``algo`` for a policy written by :mod:`agents.ppo_cleanrl`."""
DEFAULT_CONTROL_HZ = 20.0
"""The env's default control rate [Hz] (``SoftSoilEnv(control_hz=...)``)."""


class AgentError(ValueError):
    """Bad input to an agent tool: reported as one line on stderr, exit code 2."""


class CliParser(argparse.ArgumentParser):
    """argparse whose errors raise :attr:`error_type` (one line, no usage dump) instead of exiting."""

    error_type: type[Exception] = AgentError

    def error(self, message: str) -> NoReturn:
        raise self.error_type(message)


def cli_error(prog: str, msg: str) -> int:
    """Print ``PROG: error: MSG`` on stderr; return the bad-input exit code, 2."""
    print(f"{prog}: error: {msg}", file=sys.stderr)
    return 2


def gym_make_kwargs(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """The keyword arguments for ``gym.make`` from the env's own keyword arguments.

    The ids are registered with ``max_episode_steps = 800`` (40 s at 20 Hz), which
    would cut a longer ``time_limit`` [s] short: when ``time_limit`` is given, the
    step limit is set to match it (``time_limit * control_hz`` steps, rounded up).

    Raises:
        AgentError: ``time_limit`` or ``control_hz`` not a positive finite number.
    """
    kw = dict(env_kwargs or {})
    if "time_limit" in kw and "max_episode_steps" not in kw:
        limit, hz = kw["time_limit"], kw.get("control_hz", DEFAULT_CONTROL_HZ)
        for name, v in (("time_limit", limit), ("control_hz", hz)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise AgentError(f"env_kwargs {name} = {v!r}: expected a finite number > 0")
        kw["max_episode_steps"] = math.ceil(float(limit) * float(hz) - 1e-9)
    return kw


def make_env(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> gym.Env[Any, Any]:
    """One env of a registered id with keyword arguments (see :func:`gym_make_kwargs`).

    Raises:
        AgentError: an unknown id (the ``SoftSoil/`` ids are listed) or an argument the env refuses.
    """
    kw = gym_make_kwargs(env_kwargs)
    try:
        return gym.make(env_id, **kw)
    except gym.error.Error as err:
        ids = sorted(k for k in gym.registry if k.startswith("SoftSoil/"))
        raise AgentError(f"env {env_id!r}: {err} (registered: {ids})") from None
    except (TypeError, ValueError) as err:
        raise AgentError(f"env {env_id!r} with env_kwargs {dict(env_kwargs or {})!r}: {err}") from None


def yaml_value(text: str) -> Any:
    """``text`` read as YAML with :class:`~softsoil_env.config.UniqueKeyLoader` (a repeated key is an error).

    Raises:
        yaml.YAMLError: not YAML (:class:`~softsoil_env.config.DuplicateKeyError` for a repeated key).
    """
    return yaml.load(text, Loader=UniqueKeyLoader)


def read_yaml_file(path: str | Path, what: str) -> Any:
    """The YAML document in ``path``, read strictly (a repeated key is an error).

    Args:
        path: The file.
        what: How the file was given, for messages (e.g. ``--config 'x.yaml'``).

    Raises:
        AgentError: the file cannot be read, is not valid YAML or repeats a key: the file and the line named.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            return yaml.load(fh, Loader=UniqueKeyLoader)
    except yaml.YAMLError as err:
        raise AgentError(f"{what}: {path}: {UniqueKeyLoader.describe(err)}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise AgentError(f"{what}: cannot read {path} ({err})") from None


def parse_key_values(items: Sequence[str], what: str) -> dict[str, Any]:
    """``["course_length=800", "gvw_klb=[24, 32]"]`` -> ``{"course_length": 800, "gvw_klb": [24, 32]}``.

    Each value is read as YAML (numbers, booleans, lists, strings).

    Raises:
        AgentError: an item without ``=`` or with an empty key, or a key given twice (also
            inside a value: ``x={a: 1, a: 2}``).
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise AgentError(f"{what} {item!r}: expected KEY=VALUE")
        if key in out:
            raise AgentError(f"{what} {key!r} given twice")
        try:
            value = yaml_value(raw) if raw.strip() else ""
        except DuplicateKeyError as err:
            raise AgentError(f"{what} {item!r}: {UniqueKeyLoader.describe(err)}") from None
        except yaml.YAMLError:
            value = raw
        if isinstance(value, str):  # YAML 1.1 reads "1e6" as a string
            try:
                value = float(value)
            except ValueError:
                pass
        out[key] = value
    return out
