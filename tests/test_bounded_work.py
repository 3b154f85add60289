"""Every run a tool accepts is bounded in time and memory, or refused with the limit named; the
first stop signal of a long run stops it within seconds, keeping what completed."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import softsoil_env  # noqa: F401
from softsoil_env.envs import spec
from softsoil_env.params import ParameterError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"course_length": 1e8}, r"course_length = 100000000\.0: expected > 0 and <= 10000 m \(its soil memory"),
    ({"time_limit": 1e9}, r"time_limit = 1000000000\.0: expected > 0 and <= 600 s"),
    ({"settle_time": 1e4}, r"settle_time = 10000\.0: expected 0\.\.10 s"),
    ({"mixed_terrains": ["dry_sand", "lean_clay"], "segment_length": (0.001, 0.002)},
     r"segment_length = \(0\.001, 0\.002\): expected a \(min, max\) pair of numbers with 1 <= min"),
    ({"mixed_terrains": ["dry_sand", "lean_clay"], "segment_length": (1.0, 2.0), "course_length": 5000.0},
     r"expected at most 2000 segments"),
    ({"course": [("dry_sand", 1e7)]}, r"course\[0\] length = 10000000\.0: expected > 0 and <= 10000 m"),
])
def test_unbounded_env_work_is_refused_with_the_limit_named(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        gym.make("SoftSoil/LAV8x8-v1", **kwargs)


def test_the_longest_accepted_course_resets_within_its_memory_bound() -> None:
    env = gym.make("SoftSoil/LAV8x8-v1", course_length=spec.MAX_COURSE_LENGTH).unwrapped
    env.reset(seed=0)
    memory = env._batch.storage.memory
    assert memory.nbytes < 3e6 * spec.MAX_COURSE_LENGTH / 1000.0  # 2.2 MB per km and env, as documented


def _tool(module: str, *argv: str) -> tuple[int, str]:
    p = subprocess.run([sys.executable, "-m", module, *argv], cwd=ROOT, capture_output=True, text=True, timeout=300)
    return p.returncode, p.stderr


@pytest.mark.parametrize(("module", "argv", "match"), [
    ("agents.studies.paper_study", ["--duration", "1e9"], "--duration 1000000000.0: expected 4.05..600 s"),
    ("agents.studies.paper_study", ["--profile", "constant:1e9"], "asks 1e+09 N m of a wheel"),
    ("agents.studies.paper_study", ["--gvw-klb", "100"], "--gvw-klb 100.0: expected 16..40 klb"),
    ("agents.studies.paper_study", ["--course-length", "1e6"],
     "--course-length 1000000.0: expected > 0 and <= 10000 m"),
    ("agents.studies.single_wheel", ["--terrain", "dry_sand", "--load-kn", "30"],
     "--load-kn = 30.0: expected 1..20 kN"),
    ("agents.evaluation.evaluate", ["--policy", "constant", "--env-kwargs", "course_length=1e8"],
     "course_length = 100000000.0"),
])
def test_tools_refuse_unbounded_or_unsound_runs_in_one_line(tmp_path: Path, module: str, argv: list[str],
                                                           match: str) -> None:
    rc, err = _tool(module, *argv, "--out", str(tmp_path / "out"))
    assert rc == 2 and err.count("\n") == 1 and match in err, err
    assert not (tmp_path / "out").exists()


def _wait_for(stream: Any, text: str, timeout: float = 120.0) -> str:
    """What ``stream`` (a subprocess's pipe) says until it has said ``text`` (read a character at a time: a
    progress bar writes no newline)."""
    seen = ""
    deadline = time.monotonic() + timeout
    while text not in seen:
        c = stream.read(1)
        assert c and time.monotonic() < deadline, seen
        seen += c
    return seen


def test_the_first_sigterm_stops_a_long_paper_study_run_within_seconds(tmp_path: Path) -> None:
    """Six 600-s runs at a 1-ms step take minutes of wall time; SIGTERM abandons the one under way within
    one control step and writes the runs completed before it."""
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "agents.studies.paper_study", "--duration", "600",
                          "--physics-dt", "0.001", "--out", str(out)],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = _wait_for(p.stderr, "paper_study:")  # the progress bar: the runs under way, the stop signals taken
    time.sleep(2.0)
    assert p.poll() is None, seen
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    err = seen + err
    assert time.monotonic() - t0 < 5.0 and p.returncode == 128 + signal.SIGTERM, err
    done = "before a run completed: nothing written" in err and not out.exists()
    some = "runs completed, written below" in err and (out / "paper_study.csv").is_file()
    assert done or some, err


def test_the_first_sigterm_stops_the_robustness_run_within_seconds_with_the_totals_so_far() -> None:
    p = subprocess.Popen([sys.executable, "-m", "softsoil_env.studies.robustness", "--steps", "100000000", "--only",
                          "terrain dry_sand"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = _wait_for(p.stdout, "case ")  # the table's header: the stop signals taken
    time.sleep(2.0)
    assert p.poll() is None, seen
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    out = seen + out
    assert time.monotonic() - t0 < 5.0 and p.returncode == 0, out + err
    assert "stopped by SIGTERM in case 1 of 2" in out and out.splitlines()[-2].startswith("total"), out
