"""agents.training.train's runs lose nothing and are never mixed: stop signals save, --resume continues, a failed start
touches nothing, a used directory is refused or moved aside, checkpoints are policy directories, and every bad
input is one line with exit code 2."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
from pathlib import Path
from typing import Any

import pytest
import yaml

from agents.evaluation import evaluate as ev
from agents.training import train as tr
from agents.training import train_config as tc

from helpers import signal_run

SAND = "SoftSoil/LAV8x8-DrySand-v1"
START_TIMEOUT_S = 180.0
"""Generous: a cold start compiles the numba kernels; a slow 2-core machine runs other tests beside."""


def _quiet(fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = fn(*args, **kwargs)
    return rc, out.getvalue(), err.getvalue()


def _config(tmp_path: Path, name: str = "tiny.yaml", env: dict[str, Any] | None = None, **softsoil: Any) -> Path:
    """A tiny PPO config file: 2 envs, 32-step rollouts, 1-s episodes."""
    block = {"n_envs": 2, "n_timesteps": 256, "policy": "MlpPolicy", "normalize": True, "n_steps": 32,
             "batch_size": 32, "n_epochs": 2, "learning_rate": "lin_3e-4",
             "policy_kwargs": "dict(net_arch=dict(pi=[16], vf=[16]), activation_fn=nn.Tanh)", **(env or {})}
    ours = {"algo": "ppo", "seed": 7, "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128,
            "env_kwargs": {"time_limit": 1.0}, **softsoil}
    path = tmp_path / name
    path.write_text(yaml.safe_dump({SAND: block, "softsoil": ours}))
    return path


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` (and ``root`` itself) with the bytes of each file: what 'unchanged' means."""
    if not root.exists():
        return {}
    out: dict[str, bytes | None] = {".": None}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = p.read_bytes() if p.is_file() else None
    return out


def _one_line(rc: int, err: str, prog: str = "train") -> None:
    assert rc == 2, err
    assert err.startswith(f"{prog}: error: ") and err.count("\n") == 1 and "Traceback" not in err, err


def _evaluate(tmp_path: Path, *policies: Path) -> None:
    rc, _, err = _quiet(ev.main, ["--policy", *map(str, policies), "--episodes", "1", "--env-kwargs", "time_limit=1",
                                  "--out", str(tmp_path / "evaluation"), "--no-plots"])
    assert rc == 0, err


def _rows(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.is_file() else []


# --------------------------------------------------------------------------- stop signals


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_saves_a_loadable_run_and_resume_completes_it(tmp_path: Path, signum: int) -> None:
    """A training subprocess signalled once it has done some updates: exit code 128 + signal (143 for
    SIGTERM, 130 for SIGINT), model, statistics and meta saved (interrupted, by that signal),
    agents.evaluation.evaluate loads the run and its checkpoints; --resume continues it in the same directory
    from the steps done to the requested total, appending to its logs."""
    cfg = _config(tmp_path, env={"n_timesteps": 10_000_000})  # never reached: the signal ends it
    run, log = tmp_path / "run", tmp_path / "stderr.txt"
    rc = signal_run("agents.training.train", ["--config", str(cfg), "--out", str(run), "--no-progress"], log,
                    "two logged updates", lambda: len(_rows(run / "progress.csv")) >= 3, signum,
                    timeout=START_TIMEOUT_S, stdout=False)
    assert rc == 128 + signum, log.read_text()
    meta = json.loads((run / "meta.json").read_text())
    assert meta["interrupted"] is True and meta["stopped_by"] == signal.Signals(signum).name
    done = meta["timesteps"]
    assert done >= 128 and meta["phase"] == "train"
    for f in ("model.zip", "vecnormalize.json", "resume_state.json", "config.yaml"):
        assert (run / f).is_file(), f
    assert not list(run.rglob(".*.tmp"))  # no temporary file left behind
    checkpoint = tr.latest_checkpoint(run)
    assert checkpoint is not None
    _evaluate(tmp_path, run, checkpoint)

    monitor_before = _rows(run / "monitor" / "train.monitor.csv")
    progress_before = _rows(run / "progress.csv")
    target = done + 128
    rc, _, err = _quiet(tr.main, ["--resume", "--out", str(run), "--timesteps", str(target), "--no-progress"])
    assert rc == 0, err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["interrupted"] is False and meta["stopped_by"] is None
    assert target <= meta["timesteps"] < target + 64 and meta["n_timesteps"] == target
    assert meta["resumes"][0]["from_timesteps"] == done and meta["seed"] == 7
    assert f"training from step {done}" in err
    monitor_after = _rows(run / "monitor" / "train.monitor.csv")
    assert monitor_after[:len(monitor_before)] == monitor_before and len(monitor_after) > len(monitor_before)
    assert sum(r.startswith("#") for r in monitor_after) == 1  # one header: appended, not restarted
    progress_after = _rows(run / "progress.csv")
    assert len(progress_after) > len(progress_before) and progress_after[1] == progress_before[1]
    assert not (tmp_path / "run.old").exists() and [p.name for p in tmp_path.iterdir() if ".old-" in p.name] == []


def test_a_stop_in_process_is_saved_and_sac_resumes_with_its_replay_buffer(tmp_path: Path) -> None:
    """SIGTERM raised inside a SAC training (as `timeout` would send it): the run stops at the next step with
    its replay buffer saved; --resume reloads it (the buffer keeps its transitions) and finishes."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Terminate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 100:
                os.kill(os.getpid(), signal.SIGTERM)
            return True

    data = {SAND: {"n_envs": 2, "n_timesteps": 200, "policy": "MlpPolicy", "normalize": True, "learning_starts": 50,
                   "batch_size": 32, "buffer_size": 1000, "train_freq": 4, "gradient_steps": 1,
                   "policy_kwargs": "dict(net_arch=[16, 16])"},
            "softsoil": {"algo": "sac", "seed": 9, "eval_freq": 0, "checkpoint_freq": 0,
                         "env_kwargs": {"time_limit": 1.0}}}
    def unhandled(signum: int, frame: Any) -> None:
        raise RuntimeError("SIGTERM reached the test's handler: agents.training.train did not handle it")

    run = tmp_path / "sac"
    prior = signal.signal(signal.SIGTERM, unhandled)  # without agents.training.train's handler, fail rather than die
    try:
        result, _, _ = _quiet(tr.train, tc.config_from_dict(data), run, progress_bar=False,
                              extra_callbacks=[Terminate()])
        assert signal.getsignal(signal.SIGTERM) is unhandled  # the handler before training is given back
    finally:
        signal.signal(signal.SIGTERM, prior)
    assert result.interrupted and result.signal == signal.SIGTERM and result.timesteps == 102
    meta = json.loads((run / "meta.json").read_text())
    assert meta["stopped_by"] == "SIGTERM" and (run / tr.REPLAY_FILE).is_file()
    rc, _, err = _quiet(tr.main, ["--resume", "--out", str(run), "--no-progress"])
    assert rc == 0, err
    model = tc.algo_class("sac").load(run / "model.zip", device="cpu")
    assert 200 <= model.num_timesteps < 210  # whole rollouts of train_freq steps per env
    assert not (run / tr.REPLAY_FILE).exists()  # a finished run keeps no buffer
    assert json.loads((run / "meta.json").read_text())["resumes"][0]["from_timesteps"] == 102


def test_a_stop_while_cloning_is_saved_and_resume_starts_the_cloning_over(tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    cfg_path = _config(tmp_path, bounded_mean=True, eval_freq=0, checkpoint_freq=0,
                       pretrain={"steps": 60, "epochs": 2, "batch_size": 32})
    real = tr.behaviour_clone

    def ctrl_c(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(tr, "behaviour_clone", ctrl_c)
    run = tmp_path / "run"
    try:
        rc, _, err = _quiet(tr.main, ["--config", str(cfg_path), "--out", str(run), "--no-progress"])
    except KeyboardInterrupt:  # would end the whole pytest session
        pytest.fail("a KeyboardInterrupt while cloning escaped agents.training.train")
    assert rc == 130, err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["interrupted"] is True and meta["phase"] == "pretrain" and meta["timesteps"] == 0
    _evaluate(tmp_path, run)  # the partly cloned policy is a policy directory too
    monkeypatch.setattr(tr, "behaviour_clone", real)
    rc, _, err = _quiet(tr.main, ["--resume", "--out", str(run), "--no-progress"])
    assert rc == 0, err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["interrupted"] is False and meta["pretrain"]["steps"] == 60 and meta["timesteps"] >= 256
    assert meta["resumes"][0]["restart"] is True and (run / "pretrained" / "model.zip").is_file()


def test_resume_of_a_killed_run_continues_from_its_latest_checkpoint(tmp_path: Path) -> None:
    """A session killed without saving (SIGKILL, a crash) left checkpoints further on than the run's own files
    (none at all, or those of an earlier stop): --resume continues from the latest checkpoint."""
    run = tmp_path / "run"
    rc, _, err = _quiet(tr.main, ["--config", str(_config(tmp_path)), "--out", str(run), "--no-progress"])
    assert rc == 0, err
    files = ("model.zip", "vecnormalize.json", "meta.json", "resume_state.json")
    for f in files:  # as if the run had stopped at 128 steps, then been resumed and killed after 256
        (run / f).write_bytes((run / "checkpoints" / "model_128_steps" / f).read_bytes())
    rc, _, err = _quiet(tr.main, ["--resume", "--out", str(run), "--timesteps", "384", "--no-progress"])
    assert rc == 0, err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["resumes"][-1]["from_timesteps"] == 256 and meta["timesteps"] == 384
    assert meta["resumes"][-1]["from"].endswith("model_256_steps")
    for f in files:  # and with none of the run's own files left
        (run / f).unlink()
    rc, _, err = _quiet(tr.main, ["--resume", "--out", str(run), "--timesteps", "512", "--no-progress"])
    assert rc == 0, err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["resumes"][-1]["from"].endswith("model_384_steps") and meta["timesteps"] == 512


# --------------------------------------------------------------------------- run directories


def test_a_failed_start_changes_nothing_on_disk(tmp_path: Path) -> None:
    """Bad env arguments, an env id not registered, bad normalisation arguments, a corrupt init_from, a bad
    device: exit 2 with one line, and neither a new run directory nor an existing one (given --overwrite)
    is created, changed or moved."""
    run = tmp_path / "run"
    rc, _, err = _quiet(tr.main, ["--config", str(_config(tmp_path)), "--out", str(run), "--no-progress"])
    assert rc == 0, err
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    for f in ("model.zip", "vecnormalize.json"):
        (corrupt / f).write_bytes(b"not a model")
    (corrupt / "meta.json").write_text(json.dumps({"algo": "ppo", "normalize": True}))
    bad = [
        (_config(tmp_path, "kw.yaml", env_kwargs={"time_limit": 1.0, "tyre_pressure": 3}), "tyre_pressure"),
        (_config(tmp_path, "gamma.yaml", env={"normalize": "dict(norm_obs=True, gama=0.9)"}), "gama"),
        (_config(tmp_path, "init.yaml", init_from=str(corrupt)), "cannot load"),
        (_config(tmp_path, "device.yaml", device="gpu"), "'gpu'"),
    ]
    unknown_id = tmp_path / "id.yaml"
    unknown_id.write_text("SoftSoil/LAV4x4-v1:\n  n_timesteps: 100\n")
    bad.append((unknown_id, "SoftSoil/LAV4x4-v1"))
    before = _tree(tmp_path)
    for cfg, message in bad:
        for out, extra in ((tmp_path / "new_run", []), (run, ["--overwrite"])):
            rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(out), "--no-progress", *extra])
            _one_line(rc, err)
            assert message in err, err
            assert _tree(tmp_path) == before, f"{cfg.name} -> {out.name} changed the disk"


def test_reusing_a_run_directory_is_refused_and_overwrite_moves_the_old_run_aside(tmp_path: Path) -> None:
    run = tmp_path / "run"
    cfg = _config(tmp_path)
    rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(run), "--no-progress"])
    assert rc == 0, err
    old = _tree(run)
    rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(run), "--no-progress", "--seed", "8"])
    _one_line(rc, err)
    assert str(run) in err and "--overwrite" in err and "--resume" in err
    assert _tree(run) == old
    rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(run), "--no-progress", "--seed", "8",
                                  "--overwrite", "--timesteps", "128"])
    assert rc == 0, err
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("run.old-")]
    assert len(aside) == 1 and _tree(aside[0]) == old and str(aside[0]) in err
    assert json.loads((run / "meta.json").read_text())["seed"] == 8
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["model_128_steps"]  # none of the old run's
    assert not (run / "eval" / "best").exists() or json.loads(
        (run / "eval" / "best" / "meta.json").read_text())["seed"] == 8


def test_a_checkpoint_directory_loads_in_evaluate_and_as_init_from(tmp_path: Path) -> None:
    run = tmp_path / "run"
    rc, _, err = _quiet(tr.main, ["--config", str(_config(tmp_path)), "--out", str(run), "--no-progress"])
    assert rc == 0, err
    ckpt = run / "checkpoints" / "model_128_steps"
    meta = json.loads((ckpt / "meta.json").read_text())
    assert meta["timesteps"] == 128 and meta["checkpoint"] is True and meta["algo"] == "ppo"
    _evaluate(tmp_path, ckpt)
    warm = _config(tmp_path, "warm.yaml", env={"n_timesteps": 64}, init_from=str(ckpt), eval_freq=0,
                   checkpoint_freq=0)
    rc, _, err = _quiet(tr.main, ["--config", str(warm), "--out", str(tmp_path / "warm"), "--no-progress"])
    assert rc == 0, err
    assert json.loads((tmp_path / "warm" / "meta.json").read_text())["init_from"] == str(ckpt)


# --------------------------------------------------------------------------- bad input


def test_bad_init_from_and_devices_are_named(tmp_path: Path) -> None:
    """A corrupt init_from (model or statistics), one of another algorithm, a CUDA device on a machine without."""
    import torch

    run = tmp_path / "base"
    rc, _, err = _quiet(tr.main, ["--config", str(_config(tmp_path, eval_freq=0, checkpoint_freq=0)), "--out",
                                  str(run), "--no-progress", "--timesteps", "64"])
    assert rc == 0, err
    cases: list[tuple[str, str]] = []
    for name, broken in (("model", "model.zip"), ("stats", "vecnormalize.json")):
        d = tmp_path / name
        d.mkdir()
        for f in ("model.zip", "vecnormalize.json", "meta.json"):
            (d / f).write_bytes((run / f).read_bytes())
        (d / broken).write_bytes(b"\x00garbage")
        cases.append((str(d), f"cannot load {broken}"))
    sac = tmp_path / "sac"
    sac.mkdir()
    for f in ("model.zip", "vecnormalize.json"):
        (sac / f).write_bytes((run / f).read_bytes())
    (sac / "meta.json").write_text(json.dumps({"algo": "sac", "normalize": True}))
    cases.append((str(sac), "a 'sac' policy"))
    for init_from, message in cases:
        cfg = _config(tmp_path, f"{Path(init_from).name}.yaml", init_from=init_from)
        rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(tmp_path / "run"), "--no-progress"])
        _one_line(rc, err)
        assert init_from in err and message in err, err
    if not torch.cuda.is_available():
        cfg = _config(tmp_path, "cuda.yaml", device="cuda")
        rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(tmp_path / "run"), "--no-progress"])
        _one_line(rc, err)
        assert "device = 'cuda'" in err and "0 CUDA device" in err
    assert not (tmp_path / "run").exists()


def test_bad_command_lines_are_one_line(tmp_path: Path) -> None:
    cfg = _config(tmp_path)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    done = tmp_path / "done"
    rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(done), "--no-progress", "--timesteps", "64"])
    assert rc == 0, err
    other = tmp_path / "other.yaml"
    other.write_text(cfg.read_text().replace("seed: 7", "seed: 5"))
    for argv, message in (
        (["--config", str(cfg), "--out", str(a_file)], "a file, not a directory"),
        (["--out", str(tmp_path / "x")], "--config is required"),
        (["--resume", "--out", str(tmp_path / "nothing")], "no run there"),
        (["--resume", "--overwrite", "--out", str(done)], "choose one"),
        (["--resume", "--out", str(done)], "has done 64 of its 64 steps"),
        (["--resume", "--out", str(done), "--seed", "3"], "--seed 3"),
        (["--resume", "--out", str(done), "--config", str(other)], "not the run's config"),
    ):
        rc, _, err = _quiet(tr.main, [*argv, "--no-progress"])
        _one_line(rc, err)
        assert message in err, (argv, err)
    assert a_file.read_text() == "x" and not (tmp_path / "x").exists()


# --------------------------------------------------------------------------- reproducibility


def test_the_same_config_and_seed_train_the_same_model_bit_for_bit(tmp_path: Path) -> None:
    """Two runs of one config (cloning with DAgger, then PPO, periodic evaluation) give the same
    weights and VecNormalize statistics (agents.evaluation.compare_runs), and a different seed does not."""
    from agents.evaluation import compare_runs

    cfg_path = _config(tmp_path, bounded_mean=True, eval_freq=128, checkpoint_freq=0,
                       pretrain={"steps": 60, "epochs": 2, "batch_size": 32, "dagger_iterations": 1,
                                 "dagger_steps": 40})
    other = _config(tmp_path, "other.yaml", bounded_mean=True, eval_freq=128, checkpoint_freq=0, seed=8,
                    pretrain={"steps": 60, "epochs": 2, "batch_size": 32, "dagger_iterations": 1,
                              "dagger_steps": 40})
    for cfg, out in ((cfg_path, "a"), (cfg_path, "b"), (other, "c")):
        rc, _, err = _quiet(tr.main, ["--config", str(cfg), "--out", str(tmp_path / out), "--no-progress"])
        assert rc == 0, err
    assert compare_runs.differences(tmp_path / "a", tmp_path / "b") == []
    assert compare_runs.differences(tmp_path / "a" / "eval" / "best", tmp_path / "b" / "eval" / "best") == []
    assert compare_runs.model_dir(tmp_path / "a") == tmp_path / "a"  # a run directory: its final model
    assert any(d.startswith("policy.") for d in compare_runs.differences(tmp_path / "a", tmp_path / "c"))
    rc, out, _ = _quiet(compare_runs.main, [str(tmp_path / "a"), str(tmp_path / "b")])
    assert rc == 0 and out.startswith("identical:")
    rc, _, err = _quiet(compare_runs.main, [str(tmp_path / "a"), str(tmp_path / "nothing")])
    assert rc == 2 and "nothing" in err and err.startswith("compare_runs: error:")
