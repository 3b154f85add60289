"""One type policy, through one checking helper: numbers are real numbers (numpy scalars accepted;
strings, booleans, None and containers refused), every refusal names the argument, the value and
the range in the argument's own unit."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

import softsoil_env
from softsoil_env import config
from softsoil_env.envs import single_wheel_env, spec
from softsoil_env.params import ParameterError

WHEEL = softsoil_env.SINGLE_WHEEL_ID
#: Every id (each checked against its env's table of numeric arguments: the 8x8's for the LAV ids, the rig's).
IDS = [*softsoil_env.ENV_IDS, WHEEL]


def _table(env_id: str) -> dict:
    return single_wheel_env.NUMBER_ARGS if env_id == WHEEL else spec.NUMBER_ARGS


def _valid(table: dict, name: str) -> float:
    """A value of an argument inside its range."""
    lo, hi, _, lo_open = table[name]
    return 0.5 * (lo + hi) if lo_open else lo


def _make(env_id: str, **kwargs: Any) -> gym.Env:
    env = gym.make(env_id, **kwargs)
    return env


@pytest.mark.parametrize("env_id", IDS)
def test_every_numeric_argument_refuses_strings_booleans_none_and_containers_naming_itself(env_id: str) -> None:
    table = _table(env_id)
    fixed = {"SoftSoil/LAV8x8-SandSlope-v1": ("grade_deg",), "SoftSoil/LAV8x8-Randomised-v1": ("grade_deg",)}
    for name, (lo, _, unit, _) in table.items():
        if name in fixed.get(env_id, ()):
            continue
        good = _valid(table, name)
        for bad in (str(good), True, None, [good], {"v": good}, complex(good, 1.0)):
            if bad is None and name == "course_length":  # None: the course's own length (documented)
                continue
            with pytest.raises(ParameterError) as err:
                _make(env_id, **{name: bad})
            msg = str(err.value)
            assert msg.startswith(f"{name} = {bad!r}: expected a number") and f"{lo:g}" in msg, (env_id, name, msg)
            assert not unit.strip("()") or unit in msg, (env_id, name, msg)


@pytest.mark.parametrize("env_id", IDS)
def test_numpy_scalars_are_numbers(env_id: str) -> None:
    table = _table(env_id)
    for name in ("control_hz", "physics_dt", "max_torque", "time_limit"):
        env = _make(env_id, **{name: np.float32(_valid(table, name)) if name != "physics_dt" else np.float64(0.005)})
        env.close()
    _make(env_id, settle_time=np.float64(0.5), slip_threshold=np.float32(0.25)).close()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"vehicle": None}, "vehicle = None: expected a preset name"),
    ({"action_mode": ["per_wheel"]}, "action_mode = ['per_wheel']: expected one of"),
    ({"mixed_terrains": 5}, "mixed_terrains = 5: expected None or a sequence of terrains"),
    ({"pitch_limit_deg": -1}, "pitch_limit_deg = -1: expected 0.01..180 deg"),
    ({"gvw_klb": "28"}, "gvw_klb = '28': expected a number 16..40 klb"),
    ({"slope_deg": "5"}, "slope_deg = '5': expected a number -15..15 deg"),
    ({"max_torque": True}, "max_torque = True: expected a number > 0 and <= 20000 N m"),
    ({"inflation_control": 1}, "inflation_control = 1: expected True or False"),
    ({"slip_penalty": ["mean"]}, "slip_penalty = ['mean']: expected one of"),
    ({"torque_range": ("0", 1)}, "torque_range = ('0', 1): expected a (low, high) pair of numbers"),
    ({"layout_seed": 1.5, "mixed_terrains": ["dry_sand"]}, "layout_seed = 1.5: expected a whole number"),
])
def test_bad_arguments_name_the_argument_the_value_and_the_range_in_its_unit(kwargs: dict, message: str) -> None:
    with pytest.raises(ParameterError) as err:
        gym.make("SoftSoil/LAV8x8-v1", **kwargs)
    assert str(err.value).startswith(message), str(err.value)


def test_numpy_scalars_are_accepted_where_they_were_refused() -> None:
    """``control_hz=np.float32(20.0)`` was refused as 'expected a finite value > 0'."""
    env = gym.make("SoftSoil/LAV8x8-v1", control_hz=np.float32(20.0), gvw_klb=np.int64(28),
                   soil_scatter=np.float32(0.1), inflation_kpa=np.float32(150.0))
    env.reset(seed=0)
    assert env.unwrapped.dt == pytest.approx(0.05)


def test_yaml_reads_exponent_floats_as_numbers(tmp_path: Path) -> None:
    """YAML 1.1 reads 1.0e3 and 1e5 as strings; every file and --env-kwargs value here is read as numbers."""
    assert config.parse_key_values(["a=1.0e3", "b=1e5", "c=[2e-3]"], "kw") == {"a": 1000.0, "b": 1e5, "c": [0.002]}
    path = tmp_path / "t.yaml"
    doc = config.load_yaml("terrains", "dry_sand")
    path.write_text("\n".join(f"{k}: {v}" for k, v in doc.items() if k not in ("description", "k_phi_kn"))
                    + "\nk_phi_kn: 1.52843e3\n")
    assert yaml.load("1.0e3", Loader=config.UniqueKeyLoader) == 1000.0
    assert config.load_terrain(str(path)).k_phi == pytest.approx(1528.43e3)


@pytest.mark.parametrize("options", ["x", 5, ["gvw_klb"], {"gvw_klb": "28"}, {"gvw_klb": True},
                                     {"initial_speed": None}, {"nope": 1}])
def test_bad_reset_options_are_refused_naming_them_and_leave_the_env_as_it_was(options: Any) -> None:
    env = gym.make("SoftSoil/LAV8x8-v1").unwrapped
    env.reset(seed=0)
    a = np.full(8, 0.3, np.float32)
    env.step(a)
    twin = gym.make("SoftSoil/LAV8x8-v1").unwrapped
    twin.reset(seed=0)
    twin.step(a)
    with pytest.raises(ParameterError, match=r"reset option|gvw_klb|initial_speed"):
        env.reset(seed=5, options=options)
    assert env.step(a)[1] == twin.step(a)[1]  # the episode under way, untouched


@pytest.mark.parametrize("bad", [np.zeros(8, complex), np.ma.masked_array(np.zeros(8), mask=[True] * 8),
                                 np.array(["0.5"] * 8), np.array([0.1] * 8, dtype=object), np.zeros(8, bool),
                                 ["0.1"] * 8])
def test_odd_action_arrays_are_refused_not_coerced(bad: Any) -> None:
    env = gym.make("SoftSoil/LAV8x8-v1").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"(?s)actions = .*expected (real numbers|plain real numbers)"):
        env.step(bad)
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions = "):
        venv.step(np.stack([np.asarray(bad)] * 2) if not isinstance(bad, np.ma.MaskedArray)
                  else np.ma.stack([bad, bad]))
    wheel = gym.make(WHEEL).unwrapped
    wheel.reset(seed=0)
    with pytest.raises(ValueError, match="actions = "):
        wheel.step(bad[:1])
    env.step(np.full(8, 0.1, np.float32))  # plain numbers still step


def test_evaluate_refuses_a_non_empty_out_and_overwrite_moves_it_aside(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from agents.evaluation import evaluate as ev

    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    argv = ["--policy", "constant", "--episodes", "1", "--env-kwargs", "time_limit=0.5", "--no-plots",
            "--out", str(out)]
    assert ev.main(argv) == 2 and "already holds files" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert ev.main([*argv, "--overwrite"]) == 0
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("out.old-")]
    assert len(aside) == 1 and (aside[0] / "keep.txt").read_text() == "mine" and (out / "summary.csv").is_file()
