"""Tire inflation as an action: the pressure reaches its target at the CTIS rate,
stays in its range, joins the observation and info, caps the speed, and matters: lower pressure
pulls more on dry sand and costs energy on lean clay."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import softsoil_env
from softsoil_env.envs.env import SoftSoilEnv
from softsoil_env.envs.spec import CTIS_RATE_KPA_S, allowed_speed
from softsoil_env.params import ParameterError


def _drive(env: gym.Env, torque: float, inflation: list[float], steps: int) -> tuple[dict, list[dict]]:
    a = np.array([torque] * 8 + inflation, np.float32)
    infos = []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(a)
        infos.append(info)
        if term or trunc:
            break
    return info, infos


@pytest.mark.parametrize("env_id", softsoil_env.ENV_IDS)
@pytest.mark.parametrize("mode", ["per_axle", "vehicle"])
def test_every_id_takes_inflation_control_and_passes_the_checker(env_id: str, mode: str) -> None:
    env = gym.make(env_id, inflation_control=True, inflation_mode=mode)
    n_torque = {"per_wheel": 8}[env.unwrapped.action_mode]
    assert env.action_space.shape == (n_torque + (4 if mode == "per_axle" else 1),)
    assert env.observation_space.shape == (51,)
    check_env(env.unwrapped, skip_render_check=True)
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(gym.make(env_id, inflation_control=True, inflation_mode=mode).unwrapped, warn=False)


def test_the_pressure_moves_at_the_ctis_rate_within_its_range_and_is_observed() -> None:
    """From 100 kPa toward 350 (action +1) the pressure rises by the rate times the control step
    each step, never past the range's end; the observation holds it in MPa, info in Pa; one
    vehicle-wide action moves every axle alike, per-axle actions each their own."""
    env = SoftSoilEnv(terrain="dry_sand", inflation_control=True, time_limit=80.0, stuck_min_time=100.0)
    obs, info = env.reset(seed=0)
    assert np.all(info["inflation_Pa"] == 100e3) and np.allclose(obs[40:48], 0.1)
    step = CTIS_RATE_KPA_S * 1e3 * env.sim_params.control_dt
    _, infos = _drive(env, 0.0, [1.0, 1.0, -1.0, 0.0], 10)
    assert infos[-1]["inflation_Pa"][0] == pytest.approx(100e3 + 10 * step, rel=1e-12)
    assert infos[-1]["inflation_Pa"][4] == 100e3  # axle 2 asked for the minimum: held there
    assert infos[-1]["inflation_Pa"][6] == pytest.approx(100e3 + 10 * step)  # axle 3 toward 225 kPa
    assert CTIS_RATE_KPA_S == 0.7  # the published civil rate (spec.CTIS_RATE_KPA_S's source)
    fast = SoftSoilEnv(terrain="dry_sand", inflation_control=True, inflation_rate_kpa_s=50.0, time_limit=80.0,
                       stuck_min_time=100.0)
    fast.reset(seed=0)
    last, infos = _drive(fast, 0.0, [1.0, 1.0, 1.0, 1.0], 200)  # 250 kPa at 2.5 kPa a step: 100 steps
    assert infos[9]["inflation_Pa"][0] == pytest.approx(100e3 + 10 * 50e3 * fast.sim_params.control_dt)
    assert np.all(last["inflation_Pa"] == 350e3)


def test_low_pressure_caps_the_speed() -> None:
    """The tire's allowed speed falls with pressure; the drive fades out above it."""
    assert allowed_speed(100e3) < allowed_speed(250e3) < allowed_speed(350e3)
    env = SoftSoilEnv(terrain="lean_clay", inflation_control=True, inflation_kpa=100.0)
    env.reset(seed=0)
    last, _ = _drive(env, 1.0, [-1.0] * 4, 400)
    assert float(last["speed_mps"]) <= allowed_speed(100e3) * 1.02
    free = SoftSoilEnv(terrain="lean_clay", inflation_kpa=100.0)
    free.reset(seed=0)
    last_free, _ = _drive(free, 1.0, [], 400)
    assert float(last_free["speed_mps"]) > allowed_speed(100e3) * 1.3


def _fixed(terrain: str, kpa: float, torque: float, steps: int) -> dict:
    env = SoftSoilEnv(terrain=terrain, inflation_kpa=kpa, soil_scatter=0.0)
    env.reset(seed=0)
    last, infos = _drive(env, torque, [], steps)
    return {"x": float(last["position_m"]), "energy_per_m": float(last["drive_energy_J"]) / float(last["position_m"]),
            "dp": float(np.mean([np.sum(i["drawbar_pull_N"]) for i in infos]))}


def test_lower_pressure_pulls_more_on_dry_sand_and_costs_energy_on_lean_clay() -> None:
    """Full torque on dry sand: at 100 kPa the LAV pulls and travels far more than at 200 or 350 kPa
    (the deeper, more slipping ruts of a stiff tire); on lean clay, at the same torque, 100 kPa costs
    more energy per metre than 350 kPa (the deflection-dependent tire losses)."""
    sand = {p: _fixed("dry_sand", p, 1.0, 300) for p in (100.0, 200.0, 350.0)}
    assert sand[100.0]["dp"] > sand[200.0]["dp"] > sand[350.0]["dp"]
    assert sand[100.0]["x"] > 2.0 * sand[200.0]["x"]
    clay = {p: _fixed("lean_clay", p, 0.3, 300) for p in (100.0, 350.0)}
    assert clay[100.0]["energy_per_m"] > 1.03 * clay[350.0]["energy_per_m"]


def test_inflation_control_is_bit_for_bit_in_the_batch() -> None:
    """Sub-env i of the batched env with inflation control replays the single env seeded s + i."""
    from helpers import assert_batch_replays_single

    rng = np.random.default_rng(3)
    acts = rng.uniform(-1, 1, (40, 3, 12)).astype(np.float32)
    assert_batch_replays_single("SoftSoil/LAV8x8-Mixed-v1", {"inflation_control": True}, acts, seed=10)


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"inflation_control": "yes"}, "inflation_control = 'yes': expected True or False"),
    ({"inflation_control": True, "inflation_mode": "per_wheel"}, "inflation_mode = 'per_wheel'"),
    ({"inflation_control": True, "inflation_range_kpa": (300.0, 100.0)}, "inflation_range_kpa = (300.0, 100.0)"),
    ({"inflation_control": True, "inflation_range_kpa": (-10.0, 100.0)}, "60 <= min < max <= 400 kPa"),
    ({"inflation_control": True, "inflation_range_kpa": (100.0, 500.0)}, "inflation_range_kpa = (100.0, 500.0)"),
    ({"inflation_control": True, "inflation_rate_kpa_s": 0.0}, "inflation_rate_kpa_s = 0.0: expected 0.1..50"),
    ({"inflation_control": True, "inflation_kpa": 80.0}, "inflation_kpa = 80.0: expected the starting pressure"),
])
def test_bad_inflation_arguments_raise_naming_the_value(kwargs: dict, needle: str) -> None:
    with pytest.raises(ParameterError) as err:
        SoftSoilEnv(**kwargs)
    assert needle in str(err.value), str(err.value)


def _episode(env_id: str, policy: str, seed: int, **kwargs: Any) -> tuple[dict, list[np.ndarray]]:
    from agents.controllers.baselines import make_baseline

    env = gym.make(env_id, inflation_control=True, **kwargs)
    p = make_baseline(policy, env)
    obs, info = env.reset(seed=seed)
    p.reset(seed)
    pressures = []
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(p.act(obs, info))
        pressures.append(info["inflation_Pa"])
        done = term or trunc
    return info, pressures


def test_torque_baselines_hold_the_starting_pressure() -> None:
    """On an env with inflation control, a torque baseline keeps the pressure it starts with."""
    _, pressures = _episode("SoftSoil/LAV8x8-LeanClay-v1", "slip_control", 0)
    assert np.all(np.array(pressures) == 350e3)


def test_the_inflation_schedule_beats_the_fixed_default_pressure_on_the_evaluation_course() -> None:
    """On the mixed evaluation course, at the default (published civil) CTIS rate of 0.7 kPa/s, the
    rule-based schedule (slip control plus inflation) covers more ground than the same slip controller
    at the fixed default pressure: it inflates on firm soil, where the low pressure's speed limit holds
    the vehicle back. The pressure moves by at most 0.7 kPa/s x 40 s = 28 kPa in the episode."""
    for seed in (0, 1):
        held, _ = _episode("SoftSoil/LAV8x8-MixedEval-v1", "slip_control", seed)
        sched, pressures = _episode("SoftSoil/LAV8x8-MixedEval-v1", "inflation_schedule", seed)
        assert float(sched["position_m"]) > 1.1 * float(held["position_m"])
        p = np.array(pressures)
        assert 110e3 < p.max() <= 100e3 + 0.7e3 * float(sched["time_s"]) + 1e-6


def test_with_a_faster_ctis_the_schedule_goes_farther_still() -> None:
    """With a faster CTIS (5 kPa/s, the larger compressor or reserve tank the published study says would
    be faster; the default until 2026-12) the schedule changes the pressure both ways within the episode
    and covers more than 1.2 times the held-pressure slip controller's ground, more than at 0.7 kPa/s."""
    for seed in (0, 1):
        held, _ = _episode("SoftSoil/LAV8x8-MixedEval-v1", "slip_control", seed, inflation_rate_kpa_s=5.0)
        sched, pressures = _episode("SoftSoil/LAV8x8-MixedEval-v1", "inflation_schedule", seed,
                                    inflation_rate_kpa_s=5.0)
        slow, _ = _episode("SoftSoil/LAV8x8-MixedEval-v1", "inflation_schedule", seed)
        assert float(sched["position_m"]) > 1.2 * float(held["position_m"])
        assert float(sched["position_m"]) > float(slow["position_m"])
        p = np.array(pressures)
        assert p.max() > 200e3 and p.min() <= 101e3  # it did change the pressure both ways


def test_the_schedule_never_inflates_while_the_wheels_sink() -> None:
    """Heavy clay at 16 klb from 60 kPa (below the schedule's 100 kPa for soft going): the wheels sink
    past ``sink_high_m`` and the schedule holds the start, as slip control does (the same episode bit
    for bit), where asking for its 100 kPa would inflate; from 200 kPa on the same soil it deflates,
    toward 100 kPa and never below it."""
    from agents.controllers.baselines import make_baseline

    def episode(policy: str, kpa: float) -> tuple[np.ndarray, np.ndarray, float]:
        env = gym.make("SoftSoil/LAV8x8-v1", terrain="heavy_clay", gvw_klb=16.0, inflation_kpa=kpa,
                       inflation_control=True, inflation_range_kpa=(60.0, 350.0), time_limit=8.0)
        p = make_baseline(policy, env)
        obs, info = env.reset(seed=10000)
        p.reset(10000)
        pressures, sinkage, done = [], [], False
        while not done:
            obs, _, term, trunc, info = env.step(p.act(obs, info))
            pressures.append(np.min(info["inflation_Pa"]))
            sinkage.append(np.mean(info["sinkage_m"]))
            done = term or trunc
        return np.array(pressures), np.array(sinkage), float(info["position_m"])

    held, sunk, x_sched = episode("inflation_schedule", 60.0)
    assert sunk.max() > 0.06  # the schedule's sink_high_m: it is in soft going
    assert held.max() == 60e3
    _, _, x_slip = episode("slip_control", 60.0)
    assert x_sched == x_slip
    from_200, _, _ = episode("inflation_schedule", 200.0)
    assert from_200[-1] < 200e3 and from_200.min() >= 100e3 - 1e-6


@pytest.mark.parametrize(("spec", "needle"), [
    ("inflation_schedule:low_kpa=50", "inflation_schedule.low_kpa = 50"),
    ("inflation_schedule:high_kpa=90", "inflation_schedule.high_kpa = 90"),
    ("inflation_schedule:sink_low_m=0.2", "inflation_schedule.sink_low_m = 0.2"),
    ("inflation_schedule:speed_share=2", "inflation_schedule.speed_share = 2"),
])
def test_bad_schedule_parameters_raise_naming_them(spec: str, needle: str) -> None:
    from agents.common import AgentError
    from agents.controllers.baselines import make_baseline

    with pytest.raises(AgentError) as err:
        make_baseline(spec, gym.make("SoftSoil/LAV8x8-v1", inflation_control=True))
    assert needle in str(err.value)


def test_the_schedule_needs_inflation_actions() -> None:
    from agents.common import AgentError
    from agents.controllers.baselines import make_baseline

    with pytest.raises(AgentError, match="inflation_control=True"):
        make_baseline("inflation_schedule", gym.make("SoftSoil/LAV8x8-v1"))


def test_the_single_wheel_rig_takes_inflation_control() -> None:
    """The rig: a second action sets the target pressure, reached at the CTIS rate; the pressure is
    observed after the load ratio and in info; each episode starts at the tire's setting again; the
    checker passes; lower pressure pulls more on dry sand here too."""
    from softsoil_env.envs.single_wheel_env import SingleWheelEnv

    env = SingleWheelEnv(inflation_control=True)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (2,) and env.observation_space.shape == (7,)
    obs, info = env.reset(seed=0)
    assert info["inflation_Pa"] == 100e3 and obs[5] == pytest.approx(0.1)
    for _ in range(10):
        obs, _, _, _, info = env.step(np.array([0.0, 1.0], np.float32))
    assert info["inflation_Pa"] == pytest.approx(100e3 + 10 * CTIS_RATE_KPA_S * 1e3 / 20.0)
    _, info = env.reset(seed=1)
    assert info["inflation_Pa"] == 100e3
    with pytest.raises(ValueError, match="expected 2 finite"):
        env.step(np.array([0.5], np.float32))
    pulls = {}
    for kpa in (100.0, 350.0):
        rig = SingleWheelEnv(inflation_control=True, inflation_kpa=kpa)
        rig.reset(seed=0)
        act = np.array([1.0, 2.0 * (kpa - 100.0) / 250.0 - 1.0], np.float32)  # hold the pressure
        dp = [rig.step(act)[-1]["drawbar_pull_N"] for _ in range(100)]
        pulls[kpa] = float(np.mean(dp))
    assert pulls[100.0] > pulls[350.0]


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"inflation_control": True, "inflation_range_kpa": (150.0, 300.0)}, "starting pressure, 100 kPa on 'dry_sand'"),
    ({"inflation_control": True, "inflation_kpa": "150"}, "inflation_kpa = '150'"),
    ({"slope_deg": 5.0, "grade_deg": 3.0}, "grade_deg = 3.0 with slope_deg = 5.0"),
])
def test_inconsistent_arguments_raise_naming_them(kwargs: dict, needle: str) -> None:
    with pytest.raises(ParameterError) as err:
        SoftSoilEnv(**kwargs)
    assert needle in str(err.value), str(err.value)


def test_the_adaptive_controller_reads_the_hull_speed_past_the_pressures() -> None:
    """With the inflation block in the observation, the adaptive slip controller's acceleration
    signal is still the hull's (its target moves off the dither band as without inflation)."""
    from agents.controllers.baselines import HoldPressure, TorqueRemap, make_baseline

    targets = {}
    for infl in (False, True):
        env = gym.make("SoftSoil/LAV8x8-DrySand-v1", inflation_control=infl)
        p = make_baseline("adaptive_slip", env)
        adaptive = p.inner if isinstance(p, TorqueRemap) else p
        adaptive = adaptive.inner if isinstance(adaptive, HoldPressure) else adaptive
        assert adaptive.spec.hull_speed_index == (48 if infl else 40)
        obs, info = env.reset(seed=0)
        p.reset(0)
        seen = []
        for _ in range(60):
            obs, *_, info = env.step(p.act(obs, info))
            seen.append(adaptive.target_slip)
        targets[infl] = seen
    assert targets[True] == pytest.approx(targets[False], abs=1e-9)
