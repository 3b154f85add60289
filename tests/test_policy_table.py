"""The policy benchmark (``python -m agents.evaluation.policy_table``): its aggregate score, the
held-out tasks and their ranges, the held-pressure adapter, and a tiny run of the command."""

from __future__ import annotations

import math
import signal
from pathlib import Path

import numpy as np
import pytest

from agents.common import make_env
from agents.evaluation import policy_table as pt
from agents.evaluation.evaluate import load_trained
from softsoil_env.config import load_randomisation
from softsoil_env.params import Randomisation

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "policies"
"""SB3 policies trained on the -v0 ids, kept as fixtures of the adapters (not shipped)."""
SAND_POLICY = str(FIXTURES / "ppo_dry_sand")


def _row(success: float, go: float, distance: float, energy: float, policy: str = "p") -> dict[str, object]:
    return {"policy": policy, "reached_goal_rate": success, "go_rate": go, "distance_m_mean": distance,
            "energy_per_m_J_mean": energy}


def test_the_score_orders_success_then_go_then_distance_then_energy() -> None:
    """Success beats any distance; go decides between equal success; then distance; then less energy
    per metre; an undefined energy (NaN: the vehicle did not move) ranks below any defined one;
    equal keys share a rank and the next one skips."""
    rows = [_row(0.0, 1.0, 900.0, 10e3),    # goes far, never succeeds
            _row(0.5, 0.5, 30.0, 50e3),     # succeeds half the time: first
            _row(0.0, 1.0, 900.0, 12e3),    # as the first, more energy
            _row(0.0, 0.9, 950.0, 1e3),     # further, cheaper, but stuck once: below both go-always rows
            _row(0.0, 0.0, 0.0, math.nan),  # dug in at the start
            _row(0.0, 0.0, 0.0, 5e3),       # the same distance with energy defined: above it
            _row(0.0, 1.0, 900.0, 10e3)]    # a tie with the first
    assert pt.ranks(rows) == [2, 1, 4, 5, 7, 6, 2]
    assert pt.score_key(_row(0.0, 0.0, math.nan, math.nan)) < pt.score_key(_row(0.0, 0.0, -5.0, math.nan))


def test_the_best_baseline_is_marked_and_the_trained_rows_compared_seed_by_seed() -> None:
    """The best-ranked baseline (the first among equals) is marked; a trained row is 'beats' only with a
    strictly better key, and counts the seeds where it is no-go and the best baseline go."""
    rows = [{**_row(0.0, 0.5, 300.0, 10e3, "slip_control"), "task": "T", "go_episodes": "1100"},
            {**_row(0.0, 0.5, 300.0, 10e3, "adaptive_slip"), "task": "T", "go_episodes": "0011"},
            {**_row(0.0, 0.5, 300.0, 9e3, "ppo_x"), "task": "T", "go_episodes": "0110"},
            {**_row(0.0, 0.5, 300.0, 10e3, "ppo_y"), "task": "T", "go_episodes": "1100"},
            {"policy": "ppo_z", "task": "T", "episodes": 0, "na": pt.NA_SPACES}]
    out = {r["policy"]: r for r in pt.annotate(rows, baselines=("slip_control", "adaptive_slip"))}
    assert out["slip_control"]["vs_best_baseline"] == "best baseline" and "vs_best_baseline" not in out["adaptive_slip"]
    assert out["ppo_x"]["vs_best_baseline"] == "beats" and out["ppo_x"]["no_go_where_best_goes"] == 1
    assert out["ppo_y"]["vs_best_baseline"] == "below" and out["ppo_y"]["no_go_where_best_goes"] == 0
    assert "rank" not in out["ppo_z"] and out["ppo_x"]["rank"] == 1 and out["slip_control"]["rank"] == 2


def test_the_inflation_policy_is_compared_with_itself_at_fixed_pressure() -> None:
    """against_fixed_pressure: per task, beats / ties / below its own (fixed pressure) rows by the score."""
    fm = pt.FIXED_MARK
    keys = {"A": ((0.5, 0.5, 40.0), (0.0, 0.0, 1.0)), "B": ((0.0, 1.0, 500.0), (0.0, 1.0, 500.0)),
            "C": ((0.0, 1.0, 200.0), (0.0, 1.0, 300.0))}
    rows = [{**_row(*k, 9e3, name), "task": task} for task, pair in keys.items()
            for name, k in zip(("ppo_i", "ppo_i" + fm), pair)]
    rows.append({**_row(0.0, 1.0, 200.0, 9e3, "slip_control"), "task": "C"})
    (line,) = pt.against_fixed_pressure(rows)
    assert line.startswith("`ppo_i` against itself at fixed pressure")
    assert "beats on 1 (A)" in line and "ties on 1 (B)" in line and "below on 1 (C)" in line


class _Full:
    """A stand-in for a policy trained with inflation control: full torque, every pressure action +1."""

    name = "full"

    def __init__(self, n: int) -> None:
        self.n = n

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: object, info: object) -> np.ndarray:
        return np.ones(self.n, np.float32)


def test_fixed_pressure_holds_the_starting_pressure_and_passes_the_torques() -> None:
    from agents.controllers.baselines import EnvSpec

    env = make_env("SoftSoil/LAV8x8-SandSlope-v1", {"inflation_control": True, "inflation_kpa": 200.0})
    es = EnvSpec.from_env(env)
    fixed = pt.FixedPressure(_Full(env.action_space.shape[0]), es)
    obs, info = env.reset(seed=0)
    fixed.reset(0)
    for _ in range(20):
        a = fixed.act(obs, info)
        obs, _, _, _, info = env.step(a)
    assert np.all(a[:es.n_actions] == 1.0)
    assert info["inflation_Pa"] == pytest.approx(np.full(8, 200e3), rel=1e-8)  # float32 actions: within 1 mPa
    assert fixed.label == "full" + pt.FIXED_MARK
    # a policy trained without inflation control has no fixed-pressure twin (its held-pressure row is that)
    assert pt.fixed_pressure_for(SAND_POLICY, env) is None
    assert pt.fixed_pressure_for(SAND_POLICY, make_env("SoftSoil/LAV8x8-SandSlope-v1", {})) is None


def test_the_heldout_randomisation_lies_outside_the_training_ranges() -> None:
    """Every range of heldout.yaml reaches beyond default.yaml's (none inside it), and all but
    k_phi's are disjoint from it (at most touching at an end)."""
    train, held = load_randomisation("default"), load_randomisation("heldout")

    def ranges(rz: Randomisation) -> dict[str, tuple[float, float]]:
        return {**{k: (d.low, d.high) for k, d in rz.soil}, "gvw_klb": rz.gvw_klb, "grade": rz.grade,
                "segment_length": rz.segment_length, "soils": rz.soils}

    a, b = ranges(train), ranges(held)
    assert a.keys() == b.keys()
    for key in a:
        (lo, hi), (hlo, hhi) = a[key], b[key]
        assert hlo < lo or hhi > hi, f"{key}: held-out {(hlo, hhi)} inside training {(lo, hi)}"
        if key not in ("k_phi", "grade"):
            assert hlo >= hi or hhi <= lo, f"{key}: held-out {(hlo, hhi)} overlaps training {(lo, hi)}"


@pytest.mark.parametrize("label", [label for label, _, kw in pt.HELDOUT_TASKS if not kw.get("inflation_control")])
def test_every_heldout_task_settles_with_the_hull_clear(label: str) -> None:
    """Five of the benchmark's resets of each held-out task: the hull carried clear of the soil, the
    wheels less than 0.3 m deep (0.48 m is on the belly)."""
    _, env_id, kwargs = next(t for t in pt.HELDOUT_TASKS if t[0] == label)
    env = make_env(env_id, kwargs)
    try:
        for seed in range(10000, 10005):
            _, info = env.reset(seed=seed)
            assert float(info["belly_load_N"]) == 0.0, (label, seed)
            assert float(np.max(info["depth_m"])) < 0.3, (label, seed, info["depth_m"])
    finally:
        env.close()


def test_snow_is_left_out_because_it_cannot_carry_the_vehicle() -> None:
    """The excluded soil: at the env's lightest weight and lowest pressure the LAV rests on its hull."""
    assert [name for name, _ in pt.EXCLUDED] == ["Snow"]
    env = make_env("SoftSoil/LAV8x8-v1", {"terrain": "snow", "gvw_klb": 16.0, "inflation_kpa": 60.0})
    try:
        _, info = env.reset(seed=10000)
        assert float(info["belly_load_N"]) > 10e3 and float(np.max(info["depth_m"])) > 0.45
    finally:
        env.close()


def test_the_held_pressure_adapter_is_exact() -> None:
    """A 43-observation policy on SandSlope with inflation control, through the adapter, sees bit for bit
    the observation it sees on SandSlope without it, gives the same torques, and holds its pressure."""
    plain = make_env("SoftSoil/LAV8x8-SandSlope-v1", {})
    infl = make_env("SoftSoil/LAV8x8-SandSlope-v1", {"inflation_control": True})
    try:
        ref = load_trained(Path(SAND_POLICY), plain, SAND_POLICY)
        adapted = pt.trained_for(SAND_POLICY, infl)
        assert isinstance(adapted, pt.HeldPressureAdapter) and adapted.label == SAND_POLICY + " (held pressure)"
        assert pt.trained_for(SAND_POLICY, plain) is not None
        o1, i1 = plain.reset(seed=10000)
        o2, i2 = infl.reset(seed=10000)
        p0 = np.array(i2["inflation_Pa"])
        ref.reset(10000)
        adapted.reset(10000)
        keep = pt.pressure_blind_index()
        assert keep.shape == o1.shape and o2.shape == (o1.size + 8,)
        for _ in range(100):
            assert np.array_equal(o1, o2[keep])
            a1, a2 = ref.act(o1, i1), adapted.act(o2, i2)
            assert a2.shape == (12,) and np.array_equal(a1, a2[:8])
            o1, _, end1, _, i1 = plain.step(a1)
            o2, _, end2, _, i2 = infl.step(a2)
            assert end1 == end2
            if end1:
                break
        np.testing.assert_allclose(i2["inflation_Pa"], p0, rtol=1e-9)
    finally:
        plain.close()
        infl.close()


def _table_rows(text: str) -> dict[tuple[str, str], list[str]]:
    return {(c[1].strip(), c[3].strip()): [x.strip() for x in c] for c in
            (line.split("|") for line in text.splitlines() if line.startswith("| ") and "`" in line)
            if len(c) > 10}


def test_a_tiny_policy_table(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """2 episodes of a baseline pair and a trained policy (a directory here: the name resolves from the
    working directory) on a task with inflation control (the adapter), a held-out soil (marked) and a
    per-axle task (the 8-action policy's row n/a, not dropped)."""
    monkeypatch.chdir(FIXTURES)
    per_axle = ("SandSlope per axle", "SoftSoil/LAV8x8-SandSlope-v1", {"action_mode": "per_axle", "time_limit": 5.0})
    monkeypatch.setitem(pt.TASK_SETS, "benchmark", ((*pt.ALL_TASKS, per_axle), 10000))
    rc = pt.main(["--episodes", "2", "--tasks", "SandSlope + inflation", "HeavyClay 16 klb 60 kPa",
                  "SandSlope per axle", "--baselines", "inflation_schedule", "slip_control", "--shipped",
                  "--policy", "ppo_dry_sand", "--out", str(tmp_path)])
    assert rc == 0
    text = (tmp_path / "policy_table.md").read_text()
    rows = _table_rows(text)
    assert len(rows) == 7  # the schedule only where there are inflation actions
    held = {task for (task, _), cells in rows.items() if cells[2] == "**held-out**"}
    assert held == {"HeavyClay 16 klb 60 kPa"}
    sand = {p: cells for (task, p), cells in rows.items() if task == "SandSlope + inflation"}
    # from 138 kPa the schedule deflates and climbs (seeds 10000-1); slip control holding 138 kPa digs in
    assert sand["`inflation_schedule`"][4] == "1" and sand["`inflation_schedule`"][-2] == "**best baseline**"
    assert float(sand["`inflation_schedule`"][5]) > float(sand["`slip_control`"][5])  # success decides
    assert "`ppo_dry_sand (held pressure)`" in sand
    assert rows[("SandSlope per axle", "`ppo_dry_sand`")][-2] == pt.NA_SPACES
    assert rows[("SandSlope per axle", "`ppo_dry_sand`")][5] == "n/a"
    clay = {p: cells for (task, p), cells in rows.items() if task.startswith("HeavyClay")}
    assert clay["`ppo_dry_sand`"][-2].startswith(("**beats**", "below"))
    assert "Not a task: Snow" in text and "--episodes 2" in text
    csv = (tmp_path / "policy_table.csv").read_text().splitlines()
    assert csv[0].startswith("task,held_out,policy,") and len(csv) == 8


@pytest.mark.parametrize("repeat", [1, 2], ids=["one signal", "two signals"])
def test_a_stopped_policy_table_keeps_its_completed_rows(tmp_path: Path, repeat: int) -> None:
    """SIGTERM during the run: the rows done so far are written, the table says it was interrupted,
    and the exit code is 128 + 15. A second SIGTERM 10 ms after the first (inside the next row's first
    episode: slip control's Tow episodes take ~0.3 s here) abandons the episode under way but still
    writes the rows completed, without a traceback."""
    from helpers import signal_run

    log = tmp_path / "log.txt"
    argv = ["--episodes", "3", "--tasks", "Tow", "--baselines", "stepped", "slip_control",
            "--shipped", "--policy", SAND_POLICY, "--out", str(tmp_path / "out")]
    rc = signal_run("agents.evaluation.policy_table", argv, log, "a finished row", lambda: "done: " in log.read_text(),
                    signal.SIGTERM, repeat=repeat)
    # -15: the second signal came after the files were written, when the default handler was back
    assert rc == 128 + signal.SIGTERM or (repeat == 2 and rc == -signal.SIGTERM), log.read_text()
    assert "Traceback" not in log.read_text()
    text = (tmp_path / "out" / "policy_table.md").read_text()
    assert "Interrupted by SIGTERM" in text and "| Tow |  | `stepped` |" in text


def test_jobs_give_the_same_table_as_one_process(tmp_path: Path) -> None:
    """``--jobs 2`` (the tasks in two spawned workers) writes the CSV of one process byte for byte, a
    trained policy's rows included; ``--jobs 0`` is a usage error naming it."""
    argv = ["--episodes", "2", "--tasks", "SandSlope", "Tow", "--baselines", "constant", "slip_control",
            "--shipped", "--policy", str(FIXTURES / "ppo_generalist_drive")]
    assert pt.main([*argv, "--out", str(tmp_path / "one")]) == 0
    assert pt.main([*argv, "--jobs", "2", "--out", str(tmp_path / "two")]) == 0
    one = (tmp_path / "one" / "policy_table.csv").read_bytes()
    assert one == (tmp_path / "two" / "policy_table.csv").read_bytes()
    assert len(one.splitlines()) == 1 + 2 * 3
    with pytest.raises(SystemExit):
        pt.main([*argv, "--jobs", "0", "--out", str(tmp_path / "zero")])
    assert not (tmp_path / "zero").exists()


@pytest.mark.parametrize("repeat", [1, 2], ids=["one signal", "two signals"])
def test_a_stopped_parallel_policy_table_keeps_its_completed_rows(tmp_path: Path, repeat: int) -> None:
    """SIGTERM to the parent of two workers: each finishes its episode, the rows completed are written
    with the interruption line, and the exit code is 128 + 15. A second SIGTERM right after the first
    kills the workers at once: the rows of the tasks they had completed (maybe none) are still written,
    without a traceback, and no worker is left behind."""
    from helpers import signal_run

    log = tmp_path / "log.txt"
    argv = ["--episodes", "4", "--tasks", "SandSlope", "Tow", "MixedEval", "--baselines", "stepped", "slip_control",
            "--shipped", "--jobs", "2", "--out", str(tmp_path / "out")]
    rc = signal_run("agents.evaluation.policy_table", argv, log, "a finished row", lambda: "done: " in log.read_text(),
                    signal.SIGTERM, repeat=repeat)
    # -15: the second signal came after the files were written, when the default handler was back
    assert rc == 128 + signal.SIGTERM or (repeat == 2 and rc == -signal.SIGTERM), log.read_text()
    assert "Traceback" not in log.read_text()
    text = (tmp_path / "out" / "policy_table.md").read_text()
    assert "Interrupted by SIGTERM" in text
    rows = _table_rows(text)
    assert (1 if repeat == 1 else 0) <= len(rows) < 3 * 2


def test_bad_input_is_refused_before_any_episode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown task or baseline is a usage error naming it; an unknown trained policy exits 2 with its name."""
    with pytest.raises(SystemExit):
        pt.main(["--tasks", "Moon", "--out", str(tmp_path)])
    assert "Moon" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        pt.main(["--baselines", "bang_bang", "--out", str(tmp_path)])
    assert "bang_bang" in capsys.readouterr().err
    assert pt.main(["--shipped", "ppo_nowhere", "--out", str(tmp_path / "x")]) == 2
    assert "ppo_nowhere" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_a_vehicle_pressure_policy_on_a_per_axle_task_is_exact() -> None:
    """AxlesFromVehicle: a policy trained with one pressure for the vehicle (a fixture) on the per-axle
    env drives the episode it drives on the vehicle-mode env, bit for bit; so does its fixed-pressure twin."""
    from agents.evaluation.evaluate import resolve_policy
    from agents.evaluation.metrics import run_episode

    kw = {"inflation_control": True, "time_limit": 6.0}
    axles = make_env("SoftSoil/LAV8x8-Randomised-v1", kw)
    vehicle = make_env("SoftSoil/LAV8x8-Randomised-v1", {**kw, "inflation_mode": "vehicle"})
    vehicle_policy = str(FIXTURES / "ppo_generalist_inflation")
    adapted = pt.trained_for(vehicle_policy, axles)
    assert isinstance(adapted, pt.AxlesFromVehicle) and axles.action_space.shape == (12,)
    a = run_episode(axles, adapted, 10_003, "a")
    b = run_episode(vehicle, resolve_policy(vehicle_policy, vehicle), 10_003, "b")
    assert a.distance_m == b.distance_m and a.energy_per_m_J == b.energy_per_m_J and a.distance_m > 1.0
    assert isinstance(pt.fixed_pressure_for(vehicle_policy, axles), pt.FixedPressure)


def test_env_kwargs_reach_every_task_and_a_bad_one_is_refused_first(tmp_path: Path) -> None:
    """``--env-kwargs inflation_rate_kpa_s=5`` (a faster CTIS than the default, published 0.7 kPa/s)
    reaches the task's env: the schedule, which deflates and inflates faster, goes farther on the mixed
    course than at the default, which still goes farther than full torque at the held pressure, whose row
    does not change; the command beside the table carries it. A value the env refuses is a usage error
    naming the task, before any episode and with nothing written."""
    import csv

    argv = ["--episodes", "1", "--tasks", "MixedEval + inflation", "--baselines", "constant",
            "inflation_schedule", "--shipped"]

    def distances(out: Path) -> dict[str, float]:
        with open(out / "policy_table.csv", newline="") as fh:
            return {r["policy"]: float(r["distance_m_mean"]) for r in csv.DictReader(fh)}

    assert pt.main([*argv, "--out", str(tmp_path / "default")]) == 0
    assert pt.main([*argv, "--env-kwargs", "inflation_rate_kpa_s=5", "--out", str(tmp_path / "fast")]) == 0
    slow, fast = distances(tmp_path / "default"), distances(tmp_path / "fast")
    assert slow["constant"] == fast["constant"]
    assert fast["inflation_schedule"] > slow["inflation_schedule"] > 1.05 * slow["constant"]
    assert "--env-kwargs inflation_rate_kpa_s=5" in (tmp_path / "fast" / "policy_table.md").read_text()
    with pytest.raises(SystemExit):
        pt.main([*argv, "--env-kwargs", "inflation_rate_kpa_s=-1", "--out", str(tmp_path / "bad")])
    assert not (tmp_path / "bad").exists()


def test_parallel_tasks_end_their_pool_without_terminate(monkeypatch: pytest.MonkeyPatch) -> None:
    """The normal end of ``--jobs`` closes and joins its pool: ``Pool.terminate`` (whose SIGTERM the workers
    ignore by design) once left a worker waiting on the task queue's lock and the parent's join hung.
    The rows are those of one process."""
    import multiprocessing.pool

    calls: list[str] = []
    real = multiprocessing.pool.Pool.terminate

    def spy(self: multiprocessing.pool.Pool) -> None:
        calls.append("terminate")
        real(self)

    monkeypatch.setattr(multiprocessing.pool.Pool, "terminate", spy)
    tasks = [t for t in pt.ALL_TASKS if t[0] in ("SandSlope", "Tow")]
    rows = pt.run_parallel(tasks, ["stepped"], [], 1, 10_000, jobs=2)
    assert calls == []
    one = pt.run_tasks(tasks, ["stepped"], 1, 10_000)
    assert [(r["task"], r["distance_m_mean"]) for r in rows] == [(r["task"], r["distance_m_mean"]) for r in one]


def test_the_range_task_set_is_off_the_benchmark_and_spread_over_the_range() -> None:
    """Tasks off the benchmark: none of its env arguments, every family, other weights and grades, each with
    and without inflation control, on seeds neither training nor the benchmark uses."""
    tasks, seed = pt.TASK_SETS["range"]
    bench = {(env_id, tuple(sorted(map(str, kw.items())))) for _, env_id, kw in pt.ALL_TASKS}
    assert all((env_id, tuple(sorted(map(str, kw.items())))) not in bench for _, env_id, kw in tasks)
    assert {env_id for _, env_id, _ in tasks} >= {f"SoftSoil/LAV8x8-{f}v1" for f in
                                                  ("", "Tow-", "SandSlope-", "Mixed-", "Randomised-")}
    weights = {kw.get("gvw_klb") for _, _, kw in tasks} - {None}
    assert min(weights) <= 20.0 and max(weights) >= 38.0
    assert sum(bool(kw.get("inflation_control")) for _, _, kw in tasks) * 2 == len(tasks)
    assert seed >= 70000 and seed != pt.TASK_SETS["benchmark"][1]
    for _, env_id, kw in tasks:  # every one is an env the package accepts
        pt.make_env(env_id, kw).close()
