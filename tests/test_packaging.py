"""Packaging: the core imports without the tools' dependencies, the console scripts point at
real entry points, the shipped policies resolve by short name from any directory and load under
either import name of the tools (``agents`` in the repository, ``softsoil_agents`` installed).

The wheel itself is built, installed in a fresh virtual environment and run from a temporary
directory by ``.ci/installed_checks`` (called by ``.ci/run``)."""

from __future__ import annotations

import base64
import inspect
import json
import subprocess
import sys
import zipfile
from importlib import import_module
from pathlib import Path
from typing import Any

import pytest

from agents import common
from agents.evaluation import evaluate as ev

from helpers import TOOLS_ONLY, import_blocker

ROOT = Path(__file__).resolve().parents[1]
tomllib = pytest.importorskip("tomllib")
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
SCRIPTS: dict[str, str] = PYPROJECT["project"]["scripts"]


def test_the_env_imports_and_steps_without_the_tools_dependencies() -> None:
    """In a fresh interpreter where importing any package of the extras fails, softsoil_env
    imports, makes an id and steps it (and the blocker really blocks)."""
    code = import_blocker(TOOLS_ONLY) + """
try:
    import matplotlib
except ImportError:
    pass
else:
    raise SystemExit("the blocker let matplotlib through")
import gymnasium as gym
import softsoil_env
env = gym.make("SoftSoil/LAV8x8-v1", time_limit=1.0)
env.reset(seed=0)
env.step(env.action_space.sample())
env.close()
loaded = sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED)
assert not loaded, loaded
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_the_core_dependencies_are_the_envs_only() -> None:
    """matplotlib and tqdm (the tools') sit in the train extra, not in the core."""
    core = {d.split(">")[0].split("<")[0].split("=")[0].strip().lower() for d in PYPROJECT["project"]["dependencies"]}
    assert core == {"numpy", "numba", "scipy", "pymunk", "gymnasium", "pyyaml"}, core
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert {"train", "render", "video", "ray", "rllib", "docs", "test", "dev"} <= set(extras)
    assert all(any(d.startswith(name) for d in extras["train"]) for name in ("matplotlib", "tqdm"))
    assert not any(d.startswith(("ruff", "mypy")) for d in extras["test"]), "lint tools belong to dev"


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_each_console_script_is_a_main_taking_argv(script: str) -> None:
    """Each ``project.scripts`` entry names ``softsoil_agents.<module>:main`` of a module in agents/, whose
    ``main(argv=None)`` returns the exit code (0 for ``--help``)."""
    target = SCRIPTS[script]
    module, _, func = target.partition(":")
    package, _, name = module.partition(".")
    assert package == "softsoil_agents" and func == "main", target
    if not (ROOT / "agents" / f"{name}.py").is_file():
        pytest.skip(f"agents/{name}.py is not on this branch yet")
    main = getattr(import_module(f"agents.{name}"), func)
    params = list(inspect.signature(main).parameters.values())
    assert params and params[0].name == "argv" and params[0].default is None, f"{target}: {params}"
    try:
        rc = main(["--help"])
    except SystemExit as stop:  # argparse's --help
        rc = stop.code
    assert rc == 0


def test_shipped_policies_resolve_by_short_name_from_any_directory(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert common.shipped_policies() == ["generalist", "generalist_inflation"]
    assert common.policy_dir("generalist") == ROOT / "agents" / "policies" / "generalist"
    assert common.policy_dir("ppo_nothing") is None
    assert common.policy_dir("sub/generalist") is None  # a path is a path, not a short name
    (tmp_path / "generalist").mkdir()
    assert common.policy_dir("generalist") == Path("generalist")  # a directory here wins
    assert common.policy_dir(str(ROOT / "agents" / "policies" / "generalist_inflation")) == \
        ROOT / "agents" / "policies" / "generalist_inflation"


def test_an_unknown_policy_names_the_shipped_ones(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from agents.controllers.generalist import GeneralistPolicy

    monkeypatch.chdir(tmp_path)
    env = common.make_env(common.DEFAULT_ENV_ID, {"time_limit": 1.0})
    with pytest.raises(common.AgentError, match=r"'ppo_nothing'.*'generalist', 'generalist_inflation'"):
        ev.resolve_policy("ppo_nothing", env)
    policy = ev.resolve_policy("generalist", common.make_env("SoftSoil/LAV8x8-LeanClay-v1", {"time_limit": 1.0}))
    assert isinstance(policy, GeneralistPolicy) and policy.name == "generalist"


def _renamed_model(src: Path, dst: Path, module: str) -> None:
    """A copy of the model zip ``src`` whose pickled policy class is ``<module>.TanhMeanPolicy``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "data":
                d: dict[str, Any] = json.loads(data)
                pickled = b"\x80\x02c" + module.encode() + b"\nTanhMeanPolicy\n."
                d["policy_class"][":serialized:"] = base64.b64encode(pickled).decode()
                d["policy_class"]["__module__"] = module
                data = json.dumps(d).encode()
            zout.writestr(item, data)


def test_a_bounded_mean_model_loads_under_the_other_import_name(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """A model saved by the installed tools (``softsoil_agents.nets.TanhMeanPolicy``) loads where
    only the repository's ``agents`` is importable, as the repository's shipped ones
    (``agents.nets``) load installed: the class is given by name
    (:func:`agents.nets.saved_policy_objects`); without it the load fails."""
    monkeypatch.setitem(sys.modules, "softsoil_agents", None)  # as if not installed (CI installs it)
    from stable_baselines3 import PPO

    from agents.nets import TanhMeanPolicy, saved_policy_objects

    shipped = ROOT / "tests" / "fixtures" / "policies" / "ppo_dry_sand" / common.MODEL_FILE
    assert saved_policy_objects(shipped) == {"policy_class": TanhMeanPolicy}
    renamed = tmp_path / "model.zip"
    _renamed_model(shipped, renamed, "softsoil_agents.nets")
    with pytest.raises(ModuleNotFoundError, match="softsoil_agents"):
        PPO.load(renamed, device="cpu")
    model = PPO.load(renamed, device="cpu", custom_objects=saved_policy_objects(renamed))
    assert isinstance(model.policy, TanhMeanPolicy)
    _renamed_model(shipped, renamed, "someone_else.nets")
    assert saved_policy_objects(renamed) == {}
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    assert saved_policy_objects(tmp_path / "junk.zip") == {}


def test_usage_lines_name_the_command_as_called(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "argv", ["/venv/bin/softsoil-evaluate", "--help"])
    assert common.command_name("evaluation.evaluate") == "softsoil-evaluate"
    monkeypatch.setattr(sys, "argv", ["/repo/agents/evaluate.py", "--help"])
    assert common.command_name("evaluation.evaluate") == "python -m agents.evaluation.evaluate"


DATA_ROOTS = {"softsoil_env.configs": ROOT / "softsoil_env" / "configs",
              "softsoil_agents.policies": ROOT / "agents" / "policies"}
"""The package data's directories, by the package each is installed as."""


def _data_files() -> list[tuple[str, Path]]:
    """Every data file (not Python, not a cache) under :data:`DATA_ROOTS`, with its root's package."""
    return [(package, path) for package, root in DATA_ROOTS.items() for path in root.rglob("*")
            if path.is_file() and path.suffix != ".py" and "__pycache__" not in path.parts]


def test_every_data_directory_is_a_listed_package() -> None:
    """pyproject.toml lists every code folder, every config family and every shipped policy directory as a package
    (setuptools would otherwise warn and, in a later release, leave it out of the wheel), and lists
    no directory that does not exist; its package data takes every file kind these hold."""
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    files = _data_files()
    code = {".".join([name, *init.parent.relative_to(root).parts])
            for name, root in (("softsoil_env", ROOT / "softsoil_env"), ("softsoil_agents", ROOT / "agents"))
            for init in root.rglob("__init__.py") if "configs" not in init.parts}
    wanted = {*code, *DATA_ROOTS,
              *(".".join([package, *path.parent.relative_to(DATA_ROOTS[package]).parts]) for package, path in files)}
    assert wanted - listed == set(), f"directories missing from [tool.setuptools] packages: {sorted(wanted - listed)}"
    assert listed - wanted == set(), f"packages listed without a directory: {sorted(listed - wanted)}"
    patterns = PYPROJECT["tool"]["setuptools"]["package-data"]["*"]
    kinds = {path.suffix for _, path in files}
    assert kinds <= {pat.removeprefix("*") for pat in patterns}, (kinds, patterns)
