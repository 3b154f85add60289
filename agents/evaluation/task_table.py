"""Every baseline on every traction-limited task: ``python -m agents.evaluation.task_table --out DIR``.

The tasks: the hill start on the dry-sand grade (``SoftSoil/LAV8x8-SandSlope-v1``),
the towed sled (``SoftSoil/LAV8x8-Tow-v1``), the mixed evaluation course
(``SoftSoil/LAV8x8-MixedEval-v1``) and the randomised soils (``SoftSoil/LAV8x8-Randomised-v1``),
each at its fixed default tire pressure and with inflation control
(``inflation_control=True``: the torque baselines hold the starting pressure,
``inflation_schedule`` sets it). Each baseline runs the same unseen seeded
episodes (seed ``S + k``, ``S`` = 10000 by default: training uses seeds below 9000) with
:func:`agents.evaluation.metrics.run_episode`; the table gives, per task and baseline, the success
rate (the goal reached: the crest, the course's end), the go rate, the immobilised rate,
distance, DP/W, tractive efficiency, energy per metre, time in excess slip and drawbar
work (mean ± std over the episodes; :mod:`agents.evaluation.evaluate` defines each). Writes
``task_table.md`` and ``task_table.csv`` in ``DIR`` (atomically). Stopped by SIGINT or
SIGTERM, it finishes the episode under way, writes the rows completed so far (the table
says it was interrupted) and exits with 128 + the signal's number.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from softsoil_env.cli import ToolParser

from ..cli import add_episodes, add_out, add_seed
from ..common import (
    AgentError,
    GracefulStop,
    StopFlag,
    StopRequested,
    atomic_open,
    command_name,
    make_env,
    stop_exit_code,
)
from ..controllers.baselines import Policy, make_baseline
from ..reports import markdown_table, mean_std, write_csv
from .metrics import SUMMARY_COLUMNS, run_episode, summarise

if TYPE_CHECKING:
    import gymnasium as gym

#: (label, env id, env kwargs) of each task.
TASKS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("SandSlope", "SoftSoil/LAV8x8-SandSlope-v1", {}),
    # Starting at 138 kPa, the mud-sand-snow setting of TM 9-2320-364-10 (Table 2-7, front): a
    # vehicle that arrives on the sand at the manual's setting, with the emergency setting's
    # ~100 kPa below it. From dry sand's 100 kPa, the range's low end, inflation had nothing to
    # offer on the slope; from 200 kPa (this task's start at the former 5 kPa/s) the grade comes
    # before the published 0.7 kPa/s can lower the pressure (docs/tasks.md).
    ("SandSlope + inflation", "SoftSoil/LAV8x8-SandSlope-v1", {"inflation_control": True, "inflation_kpa": 138.0}),
    ("Tow", "SoftSoil/LAV8x8-Tow-v1", {}),
    ("Tow + inflation", "SoftSoil/LAV8x8-Tow-v1", {"inflation_control": True}),
    ("MixedEval", "SoftSoil/LAV8x8-MixedEval-v1", {}),
    ("MixedEval + inflation", "SoftSoil/LAV8x8-MixedEval-v1", {"inflation_control": True}),
    ("Randomised", "SoftSoil/LAV8x8-Randomised-v1", {}),
    ("Randomised + inflation", "SoftSoil/LAV8x8-Randomised-v1", {"inflation_control": True}),
)
#: The baselines (``inflation_schedule`` only where there are inflation actions).
BASELINES = ("stepped", "constant", "slip_control", "adaptive_slip", "inflation_schedule")
#: (summary key, header, scale, format) of the table's mean ± std columns.
COLUMNS = (("distance_m", "distance [m]", 1.0, ".1f"), ("dp_over_w", "DP/W [-]", 1.0, ".3f"),
           ("tractive_efficiency", "TE [-]", 1.0, ".2f"), ("energy_per_m_J", "energy [kJ/m]", 1e-3, ".1f"),
           ("excess_slip_time_s", "excess slip [s]", 1.0, ".1f"), ("drawbar_work_J", "drawbar work [MJ]", 1e-6, ".2f"))


#: Builds a row's policy for a task's env (``build(name, env, kwargs)``): the policy; a string, the
#: reason its row is "n/a" (its cells empty); or ``None``, no row at all.
PolicyBuilder = Callable[[str, "gym.Env[Any, Any]", Mapping[str, Any]], "Policy | str | None"]


def baseline_for(name: str, env: gym.Env[Any, Any], kwargs: Mapping[str, Any]) -> Policy | None:
    """The baseline ``name`` for a task's env; ``None`` for ``inflation_schedule`` without inflation actions."""
    if name == "inflation_schedule" and not kwargs.get("inflation_control"):
        return None
    return make_baseline(name, env)


def run_tasks(tasks: Sequence[tuple[str, str, dict[str, Any]]], policies: Sequence[str], episodes: int, seed: int,
              stop: StopFlag | None = None, build: PolicyBuilder = baseline_for) -> list[dict[str, Any]]:
    """The summary rows of every policy on every task (each with its ``task`` label and ``go_episodes``, the
    go flag of each episode in seed order as ``0``/``1``; an n/a row has ``na``, its reason), one printed
    as each is done; with ``stop``, only the rows completed before a stop signal (the episode under way
    finishes; a second signal, raised as :class:`~agents.common.StopRequested`, abandons it). A row is
    labelled with the policy's ``label`` attribute where it has one, else with its name in ``policies``."""
    rows: list[dict[str, Any]] = []
    try:
        _run_rows(rows, tasks, policies, episodes, seed, stop, build)
    except StopRequested:  # a second signal: stop at once, keep the rows completed
        pass
    return rows


def _run_rows(rows: list[dict[str, Any]], tasks: Sequence[tuple[str, str, dict[str, Any]]], policies: Sequence[str],
              episodes: int, seed: int, stop: StopFlag | None, build: PolicyBuilder) -> None:
    """:func:`run_tasks`'s loop, appending each row to ``rows`` as it is completed."""
    for label, env_id, kwargs in tasks:
        env = make_env(env_id, kwargs)
        try:
            for name in policies:
                policy = build(name, env, kwargs)
                if policy is None:
                    continue
                if isinstance(policy, str):
                    rows.append({"task": label, "policy": name, "episodes": 0, "na": policy})
                    print(f"done: {label} / {name}: {policy}", flush=True)
                    continue
                label_of = str(getattr(policy, "label", name))
                eps = []
                for k in range(episodes):
                    if stop is not None and stop.requested:
                        return
                    eps.append(run_episode(env, policy, seed + k, label_of, k))
                go = "".join(str(int(e.go)) for e in eps)
                rows.extend([{"task": label, **row, "go_episodes": go} for row in summarise(eps)])  # at once
                print(f"done: {label} / {label_of}", flush=True)
        finally:
            env.close()


def run(episodes: int, seed: int, stop: GracefulStop | None = None) -> list[dict[str, Any]]:
    """The summary rows of every baseline on every task (:func:`run_tasks`)."""
    return run_tasks(TASKS, BASELINES, episodes, seed, stop)


#: The headers of :func:`metric_cells`.
METRIC_HEAD = ("success", "go", "immobilised", *(h for _, h, _, _ in COLUMNS))


def metric_cells(row: Mapping[str, Any]) -> list[str]:
    """A summary row's rates and mean ± std cells (:data:`METRIC_HEAD`); ``n/a`` cells for an n/a row."""
    if "na" in row:
        return ["n/a"] * len(METRIC_HEAD)
    return [f"{row['reached_goal_rate']:.2f}", f"{row['go_rate']:.2f}", f"{row['immobilised_rate']:.2f}",
            *(mean_std(row[f"{k}_mean"], row[f"{k}_std"], sc, sp) for k, _, sc, sp in COLUMNS)]


def format_table(rows: list[dict[str, Any]], episodes: int, seed: int, interrupted: str | None = None) -> str:
    """The rows as a Markdown table, with the command that made it (and, if ``interrupted`` by a
    signal of that name, a line saying so)."""
    head = ["task", "policy", *METRIC_HEAD]
    cells = [[r["task"], f"`{r['policy']}`", *metric_cells(r)] for r in rows]
    lines = [f"`python -m agents.evaluation.task_table --episodes {episodes} --seed {seed} --out DIR`: "
             f"{episodes} episodes per row, seeds {seed}..{seed + episodes - 1}.", "",
             *markdown_table(head, cells)]
    if interrupted:
        lines += ["", interrupted_line(interrupted)]
    return "\n".join(lines) + "\n"


def interrupted_line(signal_name: str) -> str:
    """The line a table stopped by ``signal_name`` ends with."""
    return f"Interrupted by {signal_name}: only the rows above were completed."


def run_and_write(prog: str, out: Path, stem: str, columns: Sequence[str],
                  make_rows: Callable[[GracefulStop], list[dict[str, Any]]],
                  make_text: Callable[[list[dict[str, Any]], str | None], str]) -> int:
    """Run ``make_rows`` under SIGINT/SIGTERM handling and write ``DIR/<stem>.md`` (``make_text(rows,
    signal name or None)``) and ``DIR/<stem>.csv`` atomically; returns the exit code (0; 2 on an
    :class:`AgentError`; 128 + the signal's number when stopped, after the episode under way and the
    rows so far are written)."""
    t0 = time.time()
    with GracefulStop() as stop:
        try:
            with stop.polled():
                rows = make_rows(stop)
        except AgentError as err:
            print(f"{prog}: error: {err}", file=sys.stderr)
            return 2
        with stop.deferred():
            out.mkdir(parents=True, exist_ok=True)
            text = make_text(rows, stop.name)
            with atomic_open(out / f"{stem}.md") as f:
                f.write(text)
            write_csv(out / f"{stem}.csv", rows, columns)
    print(text)
    print(f"wrote: {out / f'{stem}.md'}, {out / f'{stem}.csv'}  (done in {time.time() - t0:.0f} s)")
    return stop_exit_code(stop.signum) if stop.requested else 0


def main(argv: list[str] | None = None) -> int:
    p = ToolParser(prog=command_name("evaluation.task_table"), description=__doc__.split("\n\n")[0])
    add_episodes(p, 20, "per baseline and task")
    add_seed(p)
    add_out(p)
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes {args.episodes}: expected >= 1")
    return run_and_write("task_table", args.out, "task_table", ("task", *SUMMARY_COLUMNS),
                         lambda stop: run(args.episodes, args.seed, stop),
                         lambda rows, sig: format_table(rows, args.episodes, args.seed, sig))


if __name__ == "__main__":
    sys.exit(main())
