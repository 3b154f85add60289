"""Every snippet and command of the README and the tutorials runs as written.

A page's blocks run in order in one temporary directory: its ``python`` blocks in one
interpreter (a namespace shared from block to block, as a reader running them in turn), its
``console`` lines that start with ``$ `` and its ``bash`` lines through bash, with the
environment's own console scripts first on the path (in CI those of the installed wheel). A
``yaml`` block after ``<!-- file: NAME -->`` is written to ``NAME`` first. A block after
``<!-- not run: REASON -->`` is skipped, and the reasons allowed are listed here (the set-up
commands, which ``.ci/run`` runs itself).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "docs" / "tutorials"
PAGES = [ROOT / "README.md", *sorted(p for p in TUTORIALS.glob("*.md") if p.name != "index.md")]
#: Why a block may be left out: the set-up itself, which .ci/run runs (building the wheel, a fresh
#: venv, ``./softsoil test`` and ``./softsoil study``).
NOT_RUN_REASONS = {"set-up, run by .ci/run"}
_FENCE = re.compile(r"(?:<!-- (?P<note>[^>]*) -->\n)?```(?P<lang>\w+)\n(?P<body>.*?)```", re.S)
PAGE_TIMEOUT_S = 420


@dataclass(frozen=True)
class Block:
    lang: str
    body: str
    note: str


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of a page, each with the HTML comment just above it (if any)."""
    return [Block(m["lang"], m["body"], (m["note"] or "").strip()) for m in _FENCE.finditer(page.read_text())]


def shell_commands(block: Block) -> list[str]:
    """The commands of a ``console`` block (lines after ``$ ``) or a ``bash`` block (every line but
    comments), with backslash continuations joined."""
    lines = block.body.splitlines()
    if block.lang == "console":
        out: list[str] = []
        joining = False
        for line in lines:
            if line.startswith("$ ") or joining:
                text = line[2:] if line.startswith("$ ") and not joining else line
                if joining:
                    out[-1] += " " + text.strip()
                else:
                    out.append(text)
                joining = out[-1].endswith("\\")
                if joining:
                    out[-1] = out[-1][:-1].rstrip()
        return out
    joined = re.sub(r"\s*\\\n\s*", " ", block.body)
    return [line for line in joined.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def test_the_block_reader_joins_continuations_and_skips_output() -> None:
    console = Block("console", "$ softsoil-rig --terrain dry_sand \\\n    --out rig\nwrote rig/x.csv\n$ ls\n", "")
    assert shell_commands(console) == ["softsoil-rig --terrain dry_sand --out rig", "ls"]
    bash = Block("bash", "# a comment\nsoftsoil-evaluate --policy a \\\n  b --out o\n", "")
    assert shell_commands(bash) == ["softsoil-evaluate --policy a b --out o"]


_DRIVER = """
import json, subprocess, sys
steps = json.load(open(sys.argv[1]))
namespace = {"__name__": "__main__"}
for i, (kind, text) in enumerate(steps):
    print(f"--- step {i}: {kind}", flush=True)
    if kind == "python":
        exec(compile(text, f"block {i}", "exec"), namespace)
    else:
        done = subprocess.run(["bash", "-euo", "pipefail", "-c", text])
        if done.returncode:
            raise SystemExit(f"command {text!r} exited with {done.returncode}")
"""


def page_steps(page: Path, tmp: Path) -> list[tuple[str, str]]:
    """The page's runnable steps in order (``("python", code)`` or ``("shell", command)``); files
    written into ``tmp`` on the way."""
    steps: list[tuple[str, str]] = []
    for block in blocks(page):
        if block.note.startswith("not run:"):
            reason = block.note.removeprefix("not run:").strip()
            assert reason in NOT_RUN_REASONS, f"{page.name}: a block is not run for {reason!r}"
            continue
        if block.note.startswith("file:"):
            (tmp / block.note.removeprefix("file:").strip()).write_text(block.body)
        elif block.lang == "python":
            steps.append(("python", block.body))
        elif block.lang in ("console", "bash"):
            steps += [("shell", c) for c in shell_commands(block)]
    return steps


def _run(page: Path, tmp: Path) -> None:
    import json

    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "MPLBACKEND": "Agg", "SDL_VIDEODRIVER": "dummy"}
    env.pop("PYTHONPATH", None)  # the installed package, not the checkout
    steps = page_steps(page, tmp)
    (tmp / "_steps.json").write_text(json.dumps(steps))
    (tmp / "_driver.py").write_text(_DRIVER)
    # a session of its own, so that a page that runs too long is stopped with every command it started
    proc = subprocess.Popen([sys.executable, "_driver.py", "_steps.json"], cwd=tmp, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=PAGE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        pytest.fail(f"{page.name}: still running after {PAGE_TIMEOUT_S} s:\n{out[-3000:]}")
    assert proc.returncode == 0, f"{page.name}:\n{out[-6000:]}"


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_the_page_runs_as_written(page: Path, tmp_path: Path) -> None:
    assert blocks(page), f"{page.name} has no block"
    _run(page, tmp_path)
