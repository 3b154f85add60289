"""The command-line base of every tool, the package's and the agents': one parser whose errors are
one line ``PROG: error: MESSAGE`` on stderr and exit code 2 (no usage dump), that line's printer,
and the one handler of SIGINT and SIGTERM (:class:`GracefulStop`: the first a request to stop and
save, a second at once; the exit code after a stop ``128 + signal``).

:class:`agents.cli.ToolParser` builds on it for the agents' tools, whose other errors
(:class:`~agents.common.AgentError`, :class:`~softsoil_env.params.ParameterError`) take the same
line and code through :func:`agents.cli.run`.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any, NoReturn

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def error_line(prog: str, msg: str) -> int:
    """Print ``PROG: error: MSG`` on stderr, on one line (line breaks inside ``MSG``, as in some library
    messages, become spaces); return the bad-input exit code, 2."""
    one_line = " ".join(part.strip() for part in str(msg).splitlines() if part.strip())
    print(f"{prog}: error: {one_line}", file=sys.stderr)
    return 2


def exit_code(stop: SystemExit) -> int:
    """The exit code of a ``SystemExit`` a parser raised (``--help``: 0; a refusal: its code, 2)."""
    if stop.code is None:
        return 0
    return stop.code if isinstance(stop.code, int) else 2


class ToolParser(argparse.ArgumentParser):
    """argparse whose errors are one line on stderr and exit code 2 (argparse's own print the usage first)."""

    def error(self, message: str) -> NoReturn:
        sys.exit(error_line(self.prog, message))


class StopRequested(KeyboardInterrupt):
    """Raised by :class:`GracefulStop` where a stop signal cannot wait for the next poll."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def stop_exit_code(signum: int | None) -> int:
    """The exit code after a stop by ``signum``: ``128 + signum`` (SIGINT 130, SIGTERM 143); 130 for ``None``."""
    return 128 + int(signum if signum is not None else signal.SIGINT)


class GracefulStop:
    """SIGINT and SIGTERM as a request to stop and save, while the ``with`` block runs.

    Outside :meth:`polled` and :meth:`deferred` blocks a signal raises
    :class:`StopRequested` (a ``KeyboardInterrupt``) at once, as Ctrl-C normally does.
    Inside :meth:`polled` the first signal only sets :attr:`signum`, for the training
    loop to see at its next step (so that it stops between two steps, not inside
    one); a second one raises. Inside :meth:`deferred` (saving) signals are only
    recorded. The previous handlers come back at the end. Outside the main thread
    (where Python cannot install handlers) it does nothing.
    """

    def __init__(self, on_first: Callable[[int], None] | None = None, *, polled: bool = False) -> None:
        self.signum: int | None = None
        """The first stop signal received (``None``: none)."""
        self.on_first = on_first
        """Called with the first signal's number when it comes (may raise :class:`StopRequested` to stop at
        once)."""
        self._mode = "polled" if polled else "raise"  # polled: the whole block is a polled one
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> GracefulStop:
        if threading.current_thread() is threading.main_thread():
            for s in STOP_SIGNALS:
                self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()

    @property
    def requested(self) -> bool:
        """Whether a stop signal came."""
        return self.signum is not None

    @property
    def name(self) -> str | None:
        """The signal's name (``SIGTERM``), or ``None``."""
        return None if self.signum is None else signal.Signals(self.signum).name

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
            if self.on_first is not None:
                self.on_first(signum)
        if self._mode == "deferred" or (self._mode == "polled" and first):
            return
        raise StopRequested(signum)

    @contextlib.contextmanager
    def _in(self, mode: str) -> Iterator[None]:
        before, self._mode = self._mode, mode
        try:
            yield
        finally:
            self._mode = before

    def polled(self) -> contextlib.AbstractContextManager[None]:
        """A block whose loop checks :attr:`requested` at each step: the first signal does not raise."""
        return self._in("polled")

    def deferred(self) -> contextlib.AbstractContextManager[None]:
        """A block that must not be cut short (saving): signals are recorded, nothing raised."""
        return self._in("deferred")
