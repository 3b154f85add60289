"""The benchmark page, the README's headline and the model cards are generated from the committed CSVs."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from agents.evaluation import benchmark_page as bp
from agents.evaluation import policy_table as pt
from agents.evaluation.task_table import write_csv


def test_the_generated_pages_are_up_to_date() -> None:
    """docs/benchmark.md, the README's headline block and every shipped policy's README.md are what the
    generator makes of docs/data/*.csv (regenerate with python -m agents.evaluation.benchmark_page)."""
    assert bp.main(["--check"]) == 0


def _row(task: str, policy: str, goal: float, distance: float) -> dict[str, object]:
    row: dict[str, object] = {c: 0.0 for c in pt.SUMMARY_COLUMNS}
    row.update(task=task, policy=policy, episodes=4, reached_goal_rate=goal, distance_m_mean=distance,
               go_rate=goal, go_episodes="1010", energy_per_m_J_mean=1000.0, end_reasons="time_limit: 4",
               excess_slip_episodes=0)
    return row


def test_rows_read_back_from_csvs_score_as_the_rows_themselves(tmp_path: Path) -> None:
    """Two CSVs of one task set (baselines in one, a policy in the other) read as one table give the scores
    that annotating all the rows at once gives: the policy's score is against the baselines of the other file."""
    base = [_row("SandSlope", "constant", 0.25, 30.0), _row("SandSlope", "slip_control", 0.5, 50.0),
            _row("MixedEval", "constant", 0.0, 400.0), _row("MixedEval", "slip_control", 0.0, 500.0)]
    mine = [_row("SandSlope", "generalist", 0.75, 55.0), _row("MixedEval", "generalist", 0.0, 450.0)]
    write_csv(tmp_path / "a.csv", pt.annotate(base, ["constant", "slip_control"]), pt.COLUMNS)
    write_csv(tmp_path / "b.csv", pt.annotate(mine, []), pt.COLUMNS)
    rows, episodes = bp.load_table(["a.csv", "b.csv", "missing.csv"], tmp_path)
    assert episodes == 4
    score = {(r["task"], r["policy"]): r["normalised_score"] for r in rows}
    assert score[("SandSlope", "generalist")] == pytest.approx(1.5)  # 0.75 over the best baseline's 0.5
    assert score[("MixedEval", "generalist")] == pytest.approx(0.9)  # no baseline succeeds: 450 m over 500 m
    assert score[("SandSlope", "constant")] == pytest.approx(0.5)
    assert [r["task"] for r in rows] == ["SandSlope"] * 3 + ["MixedEval"] * 3
    summary = {(r["policy"], r["group"]): r for r in pt.score_summary(rows)}
    g = summary[("generalist", "all tasks")]
    assert g["mean"] == pytest.approx(1.2) and g["worst"] == pytest.approx(0.9) and g["worst_task"] == "MixedEval"
    assert math.isnan(pt.normalised_score(rows[0], []))
    with pytest.raises(FileNotFoundError):
        bp.load_table(["missing.csv"], tmp_path)


def test_the_headline_block_is_replaced_and_nothing_else(tmp_path: Path) -> None:
    base = [_row("SandSlope", "constant", 0.25, 30.0), _row("SandSlope", "slip_control", 0.5, 50.0),
            _row("SandSlope", "generalist", 0.5, 55.0)]
    rows = pt.annotate(base, ["constant", "slip_control"])
    readme = "# title\n\n<!-- headline -->\nold text\n<!-- /headline -->\n\n## Read on\n"
    new = bp.headline(rows, readme)
    assert new.startswith("# title\n\n<!-- headline -->\n") and new.endswith("<!-- /headline -->\n\n## Read on\n")
    assert "old text" not in new and "| `generalist` | 1.00 / 1.00 | - |" in new
    assert "| `constant` | 0.50 / 0.50 | - |" in new
