"""The mobility metrics of agents.evaluation.metrics: hand-computed values on scripted infos, and a real
run."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents.common import make_env
from agents.controllers.baselines import make_baseline
from agents.evaluation import evaluate as ev
from agents.evaluation import metrics
from softsoil_env.config import klb_to_kg
from softsoil_env.params import G

SAND = "SoftSoil/LAV8x8-DrySand-v1"


class ScriptedEnv(gym.Env[Any, Any]):
    """Replays a list of step infos (after the reset info); terminates or truncates on the last."""

    def __init__(self, reset_info: dict[str, Any], infos: list[dict[str, Any]], terminated: bool = False) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (43,))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (8,))
        self.reward_params = SimpleNamespace(slip_threshold=0.2, stuck_time=3.0, stuck_distance=0.1)
        self.sim_params = SimpleNamespace(control_dt=0.05)
        self.reset_info, self.infos, self.terminated = reset_info, infos, terminated
        self.n = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, dict[str, Any]]:
        self.n = 0
        return np.zeros(43, np.float32), dict(self.reset_info)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        info = self.infos[self.n]
        self.n += 1
        last = self.n == len(self.infos)
        return np.zeros(43, np.float32), 1.0, last and self.terminated, last and not self.terminated, info


class Zero:
    name = "zero"

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Any, info: Any) -> Any:
        return np.zeros(8, np.float32)


def _info(t: float, x: float, v: float, dp_per_wheel: float, energy: float, **extra: Any) -> dict[str, Any]:
    return {"time_s": t, "position_m": x, "speed_mps": v, "slip": np.full(8, 0.1), "gvw_klb": 28.0,
            "drawbar_pull_N": np.full(8, dp_per_wheel), "drive_energy_J": energy, "immobilised": False,
            "reached_goal": False, "pitched_over": False, "left_course": False, "out_of_bounds": False, **extra}


def test_mobility_metrics_on_a_scripted_episode() -> None:
    """Three steps of 0.05 s: every metric computed by hand."""
    start = _info(0.0, 0.0, 0.0, 0.0, 0.0, terrain="dry_sand")
    steps = [_info(0.05, 0.1, 2.0, 1000.0, 5_000.0, tow_force_N=4000.0),
             _info(0.10, 0.2, 4.0, 500.0, 10_000.0, tow_force_N=2000.0),
             _info(0.15, 0.4, 6.0, -250.0, 20_000.0)]  # tow_force_N absent on this step: no tow work
    e = metrics.run_episode(ScriptedEnv(start, steps), Zero(), 0, "zero")
    weight = klb_to_kg(28.0) * G  # 124.55 kN
    assert e.dp_over_w == pytest.approx((8000.0 + 4000.0 - 2000.0) / 3 / weight)
    drawbar_work = (8000.0 * 2.0 + 4000.0 * 4.0 - 2000.0 * 6.0) * 0.05  # 1000 J
    assert e.tractive_efficiency == pytest.approx(drawbar_work / 20_000.0)  # 0.05
    assert e.drawbar_work_J == pytest.approx((4000.0 * 2.0 + 2000.0 * 4.0) * 0.05)  # 800 J
    assert e.energy_per_m_J == pytest.approx(20_000.0 / 0.4)
    assert e.excess_slip_time_s == 0.0 and not e.immobilised and not e.reached_goal
    assert e.end_reason == "time_limit" and e.go  # 0.4 m in the last (whole) 0.15 s
    row = e.row()
    assert list(row) == list(metrics.EPISODE_COLUMNS) and list(row)[-4:] == ["dp_over_w", "tractive_efficiency",
                                                                             "drawbar_work_J", "go"]


def test_tractive_efficiency_is_zero_without_drive_energy_and_go_needs_motion() -> None:
    start = _info(0.0, 0.0, 0.0, 0.0, 0.0)
    still = [_info(0.05 * (k + 1), 0.001 * k, 0.0, -100.0, 0.5) for k in range(80)]  # 4 s, 8 cm, 0.5 J
    e = metrics.run_episode(ScriptedEnv(start, still), Zero(), 0, "zero")
    assert e.tractive_efficiency == 0.0 and e.drawbar_work_J == 0.0 and math.isnan(e.energy_per_m_J)
    assert e.end_reason == "time_limit" and not e.go  # under 0.1 m in the last 3 s: not moving


@pytest.mark.parametrize(("flag", "go"), [("reached_goal", True), ("immobilised", False), ("pitched_over", False),
                                          ("left_course", False), ("out_of_bounds", False)])
def test_go_no_go_by_end_flag(flag: str, go: bool) -> None:
    steps = [_info(0.05, 1.0, 20.0, 0.0, 100.0), _info(0.10, 2.0, 20.0, 0.0, 200.0, **{flag: True})]
    e = metrics.run_episode(ScriptedEnv(_info(0.0, 0.0, 20.0, 0.0, 0.0), steps, terminated=True), Zero(), 0, "z")
    assert e.end_reason == flag and e.go is go and e.reached_goal is (flag == "reached_goal")


def test_is_go_looks_at_the_last_stuck_time_only() -> None:
    t = np.arange(0.0, 10.01, 0.5)
    x = np.where(t < 5.0, t, 5.0)  # drove 5 m, then stopped for the last 5 s
    assert not metrics.is_go("time_limit", t, x, 3.0, 0.1)
    assert metrics.is_go("time_limit", t, x, 6.0, 0.1)  # a longer window sees it move
    assert not metrics.is_go("terminated", t, t, 3.0, 0.1) and metrics.is_go("reached_goal", t, x, 3.0, 0.1)


def test_summary_appends_the_mobility_columns() -> None:
    old = metrics.SUMMARY_COLUMNS[:metrics.SUMMARY_COLUMNS.index("end_reasons") + 1]
    assert old[-4:] == ("excess_slip_episodes", "immobilised_rate", "reached_goal_rate", "end_reasons")
    assert metrics.SUMMARY_COLUMNS[len(old):] == ("dp_over_w_mean", "dp_over_w_std", "tractive_efficiency_mean",
                                                  "tractive_efficiency_std", "drawbar_work_J_mean",
                                                  "drawbar_work_J_std", "go_rate")
    assert metrics.EPISODE_COLUMNS.index("start_terrain") == 14


def test_mobility_metrics_of_a_real_run_are_physical(tmp_path: Path) -> None:
    """3 s of slip control and of full torque on dry sand: truncated while moving, so go."""
    episodes = ev.evaluate(["slip_control", "constant"], SAND, episodes=1, env_kwargs={"time_limit": 3.0},
                           progress=False)
    for e in episodes:
        assert e.end_reason == "time_limit" and e.go and e.distance_m > 1.0
        assert np.isfinite([e.dp_over_w, e.tractive_efficiency, e.drawbar_work_J]).all()
        assert 0.0 <= e.tractive_efficiency <= 1.0 and 0.0 < e.dp_over_w < 2.0
        assert e.drawbar_work_J == 0.0  # no towed load on this task
    ev.write_outputs(episodes, tmp_path, SAND, 1, ev.DEFAULT_SEED, plots=False)
    with open(tmp_path / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["go_rate"]) for r in rows] == [1.0, 1.0]
    table = (tmp_path / "summary.md").read_text()
    for head in ("DP/W [-]", "tractive efficiency [-]", "drawbar work [kJ]", "| go |"):
        assert head in table


def test_drawbar_pull_sums_the_wheels_of_the_env() -> None:
    """DP/W of one real step equals the info's drawbar pull over the weight (no hidden scaling)."""
    env = make_env(SAND, {"time_limit": 0.05})
    e = metrics.run_episode(env, make_baseline("constant", env), 3, "constant")
    _, info = env.reset(seed=3)
    _, _, _, _, info = env.step(np.ones(8, np.float32))
    assert e.dp_over_w == pytest.approx(np.sum(info["drawbar_pull_N"]) / (klb_to_kg(info["gvw_klb"]) * G))
    env.close()
