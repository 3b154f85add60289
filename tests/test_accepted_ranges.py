"""Every accepted argument stays physical; beyond what was shown to hold, a refusal naming the range.

The long check is ``python -m softsoil_env.studies.robustness`` (its table in ``docs/robustness.md``);
these are the defects it found, each as a short run under mixed action kinds, and the refusals
that replaced the ranges it found unsound.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import softsoil_env
from softsoil_env import config
from softsoil_env.envs import single_wheel_env, spec
from softsoil_env.params import ParameterError
from softsoil_env.studies import robustness as rb

WHEEL = softsoil_env.SINGLE_WHEEL_ID


def _guard_firings(env_id: str, kwargs: dict, steps: int, num_envs: int = 8, seed: int = 0) -> dict[str, int]:
    return rb.run_case(rb.Case("test", env_id, kwargs), steps, num_envs, seed=seed, log=lambda _: None)


def test_the_single_wheel_at_its_largest_accepted_torque_stays_in_bounds_under_mixed_actions() -> None:
    """20 kN m (accepted before) spun the rig's wheel past 100 m/s within four steps of full torque; the
    drive now fades out at the LAV's top speed and the torque scale ends at 6 kN m."""
    with pytest.raises(ParameterError, match=r"max_torque = 20000\.0: expected > 0 and <= 6000 N m"):
        gym.make(WHEEL, max_torque=20000.0)
    for load_kn in (1.0, 15.6):
        counts = _guard_firings(WHEEL, {"max_torque": single_wheel_env.MAX_TORQUE, "load_kn": load_kn}, 1200)
        assert counts["steps"] >= 1200 and counts["guard"] == counts["out_of_bounds"] == counts["jumps"] == 0, counts
        assert counts["nonfinite"] == counts["exceptions"] == 0, counts


def test_the_rig_drive_fades_out_at_its_top_speed() -> None:
    env = gym.make(WHEEL, load_kn=1.0, max_torque=single_wheel_env.MAX_TORQUE, stuck_min_time=100.0,
                   time_limit=10.0).unwrapped
    env.reset(seed=0)
    fastest = 0.0
    for _ in range(100):
        _, _, term, trunc, _ = env.step(np.ones(1, np.float32))
        fastest = max(fastest, abs(env.bodies[1, 5]) * env.tire.radius)
        if term or trunc:
            break
    assert 0.9 * env.top_speed < fastest <= 1.02 * env.top_speed


def test_a_course_with_a_soil_that_cannot_carry_the_vehicle_is_refused_naming_it() -> None:
    """Lean clay and snow: the wheels that reach the snow from the clay at the clay's 350 kPa plunged past
    the guard's depth under reversals; snow carries 6 kN on a wheel sunk to its axle, against 16 kN."""
    with pytest.raises(ParameterError, match=r"terrain 'snow' on a course of several soils: it carries 6\.3 kN .* "
                                             r"less than the 16\.3 kN static wheel load at 28 klb"):
        gym.make("SoftSoil/LAV8x8-v1", mixed_terrains=["lean_clay", "snow"])
    with pytest.raises(ParameterError, match="heavy_clay"):
        gym.make("SoftSoil/LAV8x8-v1", course=[("dry_sand", 100.0), ("heavy_clay", 100.0)])
    gym.make("SoftSoil/LAV8x8-v1", terrain="snow").reset(seed=0)  # alone: settles on its belly, accepted
    with pytest.raises(ParameterError, match="without the hull contact"):
        gym.make("SoftSoil/LAV8x8-v1", terrain="snow", model={"hull_contact": False})


def test_mixed_soils_at_the_accepted_extremes_stay_in_bounds_under_reversals() -> None:
    kwargs = {"mixed_terrains": ["lean_clay", "dry_sand", "sandy_loam"], "max_torque": spec.MAX_TORQUE,
              "gvw_klb": 40.0, "inflation_kpa": 60.0, **rb.NO_EARLY_END}
    counts = rb.run_case(rb.Case("t", "SoftSoil/LAV8x8-v1", kwargs), 3200, 16, seed=1, log=lambda _: None,
                         kinds=("reversal", "bang", "flip", "held"))
    assert counts["guard"] == counts["out_of_bounds"] == counts["jumps"] == counts["nonfinite"] == 0, counts


def _randomisation(tmp_path: Path, **changes: dict) -> Path:
    doc = yaml.safe_load((config.preset_dir("randomisation") / "default.yaml").read_text())
    doc.update(changes)
    path = tmp_path / "wide.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("key", "dist", "match"), [
    ("n", {"dist": "uniform", "low": 0.01, "high": 3.0}, r"n = uniform 0\.01\.\.3 \[-\]: expected a range within "
                                                         r"0\.1\.\.1\.6"),
    ("k_phi_kn", {"dist": "log_uniform", "low": 1e-6, "high": 1e12}, r"k_phi = log_uniform 0\.001\.\.1e\+15"),
])
def test_a_randomisation_beyond_the_shipped_soils_is_refused_naming_key_and_range(tmp_path: Path, key: str,
                                                                                  dist: dict, match: str) -> None:
    """n 0.01-3 and k_phi over 18 decades threw the vehicle 1,878 m in one step (+1877 reward)."""
    with pytest.raises(ParameterError, match=match):
        gym.make("SoftSoil/LAV8x8-Randomised-v1", randomisation=str(_randomisation(tmp_path, **{key: dist})))


def test_the_shipped_randomisations_and_presets_lie_inside_the_envelope() -> None:
    for name in config.list_presets("randomisation"):
        gym.make("SoftSoil/LAV8x8-Randomised-v1", randomisation=name)
    for name in config.list_presets("terrains"):
        spec.check_soil(config.load_terrain(name), "terrain")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"stuck_depth": 5.0}, r"stuck_depth = 5\.0: expected 0\.01\.\.0\.9 \(fraction of the tire radius\)"),
    ({"terrain": {**config.load_yaml("terrains", "dry_sand"), "n": 2.5}},
     r"n = 2\.5 \[-\]: expected 0\.1\.\.1\.6"),
])
def test_ranges_narrowed_to_what_was_shown_to_hold_are_refused_beyond(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        gym.make("SoftSoil/LAV8x8-v1", **kwargs)


def test_the_robustness_schedule_mixes_action_kinds_within_one_run() -> None:
    schedule = rb.ActionSchedule(np.random.default_rng(0), 4, 8)
    seen: list[set[str]] = [set() for _ in range(4)]
    for _ in range(600):
        a = schedule()
        assert a.shape == (4, 8) and np.all(np.abs(a) <= 1.0)
        for i in range(4):
            seen[i].add(schedule.kinds[schedule.kind[i]])
    assert all(len(s) >= 5 for s in seen), seen
    assert {"reversal", "bang", "random", "held"} <= set().union(*seen)


def test_the_jump_check_flags_a_body_that_moved_farther_than_its_speed_allows() -> None:
    before = np.zeros((2, 9, 6))
    after = before.copy()
    after[:, :, 0] = 0.5  # 0.5 m in 50 ms at rest at both ends: more than 0.25 * 200 m/s^2 * dt^2 allows
    after[0, :, 0] = 0.0
    before[0, :, 2] = after[0, :, 2] = 10.0  # 10 m/s and not moving: fine (moved 0)
    assert rb.jumps(before, after, 0.05).tolist() == [False, True]
    after[1, :, 0] = 1878.0
    after[1, :, 2] = 50.0
    assert rb.jumps(before, after, 0.05).tolist() == [False, True]


def test_robustness_lists_every_id_and_its_extremes() -> None:
    names = {c.name for c in rb.cases()}
    ids = {c.env_id for c in rb.cases()}
    assert ids == {*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID}
    for arg in rb.VEHICLE_PHYSICS_ARGS:
        hi = spec.NUMBER_ARGS[arg][1]
        assert f"{arg}={hi:g}" in names, arg
    assert any("combination" in n for n in names)


@pytest.mark.slow
def test_the_full_robustness_run_finds_nothing_wrong() -> None:
    """The must-show run: >= 5 M steps, mixed action kinds over every id's extremes (tens of minutes)."""
    assert rb.main(["--steps", "5000000"]) == 0


def test_short_robustness_run_counts_and_passes(capsys: pytest.CaptureFixture[str]) -> None:
    rc = rb.main(["--steps", "1200", "--num-envs", "4", "--only", "terrain dry_sand"])
    out = capsys.readouterr().out
    total = next(line for line in out.splitlines() if line.startswith("total")).split()[1:]
    assert rc == 0 and int(total[0]) >= 1200 and all(int(v) == 0 for v in total[3:]), out
    assert math.isclose(rb.JUMP_ACCELERATION, 200.0)
