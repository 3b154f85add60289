"""Sphinx configuration of the softsoil_env documentation.

Build (warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The environment pages, the env arguments and the preset tables are generated from the code
on every build (``_ext/softsoil_pages.py``, into ``docs/_generated/``, not committed).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))  # the package of this checkout, installed or not

import softsoil_env  # noqa: E402

project = "softsoil_env"
author = "the softsoil_env developers"
copyright = "2026, the softsoil_env developers"
release = softsoil_env.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "softsoil_pages",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "_generated/include", "Thumbs.db", ".DS_Store"]
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
# Gymnasium's own docstrings (Env.step, ...) are written for its site, not for autodoc
autodoc_inherit_docstrings = False
# The docs build from the docs extra alone: the tools' dependencies are mocked where a documented
# module imports them (softsoil_env.envs.sb3 needs stable-baselines3).
autodoc_mock_imports = ["pygame", "stable_baselines3", "torch", "matplotlib", "tqdm", "rich", "tensorboard"]
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False

html_theme = "furo"
html_title = f"softsoil_env {release}"
html_static_path: list[str] = []
html_theme_options = {
    "source_repository": "https://github.com/softsoil-env/softsoil_env",
    "source_branch": "main",
    "source_directory": "docs/",
}
