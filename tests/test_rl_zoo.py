"""rl-zoo3's hyperparameter files: ``configs/zoo/ppo.yaml`` (PPO from scratch on every id) and the
``configs/agents`` recipes, read where rl-zoo3 reads them, a short rl-zoo3 run, and agents.evaluation.zoo_eval on it."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

import softsoil_env
from agents.common import AgentError
from agents.training import train_config as tc
from softsoil_env import config

ROOT = Path(__file__).resolve().parents[1]
ZOO = config.preset_dir("zoo") / "ppo.yaml"
IDS = [*softsoil_env.ENV_IDS, softsoil_env.SINGLE_WHEEL_ID]
ZOO_ENV = "SoftSoil/LAV8x8-DrySand-v1"


def test_the_zoo_file_has_a_block_per_registered_id_that_both_tools_read() -> None:
    """One block per id, no other top-level key (rl-zoo3 takes a key as an env id); each
    block's env kwargs make its env, and agents.training.train reads the same block and kwargs."""
    data = yaml.safe_load(ZOO.read_text(encoding="utf-8"))
    assert sorted(data) == sorted(IDS)
    for env_id in IDS:
        block = data[env_id]
        assert {"n_envs", "n_timesteps", "policy", "normalize", "env_kwargs"} <= set(block), env_id
        kw = block["env_kwargs"]
        assert kw["slip_weight"] == 2.0 and kw["energy_weight"] == 0.0 and kw["torque_range"][1] == 1.0
        assert kw["torque_range"][0] == (0.3 if env_id.endswith(("SandSlope-v1", "Tow-v1")) else 0.0)  # drive only
        assert gym.make(env_id, **kw).unwrapped.torque_range == tuple(kw["torque_range"])
        gym.make(env_id, **block["env_kwargs"]).close()
        cfg = tc.load_config(ZOO, env_id=env_id)
        assert cfg.env_kwargs == block["env_kwargs"] and "env_kwargs" not in tc.algo_kwargs(cfg)


@pytest.mark.parametrize("name", ["ppo_dry_sand", "ppo_lean_clay", "ppo_mixed", "ppo_generalist",
                                  "ppo_generalist_drive", "ppo_generalist_inflation", "ppo_generalist_mix",
                                  "ppo_generalist_mix_inflation", "ppo_generalist_mix_stuck",
                                  "ppo_generalist_residual_inflation",
                                  "sac_dry_sand"])
def test_shipped_recipes_keep_their_env_kwargs_where_rl_zoo3_reads_them(name: str) -> None:
    data = yaml.safe_load((config.preset_dir("agents") / f"{name}.yaml").read_text(encoding="utf-8"))
    env_id = next(k for k in data if k != tc.SOFTSOIL_KEY)
    assert "env_kwargs" not in data[tc.SOFTSOIL_KEY]
    assert tc.load_config(name).env_kwargs == data[env_id]["env_kwargs"] != {}


def test_env_kwargs_in_both_places_are_refused() -> None:
    data = {"SoftSoil/LAV8x8-DrySand-v1": {"n_timesteps": 100, "env_kwargs": {"slip_weight": 2.0}},
            "softsoil": {"env_kwargs": {"slip_weight": 3.0}}}
    with pytest.raises(AgentError, match="env kwargs in both"):
        tc.config_from_dict(data)
    del data["softsoil"]
    assert tc.config_from_dict(data).env_kwargs == {"slip_weight": 2.0}


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``python -m rl_zoo3.train`` on the zoo file for one PPO update (8 envs x 256 steps): its
    experiment folder (shared by the tests below: one rl-zoo3 run)."""
    pytest.importorskip("rl_zoo3", reason="rl_zoo3 is not installed")
    logs = tmp_path_factory.mktemp("zoo")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ZOO_ENV, "--gym-packages", "softsoil_env",
           "-conf", str(ZOO), "-n", "2048", "--seed", "3", "-f", str(logs), "--eval-freq", "-1",
           "--num-threads", "1", "--log-interval", "-1"]
    done = subprocess.run(cmd, cwd=logs, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return logs / "ppo" / f"{ZOO_ENV.replace('/', '-')}_1"


def test_rl_zoo3_trains_a_zoo_block_with_its_env_kwargs(zoo_run: Path) -> None:
    """rl-zoo3 writes the model and the normalisation statistics, and the hyperparameters it saved
    carry the block's env kwargs (what it passed to each env)."""
    name = ZOO_ENV.replace("/", "-")
    assert (zoo_run / f"{name}.zip").is_file()
    saved = zoo_run / name
    assert (saved / "vecnormalize.pkl").is_file()
    hyper = dict(yaml.load((saved / "config.yml").read_text(encoding="utf-8"), Loader=yaml.UnsafeLoader))
    block = yaml.safe_load(ZOO.read_text(encoding="utf-8"))[ZOO_ENV]
    assert hyper["env_kwargs"] == block["env_kwargs"]


def test_zoo_eval_evaluates_the_run_beside_a_baseline_on_the_blocks_env_kwargs(zoo_run: Path, tmp_path: Path) -> None:
    """agents.evaluation.zoo_eval exports the run as a policy directory that agents.evaluation.evaluate loads, and
    evaluates
    it with a baseline on the same seeded episodes: the exported policy drives exactly as the run's
    final model loaded by hand (same distance), and the env is the block's."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.common import make_env
    from agents.evaluation import zoo_eval

    out = tmp_path / "eval"
    assert zoo_eval.main([str(zoo_run), "--episodes", "1", "--baselines", "constant:fraction=0",
                          "--out", str(out), "--no-plots"]) == 0
    block = yaml.safe_load(ZOO.read_text(encoding="utf-8"))[ZOO_ENV]
    meta = json.loads((out / zoo_eval.POLICY_DIR / "meta.json").read_text(encoding="utf-8"))
    assert meta["algo"] == "ppo" and meta["normalize"] is True and meta["env_kwargs"] == block["env_kwargs"]
    rows = list(csv.DictReader((out / "episodes.csv").open(encoding="utf-8")))
    assert [r["policy"] for r in rows] == [str(out / zoo_eval.POLICY_DIR), "constant:fraction=0"]
    assert [r["seed"] for r in rows] == ["10000", "10000"]
    assert rows[1]["end_reason"] == "immobilised" and float(rows[1]["duration_s"]) == pytest.approx(10.0)  # 10 s
    # the run's final model and statistics, loaded with SB3 directly, over the same episode
    name = ZOO_ENV.replace("/", "-")
    env = make_env(ZOO_ENV, block["env_kwargs"])
    model = PPO.load(zoo_run / f"{name}.zip", device="cpu")
    norm = VecNormalize.load(str(zoo_run / name / "vecnormalize.pkl"), DummyVecEnv([lambda: make_env(ZOO_ENV)]))
    obs, info = env.reset(seed=10000)
    done = False
    while not done:
        action, _ = model.predict(norm.normalize_obs(obs).astype("float32"), deterministic=True)
        obs, _, term, trunc, info = env.step(action.clip(-1.0, 1.0))
        done = term or trunc
    env.close()
    assert float(rows[0]["distance_m"]) == pytest.approx(info["position_m"], abs=1e-3)
    assert (out / zoo_eval.COMPACT_FILE).read_text(encoding="utf-8").count("\n| `") == 2
    # the drive-only policy on a signed torque range asks for the same torques (TorqueRemap); on the
    # id's default range (drive only, as the block's) it runs as it is
    from agents.evaluation.evaluate import TorqueRemap, load_trained
    from agents.evaluation.metrics import run_episode

    default = make_env(ZOO_ENV, {k: v for k, v in block["env_kwargs"].items() if k != "torque_range"})
    assert default.unwrapped.torque_range == (0.0, 1.0)
    assert not isinstance(load_trained(out / zoo_eval.POLICY_DIR, default), TorqueRemap)
    signed = make_env(ZOO_ENV, {**block["env_kwargs"], "torque_range": (-1.0, 1.0)})
    remapped = load_trained(out / zoo_eval.POLICY_DIR, signed)
    assert isinstance(remapped, TorqueRemap)
    episode = run_episode(signed, remapped, seed=10000, label="remapped")
    assert episode.distance_m == pytest.approx(info["position_m"], abs=1e-3)


def _fake_run(root: Path, env_id: str) -> Path:
    """An rl-zoo3 experiment folder's saved hyperparameters only, dumped as rl-zoo3 dumps them."""
    from collections import OrderedDict

    saved = root / env_id.replace("/", "-")
    saved.mkdir(parents=True)
    (saved / "args.yml").write_text(yaml.dump(OrderedDict([("algo", "ppo"), ("env", env_id), ("env_kwargs", None)])),
                                    encoding="utf-8")
    import torch  # a class in policy_kwargs (as given with -params) is dumped by its Python name

    hyper = OrderedDict([("env_kwargs", {"slip_weight": 10.0}), ("policy_kwargs", {"activation_fn": torch.nn.Tanh})])
    (saved / "config.yml").write_text(yaml.dump(hyper), encoding="utf-8")
    return root


def test_zoo_eval_reads_rl_zoo3s_saved_files_and_refuses_what_it_cannot_evaluate(tmp_path: Path,
                                                                                 capsys: pytest.CaptureFixture[str]
                                                                                 ) -> None:
    from agents.evaluation import zoo_eval

    run = _fake_run(tmp_path / "run", ZOO_ENV)
    assert zoo_eval.read_run(run) == ("ppo", ZOO_ENV, {"slip_weight": 10.0})
    out = str(tmp_path / "out")
    assert zoo_eval.main([str(tmp_path / "nowhere"), "--out", out]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert zoo_eval.main([str(run), "--out", out]) == 2  # no model
    assert f"no {ZOO_ENV.replace('/', '-')}.zip" in capsys.readouterr().err
    rig = _fake_run(tmp_path / "rig", "SoftSoil/SingleWheel-v1")
    assert zoo_eval.main([str(rig), "--baselines", "slip_control", "--out", out]) == 2
    assert "the rig is evaluated beside no torque and random torque only" in capsys.readouterr().err
    assert zoo_eval.main([str(run), "--episodes", "0", "--out", out]) == 2
    assert "--episodes 0" in capsys.readouterr().err
    assert zoo_eval.main([str(run), "--baselines", "pid", "--out", out]) == 2  # before the model is read
    assert "unknown policy 'pid'" in capsys.readouterr().err
    assert not Path(out).exists()  # a failed start changes nothing on disk


def test_zoo_eval_runs_the_rig_beside_no_torque_and_random_torque(tmp_path: Path) -> None:
    """On the single-wheel rig (no baselines there) the run's model drives beside no torque and
    random torque over the same seeded episodes; the random rows are the same run twice."""
    from collections import OrderedDict

    from stable_baselines3 import PPO

    from agents.common import make_env
    from agents.evaluation import zoo_eval

    env_id = "SoftSoil/SingleWheel-v1"
    run = _fake_run(tmp_path / "run", env_id)
    kwargs = {"time_limit": 3.0}
    (run / env_id.replace("/", "-") / "config.yml").write_text(yaml.dump(OrderedDict([("env_kwargs", kwargs)])),
                                                                encoding="utf-8")
    PPO("MlpPolicy", make_env(env_id, kwargs), seed=0, device="cpu").save(run / f"{env_id.replace('/', '-')}.zip")
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert zoo_eval.main([str(run), "--episodes", "2", "--out", str(out)]) == 0
    rows = list(csv.DictReader((outs[0] / "episodes.csv").open(encoding="utf-8")))
    assert [r["policy"] for r in rows] == [str(outs[0] / zoo_eval.POLICY_DIR)] * 2 + ["constant:fraction=0"] * 2 \
        + ["random"] * 2
    assert [r["seed"] for r in rows] == ["10000", "10001"] * 3
    assert all(float(r["duration_s"]) <= 3.0 + 1e-9 for r in rows)
    zero = [r for r in rows if r["policy"] == "constant:fraction=0"]
    assert all(abs(float(r["distance_m"])) < 0.05 and r["end_reason"] == "time_limit" for r in zero)
    again = list(csv.DictReader((outs[1] / "episodes.csv").open(encoding="utf-8")))
    assert [r["episode_return"] for r in rows[4:]] == [r["episode_return"] for r in again[4:]]
    meta = json.loads((outs[0] / zoo_eval.POLICY_DIR / "meta.json").read_text(encoding="utf-8"))
    assert meta["normalize"] is False and meta["env_kwargs"] == kwargs
    assert (outs[0] / zoo_eval.COMPACT_FILE).read_text(encoding="utf-8").count("| - |") == 3  # no go column


def test_a_stopped_zoo_eval_writes_the_episodes_it_completed(zoo_run: Path, tmp_path: Path) -> None:
    """SIGTERM during the evaluation: the episode under way finishes, episodes.csv holds the episodes
    completed so far, summary.md and zoo.md say it was interrupted, and the exit code is 128 + 15."""
    import re
    import signal

    from helpers import signal_run

    log, out = tmp_path / "log.txt", tmp_path / "out"
    argv = [str(zoo_run), "--episodes", "100", "--baselines", "constant:fraction=0", "--out", str(out),
            "--no-plots"]
    rc = signal_run("agents.evaluation.zoo_eval", argv, log, "two finished episodes",
                    lambda: re.search(r"\b([2-9]|\d\d+)/200\b", log.read_text()) is not None, signal.SIGTERM)
    assert rc == 128 + signal.SIGTERM, log.read_text()
    rows = (out / "episodes.csv").read_text().strip().splitlines()
    assert 2 <= len(rows) - 1 < 200
    for name in ("summary.md", "zoo.md"):
        assert f"Interrupted by SIGTERM: {len(rows) - 1} of 200 episodes completed" in (out / name).read_text()


def test_an_unknown_softsoil_key_is_named_with_its_value() -> None:
    data = {"SoftSoil/LAV8x8-DrySand-v1": {"n_timesteps": 100}, "softsoil": {"sed": 4}}
    with pytest.raises(AgentError, match=r"softsoil\.sed \(value 4\): unknown key; expected any of \['algo'"):
        tc.config_from_dict(data)
