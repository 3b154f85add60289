"""The agent tools: baselines (agents.controllers.baselines), training (agents.training.train) and evaluation
(agents.evaluation.evaluate)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.common import AgentError, gym_make_kwargs, make_env
from agents.controllers.baselines import (
    BASELINES,
    EnvSpec,
    SlipControlParams,
    SlipControlPolicy,
    make_baseline,
)
from agents.evaluation import evaluate as ev
from agents.evaluation import metrics
from agents.training import train as tr
from agents.training import train_config as tc
from softsoil_env import config
from softsoil_env.envs.task import OBS_SIZE

SAND = "SoftSoil/LAV8x8-DrySand-v1"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _quiet(fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = fn(*args, **kwargs)
    return rc, out.getvalue(), err.getvalue()


def _rollout(spec: str, seconds: float, seed: int = 10_000, **env_kwargs: Any) -> tuple[np.ndarray, np.ndarray,
                                                                                        np.ndarray, dict[str, Any]]:
    """Times [s], per-wheel slips and actions of one short episode, and the last info."""
    env = make_env(SAND, {"time_limit": seconds, **env_kwargs})
    policy = make_baseline(spec, env)
    obs, info = env.reset(seed=seed)
    policy.reset(seed)
    times, slips, actions = [], [], []
    while True:
        a = policy.act(obs, info)
        actions.append(a)
        obs, _, terminated, truncated, info = env.step(a)
        times.append(info["time_s"])
        slips.append(info["slip"])
        if terminated or truncated:
            break
    env.close()
    return np.array(times), np.array(slips), np.array(actions), info


# --------------------------------------------------------------------------- baselines


@pytest.mark.parametrize("name", sorted(BASELINES))
@pytest.mark.parametrize("action_mode", ["per_wheel", "per_axle", "shared"])
@pytest.mark.parametrize("inflation", [False, True])
def test_every_baseline_gives_valid_actions(name: str, action_mode: str, inflation: bool) -> None:
    """Every baseline on every action mode, with and without inflation actions (the inflation
    schedule only with them: without, it is refused by name)."""
    env = make_env(SAND, {"time_limit": 0.5, "action_mode": action_mode, "inflation_control": inflation})
    if name == "inflation_schedule" and not inflation:
        with pytest.raises(AgentError, match="inflation_control=True"):
            make_baseline(name, env)
        return
    policy = make_baseline(name, env)
    obs, info = env.reset(seed=1)
    policy.reset(seed=1)
    for _ in range(10):
        a = policy.act(obs, info)
        assert a.shape == env.action_space.shape and a.dtype == np.float32
        assert np.all(np.isfinite(a)) and np.all(a >= -1.0) and np.all(a <= 1.0)
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break


def test_bad_baseline_specs_are_named() -> None:
    env = make_env(SAND)
    with pytest.raises(AgentError, match=r"unknown baseline 'pid'.*slip_control"):
        make_baseline("pid", env)
    with pytest.raises(AgentError, match=r"unknown parameter.*'gain'.*target_slip"):
        make_baseline("slip_control:gain=2", env)
    with pytest.raises(AgentError, match=r"constant.fraction = 1.5"):
        make_baseline("constant:fraction=1.5", env)
    with pytest.raises(AgentError, match=r"baseline 'constant:0.5': parameter '0.5': expected KEY=VALUE"):
        make_baseline("constant:0.5", env)
    with pytest.raises(AgentError, match="tracking_time"):
        make_baseline("slip_control:tracking_time=0", env)


def test_stepped_is_the_papers_profile_shifted_by_its_settling() -> None:
    env = make_env(SAND, {"torque_range": (-1.0, 1.0)})  # actions are torque fractions on the signed range
    policy = make_baseline("stepped", env)
    obs, info = env.reset(seed=0)
    scenario = config.load_scenario("paper_stepped")
    t_max = scenario.max_torque(config.klb_to_kg(28.0), "dry_sand")
    assert t_max == pytest.approx(2172.7, abs=0.1)  # GVW g (sin 17 + 0.015 cos 17) 0.455 / 8
    steps = ((0.0, 0.01), (3.9, 0.01), (4.0, 0.2), (12.0, 0.4), (14.0, 0.6), (24.0, 1.0), (39.0, 1.0))
    for t_env, fraction_of_t_max in steps:  # env time -> fraction of T_max: the paper's steps 4 s earlier
        a = policy.act(obs, {**info, "time_s": t_env})
        np.testing.assert_allclose(a, fraction_of_t_max * t_max / 3000.0, rtol=1e-6)
    policy.reset()
    a = policy.act(obs, {**info, "gvw_klb": 32.0, "time_s": 30.0})  # a new episode re-reads the weight
    np.testing.assert_allclose(a, scenario.max_torque(config.klb_to_kg(32.0), "dry_sand") / 3000.0, rtol=1e-6)


def test_random_is_seeded_by_reset() -> None:
    env = make_env(SAND)
    p, q = make_baseline("random", env), make_baseline("random", env)
    p.reset(seed=5)
    q.reset(seed=5)
    a = [p.act(np.zeros(43), {}) for _ in range(3)]
    b = [q.act(np.zeros(43), {}) for _ in range(3)]
    np.testing.assert_array_equal(a, b)
    q.reset(seed=6)
    assert not np.array_equal(a[0], q.act(np.zeros(43), {}))


# --------------------------------------------------------------------------- slip controller

SPEC = EnvSpec(n_actions=8, max_torque=3000.0, control_dt=0.05, slip_threshold=0.2)


def _drive(policy: SlipControlPolicy, slip: float, steps: int, info: dict[str, Any] | None = None) -> list[float]:
    """Outputs of wheel 0 when every wheel reads ``slip`` for ``steps`` control steps."""
    obs = np.zeros(43)
    obs[:8] = slip
    return [float(policy.act(obs, info or {})[0]) for _ in range(steps)]


def test_anti_windup_bounds_the_integrator_and_leaves_saturation_at_once() -> None:
    params = SlipControlParams()
    pol = SlipControlPolicy(SPEC, params)
    pol.reset()
    # target 0.10 unreachable (the wheel reads zero slip whatever the torque): saturate for 20 s
    out = _drive(pol, 0.0, 400)
    assert out[-1] == pytest.approx(params.u_max)
    e = params.target_slip
    bound = params.u_max + abs(params.feedforward) + (params.kp + params.ki * params.tracking_time) * e
    assert np.all(np.abs(pol.integral) <= bound + 1e-9)
    fixed_point = params.u_max - params.feedforward - params.kp * e + params.ki * e * params.tracking_time
    np.testing.assert_allclose(pol.integral, fixed_point, atol=1e-6)
    # the error reverses (the wheel spins at 40 % slip): out of saturation within two steps
    after = _drive(pol, 0.4, 5)
    assert after[1] < params.u_max - 0.05

    # without anti-windup the same run winds the integrator up to ki * e * 20 s and sticks at u_max
    naive = SlipControlPolicy(SPEC, SlipControlParams(tracking_time=float("inf")))
    naive.reset()
    _drive(naive, 0.0, 400)
    assert naive.integral[0] > 10 * bound
    assert min(_drive(naive, 0.4, 10)) == pytest.approx(params.u_max)


def test_anti_windup_tracks_the_applied_torque_under_the_power_cap() -> None:
    params = SlipControlParams()
    pol = SlipControlPolicy(SPEC, params)
    pol.reset()
    capped = {"torque_Nm": np.full(8, 600.0)}  # the engine delivers 0.2 of max_torque whatever is asked
    out = _drive(pol, 0.0, 200, capped)
    # the command settles just above what the engine delivers (not at u_max = 1), so it acts at once
    # when slip rises: u* = u_applied + ki e T_t
    assert out[-1] == pytest.approx(0.2 + params.ki * params.target_slip * params.tracking_time, abs=1e-6)
    ignored = SlipControlPolicy(SPEC, SlipControlParams(use_applied_torque=False))
    ignored.reset()
    assert _drive(ignored, 0.0, 200, capped)[-1] == pytest.approx(params.u_max)


def test_slip_control_regulates_slip_better_than_full_torque() -> None:
    """3 s from standstill on dry sand: full torque spins the wheels past 50 % slip; the controller holds ~10 %."""
    target = SlipControlParams().target_slip
    t_pi, s_pi, a_pi, info_pi = _rollout("slip_control", 3.0)
    t_ff, s_ff, _, _ = _rollout("constant:fraction=1.0", 3.0)
    late = t_pi >= 0.5  # after the first wheel spin-up
    rms_pi = float(np.sqrt(np.mean((s_pi[late] - target) ** 2)))
    rms_ff = float(np.sqrt(np.mean((s_ff[t_ff >= 0.5] - target) ** 2)))
    assert rms_pi < 0.06 and rms_pi < 0.5 * rms_ff, (rms_pi, rms_ff)
    assert s_pi.max() < 0.3 < 0.5 < s_ff.max()
    assert np.sum(np.any(np.abs(s_pi) > 0.2, axis=1)) == 0 < np.sum(np.any(np.abs(s_ff) > 0.2, axis=1))
    assert info_pi["position_m"] > 5.0  # it does drive (more slowly off the line than full torque)
    assert np.mean(np.abs(np.diff(a_pi, axis=0))) < 0.05  # no chatter at 20 Hz


# --------------------------------------------------------------------------- evaluation


def test_evaluate_is_deterministic_and_tabulates_every_policy(tmp_path: Path) -> None:
    policies = ["stepped", "constant", "slip_control", "random", "constant:fraction=0.5"]
    argv = ["--policy", *policies, "--env", SAND, "--episodes", "2", "--seed", "10000", "--env-kwargs",
            "time_limit=2"]
    rc1, out1, err1 = _quiet(ev.main, [*argv, "--out", str(tmp_path / "a")])
    rc2, _, _ = _quiet(ev.main, [*argv, "--out", str(tmp_path / "b"), "--no-plots"])
    assert rc1 == 0 and rc2 == 0, err1
    a = (tmp_path / "a" / "episodes.csv").read_text()
    assert a == (tmp_path / "b" / "episodes.csv").read_text()
    with open(tmp_path / "a" / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["policy"] for r in rows] == [p for p in policies for _ in range(2)]
    assert [int(r["seed"]) for r in rows] == [10000, 10001] * len(policies)
    assert all(float(r["duration_s"]) <= 2.0 + 1e-9 for r in rows)
    table = (tmp_path / "a" / "summary.md").read_text()
    for p in policies:
        assert f"| `{p}` |" in table and f"`{p}`" in out1
    for name in ev.FIGURES:
        assert (tmp_path / "a" / name).read_bytes()[:8] == PNG_MAGIC
    with open(tmp_path / "a" / "summary.csv", newline="") as fh:
        summary = list(csv.DictReader(fh))
    assert [r["policy"] for r in summary] == policies and list(summary[0]) == list(metrics.SUMMARY_COLUMNS)
    with open(tmp_path / "a" / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in summary:  # the count of episodes with excess slip is the episodes' own
        mine = [float(e["excess_slip_time_s"]) for e in rows if e["policy"] == r["policy"]]
        assert int(r["excess_slip_episodes"]) == sum(t > 0 for t in mine)


def test_episode_metrics_add_up() -> None:
    env = make_env(SAND, {"time_limit": 2.0})
    e = metrics.run_episode(env, make_baseline("constant", env), 10_000, "constant")
    assert e.end_reason == "time_limit" and e.duration_s == pytest.approx(2.0)
    assert e.mean_speed_mps == pytest.approx(e.distance_m / e.duration_s)
    assert 0.0 < e.excess_slip_time_s <= e.duration_s  # full torque spins at launch
    assert e.energy_per_m_J > 0 and e.time_s.shape == e.speed_mps.shape == (41,)


@pytest.mark.parametrize(("argv", "message"), [
    (["--policy", "pid"], "unknown policy 'pid'"),
    (["--policy", "stepped", "--episodes", "0"], "--episodes 0"),
    (["--policy", "stepped", "stepped"], "given twice"),
    (["--policy", "stepped", "--env", "SoftSoil/Nope-v1"], "SoftSoil/Nope-v1"),
    (["--policy", "stepped", "--env-kwargs", "course_length"], "KEY=VALUE"),
])
def test_evaluate_bad_input_is_one_line(tmp_path: Path, argv: list[str], message: str) -> None:
    out = tmp_path / "new" / "out"
    rc, _, err = _quiet(ev.main, [*argv, "--out", str(out)])
    assert rc == 2 and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "new").exists()  # a failed start changes nothing on disk


def test_evaluate_refuses_an_out_it_cannot_write(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, _, err = _quiet(ev.main, ["--policy", "stepped", "--out", str(blocker / "out")])
    assert rc == 2 and "--out" in err and err.count("\n") == 1, err
    rc, _, err = _quiet(ev.main, ["--policy", "stepped", "--out", str(blocker)])
    assert rc == 2 and "not a writable folder" in err, err


def test_a_stopped_evaluation_writes_the_episodes_it_completed(tmp_path: Path) -> None:
    """SIGINT during the run: the episode under way finishes, the files hold the episodes completed so far,
    summary.md says it was interrupted, and the exit code is 128 + 2."""
    import signal

    from helpers import signal_run

    log, out = tmp_path / "log.txt", tmp_path / "out"
    argv = ["--policy", "constant", "--episodes", "200", "--env", SAND, "--env-kwargs", "time_limit=1.0",
            "--out", str(out), "--no-plots"]
    rc = signal_run("agents.evaluation.evaluate", argv, log, "two finished episodes",
                    lambda: re.search(r"\b([2-9]|\d\d+)/200\b", log.read_text()) is not None, signal.SIGINT)
    assert rc == 128 + signal.SIGINT, log.read_text()
    rows = (out / "episodes.csv").read_text().strip().splitlines()
    assert 2 <= len(rows) - 1 < 200  # a header and the completed episodes
    text = (out / "summary.md").read_text()
    assert f"Interrupted by SIGINT: {len(rows) - 1} of 200 episodes completed" in text


def test_evaluate_names_missing_model_files(tmp_path: Path) -> None:
    d = tmp_path / "run"
    d.mkdir()
    rc, _, err = _quiet(ev.main, ["--policy", str(d), "--out", str(tmp_path / "o")])
    assert rc == 2 and "meta.json" in err
    (d / "meta.json").write_text(json.dumps({"algo": "ppo", "normalize": True}))
    rc, _, err = _quiet(ev.main, ["--policy", str(d), "--out", str(tmp_path / "o")])
    assert rc == 2 and "model.zip" in err and "vecnormalize.json" in err


# --------------------------------------------------------------------------- training


def _tiny_config(**softsoil: Any) -> tc.TrainConfig:
    data = {
        SAND: {"n_envs": 2, "n_timesteps": 256, "policy": "MlpPolicy", "normalize": True, "n_steps": 32,
               "batch_size": 32, "n_epochs": 2, "gamma": 0.99, "learning_rate": "lin_3e-4",
               "policy_kwargs": "dict(net_arch=dict(pi=[16], vf=[16]), activation_fn=nn.Tanh)"},
        "softsoil": {"algo": "ppo", "seed": 7, "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128,
                     "env_kwargs": {"time_limit": 1.0}, **softsoil},
    }
    return tc.config_from_dict(data)


def test_train_save_load_evaluate(tmp_path: Path) -> None:
    cfg = _tiny_config()
    result, _, err = _quiet(tr.train, cfg, tmp_path / "run", progress_bar=True)
    run = tmp_path / "run"
    assert not result.interrupted and result.timesteps >= 256 and result.steps_per_s > 0
    for f in ("model.zip", "vecnormalize.json", "meta.json", "config.yaml", "progress.csv", "eval/evaluations.npz",
              "eval/best/model.zip", "eval/best/vecnormalize.json", "eval/best/meta.json"):
        assert (run / f).is_file(), f
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["model_128_steps", "model_256_steps"]
    for ckpt in (run / "checkpoints").iterdir():  # each a policy directory, with what --resume needs
        assert sorted(p.name for p in ckpt.iterdir()) == ["meta.json", "model.zip", "resume_state.json",
                                                          "vecnormalize.json"]
    monitors = list((run / "monitor").glob("*.monitor.csv"))
    assert len(monitors) == 1, monitors  # the native batched env: one monitor for all envs
    episodes = monitors[0].read_text().splitlines()[2:]
    assert len(episodes) >= 2, "no finished episodes in the monitor file"
    meta = json.loads((run / "meta.json").read_text())
    assert meta["algo"] == "ppo" and meta["seed"] == 7 and meta["interrupted"] is False
    rc, _, err = _quiet(ev.main, ["--policy", str(run), str(run / "eval" / "best"), "--episodes", "1",
                                    "--env-kwargs", "time_limit=1", "--out", str(tmp_path / "eval"), "--no-plots"])
    assert rc == 0, err
    with open(tmp_path / "eval" / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["policy"] for r in rows] == [str(run), str(run / "eval" / "best")]
    assert all(r["end_reason"] == "time_limit" for r in rows)


def test_training_is_reproducible_from_config_and_seed(tmp_path: Path) -> None:
    """Same config, same seed: the same policy parameters, bit for bit (what makes a
    shipped policy reproducible from its config and command); another seed differs."""
    import torch

    def params(seed: int, out: str) -> list[torch.Tensor]:
        cfg = _tiny_config(eval_freq=0, checkpoint_freq=0, seed=seed)
        _quiet(tr.train, cfg, tmp_path / out, progress_bar=False)
        model = tc.algo_class("ppo").load(tmp_path / out / "model.zip", device="cpu")
        return [p.detach().clone() for p in model.policy.parameters()]

    a, b, c = params(7, "a"), params(7, "b"), params(8, "c")
    assert all(torch.equal(x, y) for x, y in zip(a, b))
    assert not all(torch.equal(x, y) for x, y in zip(a, c))


def test_init_from_starts_from_the_given_policy(tmp_path: Path) -> None:
    """Warm start: with init_from and a zero learning rate, training leaves the starting
    policy's weights as they were (and normalisation statistics are carried over);
    a directory without the files is refused by name."""
    import torch

    _quiet(tr.train, _tiny_config(eval_freq=0, checkpoint_freq=0), tmp_path / "base", progress_bar=False)
    data = {
        SAND: {"n_envs": 2, "n_timesteps": 64, "policy": "MlpPolicy", "normalize": True, "n_steps": 32,
               "batch_size": 32, "n_epochs": 1, "learning_rate": 0.0,
               "policy_kwargs": "dict(net_arch=dict(pi=[16], vf=[16]), activation_fn=nn.Tanh)"},
        "softsoil": {"algo": "ppo", "seed": 3, "eval_freq": 0, "checkpoint_freq": 0,
                     "init_from": str(tmp_path / "base"), "env_kwargs": {"time_limit": 1.0}},
    }
    _quiet(tr.train, tc.config_from_dict(data), tmp_path / "warm", progress_bar=False)
    ppo = tc.algo_class("ppo")
    base = ppo.load(tmp_path / "base" / "model.zip", device="cpu").policy.state_dict()
    warm = ppo.load(tmp_path / "warm" / "model.zip", device="cpu").policy.state_dict()
    assert all(torch.equal(base[k], warm[k]) for k in base)
    assert json.loads((tmp_path / "warm" / "meta.json").read_text())["init_from"] == str(tmp_path / "base")
    # init_log_std resets exploration and leaves the rest of the policy as it was.
    data["softsoil"]["init_log_std"] = -0.5
    _quiet(tr.train, tc.config_from_dict(data), tmp_path / "explore", progress_bar=False)
    again = ppo.load(tmp_path / "explore" / "model.zip", device="cpu").policy.state_dict()
    assert torch.all(again["log_std"] == -0.5) and not torch.all(base["log_std"] == -0.5)
    assert all(torch.equal(base[k], again[k]) for k in base if k != "log_std")
    data["softsoil"]["init_from"] = str(tmp_path / "nowhere")
    with pytest.raises(AgentError, match=r"init_from.*model\.zip"):
        tc.config_from_dict(data)
    data["softsoil"]["init_from"] = None
    with pytest.raises(AgentError, match="init_log_std"):
        tc.config_from_dict(data)


def test_bounded_mean_policy_keeps_the_mean_inside_the_limits_and_warm_starts(tmp_path: Path) -> None:
    """bounded_mean: the Gaussian mean is tanh of the plain policy's mean layer, so no
    observation puts it past +-1 (a plain policy's can: its mean layer is linear);
    a warm start from a plain policy keeps every weight, the mean becoming tanh of
    the old one; it trains, saves and loads for agents.evaluation.evaluate."""
    import torch

    from agents.nets import TanhMeanPolicy, adapt_state_dict

    _quiet(tr.train, _tiny_config(eval_freq=0, checkpoint_freq=0), tmp_path / "plain", progress_bar=False)
    cfg = _tiny_config(eval_freq=0, checkpoint_freq=0, bounded_mean=True, init_from=str(tmp_path / "plain"))
    data_lr0 = dict(cfg.hyperparams, learning_rate=0.0, n_timesteps=64, n_epochs=1)
    cfg0 = tc.config_from_dict({SAND: data_lr0, "softsoil": {"algo": "ppo", "seed": 3, "eval_freq": 0,
                                                            "checkpoint_freq": 0, "bounded_mean": True,
                                                            "init_from": str(tmp_path / "plain"),
                                                            "env_kwargs": {"time_limit": 1.0}}})
    _quiet(tr.train, cfg0, tmp_path / "bounded", progress_bar=False)
    ppo = tc.algo_class("ppo")
    plain = ppo.load(tmp_path / "plain" / "model.zip", device="cpu").policy
    bounded = ppo.load(tmp_path / "bounded" / "model.zip", device="cpu").policy
    assert isinstance(bounded, TanhMeanPolicy) and not isinstance(plain, TanhMeanPolicy)
    assert json.loads((tmp_path / "bounded" / "meta.json").read_text())["bounded_mean"] is True
    # Same weights under the renamed keys, both ways.
    ps, bs = plain.state_dict(), bounded.state_dict()
    assert set(adapt_state_dict(ps, bounded)) == set(bs) and set(adapt_state_dict(bs, plain)) == set(ps)
    assert all(torch.equal(v, bs[k]) for k, v in adapt_state_dict(ps, bounded).items())
    # A mean layer scaled up 1000x (as a policy pushing torques to the limit grows it): the plain
    # mean leaves [-1, 1], the bounded one cannot.
    with torch.no_grad():
        plain.action_net.weight.mul_(1e3)
    bounded.load_state_dict(adapt_state_dict(plain.state_dict(), bounded))
    obs = torch.as_tensor(np.random.default_rng(0).normal(0.0, 3.0, (256, *plain.observation_space.shape)),
                          dtype=torch.float32)
    with torch.no_grad():
        mp = plain.get_distribution(obs).distribution.mean
        mb = bounded.get_distribution(obs).distribution.mean
    assert float(mp.abs().max()) > 1.0
    assert float(mb.abs().max()) <= 1.0 and torch.allclose(mb, torch.tanh(mp), atol=1e-6)
    # A bounded policy trains with a learning rate too, and evaluates.
    _quiet(tr.train, cfg, tmp_path / "trained", progress_bar=False)
    rc, _, err = _quiet(ev.main, ["--policy", str(tmp_path / "trained"), "--episodes", "1", "--env-kwargs",
                                    "time_limit=1", "--out", str(tmp_path / "eval"), "--no-plots"])
    assert rc == 0, err
    for bad, message in (({"bounded_mean": "yes"}, "bounded_mean = 'yes'"),
                         ({"bounded_mean": True, "algo": "sac"}, "needs algo ppo")):
        with pytest.raises(AgentError) as info:
            tc.config_from_dict({SAND: {"n_timesteps": 100}, "softsoil": bad})
        assert message in str(info.value)


def test_pretraining_clones_the_teacher_and_its_returns(tmp_path: Path) -> None:
    """softsoil.pretrain: the teacher's returns-to-go are the discounted sums of its rewards
    (episode by episode, seeded below the evaluation seeds); behaviour cloning brings the
    policy's mean action close to the teacher's on the states it visited (far closer than
    before the fit) and is reproducible; the cloned policy is saved as a policy directory."""
    import torch

    from agents.training import pretrain as pt

    cfg = pt.pretrain_config("test", {"teacher": "slip_control", "steps": 200, "epochs": 40, "batch_size": 64})
    assert cfg is not None
    obs, act, ret, episodes = pt.collect(cfg, SAND, {"time_limit": 1.0}, seed=7, gamma=0.9)
    assert obs.shape == (200, OBS_SIZE) and act.shape == (200, 8) and episodes == 10  # 20 steps per 1-s episode
    env = make_env(SAND, {"time_limit": 1.0})
    o, info = env.reset(seed=7 + pt.PRETRAIN_SEED_OFFSET)
    teacher = make_baseline("slip_control", env)
    teacher.reset(7 + pt.PRETRAIN_SEED_OFFSET)
    rewards, actions = [], []
    for _ in range(20):
        a = teacher.act(o, info)
        actions.append(a)
        o, r, *_, info = env.step(a)
        rewards.append(r)
    assert np.array_equal(act[:20], np.array(actions, dtype=np.float32))  # the teacher's own actions
    want = [sum(0.9 ** k * rewards[t + k] for k in range(20 - t)) for t in range(20)]
    assert np.allclose(ret[:20], want, rtol=1e-9, atol=1e-12)

    def cloned(out: str) -> tuple[dict[str, torch.Tensor], dict[str, object]]:
        c = _tiny_config(eval_freq=0, checkpoint_freq=0, bounded_mean=True,
                         pretrain={"steps": 200, "epochs": 100, "batch_size": 64, "learning_rate": 1e-2})
        _quiet(tr.train, c, tmp_path / out, progress_bar=False)
        model = tc.algo_class("ppo").load(tmp_path / out / "pretrained" / "model.zip", device="cpu")
        return model.policy.state_dict(), json.loads((tmp_path / out / "meta.json").read_text())["pretrain"]

    a, meta_a = cloned("a")
    b, _ = cloned("b")
    assert all(torch.equal(a[k], b[k]) for k in a)
    # The fit: the mean action's error on the teacher's states, before (the initial policy,
    # mean ~0) and after.
    before = float(np.mean(np.clip(act, -0.98, 0.98) ** 2))
    assert meta_a["steps"] == 200 and meta_a["action_mse"] < 0.1 * before, (meta_a, before)
    policy = ev.load_trained(tmp_path / "a" / "pretrained", env)
    o, info = env.reset(seed=0)
    assert policy.act(o, info).shape == (8,)
    for bad, message in (({"pretrain": {"teacher": "pid"}}, "teacher = 'pid'"),
                         ({"pretrain": {"steps": 0}}, "pretrain.steps = 0"),
                         ({"pretrain": {"dagger_iterations": -1}}, "pretrain.dagger_iterations = -1"),
                         ({"pretrain": {"speed": 1}}, "pretrain.speed"),
                         ({"pretrain": {"learning_rate": 0}}, "pretrain.learning_rate = 0"),
                         ({"pretrain": 5}, "softsoil.pretrain = 5"),
                         ({"pretrain": {}, "init_from": str(tmp_path / "a")}, "no init_from"),
                         ({"pretrain": {}, "algo": "sac"}, "needs algo ppo")):
        with pytest.raises(AgentError) as err:
            tc.config_from_dict({SAND: {"n_timesteps": 100}, "softsoil": bad})
        assert message in str(err.value)


def test_seed_warning_covers_the_cloning_episodes() -> None:
    quiet = _tiny_config(pretrain={"steps": 200})
    assert tr._seed_warning(quiet) is None
    loud = _tiny_config(seed=6500, pretrain={"steps": 200, "dagger_iterations": 1})
    warning = tr._seed_warning(loud)
    assert warning is not None and "cloning episodes" in warning and "8500" in warning


def test_dagger_labels_the_learners_states_with_the_teachers_actions() -> None:
    """In a DAgger round the learner drives and the teacher only labels: with a learner that
    applies no torque the vehicle stays put, and the PI teacher's label, pulled by its
    back-calculation towards the zero torque applied, settles at its fixed point
    ``u_applied + ki e tracking_time`` = ``ki (target - slip) tracking_time``."""
    from agents.training import pretrain as pt

    cfg = pt.pretrain_config("test", {"teacher": "slip_control", "steps": 20, "dagger_iterations": 1,
                                      "dagger_steps": 20})
    assert cfg is not None and cfg.dagger_iterations == 1
    env_kwargs = {"time_limit": 1.0, "torque_range": (-1.0, 1.0)}  # the zero action: no torque
    _, driven, _, _ = pt.collect(cfg, SAND, env_kwargs, seed=7, gamma=0.9)
    obs, labels, _, episodes = pt.collect(cfg, SAND, env_kwargs, seed=7, gamma=0.9,
                                            learner=lambda o: np.zeros(8, dtype=np.float32), steps=20,
                                            first_seed=7 + pt.PRETRAIN_SEED_OFFSET)
    assert episodes == 1 and labels.shape == (20, 8)
    speed = obs[:, OBS_SIZE - 3]  # hull speed [m/s]
    assert np.all(np.abs(speed) < 0.05)  # nobody drove
    p = SlipControlParams()
    fixed_point = p.ki * (p.target_slip - obs[-1, :8]) * p.tracking_time
    assert np.allclose(labels[-1], fixed_point, rtol=0.02), (labels[-1], fixed_point)
    assert np.all(np.diff(labels.mean(axis=1)) <= 1e-6) and labels[0].mean() > 1.5 * labels[-1].mean()
    assert not np.allclose(labels, driven)  # other states, other labels than when the teacher drove


def test_sac_trains_saves_and_evaluates(tmp_path: Path) -> None:
    """The SAC path: a few hundred steps with VecNormalize, saved, loaded by agents.evaluation.evaluate."""
    data = {
        SAND: {"n_envs": 2, "n_timesteps": 200, "policy": "MlpPolicy", "normalize": True, "learning_starts": 50,
               "batch_size": 32, "buffer_size": 1000, "train_freq": 4, "gradient_steps": 1,
               "policy_kwargs": "dict(net_arch=[16, 16])"},
        "softsoil": {"algo": "sac", "seed": 9, "eval_freq": 0, "checkpoint_freq": 0,
                     "env_kwargs": {"time_limit": 1.0}},
    }
    cfg = tc.config_from_dict(data)
    result, _, _ = _quiet(tr.train, cfg, tmp_path / "sac", progress_bar=False)
    assert not result.interrupted and result.timesteps >= 200
    assert json.loads((tmp_path / "sac" / "meta.json").read_text())["algo"] == "sac"
    rc, _, err = _quiet(ev.main, ["--policy", str(tmp_path / "sac"), "--episodes", "1", "--env-kwargs",
                                    "time_limit=1", "--out", str(tmp_path / "eval"), "--no-plots"])
    assert rc == 0, err


def test_ctrl_c_saves_the_model_and_statistics(tmp_path: Path) -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 40:
                raise KeyboardInterrupt
            return True

    cfg = _tiny_config(eval_freq=0, checkpoint_freq=0)
    result, _, _ = _quiet(tr.train, cfg, tmp_path, progress_bar=False, extra_callbacks=[CtrlC()])
    assert result.interrupted and 40 <= result.timesteps < cfg.n_timesteps
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["interrupted"] is True and meta["timesteps"] == result.timesteps
    assert (tmp_path / "model.zip").is_file() and (tmp_path / "vecnormalize.json").is_file()
    env = make_env(SAND, {"time_limit": 0.5})
    policy = ev.load_trained(tmp_path, env)
    obs, info = env.reset(seed=0)
    assert policy.act(obs, info).shape == (8,)


@pytest.mark.parametrize("name", ["ppo_dry_sand", "ppo_lean_clay", "ppo_mixed", "ppo_generalist",
                                  "ppo_generalist_drive", "ppo_generalist_inflation", "ppo_generalist_mix",
                                  "ppo_generalist_mix_inflation", "ppo_generalist_mix_stuck",
                                  "ppo_generalist_residual_inflation",
                                  "sac_dry_sand"])
def test_shipped_configs_load_in_the_rl_zoo_layout(name: str) -> None:
    path = config.preset_dir("agents") / f"{name}.yaml"
    assert tc.config_path(name) == path  # --config takes the shipped name too
    data = tc.read_yaml(path)
    env_ids = [k for k in data if k != "softsoil"]
    assert len(env_ids) == 1 and env_ids[0].startswith("SoftSoil/LAV8x8-")
    block = data[env_ids[0]]
    assert {"n_timesteps", "policy", "normalize", "n_envs"} <= set(block)  # rl-zoo3 keys
    assert isinstance(block["policy_kwargs"], str)  # rl-zoo3 evaluates it
    cfg = tc.load_config(path)
    assert cfg.algo == name.split("_")[0] and cfg.normalize and cfg.seed + cfg.n_envs < tr.EVALUATION_SEED - 1000
    kwargs = tc.algo_kwargs(cfg)
    assert "policy_kwargs" in kwargs and "n_timesteps" not in kwargs
    make_env(cfg.env_id, cfg.env_kwargs).close()


FIXTURES = Path(__file__).resolve().parent / "fixtures" / "policies"
"""SB3 policy directories trained on the -v0 ids (drive and brake, (-1, 1); or their own torque_range), kept
as fixtures of the loaders and adapters, not shipped."""


@pytest.mark.parametrize(("name", "kwargs", "n_actions"), [
    ("ppo_generalist_drive", {}, 8),
    ("ppo_generalist_inflation", {"inflation_control": True, "inflation_mode": "vehicle"}, 9)])
def test_a_policy_trained_on_its_own_torque_range_asks_for_the_same_torques_on_any(
        name: str, kwargs: dict, n_actions: int) -> None:
    """An SB3 policy trained drive only on 0.3..1 of full torque (its meta.json's env kwargs) loads on the
    default range through TorqueRemap and on its own range as itself, and asks for the same torques on
    both (the same distance over 4 s of a randomised episode, from rest)."""
    folder = FIXTURES / name
    assert json.loads((folder / "meta.json").read_text())["env_kwargs"]["torque_range"] == [0.3, 1.0]
    distances = []
    for extra in ({}, {"torque_range": (0.3, 1.0)}):
        env = make_env("SoftSoil/LAV8x8-Randomised-v1", {"time_limit": 4.0, **kwargs, **extra})
        policy = ev.resolve_policy(str(folder), env)
        assert isinstance(policy, ev.TorqueRemap if not extra else ev.TrainedPolicy)
        assert env.action_space.shape == (n_actions,)
        distances.append(metrics.run_episode(env, policy, 10_003, name).distance_m)
        env.close()
    assert distances[0] > 1.0 and distances[0] == pytest.approx(distances[1], abs=1e-3)


def test_a_v0_policy_asks_for_its_signed_torques_on_a_v1_env() -> None:
    """A policy trained on a -v0 id (no torque_range in its env kwargs: that id's (-1, 1)) runs on the -v1
    default through TorqueRemap, and on a signed env as itself, with the same torques (same distance)."""
    from agents.nets import TanhMeanPolicy

    folder = FIXTURES / "ppo_dry_sand"
    assert ev.trained_torque_range(ev.read_meta(folder)) == (-1.0, 1.0)
    distances = []
    for extra in ({}, {"torque_range": (-1.0, 1.0)}):
        env = make_env(SAND, {"time_limit": 5.0, **extra})
        policy = ev.load_trained(folder, env)
        inner = policy.inner if isinstance(policy, ev.TorqueRemap) else policy
        assert isinstance(policy, ev.TorqueRemap) != bool(extra)
        assert isinstance(inner, ev.TrainedPolicy) and isinstance(inner.model.policy, TanhMeanPolicy)
        distances.append(metrics.run_episode(env, policy, 10_000, "p").distance_m)
    assert distances[0] == pytest.approx(distances[1], abs=1e-3)


@pytest.mark.parametrize(("change", "message"), [
    ({"softsoil": {"algo": "dqn"}}, "algo = 'dqn'"),
    ({"softsoil": {"speed": 1}}, "softsoil.speed"),
    ({SAND: {"n_timesteps": 0}}, "n_timesteps = 0"),
    ({SAND: {"n_timesteps": 100, "frame_stack": 0}}, "frame_stack = 0"),
    ({SAND: {"n_timesteps": 100, "learning_rate": "exp_3e-4"}}, "learning_rate = 'exp_3e-4'"),
    ({SAND: {"n_timesteps": 100, "n_step": 64}}, "n_step"),
    ({SAND: {"n_timesteps": 100, "policy_kwargs": "dict(net_arch=[64,"}}, "policy_kwargs"),
])
def test_bad_training_configs_are_named(change: dict[str, Any], message: str) -> None:
    data: dict[str, Any] = {SAND: {"n_timesteps": 100}, **change}
    with pytest.raises(AgentError, match=None) as info:
        tc.algo_kwargs(tc.config_from_dict(data))
    assert message in str(info.value)


def test_train_cli_reports_a_missing_config(tmp_path: Path) -> None:
    rc, _, err = _quiet(tr.main, ["--config", str(tmp_path / "nope.yaml"), "--out", str(tmp_path)])
    assert rc == 2 and "nope.yaml" in err and err.startswith("train: error:")


def test_gym_make_kwargs() -> None:
    # No step limit to match: the env's own time_limit truncates (tests/test_guards.py).
    assert gym_make_kwargs({"time_limit": 60}) == {"time_limit": 60}
    assert gym_make_kwargs({"time_limit": 1.0, "control_hz": 10}) == {"time_limit": 1.0, "control_hz": 10}
    with pytest.raises(AgentError, match="time_limit"):
        gym_make_kwargs({"time_limit": -1})
