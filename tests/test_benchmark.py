"""The benchmark and accuracy scripts run and report sane figures (speed itself is
reported by ``python -m softsoil_env.studies.benchmark``, never asserted by a timed test)."""

from __future__ import annotations

import json

import pytest

from softsoil_env.studies import accuracy, benchmark


def test_rates_are_positive_and_count_resets() -> None:
    single = benchmark.single_rate("SoftSoil/LAV8x8-v1", 0.5, time_limit=0.5)
    assert single["rate"] > 0.0 and single["resets"] >= 1 and 0.0 < single["reset_s"] < single["wall_s"]
    batched = benchmark.batched_rate("SoftSoil/LAV8x8-v1", 2, 0.5, time_limit=0.5)
    assert batched["rate"] > 0.0 and batched["resets"] >= 2 and 0.0 < batched["reset_s"] < batched["cpu_s"]


def test_worker_reports_memory(capsys: pytest.CaptureFixture[str]) -> None:
    assert benchmark.main(["--worker", json.dumps({"kind": "baseline"})]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["rss_mb"] > 10.0 and out["rate"] == 0.0


def test_step_cost_helper_runs_mid_course() -> None:
    us, speed = benchmark.step_cost_us(100.0, 5, 5, initial_speed=1.0)
    assert us > 0.0 and 0.5 < speed < 2.0


def test_relative_error() -> None:
    assert accuracy.relative_error(1.01, 1.0) == pytest.approx(0.01)
    assert accuracy.relative_error(0.5, 0.0) == 0.5
    with pytest.raises(ValueError, match="unknown worker"):
        benchmark._worker({"kind": "nope"})
