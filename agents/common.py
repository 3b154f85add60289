"""What the agent tools share: envs from an id and keyword arguments, strict YAML, atomic writes,
run directories and stop signals (``KEY=VALUE`` arguments: :func:`softsoil_env.config.parse_key_values`).

* The one place where an env id plus keyword arguments becomes an env, so that the
  baselines, :mod:`agents.training.train` and :mod:`agents.evaluation.evaluate` all see the same env.
* Atomic writes (:func:`atomic_open` and the helpers on it): every result the agent
  tools write (models, normalisation statistics, ``meta.json``, configs, CSV and
  Markdown summaries, figures) goes to a temporary file in the same directory, which
  then replaces the target in one ``os.replace``: a reader, or a run killed while
  writing, sees the old file or the new one, never half of one. Directories that
  appear whole (checkpoints) are built under a temporary name and renamed
  (:func:`atomic_dir`).
* Run directories (:func:`check_run_dir`, :func:`move_aside`): a directory that holds
  anything is not written into unless the run is resumed, or, with ``--overwrite``,
  moved aside to ``DIR.old-<timestamp>`` first.
* Trained policies by short name (:func:`policy_dir`): a path to a policy directory,
  or the name of a shipped one (``generalist``, from :data:`POLICIES_DIR`).
* Stop signals (:class:`GracefulStop`): SIGINT (Ctrl-C) and SIGTERM (``timeout``,
  Slurm, Kubernetes, ``docker stop``) ask a training loop to stop and save; the exit
  code is then ``128 + signal number`` (130, 143).
"""

from __future__ import annotations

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
from typing import IO, Any, NoReturn, Protocol

import gymnasium as gym
import yaml

import softsoil_env  # noqa: F401  (registers the ids)
from softsoil_env.cli import STOP_SIGNALS as STOP_SIGNALS
from softsoil_env.cli import GracefulStop as GracefulStop
from softsoil_env.cli import StopRequested as StopRequested
from softsoil_env.cli import ToolParser, error_line
from softsoil_env.cli import stop_exit_code as stop_exit_code
from softsoil_env.config import UniqueKeyLoader

DEFAULT_ENV_ID = "SoftSoil/LAV8x8-DrySand-v1"
MODEL_FILE, VECNORM_FILE, META_FILE = "model.zip", "vecnormalize.json", "meta.json"
"""A trained-policy directory's files: the SB3 model, its VecNormalize statistics (JSON; an older
directory's ``vecnormalize.pkl`` is read too, :mod:`agents.policy_files`), what made it."""
LEGACY_VECNORM_FILE = "vecnormalize.pkl"
"""The statistics file of a policy directory written by an older version (a pickle)."""


def has_statistics(folder: Path) -> bool:
    """Whether a policy directory holds its normalisation statistics (JSON, or an older pickle)."""
    return (folder / VECNORM_FILE).is_file() or (folder / LEGACY_VECNORM_FILE).is_file()
CLEANRL_ALGO = "cleanrl_ppo"
"""``meta.json``'s ``algo`` for a policy written by :mod:`agents.training.ppo_cleanrl`."""
GENERALIST_ALGO = "generalist"
"""``meta.json``'s ``algo`` for a policy written by :mod:`agents.training.train_generalist`
(:mod:`agents.controllers.generalist`)."""
DEFAULT_CONTROL_HZ = 20.0
"""The env's default control rate [Hz] (``SoftSoilEnv(control_hz=...)``)."""
POLICIES_DIR = Path(__file__).resolve().parent / "policies"
"""The shipped trained policies, one directory each (``agents/policies/`` in the repository;
installed with the package as its data, so a short name resolves from any directory)."""


class AgentError(ValueError):
    """Bad input to an agent tool: reported as one line on stderr, exit code 2."""


class CliParser(ToolParser):
    """argparse whose errors raise :attr:`error_type` (one line, no usage dump) instead of exiting."""

    error_type: type[Exception] = AgentError

    def error(self, message: str) -> NoReturn:
        raise self.error_type(message)


def command_name(tool: str) -> str:
    """How the user called ``tool`` (a module of this package, ``evaluation.evaluate``), for usage lines: its console
    script (``softsoil-evaluate``) when run as one, else ``python -m agents.evaluation.evaluate``
    (``softsoil_agents.evaluation.evaluate`` installed)."""
    called = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    if called.startswith("softsoil-"):
        return called
    package = __name__.rpartition(".")[0] or "agents"
    return f"python -m {package}.{tool}"


cli_error = error_line
"""Print ``PROG: error: MSG`` on stderr on one line and return 2 (:func:`softsoil_env.cli.error_line`)."""


def gym_make_kwargs(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """The keyword arguments for ``gym.make`` from the env's own keyword arguments.

    The ids are registered with no step limit: each env truncates itself at its own
    ``time_limit`` [s] for any ``control_hz``, so the arguments pass through as they are
    (a copy); ``time_limit`` and ``control_hz`` are checked here for a clear error.

    Raises:
        AgentError: ``time_limit`` or ``control_hz`` not a positive finite number.
    """
    kw = dict(env_kwargs or {})
    for name in ("time_limit", "control_hz"):
        if name in kw:
            v = kw[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise AgentError(f"env_kwargs {name} = {v!r}: expected a finite number > 0")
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


def terrain_name(terrain_names: Sequence[str], info: Mapping[str, Any], who: str) -> str:
    """The name of the terrain ``info["terrain_id"]`` stands for (an index into the env's
    ``env.unwrapped.terrain_names``, given as ``terrain_names``).

    Raises:
        AgentError: no ``terrain_id`` in ``info``, or an id outside ``terrain_names`` (``who`` named).
    """
    if "terrain_id" not in info:
        raise AgentError(f"{who}: info has no 'terrain_id'; pass the info dict of the LAV env's reset/step")
    tid = int(info["terrain_id"])
    if not 0 <= tid < len(terrain_names):
        raise AgentError(f"{who}: info['terrain_id'] = {tid}: expected an index into the env's terrain_names "
                         f"{tuple(terrain_names)}")
    return str(terrain_names[tid])


def shipped_policies() -> list[str]:
    """The short names of the shipped trained policies (``generalist``, ...), sorted."""
    if not POLICIES_DIR.is_dir():
        return []
    return sorted(d.name for d in POLICIES_DIR.iterdir() if (d / META_FILE).is_file())


def policy_dir(name_or_path: str | Path) -> Path | None:
    """A trained-policy directory: an existing directory as given (a path, relative to the
    working directory or absolute), else a shipped policy's short name; ``None`` when neither."""
    p = Path(name_or_path)
    if p.is_dir():
        return p
    if p.name == str(name_or_path) and p.name in shipped_policies():
        return POLICIES_DIR / p.name
    return None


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


# --------------------------------------------------------------------------- run directories


def check_run_dir(out: Path, flag: str = "--out", *, resume: bool = False, overwrite: bool = False,
                  marker: str = META_FILE) -> bool:
    """Check that ``out`` may receive a run; touches nothing.

    Args:
        out: The run directory.
        flag: The option it came from, for messages.
        resume: The run in ``out`` is to be continued: it must exist.
        overwrite: A non-empty ``out`` is to be moved aside (:func:`move_aside`) before writing.
        marker: A file every run directory has once it was started and stopped (for ``resume``).

    Returns:
        Whether ``out`` exists and holds something (moved aside with ``overwrite``).

    Raises:
        AgentError: ``out`` is a file; holds something and neither ``resume`` nor ``overwrite``;
            ``resume`` without a run in it; ``resume`` with ``overwrite``.
    """
    if resume and overwrite:
        raise AgentError("--resume and --overwrite: choose one (continue the run, or move it aside and start anew)")
    if out.exists() and not out.is_dir():
        raise AgentError(f"{flag} {str(out)!r}: a file, not a directory")
    held = out.is_dir() and any(out.iterdir())
    if resume:
        if not held:
            raise AgentError(f"{flag} {str(out)!r}: --resume: no run there to continue")
        return True
    if held and not overwrite:
        raise AgentError(f"{flag} {str(out)!r}: already holds a run (or other files): give --resume to continue it, "
                         f"--overwrite to move it aside to {out.name}.old-<time> and start anew, or another {flag}")
    return held


def move_aside(out: Path) -> Path:
    """Rename ``out`` to ``out.old-<YYYYmmdd-HHMMSS>`` (``-2``, ``-3``, ... if taken); returns the new path.

    Raises:
        AgentError: the rename failed.
    """
    stamp = time.strftime("%Y%m%d-%H%M%S")
    aside = out.with_name(f"{out.name}.old-{stamp}")
    n = 1
    while aside.exists():
        n += 1
        aside = out.with_name(f"{out.name}.old-{stamp}-{n}")
    try:
        os.replace(out, aside)
    except OSError as err:
        raise AgentError(f"--overwrite: cannot move {str(out)!r} aside to {str(aside)!r} ({err})") from None
    return aside


# --------------------------------------------------------------------------- stop signals



class StopFlag(Protocol):
    """What a loop that stops between episodes reads: :class:`GracefulStop`, or a worker's view of its parent's."""

    @property
    def requested(self) -> bool:
        """Whether the loop should stop."""
        ...


def unwritable_folder(out: Path) -> str | None:
    """Why the output folder ``out`` cannot be made or written (``None``: it can), without creating anything:
    the tools check ``--out`` so before a run, so that a failed start changes nothing on disk."""
    if out.exists():
        return None if out.is_dir() and os.access(out, os.W_OK) else "not a writable folder"
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        return f"cannot create the folder (no writable folder above it: {str(parent)!r})"
    return None


# --------------------------------------------------------------------------- one writer per output folder


class FolderBusy(AgentError):
    """Another process holds the output folder's lock (:func:`folder_lock`)."""


def _lock_path(out: Path) -> Path:
    """Where ``out``'s lock lives: beside it, in its nearest existing ancestor, so that taking the lock
    creates nothing in a folder that does not exist yet (and leaves nothing once released)."""
    import hashlib

    target = out.resolve()
    base = target.parent
    while not base.exists() and base != base.parent:
        base = base.parent
    digest = hashlib.sha1(str(target).encode()).hexdigest()[:16]
    return base / f".{target.name}.{digest}.lock"


@contextlib.contextmanager
def folder_lock(out: Path, flag: str = "--out") -> Iterator[None]:
    """Hold the one-writer lock of the output folder ``out`` while the block runs.

    An exclusive ``flock`` on a lock file beside ``out`` (:func:`_lock_path`), taken before anything is
    written and released on every exit path (an exception, a signal, and by the OS when the process
    dies, SIGKILL included); the file is removed on release. A second process asking for the same
    folder is refused at once.

    Raises:
        FolderBusy: another process holds it (its pid named).
        AgentError: the lock file cannot be created (the folder's parent is not writable).
    """
    import fcntl

    path = _lock_path(out)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_UMASK)
        except OSError as err:
            raise AgentError(f"{flag} {str(out)!r}: cannot take its lock {str(path)!r} ({err})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise FolderBusy(f"{flag} {str(out)!r}: another run is writing to it (pid {holder}); wait for it to end, "
                             f"or give another {flag}") from None
        try:  # the file taken must still be the one at the path (a releasing holder removes it)
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        os.close(fd)
