"""The task table (``python -m agents.evaluation.task_table``): it runs every baseline on every task and writes
its table, with the rows a traction engineer would read it for."""

from __future__ import annotations

from pathlib import Path

from agents.evaluation import task_table


def test_task_table_runs_every_baseline_on_every_task(tmp_path: Path, monkeypatch) -> None:
    """One episode per row (the full table is docs/tasks.md's command): every task, every baseline
    (the schedule only with inflation actions); SandSlope separates full torque from slip control
    in success, Tow in drawbar work; the files are written."""
    monkeypatch.setattr(task_table, "TASKS", task_table.TASKS[:4])
    assert task_table.main(["--episodes", "1", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "task_table.md").read_text()
    rows = {(line.split("|")[1].strip(), line.split("|")[2].strip()): line.split("|")[3:] for line in
            text.splitlines() if line.startswith("| ") and "`" in line}
    assert len(rows) == 2 * 4 + 2 * 5
    assert float(rows[("SandSlope", "`constant`")][0]) == 0.0 and float(rows[("SandSlope", "`slip_control`")][0]) == 1.0
    work = {p: float(rows[("Tow", f"`{p}`")][-2].split("±")[0]) for p in ("constant", "slip_control")}
    assert work["slip_control"] > 50.0 * max(work["constant"], 0.01)
    assert (tmp_path / "task_table.csv").read_text().startswith("task,policy,")


def test_a_stopped_task_table_keeps_its_completed_rows(tmp_path: Path) -> None:
    """SIGTERM during the run: the rows done so far are written, the table says it was interrupted,
    and the exit code is 128 + 15."""
    import signal

    from helpers import signal_run

    log = tmp_path / "log.txt"
    rc = signal_run("agents.evaluation.task_table", ["--episodes", "3", "--out", str(tmp_path / "out")], log,
                    "a finished row", lambda: "done: " in log.read_text(), signal.SIGTERM)
    assert rc == 128 + signal.SIGTERM, log.read_text()
    text = (tmp_path / "out" / "task_table.md").read_text()
    assert "Interrupted by SIGTERM" in text and "| SandSlope | `stepped` |" in text


def test_a_second_signal_abandons_the_episode_under_way_and_keeps_the_rows_completed() -> None:
    """A :class:`~agents.common.StopRequested` raised inside an episode (what a second SIGINT/SIGTERM
    does) ends :func:`agents.evaluation.task_table.run_tasks` at once: the rows completed before it are returned,
    the row under way and every later one are not, and nothing propagates."""
    import signal
    from typing import Any

    from agents.common import StopRequested
    from agents.controllers.baselines import make_baseline

    class Interrupted:
        """Constant torque whose 5th step of its second episode receives the second signal."""

        def __init__(self, env: Any) -> None:
            self.inner, self.episode, self.steps = make_baseline("constant", env), -1, 0

        def reset(self, seed: int | None = None) -> None:
            self.episode, self.steps = self.episode + 1, 0
            self.inner.reset(seed)

        def act(self, obs: Any, info: Any) -> Any:
            self.steps += 1
            if self.episode == 1 and self.steps == 5:
                raise StopRequested(signal.SIGTERM)
            return self.inner.act(obs, info)

    def build(name: str, env: Any, kwargs: Any) -> Any:
        return Interrupted(env) if name == "interrupted" else make_baseline(name, env)

    tasks = [task_table.TASKS[0], task_table.TASKS[1]]
    rows = task_table.run_tasks(tasks, ["stepped", "interrupted", "slip_control"], 2, 10_000, build=build)
    assert [(r["task"], r["policy"]) for r in rows] == [(tasks[0][0], "stepped")]
    assert rows[0]["episodes"] == 2
