"""The single-file PPO (agents.training.ppo_cleanrl): its GAE, a short training run, determinism, loading."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import torch

from agents.common import AgentError, make_env
from agents.evaluation import evaluate as ev
from agents.training import ppo_cleanrl as pc

from helpers import signal_run


def _gae_by_hand(r: list[float], v: list[float], nv: list[float], term: list[int], done: list[int],
                 g: float, lam: float) -> list[float]:
    """One env, written out from the definition: A_t = sum_k (g lam)^k delta_{t+k} within the episode."""
    deltas = [r[t] + g * nv[t] * (1 - term[t]) - v[t] for t in range(len(r))]
    out = []
    for t in range(len(r)):
        a, w = 0.0, 1.0
        for k in range(t, len(r)):
            a += w * deltas[k]
            if done[k]:
                break
            w *= g * lam
        out.append(a)
    return out


def test_gae_bootstraps_truncations_not_terminations_and_stops_at_episode_ends() -> None:
    rng = np.random.default_rng(0)
    T = 9
    r, v, nv = (rng.normal(size=T).tolist() for _ in range(3))
    term = [0, 0, 1, 0, 0, 0, 0, 0, 0]  # terminated at 2
    done = [0, 0, 1, 0, 0, 1, 0, 0, 0]  # truncated at 5
    got = pc.advantages(*(torch.tensor(x, dtype=torch.float64)[:, None] for x in (r, v, nv, term, done)),
                        gamma=0.9, gae_lambda=0.8)[:, 0]
    want = _gae_by_hand(r, v, nv, term, done, 0.9, 0.8)
    assert np.allclose(got.numpy(), want, atol=1e-12)
    # The truncated step keeps its bootstrap, the terminated one loses it.
    assert got[5].item() == pytest.approx(r[5] + 0.9 * nv[5] - v[5])
    assert got[2].item() == pytest.approx(r[2] - v[2])


def _tiny(seed: int = 5, **kw: object) -> pc.Args:
    args = pc.Args(seed=seed, total_timesteps=256, num_envs=2, num_steps=64, num_minibatches=2, update_epochs=2,
                   hidden=16, env_kwargs={"time_limit": 1.0})
    for k, value in kw.items():
        setattr(args, k, value)
    return args


def test_trains_saves_reproducibly_and_evaluates(tmp_path: Path) -> None:
    """Two iterations with 1 s episodes (several autoresets inside the rollout): the files,
    the steps counted, the same agent.pt bit for bit from the same seed, another from
    another seed; agents.evaluation.evaluate loads it beside a baseline."""
    def run(out: str, seed: int) -> dict[str, torch.Tensor]:
        with contextlib.redirect_stderr(io.StringIO()):
            meta = pc.train(_tiny(seed, bounded_mean=True), tmp_path / out)
        assert meta["timesteps"] == 256 and meta["algo"] == "cleanrl_ppo"
        return torch.load(tmp_path / out / pc.AGENT_FILE, weights_only=True)["state_dict"]

    a, b, c = run("a", 5), run("b", 5), run("c", 6)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)
    progress = (tmp_path / "a" / pc.PROGRESS_FILE).read_text().splitlines()
    assert len(progress) == 3 and progress[0].startswith("iteration,timesteps,episodes")
    assert int(progress[1].split(",")[2]) >= 2  # episodes finished within the first rollout
    assert json.loads((tmp_path / "a" / pc.META_FILE).read_text())["args"]["bounded_mean"] is True
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        rc = ev.main(["--policy", "stepped", str(tmp_path / "a"), "--episodes", "1", "--env-kwargs", "time_limit=1",
                      "--out", str(tmp_path / "eval"), "--no-plots"])
    assert rc == 0
    assert str(tmp_path / "a") in (tmp_path / "eval" / "summary.md").read_text()


@pytest.mark.parametrize(("argv", "message"), [
    (["--num-envs", "0"], "--num-envs 0"),
    (["--num-minibatches", "7"], "--num-minibatches 7"),
    (["--gamma", "1.5"], "--gamma 1.5"),
    (["--env-id", "SoftSoil/Nope-v1"], "SoftSoil/Nope-v1"),
])
def test_bad_arguments_are_one_line(tmp_path: Path, argv: list[str], message: str) -> None:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = pc.main([*argv, "--total-timesteps", "64", "--out", str(tmp_path)])
    assert rc == 2 and message in err.getvalue() and err.getvalue().startswith("ppo_cleanrl: error:")


def test_bad_agent_file_is_named(tmp_path: Path) -> None:
    (tmp_path / pc.AGENT_FILE).write_bytes(b"not a torch file")
    with pytest.raises(AgentError, match=r"cannot load agent\.pt"):
        pc.CleanRLPolicy(tmp_path)


def test_an_agent_for_other_spaces_is_refused_by_evaluate(tmp_path: Path) -> None:
    """An agent.pt trained for another observation size is named, with both shapes."""
    torch.save({"state_dict": pc.Agent(10, 8, 16).state_dict(), "obs_mean": torch.zeros(10),
                "obs_var": torch.ones(10), "n_obs": 10, "n_act": 8, "hidden": 16, "bounded_mean": False},
               tmp_path / pc.AGENT_FILE)
    (tmp_path / pc.META_FILE).write_text(json.dumps({"algo": "cleanrl_ppo"}))
    env = make_env("SoftSoil/LAV8x8-DrySand-v1", {"time_limit": 1.0})
    with pytest.raises(AgentError, match=r"trained for 10 observations and 8 actions"):
        ev.load_trained(tmp_path, env)


# --------------------------------------------------------------------------- stops, resumes, run directories

TINY_ARGV = ["--num-envs", "2", "--num-steps", "64", "--num-minibatches", "2", "--update-epochs", "1", "--hidden", "16",
             "--env-kwargs", "time_limit=1"]


def _quiet_main(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = pc.main(argv)
    return rc, err.getvalue()


def _one_line(rc: int, err: str) -> None:
    assert rc == 2 and err.startswith("ppo_cleanrl: error: ") and err.count("\n") == 1, (rc, err)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_saves_agent_and_meta_and_resume_completes(tmp_path: Path, signum: int) -> None:
    """A training subprocess signalled after a few updates exits with 128 + the signal after saving agent.pt and
    meta.json (interrupted, the last completed update); agents.evaluation.evaluate loads it; --resume continues the
    same run
    from that update to the requested total, its progress rows following on without a gap."""
    run, log = tmp_path / "run", tmp_path / "stderr.txt"
    # Sent after two updates (1-s episodes end in each).
    rc = signal_run("agents.training.ppo_cleanrl",
                    [*TINY_ARGV, "--total-timesteps", "100000000", "--out", str(run)], log,
                    "two updates", lambda: log.read_text().count(" steps  return ") >= 2, signum, stdout=False)
    assert rc == 128 + signum, log.read_text()
    meta = json.loads((run / pc.META_FILE).read_text())
    assert meta["interrupted"] is True and meta["stopped_by"] == signal.Signals(signum).name
    done, updates = meta["timesteps"], meta["iterations"]
    assert updates >= 2 and done == updates * 128
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        rc = ev.main(["--policy", str(run), "--episodes", "1", "--env-kwargs", "time_limit=1", "--out",
                      str(tmp_path / "eval"), "--no-plots"])
    assert rc == 0
    total = done + 3 * 128
    rc, err = _quiet_main(["--resume", "--out", str(run), "--total-timesteps", str(total)])
    assert rc == 0, err
    meta = json.loads((run / pc.META_FILE).read_text())
    assert meta["interrupted"] is False and meta["timesteps"] == total and meta["iterations"] == updates + 3
    assert meta["resumes"][0]["from_iteration"] == updates and meta["args"]["total_timesteps"] == total
    rows = (run / pc.PROGRESS_FILE).read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, updates + 4))


def test_run_directories_are_never_mixed_and_bad_starts_touch_nothing(tmp_path: Path) -> None:
    run = tmp_path / "run"
    rc, err = _quiet_main([*TINY_ARGV, "--total-timesteps", "128", "--out", str(run)])
    assert rc == 0, err
    first = {p.name: p.read_bytes() for p in run.iterdir()}
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for argv, message in (
        ([*TINY_ARGV, "--out", str(a_file)], "a file, not a directory"),
        ([*TINY_ARGV, "--out", str(run)], "already holds a run"),
        ([*TINY_ARGV, "--env-id", "SoftSoil/Nope-v1", "--overwrite", "--out", str(run)], "SoftSoil/Nope-v1"),
        ([*TINY_ARGV, "--env-kwargs", "tyre=1", "--out", str(tmp_path / "new")], "tyre"),
        (["--resume", "--out", str(run)], "has done 1 of its 1 updates"),
        (["--resume", "--seed", "3", "--out", str(run)], "--seed given"),
        (["--resume", "--out", str(tmp_path / "nothing")], "has no meta.json"),
    ):
        rc, err = _quiet_main(argv)
        _one_line(rc, err)
        assert message in err, (argv, err)
        assert {p.name: p.read_bytes() for p in run.iterdir()} == first
        assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "run"]
    rc, err = _quiet_main([*TINY_ARGV, "--total-timesteps", "256", "--seed", "2", "--overwrite", "--out", str(run)])
    assert rc == 0, err
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("run.old-")]
    assert len(aside) == 1 and {p.name: p.read_bytes() for p in aside[0].iterdir()} == first
    assert json.loads((run / pc.META_FILE).read_text())["args"]["seed"] == 2


def test_a_second_signal_stops_at_once_and_saves_the_last_completed_update(tmp_path: Path) -> None:
    """Two SIGTERMs right after the first update (from inside the progress line it prints): the second cuts the
    run short at once; what is saved is that first update's state, whole, and --resume continues from it."""

    class TwoSignals(io.StringIO):
        def write(self, text: str) -> int:
            if " steps  return " in text:
                os.kill(os.getpid(), signal.SIGTERM)
                os.kill(os.getpid(), signal.SIGTERM)
            return super().write(text)

    def unhandled(signum: int, frame: object) -> None:
        raise RuntimeError("SIGTERM reached the test's handler: ppo_cleanrl did not handle it")

    prior = signal.signal(signal.SIGTERM, unhandled)
    try:
        meta = pc.train(_tiny(5), tmp_path / "run", log=TwoSignals())
    finally:
        signal.signal(signal.SIGTERM, prior)
    assert meta["interrupted"] is True and meta["stopped_by"] == "SIGTERM"
    assert meta["iterations"] == 1 and meta["timesteps"] == 128
    assert len((tmp_path / "run" / pc.PROGRESS_FILE).read_text().splitlines()) == 2
    rc, err = _quiet_main(["--resume", "--out", str(tmp_path / "run")])
    assert rc == 0, err
    done = json.loads((tmp_path / "run" / pc.META_FILE).read_text())
    assert done["iterations"] == 2 and done["timesteps"] == 256 and done["interrupted"] is False
