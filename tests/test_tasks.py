"""The traction-limited tasks: the slope and the towed load, from the kernel's forces
to the registered ids. Each claim could be false: the slope's gravity against the rotated
gravity of a graded course, the sled's work against its integral, and the tasks separating
full torque from slip control."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env  # noqa: F401  (registers the ids)
from agents.controllers.baselines import make_baseline
from softsoil_env import config
from softsoil_env.envs.env import SoftSoilEnv
from softsoil_env.layout import (
    SC_SLOPE_COS,
    SC_SLOPE_SIN,
    SC_SLOPE_X0,
    SC_SLOPE_X1,
    SC_TOW_FORCE0,
    SC_TOW_HITCH_X,
    SC_TOW_HITCH_Y,
    SC_TOW_RATE,
    SCALARS,
)
from softsoil_env.params import ParameterError, SimulationParams, TowParams
from softsoil_env.physics import contact
from softsoil_env.physics.simulation import Simulation
from softsoil_env.physics.terrain import Course, Segment, Slope


def _scalars(x0: float = 0.0, x1: float = 0.0, grade: float = 0.0, f0: float = 0.0, rate: float = 0.0) -> np.ndarray:
    sc = np.zeros(SCALARS)
    sc[SC_SLOPE_X0], sc[SC_SLOPE_X1] = x0, x1
    sc[SC_SLOPE_SIN], sc[SC_SLOPE_COS] = math.sin(grade), math.cos(grade)
    sc[SC_TOW_FORCE0], sc[SC_TOW_RATE] = f0, rate
    return sc


def test_slope_gravity_acts_on_the_slope_only() -> None:
    """On the slope the extra gravity is W (-sin a, 1 - cos a): with pymunk's (0, -W) the body's
    gravity is W (-sin a, -cos a), of magnitude W; before the foot and past the crest, none."""
    a = math.radians(8.0)
    sc = _scalars(10.0, 50.0, a)
    gx, gy = contact.slope_gravity(sc, 20.0, 1000.0)
    assert gx == pytest.approx(-1000.0 * math.sin(a)) and gy == pytest.approx(1000.0 * (1.0 - math.cos(a)))
    assert math.hypot(gx, gy - 1000.0) == pytest.approx(1000.0, rel=1e-12)
    assert contact.slope_gravity(sc, 9.99, 1000.0) == (0.0, 0.0)
    assert contact.slope_gravity(sc, 50.0, 1000.0) == (0.0, 0.0)


def test_the_sled_resists_motion_and_never_pulls_at_rest() -> None:
    sc = _scalars(f0=20e3, rate=1e3)
    assert contact.tow_force(sc, 0.0, 0.02) == 0.0
    assert contact.tow_force(sc, 5.0, 0.02) == pytest.approx(20e3 + 5e3, rel=1e-9)
    assert contact.tow_force(sc, -5.0, 0.02) == pytest.approx(-25e3, rel=1e-9)  # against reversing too
    assert 0.0 < contact.tow_force(sc, 0.005, 0.02) < 0.3 * 20e3  # faded in from rest


def test_a_slope_under_the_whole_vehicle_is_a_graded_course() -> None:
    """A vehicle wholly on an 8 deg slope (the kernel's position-dependent gravity) moves as on a
    course graded 8 deg (pymunk's gravity rotated): the same distance and sinkage under full
    torque to within 2 %."""
    t = config.load_terrain("dry_sand")
    v = config.load_vehicle()
    runs = []
    for grade, slope in ((math.radians(8.0), None), (0.0, Slope(-20.0, 200.0, math.radians(8.0)))):
        sim = Simulation(v, Course([Segment(0.0, 200.0, t)], slope=slope), SimulationParams(grade=grade))
        for _ in range(120):
            sim.step(np.full(8, 2000.0))
        runs.append((sim.position, float(np.mean(sim.wheel_depth))))
    (x_g, d_g), (x_s, d_s) = runs
    assert x_s == pytest.approx(x_g, rel=0.02, abs=0.01) and d_s == pytest.approx(d_g, rel=0.02)


def test_the_tow_work_is_the_integral_of_force_times_speed_and_it_slows_the_vehicle() -> None:
    """``info["tow_work_J"]`` is the sum of ``tow_force_N * speed * dt`` over the steps (to 2 %, the
    kernel integrating per substep), positive; the towed vehicle covers less ground."""
    kw = {"terrain": "lean_clay", "course_length": 300.0, "time_limit": 8.0}
    dists = []
    for tow in (0.0, 15.0):
        env = SoftSoilEnv(**kw, tow_force_kn=tow)
        env.reset(seed=1)
        work = 0.0
        done = False
        while not done:
            _, _, term, trunc, info = env.step(np.full(8, 0.5, np.float32))
            if tow:
                work += float(info["tow_force_N"]) * float(info["speed_mps"]) * env.sim_params.control_dt
            done = term or trunc
        dists.append(float(info["position_m"]))
        if tow:
            assert float(info["tow_work_J"]) > 0.0
            assert float(info["tow_work_J"]) == pytest.approx(work, rel=0.02)
        else:
            assert "tow_force_N" not in info
    assert dists[1] < dists[0] - 1.0


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"slope_deg": 20.0}, "slope_deg = 20.0: expected -15..15 deg"),
    ({"slope_deg": (9.0, 6.0)}, "slope_deg = (9.0, 6.0)"),
    ({"slope_deg": 5.0, "slope_length": 0.5}, "slope_length = 0.5"),
    ({"slope_deg": 5.0, "run_up": -60.0}, "run_up = -60.0"),
    ({"slope_deg": 5.0, "run_up": -20.0, "slope_length": 10.0}, "expected the crest"),
    ({"slope_deg": 5.0, "course_length": 50.0}, "course_length = 50.0 m: expected at least"),
    ({"tow_force_kn": -1.0}, "tow_force_kn = -1.0: expected 0..60 kN"),
    ({"tow_rate_kn_s_per_m": -0.5}, "tow_rate_kn_s_per_m = -0.5: expected 0..10 kN s/m"),
    ({"tow_force_kn": float("nan")}, "tow_force_kn = nan"),
    ({"tow_hitch_m": (-1.0, 0.3)}, "tow_hitch_m = (-1.0, 0.3): expected a (behind, below) pair"),
    ({"tow_hitch_m": (2.0, 1.5)}, "tow_hitch_m = (2.0, 1.5)"),
    ({"tow_hitch_m": (2.0, float("nan"))}, "tow_hitch_m = (2.0, nan)"),
    ({"tow_hitch_m": 0.3}, "tow_hitch_m = 0.3"),
    ({"tow_hitch_m": (1.0, 2.0, 3.0)}, "tow_hitch_m = (1.0, 2.0, 3.0)"),
])
def test_bad_task_arguments_raise_naming_the_value(kwargs: dict, needle: str) -> None:
    with pytest.raises(ParameterError) as err:
        SoftSoilEnv(**kwargs)
    assert needle in str(err.value), str(err.value)


def test_tow_params_refuse_a_negative_load() -> None:
    with pytest.raises(ParameterError, match=r"tow\.force"):
        TowParams(force=-1.0)
    with pytest.raises(ParameterError, match=r"tow\.hitch_below"):
        TowParams(force=1.0, hitch_below=3.0)


def test_the_hitch_moment_is_the_lever_arm_times_the_pull() -> None:
    sc = _scalars(f0=1e4)
    assert contact.tow_moment(sc, 0.1, 1e4) == 0.0  # at the CG: no moment at any pitch
    sc[SC_TOW_HITCH_X], sc[SC_TOW_HITCH_Y] = -2.0, -0.4  # behind and below the CG
    assert contact.tow_moment(sc, 0.0, 1e4) == pytest.approx(-0.4 * 1e4)  # level: nose down, F times the drop
    a = 0.2  # nose up: the hitch behind the CG swings down, its lever grows
    assert contact.tow_moment(sc, a, 1e4) == pytest.approx((-2.0 * math.sin(a) - 0.4 * math.cos(a)) * 1e4)


def _steady_axle_loads(hitch_m: tuple[float, float]) -> tuple[np.ndarray, float, float]:
    """Axle loads [N], tow force [N] and pitch [rad] averaged over 15..25 s of steady towing on lean clay."""
    env = SoftSoilEnv(terrain="lean_clay", tow_force_kn=10.0, tow_hitch_m=hitch_m, course_length=400.0,
                      time_limit=25.0, soil_scatter=0.0, initial_speed=3.0)
    env.reset(seed=0)
    loads, force, pitch = [], [], []
    done = False
    while not done:
        _, _, term, trunc, info = env.step(np.full(8, 0.5, dtype=np.float32))
        done = term or trunc
        if info["time_s"] > 15.0:
            loads.append(np.asarray(info["load_N"]).reshape(4, 2).sum(axis=1))
            force.append(info["tow_force_N"])
            pitch.append(info["pitch_rad"])
    assert not term, "the towing run was meant to reach its time limit"
    return np.mean(loads, axis=0), float(np.mean(force)), float(np.mean(pitch))


def test_a_lower_hitch_moves_load_to_the_front_axles_by_its_moment() -> None:
    """Steady towing: lowering the hitch by d adds a nose-down moment d F, which the ground takes
    back as load moved forward: sum_i dW_i x_i = d F (x_i the axle stations, forward positive).
    Within 10 %: the hull also pitches a little less, which moves its CG over the axles."""
    stations = -np.asarray(config.load_vehicle().axle_stations)
    w0, f0, p0 = _steady_axle_loads((0.0, 0.0))
    for drop in (0.5, -0.3):
        w, f, p = _steady_axle_loads((0.0, drop))
        dw = w - w0
        assert abs(dw.sum()) < 1.0  # the weight is the same
        assert float(dw @ stations) == pytest.approx(drop * f * math.cos(p), rel=0.1)
        assert (p < p0) == (drop > 0.0)  # a hitch below the CG pitches the nose down
        assert f == pytest.approx(f0)


def _run(env_id: str, policy: str, seed: int) -> dict:
    env = gym.make(env_id)
    p = make_baseline(policy, env)
    obs, info = env.reset(seed=seed)
    p.reset(seed)
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(p.act(obs, info))
        done = term or trunc
    env.close()
    return info


def test_sand_slope_separates_full_torque_from_slip_control() -> None:
    """A hill start on the dry-sand grade: full torque spins the wheels, digs in and is
    immobilised; the slip controller climbs to the crest (the task's success)."""
    for seed in (0, 1):
        full = _run("SoftSoil/LAV8x8-SandSlope-v1", "constant", seed)
        slip = _run("SoftSoil/LAV8x8-SandSlope-v1", "slip_control", seed)
        assert math.radians(6.0) <= float(full["slope_grade_rad"]) <= math.radians(10.0)
        assert bool(full["immobilised"]) and not bool(full["reached_goal"])
        assert bool(slip["reached_goal"]) and not bool(slip["immobilised"])


def test_tow_separates_the_controllers_in_drawbar_work() -> None:
    """Under the towed sled, full torque digs in at once; the slip controller pulls the load
    down the course, doing over a hundred times the drawbar work."""
    full = _run("SoftSoil/LAV8x8-Tow-v1", "constant", 0)
    slip = _run("SoftSoil/LAV8x8-Tow-v1", "slip_control", 0)
    assert bool(full["immobilised"])
    assert float(slip["tow_work_J"]) > 100.0 * max(float(full["tow_work_J"]), 1.0)
    assert float(slip["position_m"]) > 50.0


def test_the_evaluation_course_has_one_layout_listed_in_info() -> None:
    """MixedEval: every episode, whatever its seed, runs the same segment layout (drawn from the
    layout seed), listed in info as segment starts [m] and terrain ids into the spec's terrains;
    the soils themselves are scattered per episode; the batched env lists it per sub-env."""
    env = gym.make("SoftSoil/LAV8x8-MixedEval-v1")
    _, a = env.reset(seed=0)
    _, b = env.reset(seed=7)
    assert np.array_equal(a["segment_starts_m"], b["segment_starts_m"])
    assert np.array_equal(a["segment_terrain_ids"], b["segment_terrain_ids"])
    names = [t.name for t in env.unwrapped.episode_spec.terrains]
    ids = a["segment_terrain_ids"]
    assert set(ids.tolist()) <= set(range(len(names))) and len(set(ids.tolist())) > 1
    course = env.unwrapped.sim.course
    assert [g.terrain.name for g in course.segments] == [names[i] for i in ids]
    assert a["segment_starts_m"][0] == 0.0 and np.all(np.diff(a["segment_starts_m"]) > 0.0)
    k_a = env.unwrapped.sim.course.segments[0].terrain.k_phi
    env.reset(seed=8)
    assert env.unwrapped.sim.course.segments[0].terrain.k_phi != k_a  # scattered per episode
    venv = gym.make_vec("SoftSoil/LAV8x8-MixedEval-v1", num_envs=2, vectorization_mode="vector_entry_point")
    _, vi = venv.reset(seed=3)
    assert vi["segment_starts_m"].shape == (2, len(ids)) and np.array_equal(vi["segment_terrain_ids"][1], ids)
    # The plain mixed course draws a new layout per seed.
    m = gym.make("SoftSoil/LAV8x8-Mixed-v1")
    m.reset(seed=0)
    first = [g.end for g in m.unwrapped.sim.course.segments]
    m.reset(seed=7)
    assert [g.end for g in m.unwrapped.sim.course.segments] != first


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"layout_seed": 3}, "expected only with mixed_terrains"),
    ({"mixed_terrains": ["dry_sand", "lean_clay"], "layout_seed": -1}, "layout_seed = -1"),
    ({"mixed_terrains": ["dry_sand", "lean_clay"], "layout_seed": 1.5}, "layout_seed = 1.5"),
])
def test_bad_layout_seeds_raise(kwargs: dict, needle: str) -> None:
    with pytest.raises(ParameterError) as err:
        SoftSoilEnv(**kwargs)
    assert needle in str(err.value)


def test_info_carries_the_steps_mobility_readings() -> None:
    """``dp_over_w`` is the wheels' net drawbar pull over the weight, ``excess_slip`` whether a wheel's
    |slip| is past the reward's threshold; the batched env gives the same per sub-env."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1")
    env.reset(seed=0)
    for _ in range(5):
        _, _, _, _, info = env.step(np.ones(8, np.float32))
    weight = config.klb_to_kg(float(info["gvw_klb"])) * 9.80665
    assert float(info["dp_over_w"]) == pytest.approx(float(np.sum(info["drawbar_pull_N"])) / weight, rel=1e-12)
    assert bool(info["excess_slip"]) == bool(np.any(np.abs(info["slip"]) > 0.2))
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v1", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    for _ in range(5):
        vi = venv.step(np.ones((2, 8), np.float32))[-1]
    assert vi["dp_over_w"][0] == info["dp_over_w"] and vi["excess_slip"].shape == (2,)
