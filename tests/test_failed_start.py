"""A failed start changes nothing on disk; a reset that fails part-way saves what was trained.

The training envs are built and their first resets tried before the run directory is made, so a
bad ``env_kwargs`` or a terrain refused at reset leaves no half-made directory (and the next start
into the same ``--out`` is not refused as "already holds a run"); an env whose reset fails in the
middle of a run stops it with one line, the policy trained so far saved.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

import softsoil_env
from softsoil_env.params import ParameterError

SAND = "SoftSoil/LAV8x8-DrySand-v1"
FLAKY = "SoftSoilTest/FailingReset-v1"


class FailingReset(gym.Wrapper):  # type: ignore[type-arg]
    """The dry-sand env whose resets fail from the ``fail_at``-th on (a randomisation that draws a soil the
    vehicle cannot be settled on, part-way through a run)."""

    calls = 0

    def __init__(self, fail_at: int = 10**9, **kwargs: Any) -> None:
        super().__init__(gym.make(SAND, **kwargs))
        self.fail_at = fail_at

    def reset(self, **kwargs: Any) -> Any:
        FailingReset.calls += 1
        if FailingReset.calls >= self.fail_at:
            raise ParameterError("settling for 0.25 s left physical bounds (a soil that cannot carry the vehicle)")
        return self.env.reset(**kwargs)


if FLAKY not in gym.registry:
    gym.register(FLAKY, entry_point=FailingReset)


def _config(tmp_path: Path, env_id: str = SAND, steps: int = 64, **env_kwargs: Any) -> Path:
    hp = {"n_envs": 2, "n_timesteps": steps, "policy": "MlpPolicy", "normalize": True, "n_steps": 32,
          "batch_size": 32, "n_epochs": 1, "env_kwargs": {"time_limit": 1.0, **env_kwargs}}
    if env_id == softsoil_env.SINGLE_WHEEL_ID:
        hp["n_timesteps"] = 32
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({env_id: hp, "softsoil": {"eval_freq": 0, "checkpoint_freq": 0,
                                                             "vec_env": "dummy"}}))
    return path


def _main(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    from agents.training import train as tr

    rc = tr.main(argv)
    return rc, capsys.readouterr().err


@pytest.mark.parametrize(("env_id", "env_kwargs", "message"), [
    (SAND, {"settle_time": "0.25"}, "settle_time = '0.25': expected a number"),
    (softsoil_env.SINGLE_WHEEL_ID, {"terrain": "snow"}, "its reset with seed 1 fails (load 15.6 kN on 'snow'"),
])
def test_a_failed_start_creates_nothing_and_the_next_start_proceeds(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], env_id: str, env_kwargs: dict[str, Any],
        message: str) -> None:
    """A string where a number belongs; a soil the rig's wheel cannot be settled on (refused at reset)."""
    out = tmp_path / "run"
    cfg = _config(tmp_path, env_id, **env_kwargs)
    rc, err = _main(capsys, ["--config", str(cfg), "--out", str(out), "--no-progress"])
    assert rc == 2 and err.count("\n") == 1 and message in err, err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["cfg.yaml"]
    rc, err = _main(capsys, ["--config", str(_config(tmp_path)), "--out", str(out), "--no-progress"])
    assert rc == 0 and (out / "meta.json").is_file(), err


def test_a_reset_failing_part_way_saves_what_was_trained_and_stops_with_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The 2 training envs' first resets and the start's probes succeed; a later episode's reset fails."""
    FailingReset.calls = 0
    out = tmp_path / "run"
    cfg = _config(tmp_path, FLAKY, steps=10_000, fail_at=8)
    rc, err = _main(capsys, ["--config", str(cfg), "--out", str(out), "--no-progress"])
    lines = [ln for ln in err.splitlines() if ln.startswith("train: error:")]
    assert rc == 1 and len(lines) == 1 and "left physical bounds" in lines[0] and "saved" in lines[0], err
    meta = json.loads((out / "meta.json").read_text())
    assert meta["interrupted"] and meta["stopped_by"].startswith("error: ParameterError") and meta["timesteps"] > 0
    for f in ("model.zip", "vecnormalize.json", "resume_state.json"):
        assert (out / f).is_file(), f
    from agents.evaluation.evaluate import load_trained

    policy = load_trained(out, gym.make(SAND))  # what was trained loads as a policy
    assert np.isfinite(policy.act(gym.make(SAND).observation_space.sample(), {})).all()
