"""The paper's full-vehicle study (agents.studies.paper_study): files, trends, bad input, physics-step halving."""

from __future__ import annotations

import contextlib
import csv
import io
import re
from pathlib import Path

import numpy as np
import pytest

from agents.studies.paper_study import COLUMNS, CSV_NAME, FIGURES, NPZ_NAME, main
from softsoil_env import config
from softsoil_env.params import SimulationParams
from softsoil_env.physics.terrain import Course
from softsoil_env.studies.profiles import profile_from_spec
from softsoil_env.studies.study import run_profile

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _read(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def sand_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """Dry sand at 24 and 32 klb, the full 40-s stepped-torque run (the trends need the held T_max)."""
    out = tmp_path_factory.mktemp("paper_study")
    rc, stdout, stderr = _main(["--out", str(out), "--terrain", "dry_sand", "--gvw-klb", "24", "32"])
    assert rc == 0, stderr
    return out, stdout


def _rows(out: Path) -> dict[float, dict[str, float]]:
    _, rows = _read(out / CSV_NAME)
    return {float(r["gvw_klb"]): {c: float(r[c]) for c in COLUMNS if c != "terrain"} for r in rows}


def test_csv_columns_rows_finite(sand_study: tuple[Path, str]) -> None:
    out, _ = sand_study
    header, rows = _read(out / CSV_NAME)
    assert header == list(COLUMNS)
    assert len(rows) == 2
    assert [r["terrain"] for r in rows] == ["dry_sand", "dry_sand"]
    assert [float(r["gvw_klb"]) for r in rows] == [24.0, 32.0]
    for r in rows:
        assert np.all(np.isfinite([float(r[c]) for c in COLUMNS if c != "terrain"]))
        assert float(r["mean_depth_m"]) > 0.0 and float(r["mean_tire_deflection_m"]) > 0.0
        assert float(r["speed_at_40s_mps"]) > 0.0


def test_figures_and_traces_written(sand_study: tuple[Path, str]) -> None:
    out, stdout = sand_study
    for name in FIGURES:
        png = out / name
        assert png.is_file() and png.stat().st_size > 10_000, name
        assert png.read_bytes()[:8] == PNG_MAGIC, name
        assert str(png) in stdout
    with np.load(out / NPZ_NAME) as runs:
        assert runs["dry_sand__32klb__drawbar_pull"].shape[1] == 8
        assert runs["dry_sand__24klb__time"][-1] == pytest.approx(40.0)
    assert "dry_sand" in stdout and "GVW [klb]" in stdout  # the printed table


def test_heavier_is_slower_and_sinks_deeper_on_sand(sand_study: tuple[Path, str]) -> None:
    rows = _rows(sand_study[0])
    light, heavy = rows[24.0], rows[32.0]
    assert heavy["speed_at_40s_mps"] < light["speed_at_40s_mps"]
    assert heavy["dp_over_gvw"] < light["dp_over_gvw"]
    assert heavy["mean_depth_m"] > light["mean_depth_m"]
    assert heavy["mean_tire_deflection_m"] > light["mean_tire_deflection_m"]


def test_short_duration_shifts_the_window(tmp_path: Path) -> None:
    rc, _, stderr = _main(["--out", str(tmp_path), "--terrain", "lean_clay", "--gvw-klb", "28",
                           "--duration", "12", "--profile", "constant:0.5x"])
    assert rc == 0, stderr
    assert "averaging over 4-12 s" in stderr  # the 12-s window (28-40 s) moved to the run's end (after settling)
    _, rows = _read(tmp_path / CSV_NAME)
    assert len(rows) == 1 and float(rows[0]["speed_at_40s_mps"]) > 0.0
    assert all((tmp_path / name).is_file() for name in FIGURES)


@pytest.mark.parametrize(("args", "named"), [
    (["--terrain", "mud"], "'mud'"),
    (["--profile", "bogus"], "'bogus'"),
    (["--profile", "constant:abc"], "'abc'"),
    (["--gvw-klb", "0"], "--gvw-klb 0"),
    (["--gvw-klb", "-5"], "--gvw-klb -5"),
    (["--gvw-klb", "24", "nan"], "--gvw-klb nan"),
    (["--duration", "3"], "--duration 3"),
    (["--physics-dt", "0.003"], "--physics-dt 0.003"),
    (["--scenario", "nope"], "'nope'"),
])
def test_bad_arguments_exit_2(tmp_path: Path, args: list[str], named: str) -> None:
    out = tmp_path / "out"
    rc, _, stderr = _main(["--out", str(out), *args])
    assert rc == 2
    assert named in stderr
    assert stderr.startswith("paper_study: error: ") and stderr.count("\n") == 1  # one line
    assert "Traceback" not in stderr
    assert not out.exists()  # nothing written before the inputs are checked


def test_halving_the_physics_step() -> None:
    """The 40-s stepped run on dry sand at 28 klb hardly moves when the physics step halves."""
    sc = config.load_scenario("paper_stepped")
    veh = config.load_vehicle(gvw_klb=28)
    course = Course.uniform(config.load_terrain("dry_sand"), 800.0)
    profile = profile_from_spec("stepped", veh.gross_mass, "dry_sand", sc)
    dist = []
    for dt in (0.005, 0.0025):
        tr = run_profile(veh, course, profile, sc.duration, settle_time=sc.settle_time,
                         params=SimulationParams(physics_dt=dt, control_dt=0.05))
        dist.append(float(tr.position[-1] - tr.position[0]))
    assert dist[1] > 100.0  # it did drive off
    assert abs(dist[0] - dist[1]) / dist[1] < 0.02


def test_an_out_that_cannot_be_written_is_refused_before_any_run(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, _, stderr = _main(["--out", str(blocker / "out")])
    assert rc == 2 and "--out" in stderr and stderr.count("\n") == 1, stderr


def test_a_stopped_study_writes_the_runs_it_completed(tmp_path: Path) -> None:
    """SIGTERM during the study: the run under way finishes, the CSV and figures hold the runs completed so
    far, and the exit code is 128 + 15."""
    import signal

    from helpers import signal_run

    log, out = tmp_path / "log.txt", tmp_path / "out"
    weights = [str(g) for g in range(20, 36)]  # 32 runs of 40 s: a stop lands well before the end
    rc = signal_run("agents.studies.paper_study", ["--out", str(out), "--gvw-klb", *weights], log, "a finished run",
                    lambda: re.search(r"\b[1-9]\d*/32\b", log.read_text()) is not None, signal.SIGTERM)
    text = log.read_text()
    assert rc == 128 + signal.SIGTERM, text
    rows = (out / CSV_NAME).read_text().strip().splitlines()
    assert 1 <= len(rows) - 1 < 32
    assert f"interrupted by SIGTERM: {len(rows) - 1} of 32 runs completed" in text
