"""Residual policies (agents.controllers.residual): a zero residual is its baseline bit for bit, the sum is
clipped, the settings are checked, and a residual trained by agents.training.train evaluates with the
same dynamics it trained on."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env  # noqa: F401  (registers the ids)
from agents.common import AgentError
from agents.controllers.baselines import EnvSpec, make_baseline
from agents.controllers.residual import ResidualEnv, ResidualPolicy, ResidualSettings, combine, residual_settings
from agents.evaluation.evaluate import load_trained
from agents.training.train import train
from agents.training.train_config import config_from_dict

ENV = "SoftSoil/LAV8x8-DrySand-v1"
SHORT = {"time_limit": 6.0}


def _baseline_run(seed: int) -> list[tuple[np.ndarray, float]]:
    env = gym.make(ENV, **SHORT)
    base = make_baseline("slip_control", env)
    obs, info = env.reset(seed=seed)
    base.reset(seed)
    rows, done = [], False
    while not done:
        obs, r, term, trunc, info = env.step(base.act(obs, info))
        rows.append((obs, float(r)))
        done = term or trunc
    return rows


def test_a_zero_residual_is_its_baseline_bit_for_bit() -> None:
    env = ResidualEnv(gym.make(ENV, **SHORT), ResidualSettings("slip_control", 0.5))
    obs, _ = env.reset(seed=5)
    rows, done = [], False
    while not done:
        obs, r, term, trunc, _ = env.step(np.zeros(8, dtype=np.float32))
        rows.append((obs, float(r)))
        done = term or trunc
    ref = _baseline_run(5)
    assert len(rows) == len(ref)
    for (o, r), (o_ref, r_ref) in zip(rows, ref):
        assert np.array_equal(o, o_ref) and r == r_ref


def test_a_residual_changes_the_episode_and_the_sum_is_clipped() -> None:
    env = ResidualEnv(gym.make(ENV, **SHORT), ResidualSettings("slip_control", 0.5))
    env.reset(seed=5)
    obs, *_ = env.step(np.full(8, 1.0, dtype=np.float32))
    env.reset(seed=5)
    obs0, *_ = env.step(np.zeros(8, dtype=np.float32))
    assert not np.array_equal(obs, obs0)
    a = combine([0.8, -0.9, 0.1], [1.0, -1.0, 3.0], 0.5)  # residuals beyond [-1, 1] are clipped first
    assert a == pytest.approx([1.0, -1.0, 0.6])
    with pytest.raises(AgentError, match="shape"):
        combine([0.1, 0.2], [0.0], 0.5)


def test_stepping_before_reset_is_refused() -> None:
    env = ResidualEnv(gym.make(ENV, **SHORT), ResidualSettings())
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(8, dtype=np.float32))


@pytest.mark.parametrize(("value", "needle"), [
    ([1, 2], "expected a mapping"),
    ({"base": "slip_control", "gain": 1}, "unknown key(s) ['gain']"),
    ({"base": "pid"}, "unknown baseline 'pid'"),
    ({"base": "random"}, "not the random policy"),
    ({"base": 3}, "base = 3"),
    ({"scale": 0.0}, "scale = 0.0: expected 0 < scale <= 2"),
    ({"scale": float("nan")}, "scale = nan"),
    ({"scale": True}, "scale = True"),
])
def test_bad_residual_settings_are_named(value: object, needle: str) -> None:
    with pytest.raises(AgentError) as err:
        residual_settings("cfg", value)
    assert needle in str(err.value), str(err.value)


def test_residual_and_pretrain_together_are_refused() -> None:
    block = {ENV: {"n_envs": 1, "n_timesteps": 64, "policy": "MlpPolicy"},
             "softsoil": {"algo": "ppo", "residual": {"base": "slip_control"}, "pretrain": {"teacher": "slip_control"}}}
    with pytest.raises(AgentError, match=r"residual with softsoil\.pretrain"):
        config_from_dict(block, source=None)


class _Constant:
    name = "c"

    def __init__(self, value: float) -> None:
        self.value = value

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: object, info: object) -> np.ndarray:
        return np.full(8, self.value, dtype=np.float32)


def test_the_residual_policy_is_the_residual_env_seen_from_outside() -> None:
    """ResidualPolicy(inner) on the plain env makes the episode that inner's actions make on
    ResidualEnv: the same baseline, reset and stepped in the same order."""
    plain = gym.make(ENV, **SHORT)
    policy = ResidualPolicy(_Constant(0.3), ResidualSettings("slip_control", 0.4), EnvSpec.from_env(plain))
    obs, info = plain.reset(seed=2)
    policy.reset(2)
    wrapped = ResidualEnv(gym.make(ENV, **SHORT), ResidualSettings("slip_control", 0.4))
    obs_w, _ = wrapped.reset(seed=2)
    done = False
    while not done:
        obs, r, term, trunc, info = plain.step(policy.act(obs, info))
        obs_w, r_w, term_w, trunc_w, _ = wrapped.step(np.full(8, 0.3, dtype=np.float32))
        assert np.array_equal(obs, obs_w) and r == r_w and (term, trunc) == (term_w, trunc_w)
        done = term or trunc


def test_a_trained_residual_records_its_base_and_evaluates_as_it_trained(tmp_path: Path) -> None:
    block = {ENV: {"n_envs": 2, "n_timesteps": 128, "policy": "MlpPolicy", "n_steps": 64, "batch_size": 64,
                   "n_epochs": 1, "env_kwargs": SHORT},
             "softsoil": {"algo": "ppo", "seed": 7, "eval_freq": 0, "checkpoint_freq": 0,
                          "residual": {"base": "slip_control", "scale": 0.25}}}
    cfg = config_from_dict(block, source=None)
    train(cfg, tmp_path / "run", progress_bar=False)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["residual"] == {"base": "slip_control", "scale": 0.25}
    env = gym.make(ENV, **SHORT)
    policy = load_trained(tmp_path / "run", env)
    assert isinstance(policy, ResidualPolicy) and policy.settings.scale == 0.25
    # The policy's action is the baseline's plus a quarter of the network's (clipped).
    obs, info = env.reset(seed=3)
    policy.reset(3)
    base = make_baseline("slip_control", env)
    base.reset(3)
    net = policy.inner.act(obs, info)
    assert np.allclose(policy.act(obs, info), np.clip(base.act(obs, info) + 0.25 * net, -1, 1))


class _Fixed:
    """A stand-in network: the same residual every step."""

    name = "constant residual"

    def __init__(self, value: float, n: int) -> None:
        self.value = np.full(n, value, dtype=np.float32)

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: object, info: object) -> np.ndarray:
        return self.value


def test_departure_measures_the_applied_difference_from_the_baseline() -> None:
    """A zero residual departs by nothing; a residual of +1 at scale 0.3 departs by 0.3 wherever the
    baseline's action is below 0.7 and by 1 - a_base above it (the clip), never more."""
    from agents.evaluation.departure import departure

    env = gym.make(ENV, **SHORT)
    spec = EnvSpec.from_env(env)
    zero = departure(ResidualPolicy(_Fixed(0.0, 8), ResidualSettings("slip_control", 0.3), spec), env, 5)
    assert zero.torque_mean == 0.0 and zero.torque_max == 0.0 and zero.inflation_max == 0.0
    assert zero.steps == 120 and np.isnan(zero.final_pressure_Pa)
    push = ResidualPolicy(_Fixed(1.0, 8), ResidualSettings("slip_control", 0.3), spec)
    d = departure(push, env, 5)
    assert 0.0 < d.torque_mean <= 0.3 + 1e-6 and d.torque_max == pytest.approx(0.3, abs=1e-6)
    assert d.distance_m != zero.distance_m
    env.close()


def test_the_departure_command_names_a_policy_that_is_not_a_residual(capsys: pytest.CaptureFixture[str]) -> None:
    from agents.evaluation.departure import main

    assert main(["slip_control", "--env", ENV, "--episodes", "1"]) == 2
    assert "'slip_control': not a residual policy" in capsys.readouterr().err
    assert main(["slip_control", "--episodes", "0"]) == 2
    assert "--episodes 0" in capsys.readouterr().err
