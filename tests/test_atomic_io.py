"""Atomic writes: a result is the old file or the new one, never half of one, and the agents write no other way."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from agents.common import atomic_dir, atomic_open, atomic_write_text

REPO = Path(__file__).resolve().parents[1]


def test_atomic_writes_leave_the_old_file_whole_on_failure(tmp_path: Path) -> None:
    path = tmp_path / "meta.json"
    atomic_write_text(path, "old")
    mode = path.stat().st_mode & 0o777
    with pytest.raises(RuntimeError), atomic_open(path, "w") as fh:
        fh.write("half of the new")
        raise RuntimeError("killed while writing")
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["meta.json"]
    atomic_write_text(path, "new")
    assert path.read_text() == "new" and path.stat().st_mode & 0o777 == mode == 0o666 & ~_umask()
    folder = tmp_path / "ckpt"
    with atomic_dir(folder) as tmp:
        (tmp / "a").write_text("1")
        assert not folder.exists()
    with pytest.raises(RuntimeError), atomic_dir(folder) as tmp:
        (tmp / "a").write_text("2")
        raise RuntimeError
    assert (folder / "a").read_text() == "1" and sorted(p.name for p in tmp_path.iterdir()) == ["ckpt", "meta.json"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_the_agents_write_results_only_through_the_atomic_helpers() -> None:
    """No plain ``open(..., "w")``, ``write_text``, ``savefig(path)``, ``np.save*(path)`` or ``.save(path)`` of a
    result in agents/ (single_wheel excepted)."""
    import re

    pattern = re.compile(r"(?<![\w.])open\([^)]*[\"']w|\.write_text\(|\.write_bytes\(|savefig\((?!fh)"
                         r"|np\.save\w*\((?!fh)|\.save\((?!fh|.*, fh\)$)")
    offenders = []
    for path in sorted((REPO / "agents").glob("*.py")):
        if path.name in ("single_wheel.py", "common.py"):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line) and not line.lstrip().startswith("#"):
                offenders.append(f"{path.name}:{n}: {line.strip()}")
    assert offenders == []
