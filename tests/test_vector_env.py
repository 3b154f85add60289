"""The native batched env (``gym.make_vec``) and its stable-baselines3 adapter.

The batched env must be the single env, several at a time: the same trajectories,
bit for bit, for the same seeds and actions, through episode ends and autoresets
(Gymnasium's NEXT_STEP and SAME_STEP semantics), with large batches computed by the
threaded kernel; and it must refuse bad input clearly.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from softsoil_env.envs.vector_env import SoftSoilVectorEnv
from softsoil_env.params import ParameterError

SHORT = {"time_limit": 1.5}  # 30 steps: several episodes in a short run


def single_rollout(env_id: str, seed: int, actions: np.ndarray, **kwargs) -> list[tuple]:
    """The single env driven by ``actions``, reset without a seed after each episode end
    (at the next action, as NEXT_STEP autoreset does): (obs, reward, terminated, truncated) per step."""
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    rows = [(obs, 0.0, False, False)]
    done = False
    for a in actions:
        if done:
            obs, _ = env.reset()
            rows.append((obs, 0.0, False, False))
            done = False
        else:
            obs, r, term, trunc, _ = env.step(a)
            rows.append((obs, r, term, trunc))
            done = term or trunc
    env.close()
    return rows


@pytest.mark.parametrize("env_id,n,extra", [("SoftSoil/LAV8x8-v1", 3, {}), ("SoftSoil/LAV8x8-Mixed-v1", 9, {}),
                                            ("SoftSoil/LAV8x8-SandSlope-v1", 3, {}), ("SoftSoil/LAV8x8-Tow-v1", 3, {}),
                                            ("SoftSoil/LAV8x8-Tow-v1", 3, {"tow_hitch_m": (2.1, 0.3)}),
                                            ("SoftSoil/LAV8x8-MixedEval-v1", 3, {}),
                                            ("SoftSoil/LAV8x8-Randomised-v1", 9, {})])
def test_batched_env_replays_single_envs_bit_for_bit(env_id: str, n: int, extra: dict) -> None:
    """Sub-env i of make_vec(seed=s) is gym.make reset with s + i: same observations,
    rewards and episode ends at every step, across NEXT_STEP autoresets. With 9
    sub-envs two threads share the physics; with 3 one thread runs it all."""
    rng = np.random.default_rng(3)
    steps = 75
    actions = rng.uniform(-0.3, 1.0, size=(steps, n, 8)).astype(np.float32)
    venv = gym.make_vec(env_id, num_envs=n, threads=2, **SHORT, **extra)
    assert isinstance(venv.unwrapped, SoftSoilVectorEnv), "make_vec did not use the vector_entry_point"
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=100)
    batched = [(obs.copy(), np.zeros(n), np.zeros(n, bool), np.zeros(n, bool))]
    for a in actions:
        o, r, te, tr, _ = venv.step(a)
        batched.append((o.copy(), r.copy(), te.copy(), tr.copy()))
    ends = sum(int(np.sum(te | tr)) for _, _, te, tr in batched)
    assert ends >= n, f"only {ends} episode ends in {steps} steps: the autoreset path was not exercised"
    for i in range(n):
        single = single_rollout(env_id, 100 + i, actions[:, i], **SHORT, **extra)
        for t, (s_row, b_row) in enumerate(zip(single, batched)):
            assert np.array_equal(s_row[0], b_row[0][i]), f"env {i}, step {t}: observations differ"
            assert s_row[1] == b_row[1][i], f"env {i}, step {t}: reward {b_row[1][i]!r} vs single {s_row[1]!r}"
            assert (s_row[2], s_row[3]) == (b_row[2][i], b_row[3][i]), f"env {i}, step {t}: episode end differs"


def test_same_step_autoreset_reports_the_final_observation() -> None:
    """SAME_STEP: the step that ends an episode returns the next episode's first
    observation, and info["final_obs"] holds the last one, as the single env saw it."""
    n = 2
    actions = np.full((40, n, 8), 0.5, dtype=np.float32)
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=n, autoreset_mode=AutoresetMode.SAME_STEP, **SHORT)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    venv.reset(seed=5)
    env = gym.make("SoftSoil/LAV8x8-v1", **SHORT)
    env.reset(seed=5)
    seen = 0
    for a in actions:
        o, _, te, tr, info = venv.step(a)
        so, _, ste, str_, _ = env.step(a[0])
        assert (te[0], tr[0]) == (ste, str_)
        if ste or str_:
            seen += 1
            assert info["_final_obs"][0]
            assert np.array_equal(info["final_obs"][0], so), "final_obs is not the episode's last observation"
            first, _ = env.reset()
            assert np.array_equal(o[0], first), "the returned observation is not the new episode's first"
        else:
            assert np.array_equal(o[0], so)
    assert seen >= 1


def test_disabled_autoreset_resets_only_the_masked_envs() -> None:
    venv = SoftSoilVectorEnv(num_envs=3, autoreset_mode="Disabled", **SHORT)
    venv.reset(seed=1)
    for _ in range(20):
        venv.step(np.full((3, 8), 0.9, dtype=np.float32))
    moved = venv.batch.storage.state[:, 1, 0].copy()
    venv.reset(options={"reset_mask": np.array([False, True, False])})
    x = venv.batch.storage.state[:, 1, 0]
    assert x[0] == moved[0] and x[2] == moved[2], "unmasked sub-envs were reset"
    assert abs(x[1]) < 0.01 < 0.2 < moved[1], f"the masked sub-env was not reset: x = {x[1]:.3f} m"


def test_batched_env_is_deterministic_and_seeds_matter() -> None:
    def run(seed: int) -> np.ndarray:
        venv = gym.make_vec("SoftSoil/LAV8x8-Mixed-v1", num_envs=2)
        venv.reset(seed=seed)
        for _ in range(20):
            o, *_ = venv.step(np.full((2, 8), 0.7, dtype=np.float32))
        return o
    a, b, c = run(9), run(9), run(10)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("kwargs,needle", [
    ({"num_envs": 0}, "num_envs"),
    ({"num_envs": 2, "autoreset_mode": "sometimes"}, "autoreset_mode"),
    ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps"),
    ({"num_envs": 2, "render_mode": "human"}, "render_mode"),
    ({"num_envs": 2, "threads": 0}, "threads"),
    ({"num_envs": 2, "slip_penalty": "median"}, "slip_penalty"),
])
def test_bad_batched_env_arguments_raise(kwargs: dict, needle: str) -> None:
    with pytest.raises(ParameterError, match=needle):
        SoftSoilVectorEnv(**kwargs)


def test_bad_batched_actions_raise() -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 8)))
    bad = np.zeros((2, 8))
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        venv.step(bad)
    with pytest.raises(ParameterError, match="one per sub-env"):
        venv.reset(seed=[1, 2, 3])


def test_batched_info_matches_the_single_env() -> None:
    """The info arrays carry the single env's keys and values."""
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=2)
    venv.reset(seed=4)
    env = gym.make("SoftSoil/LAV8x8-v1")
    env.reset(seed=4)
    a = np.full((2, 8), 0.6, dtype=np.float32)
    for _ in range(10):
        *_, info = venv.step(a)
        *_, sinfo = env.step(a[0])
    for key, value in sinfo.items():
        assert key in info and info[f"_{key}"].all(), key
        if isinstance(value, str):
            assert info[key][0] == value
        else:
            np.testing.assert_array_equal(info[key][0], value, err_msg=key)


def test_sb3_adapter_matches_the_single_env_and_trains() -> None:
    """SB3 VecEnv: dones = terminated | truncated, terminal_observation is the single
    env's last observation, TimeLimit.truncated on time-outs; PPO runs on it."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from softsoil_env.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv("SoftSoil/LAV8x8-v1", n_envs=2, seed=7, **SHORT)
    obs = venv.reset()
    env = gym.make("SoftSoil/LAV8x8-v1", **SHORT)
    sobs, _ = env.reset(seed=7)
    assert np.array_equal(obs[0], sobs)
    a = np.full((2, 8), 0.5, dtype=np.float32)
    ended = False
    for _ in range(35):
        obs, rew, dones, infos = venv.step(a)
        sobs, srew, ste, strunc, _ = env.step(a[0])
        assert rew[0] == np.float32(srew)
        assert dones[0] == (ste or strunc)
        if dones[0]:
            ended = True
            assert np.array_equal(infos[0]["terminal_observation"], sobs)
            assert infos[0]["TimeLimit.truncated"] == (strunc and not ste)
            assert infos[0]["episode"]["l"] == 30
            sobs, _ = env.reset()
        assert np.array_equal(obs[0], sobs)
    assert ended
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0)
    model.learn(32)
    venv.close()


def test_bad_reset_masks_raise() -> None:
    """reset_mask must be a bool array over the sub-envs, and the first reset must reset
    them all. (A course that does not fit a storage slot: tests/test_backend.py.)"""
    venv = SoftSoilVectorEnv(num_envs=2)
    with pytest.raises(gym.error.ResetNeeded, match="first reset"):
        venv.reset(options={"reset_mask": np.array([True, False])})
    venv.reset(seed=0)
    with pytest.raises(ParameterError, match="reset_mask of shape"):
        venv.reset(options={"reset_mask": np.array([1, 0])})


def test_sb3_adapter_refuses_batch_wide_calls_for_one_sub_env_and_sets_its_generator() -> None:
    """env_method("reset"/"step", indices=[i]) would act on every sub-env: refused by name;
    set_attr("np_random", g, indices=[i]) sets sub-env i's generator only."""
    from softsoil_env.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv("SoftSoil/LAV8x8-DrySand-v1", n_envs=2, seed=0)
    venv.reset()
    with pytest.raises(AttributeError, match="acts on every sub-env"):
        venv.env_method("reset", indices=[0])
    g = np.random.default_rng(5)
    venv.set_attr("np_random", g, indices=[1])
    assert venv.get_attr("np_random", indices=[1])[0] is g
    assert venv.get_attr("np_random", indices=[0])[0] is not g
    venv.close()


@pytest.mark.parametrize("mode", [*AutoresetMode, *(m.value for m in AutoresetMode)])
def test_metadata_names_the_autoreset_mode_it_implements(mode: AutoresetMode | str) -> None:
    """``metadata["autoreset_mode"]`` is the Gymnasium enum of the mode asked for (by enum or by
    its string), what Gymnasium's vector wrappers read; the registered ids default to NEXT_STEP."""
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=1, autoreset_mode=mode, **SHORT)
    want = AutoresetMode(mode)
    assert venv.metadata["autoreset_mode"] is want and venv.unwrapped.autoreset_mode is want
    venv.close()
    assert gym.make_vec("SoftSoil/LAV8x8-DrySand-v1", num_envs=1).metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
