"""One writer per run directory: two trainings into one ``--out`` at once, one is refused.

The lock (:func:`agents.common.folder_lock`) is taken before anything is written and released
on every exit path, the process dying included.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SAND = "SoftSoil/LAV8x8-DrySand-v1"


def _config(tmp_path: Path, steps: int) -> Path:
    hp = {"n_envs": 2, "n_timesteps": steps, "policy": "MlpPolicy", "n_steps": 32, "batch_size": 32,
          "n_epochs": 1, "env_kwargs": {"time_limit": 2.0}}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({SAND: hp, "softsoil": {"eval_freq": 0, "checkpoint_freq": 64}}))
    return path


def _train(cfg: Path, out: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "agents.training.train", "--config", str(cfg), "--out", str(out),
                             "--no-progress"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_trainings_started_into_one_out_at_once_one_is_refused_with_one_line(tmp_path: Path) -> None:
    cfg, out = _config(tmp_path, 256), tmp_path / "run"
    a, b = _train(cfg, out), _train(cfg, out)
    results = [(p.wait(timeout=600), *p.communicate()) for p in (a, b)]
    codes = sorted(r[0] for r in results)
    assert codes == [0, 2], results
    refused = next(r for r in results if r[0] == 2)
    assert refused[2].count("\n") == 1 and "another run is writing to it" in refused[2], refused[2]
    assert len(list((out / "monitor").iterdir())) == 1  # one run's monitor file, not two interleaved


def test_the_lock_is_released_on_every_exit_path(tmp_path: Path) -> None:
    from agents.common import AgentError, FolderBusy, folder_lock

    out = tmp_path / "run"
    with folder_lock(out), pytest.raises(FolderBusy, match=r"another run is writing to it \(pid \d+\)"), \
            folder_lock(out):
        pass
    with pytest.raises(AgentError, match="boom"), folder_lock(out):  # an exception releases it
        raise AgentError("boom")
    with folder_lock(out):  # free again
        pass
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.endswith(".lock")]
    # a holder killed with SIGKILL cannot clean up: the OS releases its lock
    code = (f"from pathlib import Path; from agents.common import folder_lock\n"
            f"with folder_lock(Path({str(out)!r})):\n    print('held', flush=True)\n    import time; time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    with pytest.raises(FolderBusy, match=f"pid {holder.pid}"), folder_lock(out):
        pass
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait(timeout=30)
    deadline = time.monotonic() + 10
    while True:
        try:
            with folder_lock(out):
                break
        except FolderBusy:
            assert time.monotonic() < deadline
            time.sleep(0.1)


def test_a_refused_second_run_leaves_the_first_runs_directory_untouched(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from agents.common import folder_lock
    from agents.training import train as tr

    cfg, out = _config(tmp_path, 64), tmp_path / "run"
    with folder_lock(out):  # the first run holds it (before it has written anything)
        rc = tr.main(["--config", str(cfg), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "another run is writing to it" in err and not out.exists(), err
