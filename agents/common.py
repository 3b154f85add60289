"""What the agent tools share: envs from an id and keyword arguments, ``KEY=VALUE`` parsing, strict YAML
and atomic writes.

* The one place where an env id plus keyword arguments becomes an env, so that the
  baselines, :mod:`agents.train` and :mod:`agents.evaluate` all see the same env.
* Atomic writes (:func:`atomic_open` and the helpers on it): every result the agent
  tools write (models, normalisation statistics, ``meta.json``, configs, CSV and
  Markdown summaries, figures) goes to a temporary file in the same directory, which
  then replaces the target in one ``os.replace``: a reader, or a run killed while
  writing, sees the old file or the new one, never half of one. Directories that
  appear whole (checkpoints) are built under a temporary name and renamed
  (:func:`atomic_dir`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any, NoReturn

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


# --------------------------------------------------------------------------- atomic writes


def _read_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()
"""The process's umask, read once at import: temporary files get the mode a plain ``open`` would give."""


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system lets a directory be opened
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", *, encoding: str = "utf-8",
                newline: str | None = None) -> Iterator[IO[Any]]:
    """Write ``path`` all at once: yields a temporary file in the same directory, which replaces ``path``
    (``os.replace``, after ``fsync``) when the block ends without an exception, and is removed otherwise.

    Args:
        path: The file to write (its directory must exist).
        mode: ``"w"`` (text) or ``"wb"`` (bytes).
        encoding: Text encoding (text mode).
        newline: As for :func:`open` (text mode; ``""`` for the csv module).

    Raises:
        ValueError: another mode.
        OSError: the directory cannot be written.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode {mode!r}: expected 'w' or 'wb'")
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        if mode == "wb":
            fh: IO[Any] = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding=encoding, newline=newline)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(target.parent)


def atomic_write_text(path: str | Path, text: str) -> None:
    """``path`` holds ``text`` (UTF-8), written atomically (:func:`atomic_open`)."""
    with atomic_open(path, "w") as fh:
        fh.write(text)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """``path`` holds ``data``, written atomically (:func:`atomic_open`)."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """``obj`` as indented, key-sorted JSON in ``path`` (``default=str``), written atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


def atomic_write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    """Rows as CSV with the given columns (a float NaN written empty), written atomically."""
    import csv

    with atomic_open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k, ""))
                        for k in columns})


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> None:
    """A matplotlib figure as a PNG in ``path``, written atomically."""
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Build a directory under a temporary name beside ``path``; it becomes ``path`` when the block ends.

    An existing ``path`` is replaced (renamed away, then removed, after the new one is
    in place). On an exception the temporary directory is removed and ``path`` is left
    as it was.
    """
    target = Path(path)
    tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"))
    try:
        os.chmod(tmp, 0o777 & ~_UMASK)
        yield tmp
        old = None
        if target.exists():
            old = target.with_name(f".{target.name}.{os.getpid()}.{time.time_ns()}.old")
            os.replace(target, old)
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _fsync_dir(target.parent)
