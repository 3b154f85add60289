"""YAML read strictly: broken syntax and repeated keys are one line naming the file and the line, in every reader."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any

import pytest
import yaml

from agents.common import AgentError
from agents.studies import paper_study, single_wheel
from agents.training import train as tr
from softsoil_env import config
from softsoil_env.params import ParameterError

SAND = "SoftSoil/LAV8x8-DrySand-v1"
BROKEN = "name: broken\nn: 1.1\n k_c_kn: 0.9\n"
"""A key indented under a scalar: PyYAML reports it on line 3."""


def _run(main: Any, argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue()


def _terrain_with_a_repeated_key(tmp_path: Path) -> Path:
    text = (config.preset_dir("terrains") / "dry_sand.yaml").read_text()
    path = tmp_path / "twice.yaml"
    path.write_text(text + "\nn: 0.5\n")  # a second n, far below the first
    return path


def test_load_yaml_names_the_file_and_line_of_a_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN)
    with pytest.raises(ParameterError) as info:
        config.load_terrain(path)
    msg = str(info.value)
    assert str(path) in msg and "line 3" in msg and "\n" not in msg


def test_a_key_given_twice_is_refused_with_both_lines(tmp_path: Path) -> None:
    path = _terrain_with_a_repeated_key(tmp_path)
    first = next(i for i, line in enumerate(path.read_text().splitlines(), 1) if line.startswith("n:"))
    last = len(path.read_text().splitlines())
    with pytest.raises(ParameterError) as info:
        config.load_terrain(path)
    msg = str(info.value)
    assert str(path) in msg and "'n' given twice" in msg and f"line {last}" in msg and f"line {first}" in msg
    # Nested mappings and quoted spellings of the same key too; a YAML merge (<<) may still be overridden.
    for text in ("a:\n  b: 1\n  b: 2\n", "{a: 1, 'a': 2}\n"):
        with pytest.raises(yaml.YAMLError, match="given twice"):
            yaml.load(text, Loader=config.UniqueKeyLoader)
    merged = yaml.load("base: &b {x: 1, y: 2}\nuse:\n  <<: *b\n  x: 3\n", Loader=config.UniqueKeyLoader)
    assert merged["use"] == {"x": 3, "y": 2}


@pytest.mark.parametrize("tool", ["paper_study", "single_wheel"])
def test_study_tools_report_broken_yaml_in_one_line(tmp_path: Path, tool: str) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN)
    main = {"paper_study": paper_study.main, "single_wheel": single_wheel.main}[tool]
    argv = ["--terrain", str(path), "--out", str(tmp_path / "out")]
    if tool == "single_wheel":
        argv += ["--load-kn", "4"]
    rc, err = _run(main, argv)
    assert rc == 2 and err.startswith(f"{tool}: error:") and err.count("\n") == 1, err
    assert str(path) in err and "line 3" in err
    assert not (tmp_path / "out").exists()


def test_study_tools_refuse_a_repeated_key(tmp_path: Path) -> None:
    path = _terrain_with_a_repeated_key(tmp_path)
    rc, err = _run(paper_study.main, ["--terrain", str(path), "--out", str(tmp_path / "out")])
    assert rc == 2 and err.count("\n") == 1 and "'n' given twice" in err, err


@pytest.mark.parametrize(("text", "message"), [
    ("SoftSoil/LAV8x8-DrySand-v1:\n  n_timesteps: 100\n  n_envs: [2,\n", "line 4"),
    ("SoftSoil/LAV8x8-DrySand-v1:\n  n_timesteps: 100\n  n_envs: 2\n  n_envs: 4\n", "'n_envs' given twice"),
    ("SoftSoil/LAV8x8-DrySand-v1:\n  n_timesteps: 100\nsoftsoil:\n  seed: 1\n  seed: 2\n", "'seed' given twice"),
    ("SoftSoil/LAV8x8-DrySand-v1:\n  n_timesteps: 100\nSoftSoil/LAV8x8-DrySand-v1:\n  n_timesteps: 200\n",
     "given twice"),
])
def test_train_config_broken_or_repeated_is_one_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "cfg.yaml"
    path.write_text(text)
    rc, err = _run(tr.main, ["--config", str(path), "--out", str(tmp_path / "run")])
    assert rc == 2 and err.startswith("train: error:") and err.count("\n") == 1, err
    assert str(path) in err and message in err
    assert not (tmp_path / "run").exists()


def test_key_value_arguments_refuse_repeated_keys() -> None:
    with pytest.raises(ParameterError, match="given twice"):
        config.parse_key_values(["gvw_klb={a: 1, a: 2}"], "--env-kwargs")
    from agents.controllers.baselines import parse_spec

    with pytest.raises(AgentError, match="'kp' given twice"):
        parse_spec("slip_control:kp=1,kp=2")


# --------------------------------------------------------------------------- agents.training.train's config, strictly


def _train_config(tmp_path: Path, env: dict[str, Any] | None = None, **softsoil: Any) -> Path:
    block = {"n_envs": 2, "n_timesteps": 256, "policy": "MlpPolicy", "normalize": True, "n_steps": 32,
             "batch_size": 32, "policy_kwargs": "dict(net_arch=[16])", **(env or {})}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({SAND: block, "softsoil": {"seed": 7, "env_kwargs": {"time_limit": 1.0},
                                                               **softsoil}}))
    return path


@pytest.mark.parametrize(("env", "softsoil", "message"), [
    ({"normalize": "dict(norm_obs=True, foo=1)"}, {}, "unknown key 'foo'"),
    ({"normalize": {"clip_obs": -1}}, {}, "clip_obs = -1"),
    ({"normalize": "dict(gamma=0.9)", "gamma": 0.99}, {}, "gamma = 0.9 differs"),
    ({}, {"device": "gpu"}, "device = 'gpu'"),
    ({}, {"device": 3}, "device = 3"),
    ({"seed": 3}, {}, "seed (value 3): set by agents.training.train"),
    ({"n_steps": "abc"}, {}, "n_steps = 'abc'"),
    ({"n_epochs": 2.5}, {}, "n_epochs = 2.5"),
    ({"normalize_advantage": "yes"}, {}, "normalize_advantage = 'yes'"),
    ({"policy_kwargs": "[64, 64]"}, {}, "policy_kwargs = '[64, 64]'"),
    ({}, {"init_from": 5}, "init_from = 5"),
    ({}, {"env_kwargs": {"time_limit": -1}}, "time_limit = -1"),
    ({"policy": "CnnPolicy"}, {}, "NatureCNN"),  # SB3's message spans lines: printed on one
])
def test_bad_train_config_values_are_one_line_naming_file_key_and_value(tmp_path: Path, env: dict[str, Any],
                                                                        softsoil: dict[str, Any], message: str) -> None:
    cfg = _train_config(tmp_path, env, **softsoil)
    rc, err = _run(tr.main, ["--config", str(cfg), "--out", str(tmp_path / "run"), "--no-progress"])
    assert rc == 2 and err.startswith("train: error:") and err.count("\n") == 1, err
    assert str(cfg) in err and message in err, err
    assert not (tmp_path / "run").exists()


def test_a_misspelt_top_level_key_is_not_ignored(tmp_path: Path) -> None:
    """With --env choosing the block, a misspelt ``softsoil`` would otherwise be skipped without a word."""
    cfg = _train_config(tmp_path)
    cfg.write_text(cfg.read_text() + "sofsoil:\n  seed: 3\n")
    rc, err = _run(tr.main, ["--config", str(cfg), "--env", SAND, "--out", str(tmp_path / "run")])
    assert rc == 2 and err.count("\n") == 1 and "top-level key 'sofsoil'" in err and str(cfg) in err, err
    assert not (tmp_path / "run").exists()
