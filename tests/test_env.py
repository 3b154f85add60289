"""The Gymnasium environments: registration, API contract, determinism, episode ends."""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import softsoil_env
from softsoil_env.envs.env import SoftSoilEnv
from softsoil_env.params import ModelParams

ALL_IDS = [*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID]


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_gymnasium_check_env(env_id):
    """Gymnasium's checker accepts every registered id (spaces, reset/step, seeding)."""
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sb3_check_env(env_id):
    """stable-baselines3's checker accepts every registered id."""
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id)
    sb3_check(env.unwrapped, warn=True)
    env.close()


def test_make_in_fresh_process_by_module_prefix():
    """``gym.make("softsoil_env:SoftSoil/LAV8x8-v1")`` works where the package was never imported."""
    code = ("import gymnasium as gym; e = gym.make('softsoil_env:SoftSoil/LAV8x8-v1'); "
            "o, _ = e.reset(seed=0); print(o.shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(43,)"


def _rollout(env_id, seed, steps, **kw):
    env = gym.make(env_id, **kw)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    rows = [obs]
    infos = [info]
    rewards = []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        rows.append(obs)
        infos.append(info)
        rewards.append(r)
        if term or trunc:
            break
    env.close()
    return np.array(rows), np.array(rewards), infos


@pytest.mark.parametrize("env_id", ["SoftSoil/LAV8x8-v1", "SoftSoil/LAV8x8-Mixed-v1", softsoil_env.SINGLE_WHEEL_ID])
def test_same_seed_same_episode_bit_for_bit(env_id):
    """Same seed, same episode: observations and rewards identical to the bit; another seed differs."""
    kw = {"gvw_klb": (24.0, 32.0), "initial_speed": (0.0, 3.0)} if env_id != softsoil_env.SINGLE_WHEEL_ID else {}
    a, ra, _ = _rollout(env_id, 3, 60, **kw)
    b, rb, _ = _rollout(env_id, 3, 60, **kw)
    c, _, _ = _rollout(env_id, 4, 60, **kw)
    assert a.tobytes() == b.tobytes() and ra.tobytes() == rb.tobytes()
    assert a.shape != c.shape or a.tobytes() != c.tobytes()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_reward_is_sum_of_info_terms(env_id):
    """The reward equals the sum of its ``reward_*`` terms in info, on every step; reset info has them too."""
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    keys = sorted(k for k in info if k.startswith("reward_"))
    assert keys == ["reward_energy", "reward_progress", "reward_slip", "reward_stuck"]
    env.action_space.seed(0)
    for _ in range(40):
        _, r, term, trunc, info = env.step(env.action_space.sample())
        assert r == pytest.approx(sum(info[k] for k in keys), abs=1e-12)
        assert info["reward_energy"] <= 0.0 and info["reward_slip"] <= 0.0
        assert info["reward_stuck"] == 0.0  # no stuck_penalty by default
        if term or trunc:
            break


@pytest.mark.parametrize("env_id", ["SoftSoil/LAV8x8-DrySand-v1", "SoftSoil/LAV8x8-Mixed-v1"])
def test_no_observation_element_stays_constant(env_id):
    """Every observation element changes over a random rollout (nothing is dead or mis-wired)."""
    obs, _, _ = _rollout(env_id, 1, 150, initial_speed=2.0)
    spread = obs.max(axis=0) - obs.min(axis=0)
    assert np.all(spread > 0.0), f"constant elements: {np.flatnonzero(spread == 0.0)}"


def test_observation_within_bounds_and_finite():
    """Observations stay finite and inside the declared Box over a hard random rollout."""
    obs, _, _ = _rollout("SoftSoil/LAV8x8-LeanClay-v1", 5, 100, initial_speed=5.0, max_torque=6000.0)
    env = gym.make("SoftSoil/LAV8x8-v1")
    assert np.all(np.isfinite(obs))
    assert np.all(obs >= env.observation_space.low) and np.all(obs <= env.observation_space.high)


def _run(env, action, steps):
    for _ in range(steps):
        _, _, term, trunc, info = env.step(action)
        if term or trunc:
            return term, trunc, info
    return False, False, info


def test_terminates_on_reaching_the_course_end():
    """Full torque on a 15 m course: terminated with reached_goal, not truncated."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", course_length=15.0)
    env.reset(seed=0)
    term, trunc, info = _run(env, np.ones(8, np.float32), 800)
    assert term and not trunc and info["reached_goal"] and info["position_m"] >= 15.0


def test_terminates_when_immobilised():
    """No torque (action -1, the drive-only range's low end): after stuck_min_time the vehicle has not
    moved: terminated with immobilised."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1")
    env.reset(seed=0)
    term, trunc, info = _run(env, np.full(8, -1.0, np.float32), 800)
    assert term and not trunc and info["immobilised"] and not info["reached_goal"]
    assert info["time_s"] == pytest.approx(20.0, abs=0.06)  # the first check, at stuck_min_time


def test_terminates_when_sunk_high_centred():
    """On heavy clay (WES, 40 % moisture) the LAV sinks past stuck_depth of its radius: immobilised."""
    env = gym.make("SoftSoil/LAV8x8-v1", terrain="heavy_clay", settle_time=0.5)
    env.reset(seed=0)
    term, _, info = _run(env, np.ones(8, np.float32), 200)
    assert term and info["immobilised"] and np.mean(info["depth_m"]) > 0.9 * 0.483


def test_terminates_when_pitched_over():
    """A pitch limit below the squat of a full-torque launch fires pitched_over."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", pitch_limit_deg=0.3)
    env.reset(seed=0)
    term, _trunc, info = _run(env, np.ones(8, np.float32), 200)
    assert term and info["pitched_over"] and abs(info["pitch_rad"]) > math.radians(0.3)


def test_truncates_only_at_the_time_limit():
    """A moderate constant torque for 2 s of a 2-s limit: truncated (not terminated) at exactly 40 steps."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", time_limit=2.0, stuck_min_time=10.0)
    env.reset(seed=0)
    for k in range(40):
        _, _, term, trunc, _info = env.step(np.full(8, 0.5, np.float32))
        assert not term
        assert trunc == (k == 39)


@pytest.mark.parametrize("mode,n", [("per_wheel", 8), ("per_axle", 4), ("shared", 1)])
def test_action_modes(mode, n):
    """action_mode sets the action size; per-axle and shared torques reach the right wheels (the default
    drive-only range: action a asks for (1 + a) / 2 of max_torque)."""
    env = gym.make("SoftSoil/LAV8x8-v1", action_mode=mode)
    assert env.action_space.shape == (n,)
    env.reset(seed=0)
    a = np.linspace(0.1, 0.8, n).astype(np.float32)
    _, _, _, _, info = env.step(a)
    tq = info["torque_Nm"]
    expected = 0.5 * (1.0 + {"per_wheel": a, "per_axle": np.repeat(a, 2), "shared": np.full(8, a[0])}[mode]) * 3000.0
    np.testing.assert_allclose(tq, expected, rtol=1e-6)


def test_out_of_range_action_is_clipped():
    """Actions beyond [-1, 1] are clipped to the torque limit."""
    env = gym.make("SoftSoil/LAV8x8-v1")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(8, 5.0, np.float32))
    np.testing.assert_allclose(info["torque_Nm"], 3000.0)


@pytest.mark.parametrize("env_id", ["SoftSoil/LAV8x8-v1", softsoil_env.SINGLE_WHEEL_ID])
def test_nan_action_raises(env_id):
    """A NaN action is a clear ValueError, never a silent NaN state."""
    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.full(env.action_space.shape, np.nan, np.float32)
    with pytest.raises(ValueError, match="finite"):
        env.step(a)


def test_subproc_vec_env_over_string_id():
    """SB3's SubprocVecEnv builds the env by its string id in child processes."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("softsoil_env:SoftSoil/LAV8x8-v1", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    obs = venv.reset()
    assert obs.shape == (2, 43)
    obs, rew, _done, _ = venv.step(np.zeros((2, 8), np.float32))
    assert obs.shape == (2, 43) and rew.shape == (2,) and np.all(np.isfinite(obs))
    venv.close()


def test_rgb_array_render_and_record_video(tmp_path):
    """rgb_array frames are images; Gymnasium's RecordVideo writes a video of an episode."""
    from gymnasium.wrappers import RecordVideo

    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", render_mode="rgb_array", time_limit=1.0)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.full(8, 0.6, np.float32))
        done = term or trunc
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_rendering_costs_no_physics():
    """Rendering reads the state only: an episode with rgb_array frames equals one without, bit for bit."""
    a, _, _ = _rollout("SoftSoil/LAV8x8-v1", 2, 20)
    env = gym.make("SoftSoil/LAV8x8-v1", render_mode="rgb_array")
    env.action_space.seed(2)
    obs, _ = env.reset(seed=2)
    rows = [obs]
    for _ in range(20):
        env.render()
        obs, *_ = env.step(env.action_space.sample())
        rows.append(obs)
    assert np.array(rows).tobytes() == a.tobytes()


def test_reversing_past_the_lead_in_ends_the_episode():
    """Reversing more than the course's 10 m lead-in past the start would put the rear wheels on
    clamped soil-memory cells (every axle a first pass): the episode ends, with left_course."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", initial_speed=-10.0)
    env.reset(seed=0)
    term, _, info = _run(env, np.zeros(8, np.float32), 200)
    assert term and info["left_course"] and not info["immobilised"]
    assert -12.0 < info["position_m"] < -5.0


def test_paper_model_through_the_env():
    """``model="paper"`` runs the reference paper's model: no dig, no bulldozing, no belly."""
    env = SoftSoilEnv(model="paper")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(8, np.float32))
    assert env.sim_params.model == ModelParams.paper()
    assert np.all(info["motion_resistance_N"] == env.sim.rolling_resistance_force)


def test_dt_and_the_effective_configuration_are_exposed() -> None:
    """``env.unwrapped.dt`` is the control period in every env; ``config`` lists every argument
    with its default filled in, the given ones as given."""
    from softsoil_env.envs.single_wheel_env import SingleWheelEnv

    env = gym.make("SoftSoil/LAV8x8-LeanClay-v1", control_hz=50.0, physics_dt=0.004)
    assert env.unwrapped.dt == pytest.approx(0.02)
    cfg = env.unwrapped.config
    assert cfg["terrain"] == "lean_clay" and cfg["control_hz"] == 50.0 and cfg["gvw_klb"] == 28.0
    assert cfg["inflation_control"] is False and "render_mode" in cfg
    assert SoftSoilEnv(**{k: v for k, v in cfg.items()}).config == cfg  # it rebuilds the same env
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=2, vectorization_mode="vector_entry_point", control_hz=10.0)
    assert venv.unwrapped.dt == pytest.approx(0.1)
    assert SingleWheelEnv(control_hz=25.0).dt == pytest.approx(0.04)
