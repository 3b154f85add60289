"""agents.studies.vehicle_checks: the coast-down and top-speed table, and its bad input."""

from __future__ import annotations

import pytest

from agents.studies import vehicle_checks as vc
from softsoil_env.params import ModelParams


def test_dry_sand_resists_more_than_the_papers_model() -> None:
    """Dry sand, 28 klb: coast-down resistance 0.06-0.20 of the weight with every rear axle resisting,
    and a top speed under the road top speed; the paper's model resists less than half as much."""
    full = vc.run_checks("dry_sand", 28.0, ModelParams())
    paper = vc.run_checks("dry_sand", 28.0, ModelParams.paper())
    assert 0.06 <= full.resistance_ratio <= 0.20
    assert all(a > 50.0 for a in full.axle_resistance[1:])
    assert full.top_speed < vc.ROAD_TOP_SPEED and abs(full.top_speed_drift) < 0.1
    assert paper.resistance_ratio < 0.5 * full.resistance_ratio
    assert paper.top_speed > vc.ROAD_TOP_SPEED


def test_cli_prints_the_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert vc.main(["--terrain", "lean_clay"]) == 0
    out = capsys.readouterr().out
    assert "lean_clay" in out and "coast-down resistance / weight" in out


@pytest.mark.parametrize(("args", "needle"), [(["--gvw-klb", "nan"], "--gvw-klb = nan"),
                                              (["--terrain", "quicksand"], "quicksand"),
                                              (["--bogus"], "--bogus")])
def test_bad_input_is_one_line(args: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert vc.main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1 and err.startswith("vehicle_checks: error:")
