"""Fuzz suite (hypothesis): constructor arguments, reset options, actions and YAML contents.

Each case either runs with finite, physically bounded state or is refused with a named
error (:class:`~softsoil_env.params.ParameterError`, a ``ValueError``, naming the
argument): never a NaN, never an opaque exception, never a state outside the bounds of
``softsoil_env.studies.robustness`` (finite, no body faster than 100 m/s, no hull or wheel
centre more than a tire radius below the original surface).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import softsoil_env  # noqa: F401
from softsoil_env import config
from softsoil_env.params import ParameterError
from softsoil_env.studies.robustness import states_out_of_bounds

FUZZ = settings(max_examples=30, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.sampled_from([0.0, -1.0, 1e-9, 1e9, math.nan, math.inf, -math.inf]))


def _bounded(env: Any) -> bool:
    sim = env.unwrapped.sim
    return not states_out_of_bounds(sim.vehicle.state[None], [sim.vehicle_params.tire.radius])[0]


def _run(env: Any, actions: np.ndarray, seed: int, options: dict[str, Any] | None = None) -> None:
    obs, info = env.reset(seed=seed, options=options)
    assert np.isfinite(obs).all() and _bounded(env)
    for a in actions:
        obs, reward, term, trunc, _info = env.step(a)
        assert np.isfinite(obs).all() and math.isfinite(reward), (obs, reward)
        assert _bounded(env) or info.get("out_of_bounds", False)
        if term or trunc:
            break


ARGS = {
    "gvw_klb": st.one_of(floats, st.floats(1.0, 100.0), st.tuples(st.floats(10.0, 50.0), st.floats(10.0, 50.0))),
    "physics_dt": st.one_of(floats, st.floats(1e-4, 0.05)),
    "control_hz": st.one_of(floats, st.floats(1.0, 200.0)),
    "initial_speed": st.one_of(floats, st.floats(-40.0, 40.0)),
    "max_torque": st.one_of(floats, st.floats(0.0, 3e4)),
    "grade_deg": st.one_of(floats, st.floats(-50.0, 50.0)),
    "inflation_kpa": st.one_of(floats, st.floats(20.0, 600.0)),
    "time_limit": st.one_of(floats, st.floats(0.05, 2.0)),
    "soil_scatter": st.one_of(floats, st.floats(0.0, 0.6)),
    "slip_threshold": st.one_of(floats, st.floats(0.0, 1.0)),
}


@FUZZ
@given(name=st.sampled_from(sorted(ARGS)), data=st.data())
def test_constructor_arguments_run_bounded_or_are_refused_naming_the_argument(name: str, data: Any) -> None:
    value = data.draw(ARGS[name])
    try:
        env = gym.make("SoftSoil/LAV8x8-v1", **{name: value, "time_limit": 0.5} if name != "time_limit"
                       else {name: value})
    except ParameterError as err:
        assert name in str(err), (name, value, str(err))
        return
    actions = data.draw(st.lists(st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8), min_size=1, max_size=6))
    _run(env, np.asarray(actions, np.float32), seed=0)
    env.close()


@FUZZ
@given(gvw=st.one_of(floats, st.floats(10.0, 50.0)), v0=st.one_of(floats, st.floats(-20.0, 20.0)),
       scatter=st.one_of(floats, st.floats(0.0, 0.5)))
def test_reset_options_run_bounded_or_are_refused(gvw: float, v0: float, scatter: float) -> None:
    for key, val in (("gvw_klb", gvw), ("initial_speed", v0), ("soil_scatter", scatter)):
        env = gym.make("SoftSoil/LAV8x8-v1", time_limit=0.3)
        try:
            _run(env, np.zeros((3, 8), np.float32), seed=1, options={key: val})
        except ParameterError as err:
            assert key in str(err), (key, val, str(err))
        env.close()


@FUZZ
@given(actions=st.lists(st.lists(floats, min_size=8, max_size=8), min_size=1, max_size=8))
def test_any_action_runs_bounded_or_is_refused(actions: list[list[float]]) -> None:
    env = gym.make("SoftSoil/LAV8x8-v1", time_limit=0.5)
    env.reset(seed=2)
    with np.errstate(over="ignore"):
        batch = np.asarray(actions, np.float64).astype(np.float32)
    for a in batch:
        try:
            obs, reward, term, trunc, _info = env.step(a)
        except ValueError as err:
            # only an action outside the action space may be refused, and the message says so
            assert not (np.isfinite(a).all() and (np.abs(a) <= 1.0).all()), (a, str(err))
            assert "action" in str(err)
            continue
        assert np.isfinite(obs).all() and math.isfinite(reward) and _bounded(env)
        if term or trunc:
            break
    env.close()


TERRAIN_KEYS = ("n", "k_c_kn", "k_phi_kn", "cohesion_kpa", "friction_angle_deg", "shear_modulus_m",
                "unit_weight_kn_per_m3", "slip_sinkage", "reload_loss")


@FUZZ
@given(key=st.sampled_from(TERRAIN_KEYS), value=st.one_of(floats, st.text(max_size=5), st.none(),
                                                          st.lists(st.integers(), max_size=2)))
def test_terrain_yaml_values_load_or_are_refused_naming_file_and_key(tmp_path: Path, key: str, value: Any) -> None:
    src = (Path(config.__file__).parent / "configs" / "terrains" / "dry_sand.yaml").read_text()
    doc = yaml.safe_load(src)
    if key not in doc:
        pytest.skip(f"{key} not a dry_sand key")
    doc[key] = value
    path = tmp_path / f"fuzz_{key}.yaml"
    path.write_text(yaml.safe_dump(doc))
    try:
        terrain = config.load_terrain(str(path))
    except ParameterError as err:
        assert key in str(err) and path.name in str(err), str(err)
        return
    env = gym.make("SoftSoil/LAV8x8-v1", terrain=terrain, time_limit=0.3)
    try:
        _run(env, np.ones((3, 8), np.float32), seed=3)
    except ParameterError as err:  # a soil the vehicle cannot be settled on is refused at reset
        assert "left physical bounds" in str(err), str(err)
    env.close()
