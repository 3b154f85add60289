"""The package's architecture as the README states it: imports only go up the module table,
no module reaches into another's private names, and the package never imports ``agents``."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import softsoil_env

PACKAGE = Path(softsoil_env.__file__).parent
README = PACKAGE.parent / "README.md"

#: The README's Architecture table, row by row (modules sharing a row may not import each other).
ORDER: tuple[tuple[str, ...], ...] = (
    ("layout",), ("params",), ("profiles",), ("config",), ("soil_tire",), ("terrain",), ("contact",),
    ("backend",), ("vehicle",), ("simulation",), ("task",), ("privileged",), ("spec",), ("batch",), ("rendering",),
    ("env", "vector_env"), ("single_wheel_env",), ("sb3",), ("study",),
    ("accuracy", "robustness", "benchmark", "presets", "retired"),
)


def _imports(path: Path) -> tuple[set[str], list[str]]:
    """Package modules a file imports (anywhere in it) and the private names it takes from them."""
    deps: set[str] = set()
    private: list[str] = []
    modules: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level == 1 or mod.startswith("softsoil_env"):
                base = mod.split(".")[1] if mod.startswith("softsoil_env.") else (mod.split(".")[0] if mod else "")
                names = [a.name for a in node.names]
                if base:
                    deps.add(base)
                    private += [f"{base}.{n}" for n in names if n.startswith("_")]
                else:  # from . import x
                    deps |= set(names)
                    modules |= {a.asname or a.name for a in node.names}
                if mod == "softsoil_env":
                    deps |= set(names)
                    modules |= {a.asname or a.name for a in node.names}
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("softsoil_env."):
                    deps.add(a.name.split(".")[1])
                if a.name.split(".")[0] == "agents":
                    deps.add("agents")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in modules \
                and node.attr.startswith("_") and not node.attr.startswith("__"):
            private.append(f"{node.value.id}.{node.attr}")
    return deps, private


def test_every_module_has_a_row() -> None:
    """The table names every module of the package (a new module must take its place in it)."""
    listed = {m for row in ORDER for m in row}
    present = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert present == listed, f"unlisted: {sorted(present - listed)}; gone: {sorted(listed - present)}"


def test_imports_only_go_up_the_table() -> None:
    rank = {m: i for i, row in enumerate(ORDER) for m in row}
    for module, i in rank.items():
        deps, _ = _imports(PACKAGE / f"{module}.py")
        deps.discard(module)
        assert "agents" not in deps, f"{module} imports agents"
        for dep in deps:
            if dep in rank:
                assert rank[dep] < i, f"{module} (row {i}) imports {dep} (row {rank[dep]}): not above it"


def test_no_module_takes_another_modules_private_names() -> None:
    for path in sorted(PACKAGE.glob("*.py")):
        _, private = _imports(path)
        assert not private, f"{path.name} uses private names of other modules: {private}"


def test_the_readme_table_lists_the_modules_in_this_order() -> None:
    """The README's Architecture table and :data:`ORDER` agree, row by row."""
    text = README.read_text()
    section = text[text.index("## Architecture"):]
    section = section[:section.index("\n## ", 3)]
    rows = [tuple(re.findall(r"`(\w+)`", line.split("|")[1])) for line in section.splitlines()
            if line.startswith("| `")]
    assert tuple(rows) == ORDER
