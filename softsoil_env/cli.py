"""The command-line base of every tool, the package's and the agents': one parser whose errors are
one line ``PROG: error: MESSAGE`` on stderr and exit code 2 (no usage dump), and that line's printer.

:class:`agents.cli.ToolParser` builds on it for the agents' tools, whose other errors
(:class:`~agents.common.AgentError`, :class:`~softsoil_env.params.ParameterError`) take the same
line and code through :func:`agents.cli.run`.
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn


def error_line(prog: str, msg: str) -> int:
    """Print ``PROG: error: MSG`` on stderr, on one line (line breaks inside ``MSG``, as in some library
    messages, become spaces); return the bad-input exit code, 2."""
    one_line = " ".join(part.strip() for part in str(msg).splitlines() if part.strip())
    print(f"{prog}: error: {one_line}", file=sys.stderr)
    return 2


class ToolParser(argparse.ArgumentParser):
    """argparse whose errors are one line on stderr and exit code 2 (argparse's own print the usage first)."""

    def error(self, message: str) -> NoReturn:
        sys.exit(error_line(self.prog, message))
