"""Custom soils and courses: ``terrain=`` in every form, ``course=[(terrain, length_m), ...]`` on every
LAV id (single and batched), its checks, what follows the last segment, and the tutorial's worked example."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env
from softsoil_env import config
from softsoil_env.params import ParameterError

PAGE = Path(__file__).resolve().parent.parent / "docs" / "tutorials" / "courses.md"
COURSE = [("dry_sand", 60.0), ("lean_clay", 40.0)]
#: Every LAV id but the randomised one (which draws its own soils and layout).
FIXED_IDS = [i for i in softsoil_env.ENV_IDS if "Randomised" not in i]


def _layout(env: Any) -> tuple[list[float], list[float], list[str]]:
    c = env.unwrapped.sim.course
    return [s.start for s in c.segments], [s.end for s in c.segments], [s.terrain.name for s in c.segments]


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_a_course_on_every_lav_id(env_id: str) -> None:
    """The same ordered layout on every id, single and batched (the Tow id's own 200-m course_length
    extends the last segment); the layout is in info and the ids index terrain_names."""
    env = gym.make(env_id, course=COURSE)
    _, info = env.reset(seed=3)
    end = 200.0 if "Tow" in env_id else 100.0
    assert _layout(env) == ([0.0, 60.0], [60.0, end], ["dry_sand", "lean_clay"])
    assert env.unwrapped.terrain_names == ("dry_sand", "lean_clay")
    assert np.array_equal(info["segment_starts_m"], [0.0, 60.0])
    assert np.array_equal(info["segment_terrain_ids"], [0, 1]) and info["terrain_id"] == 0
    venv = gym.make_vec(env_id, num_envs=2, course=COURSE)
    _, vinfo = venv.reset(seed=3)
    assert venv.terrain_names == ("dry_sand", "lean_clay")
    assert np.array_equal(vinfo["segment_terrain_ids"], [[0, 1], [0, 1]])
    assert np.array_equal(vinfo["terrain_id"], [0, 0])
    for sim in venv.sims:
        assert sim is not None and [s.end for s in sim.course.segments] == [60.0, end]
    env.close()
    venv.close()


def test_the_randomised_id_refuses_a_course() -> None:
    with pytest.raises(ParameterError, match=r"course with randomisation = 'default': expected one of the two"):
        gym.make("SoftSoil/LAV8x8-Randomised-v1", course=COURSE)


@pytest.mark.parametrize("length", [0.0, -5.0, math.inf, math.nan, True, "200"])
def test_bad_segment_lengths_are_refused(length: Any) -> None:
    with pytest.raises(ParameterError, match=r"course\[1\] length = .*: expected (a number )?> 0 and <= 10000 m"):
        gym.make("SoftSoil/LAV8x8-v1", course=[("dry_sand", 10.0), ("lean_clay", length)])


@pytest.mark.parametrize("course", ["dry_sand", [], [("dry_sand",)], [("dry_sand", 10.0, 5.0)], [["dry_sand"]],
                                    {"dry_sand": 10.0}])
def test_a_course_that_is_not_pairs_is_refused(course: Any) -> None:
    with pytest.raises(ParameterError, match=r"expected a sequence of \(terrain, length in m\) pairs"):
        gym.make("SoftSoil/LAV8x8-v1", course=course)


def test_bad_terrains_in_a_course_are_named() -> None:
    with pytest.raises(ParameterError, match=r"unknown terrain 'quicksand': expected one of \[.*'dry_sand'"):
        gym.make("SoftSoil/LAV8x8-v1", course=[("quicksand", 10.0)])
    data = {**config.load_yaml("terrains", "dry_sand"), "name": "wet", "phi_deg": 20}
    with pytest.raises(ParameterError, match=r"course\[1\] terrain \(a mapping\): unknown key 'phi_deg'.*"
                                             r"expected one of \[.*'friction_angle_deg'"):
        gym.make("SoftSoil/LAV8x8-v1", course=[("dry_sand", 10.0), (data, 10.0)])
    other = {**config.load_yaml("terrains", "dry_sand"), "cohesion_kpa": 3.0}  # still named dry_sand
    with pytest.raises(ParameterError, match=r"course\[1\] terrain 'dry_sand': its parameters differ"):
        gym.make("SoftSoil/LAV8x8-v1", course=[("dry_sand", 10.0), (other, 10.0)])


def test_course_length_against_the_total() -> None:
    """Shorter than the segments: refused; longer: the last segment goes on to it; by default the total."""
    with pytest.raises(ParameterError, match=r"course_length = 90 m: expected at least the course's total, 100 m"):
        gym.make("SoftSoil/LAV8x8-v1", course=COURSE, course_length=90)
    env = gym.make("SoftSoil/LAV8x8-v1", course=COURSE, course_length=150)
    env.reset(seed=0)
    assert _layout(env)[1] == [60.0, 150.0] and env.unwrapped.sim.course.end == 150.0
    with pytest.raises(ParameterError, match=r"course_length = 40.0 m: expected at least run_up \+ slope_length = "
                                             r"60 m \(the crest on the course\) \(the course's segments set it"):
        gym.make("SoftSoil/LAV8x8-SandSlope-v1", course=[("dry_sand", 40.0)])  # the crest at 60 m is past it


def test_the_episode_ends_at_the_course_end_on_the_last_segment() -> None:
    """Full torque over 8 m of dry sand and 8 m of lean clay: the first axle crosses onto the clay
    (terrain_id 0 -> 1) and the episode terminates with reached_goal past 16 m."""
    env = gym.make("SoftSoil/LAV8x8-v1", course=[("dry_sand", 8.0), ("lean_clay", 8.0)], stuck_min_time=40.0)
    _, info = env.reset(seed=0)
    seen = [int(info["terrain_id"])]
    for _ in range(800):
        _, _, term, trunc, info = env.step(np.ones(8, np.float32))
        seen.append(int(info["terrain_id"]))
        if term or trunc:
            break
    assert term and info["reached_goal"] and info["position_m"] >= 16.0
    assert seen[0] == 0 and seen[-1] == 1 and sorted(set(seen)) == [0, 1]
    assert seen == sorted(seen)  # never back onto the sand


def test_a_course_is_the_same_every_episode_and_batched_equals_single() -> None:
    """A terrain that appears twice is one soil (one scatter draw); the batch's slot 1 is the single
    env seeded s + 1, bit for bit."""
    course = [("dry_sand", 30.0), ("lean_clay", 30.0), ("dry_sand", 40.0)]
    env = gym.make("SoftSoil/LAV8x8-v1", course=course, soil_scatter=0.1)
    env.reset(seed=5)
    segs = env.unwrapped.sim.course.segments
    assert segs[0].terrain == segs[2].terrain and segs[0].terrain != config.load_terrain("dry_sand")
    first = _layout(env)
    env.reset()
    assert _layout(env) == first
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=2, course=course, soil_scatter=0.1)
    vobs, _ = venv.reset(seed=4)
    obs, _ = env.reset(seed=5)
    assert np.array_equal(vobs[1], obs)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-1.0, 1.0, (2, 8)).astype(np.float32)
        vobs, vr, _, _, vinfo = venv.step(a)
        obs, r, _, _, info = env.step(a[1])
        assert np.array_equal(vobs[1], obs) and vr[1] == r and vinfo["terrain_id"][1] == info["terrain_id"]
    venv.close()


def test_terrain_as_a_mapping_or_a_path_on_the_envs(tmp_path: Path) -> None:
    data = {**config.load_yaml("terrains", "lean_clay"), "name": "my_clay"}
    env = gym.make("SoftSoil/LAV8x8-v1", terrain=data)
    env.reset(seed=0)
    assert env.unwrapped.terrain_names == ("my_clay",)
    path = tmp_path / "my_clay.yaml"
    path.write_text("\n".join(f"{k}: {v!r}" if isinstance(v, str) else f"{k}: {v}" for k, v in data.items()))
    env = gym.make("SoftSoil/LAV8x8-Mixed-v1", mixed_terrains=["dry_sand", str(path)])
    assert env.unwrapped.terrain_names == ("dry_sand", "my_clay")
    rig = gym.make(softsoil_env.SINGLE_WHEEL_ID, terrain=data)
    assert rig.unwrapped.terrain.name == "my_clay"
    with pytest.raises(ParameterError, match=r"terrain \(a mapping\): unknown key 'k_phi'"):
        gym.make("SoftSoil/LAV8x8-v1", terrain={**data, "k_phi": 1.0})


def test_the_tutorials_worked_example(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                               capsys: pytest.CaptureFixture[str]) -> None:
    """The tutorial "Custom soils and courses": its YAML written as my_loam.yaml, its code run as written,
    and the printed values those its comments give."""
    section = PAGE.read_text(encoding="utf-8")
    blocks = dict((k, v) for k, v in re.findall(r"```(yaml|python)\n(.*?)```", section, flags=re.S))
    (tmp_path / "my_loam.yaml").write_text(blocks["yaml"], encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks["python"], "docs/tutorials/courses.md", "exec"), {"__name__": "readme"})
    printed = capsys.readouterr().out.splitlines()
    comments = [line.split("# ", 1)[1].split(" (")[0].strip()
                for line in blocks["python"].splitlines() if line.startswith("print(")]
    assert printed == comments, (printed, comments)
    assert os.path.isfile("my_loam.yaml")
