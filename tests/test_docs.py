"""The documentation site builds with warnings as errors, from the docs extra alone (the tools'
dependencies blocked), with a page per registered id and every page of the toctree."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import softsoil_env

from helpers import TOOLS_ONLY, import_blocker

DOCS_LACK = (*TOOLS_ONLY, "rl_zoo3", "torchrl")
"""What the docs extra does not install: the build must not need it."""

ROOT = Path(__file__).resolve().parents[1]


def test_docs_build_without_warnings_and_show_every_id(tmp_path: Path) -> None:
    for module in ("sphinx", "myst_parser", "furo"):
        pytest.importorskip(module, reason="the docs extra (pip install -e '.[docs]') is not installed")
    out = tmp_path / "html"
    args = ["-W", "--keep-going", "-q", "-j", "1", "-b", "html", "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"),
            str(out)]
    # what `pip install ".[docs]"` lacks, blocked: the extras of the tools (their import fails here)
    code = import_blocker(DOCS_LACK) + f"""
from sphinx.cmd.build import main
sys.exit(main({args!r}))
"""
    cmd = [sys.executable, "-c", code]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    ids = [*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID]
    for env_id in ids:
        page = (out / "_generated" / "envs" / f"{env_id.split('/', 1)[1]}.html").read_text(encoding="utf-8")
        assert env_id in page and "Observation Space" in page and "reward_progress" in page, env_id
        if env_id != softsoil_env.SINGLE_WHEEL_ID:  # the 8x8 ids' table, generated from task.observation_layout
            assert "hull forward speed" in page and "AutoresetMode.NEXT_STEP" in page, env_id
    toctree = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    pages = [line.strip() for line in toctree[toctree.index("```{toctree}"):].splitlines()[4:] if line.strip()]
    pages = [p for p in pages if not p.startswith("`")]
    assert len(pages) >= 15, pages
    for page in pages:
        assert (out / f"{page}.html").is_file(), page
    for page in (ROOT / "docs" / "tutorials").glob("*.md"):
        assert (out / "tutorials" / f"{page.stem}.html").is_file(), page.name
    reference = (out / "configuration.html").read_text(encoding="utf-8")
    assert "slip_weight" in reference and "k_phi_kn" in reference  # make_spec's arguments, the terrain keys
    assert "SoftSoil/LAV8x8-DrySand-v1" in (out / "tutorials" / "quickstart.html").read_text(encoding="utf-8")
