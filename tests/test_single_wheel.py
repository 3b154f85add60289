"""The single-wheel test rig (agents.studies.single_wheel): files, curve shapes, multi-pass, spin test, bad input.

The rig's physics properties (slip-sinkage, DP and efficiency against slip, the spin
test's dig-in) are checked in ``test_soil_tire_extensions.py``, the single-wheel env in
``test_single_wheel_env.py``; here, what the CLI writes.
"""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.studies import single_wheel
from agents.studies.single_wheel import PASS_COLUMNS, SPIN_COLUMNS, SWEEP_COLUMNS, main

REPO = Path(__file__).resolve().parents[1]
LOAD_KN = "15.6"


def _read(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


@pytest.fixture(scope="module", params=["dry_sand", "lean_clay"])
def sweep(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    out = tmp_path_factory.mktemp(request.param)
    assert main(["--terrain", request.param, "--load-kn", LOAD_KN, "--out", str(out)]) == 0
    return request.param, out


def test_sweep_csv_columns_and_rows(sweep: tuple[str, Path]) -> None:
    _, out = sweep
    header, rows = _read(out / "single_wheel.csv")
    assert header == list(SWEEP_COLUMNS)
    slip = np.array([float(r["slip"]) for r in rows])
    assert len(rows) == 131  # -0.3 .. 1.0 in steps of 0.01
    assert slip[0] == pytest.approx(-0.3) and slip[-1] == pytest.approx(1.0)
    assert np.all(np.diff(slip) > 0) and 0.0 in slip
    assert {r["mode"] for r in rows} <= {"rigid", "elastic"}
    assert {r["steady"] for r in rows} <= {"true", "false"}
    for r in rows:
        values = [float(r[c]) for c in SWEEP_COLUMNS if c not in ("mode", "steady")]
        assert np.all(np.isfinite(values))
        assert float(r["sinkage_m"]) >= 0.0 and float(r["tire_deflection_m"]) >= 0.0 and float(r["dig_m"]) >= 0.0
        # Both slips describe the same state: 1 - i_r = (1 - i) r_e / r, with r_e <= r.
        assert float(r["slip_unloaded"]) >= float(r["slip"]) - 1e-12


def test_sweep_curve_shapes(sweep: tuple[str, Path]) -> None:
    _, out = sweep
    _, rows = _read(out / "single_wheel.csv")
    col = {c: np.array([float(r[c]) for r in rows]) for c in SWEEP_COLUMNS if c not in ("mode", "steady")}
    slip, dp = col["slip"], col["drawbar_pull_N"]
    k0 = int(np.nonzero(slip == 0.0)[0][0])
    # Zero slip: no thrust, DP = -(compaction + bulldozing) <= 0.
    assert col["thrust_N"][k0] == pytest.approx(0.0, abs=1e-9)
    assert dp[k0] == pytest.approx(-col["rolling_resistance_N"][k0] - col["bulldozing_N"][k0], rel=1e-12, abs=1e-9)
    assert dp[k0] <= 0.0
    # DP rises with slip up to a peak past 10 % slip, then falls as the wheel digs in; braking
    # gives negative thrust.
    pos = slip >= 0.0
    peak = int(np.flatnonzero(pos)[np.argmax(dp[pos])])
    assert slip[peak] > 0.1 and np.all(np.diff(dp[k0:peak + 1]) > 0.0)
    assert dp[-1] < dp[peak]
    assert np.all(col["thrust_N"][slip < 0.0] < 0.0)
    # Efficiency: DP V / (T w) = DP (1 - i) r_e / T, 0 at slip 1.
    assert col["tractive_efficiency"][-1] == 0.0 and np.all(col["tractive_efficiency"] <= 1.0)


def test_sweep_png(sweep: tuple[str, Path]) -> None:
    _, out = sweep
    png = out / "single_wheel.png"
    assert png.is_file() and png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sand_resists_rolling(tmp_path: Path) -> None:
    assert main(["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--out", str(tmp_path), "--slip-step", "0.1"]) == 0
    _, rows = _read(tmp_path / "single_wheel.csv")
    zero = next(r for r in rows if float(r["slip"]) == 0.0)
    assert float(zero["drawbar_pull_N"]) < 0.0  # a free-rolling wheel on sand needs a push
    assert zero["mode"] == "elastic" and float(zero["tire_deflection_m"]) > 0.0  # 100 kPa: the tire flattens


def test_passes_on_dry_sand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--out", str(tmp_path), "--passes", "3",
               "--slip-step", "0.1"])
    assert rc == 0
    header, rows = _read(tmp_path / "single_wheel_passes.csv")
    assert header == list(PASS_COLUMNS)
    assert [int(r["pass"]) for r in rows] == [1, 2, 3]
    sinkage = [float(r["sinkage_m"]) for r in rows]
    resistance = [float(r["rolling_resistance_N"]) + float(r["bulldozing_N"]) for r in rows]
    rut = [float(r["rut_depth_m"]) for r in rows]
    assert sinkage[0] > sinkage[1] > sinkage[2] > 0.0
    assert resistance[0] > resistance[1] > resistance[2] > 0.0  # lossy reloading: the ruts still resist
    assert rut[0] < rut[1] < rut[2]  # each reloading pass sinks a plastic increment
    printed = capsys.readouterr().out
    assert "pass" in printed and "sinkage [mm]" in printed
    assert "peak DP/W" in printed and "zero slip" in printed


def test_one_pass_writes_no_pass_table(tmp_path: Path) -> None:
    assert main(["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--out", str(tmp_path), "--slip-step", "0.1"]) == 0
    assert not (tmp_path / "single_wheel_passes.csv").exists()
    _, rows = _read(tmp_path / "single_wheel.csv")
    assert [float(r["slip"]) for r in rows] == pytest.approx(np.round(np.arange(-0.3, 1.0001, 0.1), 10))
    assert not (tmp_path / "spin_test.csv").exists()


def test_slip_grid_contains_zero() -> None:
    grid = single_wheel.slip_grid(0.07)
    assert 0.0 in grid and grid.min() >= -0.3 - 1e-12 and grid.max() <= 1.0 + 1e-12


def test_spin_test_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--out", str(tmp_path), "--slip-step", "0.1",
               "--spin-test", "--spin-rad-s", "3", "6"])
    assert rc == 0
    header, rows = _read(tmp_path / "spin_test.csv")
    assert header == list(SPIN_COLUMNS)
    assert {float(r["spin_rad_s"]) for r in rows} == {3.0, 6.0}
    for spin in (3.0, 6.0):
        t = np.array([float(r["time_s"]) for r in rows if float(r["spin_rad_s"]) == spin])
        depth = np.array([float(r["depth_m"]) for r in rows if float(r["spin_rad_s"]) == spin])
        assert t[0] == 0.0 and np.all(np.diff(t) > 0.0) and np.all(np.diff(depth) > 0.0)
    png = tmp_path / "spin_test.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "spin test" in printed and "axle depth reached" in printed


def test_paper_model_option(tmp_path: Path) -> None:
    """``--paper-model``: no dig, no bulldozing (the reference paper's model)."""
    assert main(["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--out", str(tmp_path), "--slip-step", "0.1",
                 "--paper-model"]) == 0
    _, rows = _read(tmp_path / "single_wheel.csv")
    assert all(float(r["bulldozing_N"]) == 0.0 and float(r["dig_m"]) == 0.0 for r in rows)


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--terrain", "no_such_soil", "--load-kn", LOAD_KN], "no_such_soil"),
        (["--terrain", "dry_sand", "--load-kn", "0"], "--load-kn = 0"),
        (["--terrain", "dry_sand", "--load-kn", "-1"], "--load-kn = -1"),
        (["--terrain", "dry_sand", "--load-kn", "nan"], "--load-kn = nan"),
        (["--terrain", "dry_sand", "--load-kn", "1000"], "--load-kn = 1000.0: expected 1..20 kN"),  # the env's range
        (["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--inflation-kpa", "0"], "--inflation-kpa = 0"),
        (["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--passes", "0"], "--passes = 0"),
        (["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--tire", "no_such_tire"], "no_such_tire"),
        (["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--slip-step", "0"], "--slip-step = 0"),
        (["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--spin-test", "--spin-rad-s", "-2"], "--spin-rad-s = -2"),
        (["--terrain", "dry_sand", "--load-kn", LOAD_KN, "--spin-test", "--spin-time", "0"], "--spin-time = 0"),
    ],
)
def test_bad_input_exit_code_2(args: list[str], named: str, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    rc = main([*args, "--out", str(tmp_path / "out")])
    assert rc == 2
    err = capsys.readouterr().err
    assert named in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "single_wheel.csv").exists()


def test_module_entry_point(tmp_path: Path) -> None:
    out = tmp_path / "tmp"
    proc = subprocess.run([sys.executable, "-m", "agents.studies.single_wheel", "--terrain", "lean_clay",
                           "--load-kn", LOAD_KN, "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "peak DP/W" in proc.stdout and "lean_clay" in proc.stdout
    assert (out / "single_wheel.csv").is_file() and (out / "single_wheel.png").stat().st_size > 0


def test_all_terrains(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from softsoil_env import config

    # 4 kN: a load every shipped terrain carries (heavy clay and snow cannot carry 15.6 kN).
    assert main(["--terrain", "all", "--load-kn", "4", "--out", str(tmp_path), "--slip-step", "0.1"]) == 0
    for name in config.list_presets("terrains"):
        assert (tmp_path / name / "single_wheel.csv").is_file()
        assert (tmp_path / name / "single_wheel.png").is_file()
    assert "terrains done" in capsys.readouterr().out
