"""Episode metrics of the LAV envs: one policy over one seeded episode, and the summary over episodes.

:func:`run_episode` drives a policy through one episode and returns an
:class:`Episode`: its metrics (SI units; what each means is in :mod:`agents.evaluation.evaluate`'s
docstring) and its time trace. :func:`summarise` reduces the episodes of each policy to
the mean and sample standard deviation of each of :data:`METRICS` and
:data:`MOBILITY_METRICS` and the rates of the end flags and of *go*. The column names
of both tables are :data:`EPISODE_COLUMNS` and :data:`SUMMARY_COLUMNS`;
:mod:`agents.reports` writes them, :mod:`agents.evaluation.evaluate` orchestrates.

The mobility metrics come after the original columns in both tables, so
that outputs written before them keep their columns and order: :data:`MOBILITY_METRICS`
(DP/W, tractive efficiency, drawbar work) and the go / no-go flag (:func:`is_go`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from softsoil_env.config import klb_to_kg
from softsoil_env.params import G

from ..common import AgentError, terrain_name

if TYPE_CHECKING:
    import gymnasium as gym

    from ..controllers.baselines import Policy

MIN_DISTANCE_FOR_ENERGY = 0.1
"""Below this distance [m] energy per metre is not defined (left empty)."""
MIN_ENERGY_FOR_EFFICIENCY = 1.0
"""Below this drive energy [J] the episode's tractive efficiency is reported as 0."""
GO_END_REASONS = ("reached_goal", "time_limit")
"""End reasons that can count as *go* (:func:`is_go`)."""

EPISODE_COLUMNS = ("policy", "episode", "seed", "end_reason", "duration_s", "distance_m", "mean_speed_mps",
                   "mean_abs_slip", "excess_slip_time_s", "energy_per_m_J", "immobilised", "reached_goal",
                   "episode_return", "gvw_klb", "start_terrain", "dp_over_w", "tractive_efficiency", "drawbar_work_J",
                   "go")
METRICS: tuple[tuple[str, str, float, str], ...] = (
    ("distance_m", "distance [m]", 1.0, ".1f"),
    ("mean_speed_mps", "mean speed [m/s]", 1.0, ".2f"),
    ("mean_abs_slip", "mean abs. slip [%]", 100.0, ".2f"),
    ("excess_slip_time_s", "excess-slip time [s]", 1.0, ".2f"),
    ("energy_per_m_J", "energy per metre [kJ/m]", 1e-3, ".2f"),
    ("duration_s", "episode length [s]", 1.0, ".1f"),
)
"""(column, table header, scale for the table, format)."""
MOBILITY_METRICS: tuple[tuple[str, str, float, str], ...] = (
    ("dp_over_w", "DP/W [-]", 1.0, ".3f"),
    ("tractive_efficiency", "tractive efficiency [-]", 1.0, ".3f"),
    ("drawbar_work_J", "drawbar work [kJ]", 1e-3, ".2f"),
)
"""The mobility metrics, as :data:`METRICS`; their summary columns follow the original ones."""
SUMMARY_COLUMNS = ("policy", "episodes", *(f"{m}_{s}" for m, *_ in METRICS for s in ("mean", "std")),
                   "excess_slip_episodes", "immobilised_rate", "reached_goal_rate", "end_reasons",
                   *(f"{m}_{s}" for m, *_ in MOBILITY_METRICS for s in ("mean", "std")), "go_rate")
END_FLAGS = ("reached_goal", "immobilised", "pitched_over", "left_course", "out_of_bounds")
"""The info flags that name why an episode terminated, in the order they are looked up."""

FloatArray = npt.NDArray[np.float64]


@dataclass
class Episode:
    """One policy over one seeded episode: the metrics (see :mod:`agents.evaluation.evaluate`) and its time trace."""

    policy: str
    episode: int
    seed: int
    end_reason: str
    duration_s: float
    distance_m: float
    mean_speed_mps: float
    mean_abs_slip: float
    excess_slip_time_s: float
    energy_per_m_J: float
    immobilised: bool
    reached_goal: bool
    episode_return: float
    gvw_klb: float
    start_terrain: str
    dp_over_w: float = math.nan
    """Mean over the control steps of the net drawbar pull (sum over wheels) over the weight [-]."""
    tractive_efficiency: float = math.nan
    """Drawbar work of the wheels over the drive energy [-] (0 below :data:`MIN_ENERGY_FOR_EFFICIENCY`)."""
    drawbar_work_J: float = 0.0
    """Work against the towed load, ``sum(tow_force_N * speed_mps * dt)`` [J]; 0 without ``tow_force_N``."""
    go: bool = False
    """Go / no-go (:func:`is_go`)."""
    time_s: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    speed_mps: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    trace_mean_abs_slip: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    trace_position_m: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    trace_max_depth_m: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    """Deepest wheel's lowest point below the original surface [m], per step."""
    trace_belly_load_N: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)

    def row(self) -> dict[str, Any]:
        """The CSV row (:data:`EPISODE_COLUMNS`); NaN written empty."""
        d = asdict(self)
        return {k: ("" if isinstance(d[k], float) and math.isnan(d[k]) else d[k]) for k in EPISODE_COLUMNS}


def is_go(end_reason: str, time_s: Sequence[float], position_m: Sequence[float], window_s: float,
          min_distance_m: float) -> bool:
    """Go / no-go of an episode: *go* when it ended at its goal, or at the time limit while still moving.

    Still moving: the first axle advanced at least ``min_distance_m`` [m] over the last
    ``window_s`` [s] of the episode (the whole episode if shorter). These are the env's
    own immobilisation distance and time (``stuck_distance``, ``stuck_time``), whose flag
    only ends an episode after ``stuck_min_time``; an episode that ends on any other flag
    (``immobilised``, ``pitched_over``, ``left_course``, ``out_of_bounds``) is *no-go*.
    """
    if end_reason == "reached_goal":
        return True
    if end_reason != "time_limit" or not len(time_s):
        return False
    t, x = np.asarray(time_s, dtype=np.float64), np.asarray(position_m, dtype=np.float64)
    first = int(np.searchsorted(t, t[-1] - window_s, side="right")) - 1
    return bool(x[-1] - x[max(first, 0)] >= min_distance_m)


def _weight_N(info: Mapping[str, Any], gvw_klb: float) -> float:
    return klb_to_kg(float(info.get("gvw_klb", gvw_klb))) * G


def run_episode(env: gym.Env[Any, Any], policy: Policy, seed: int, label: str, episode: int = 0) -> Episode:
    """Run ``policy`` for one episode of ``env`` reset with ``seed``.

    Raises:
        AgentError: the policy returned an action of the wrong shape or a non-finite one.
    """
    base = env.unwrapped
    reward_params: Any = base.reward_params  # type: ignore[attr-defined]
    threshold = float(reward_params.slip_threshold)
    dt = float(base.sim_params.control_dt)  # type: ignore[attr-defined]
    obs, info = env.reset(seed=seed)
    policy.reset(seed)
    names = tuple(getattr(base, "terrain_names", ()))
    start_terrain = terrain_name(names, info, label) if "terrain_id" in info else ""
    gvw = float(info.get("gvw_klb", math.nan))
    t, v, s = [float(info["time_s"])], [float(info["speed_mps"])], [float(np.mean(np.abs(info["slip"])))]
    x, depth = [float(info["position_m"])], [float(np.max(info.get("depth_m", 0.0)))]
    belly = [float(info.get("belly_load_N", 0.0))]
    slip_sum, n_steps, excess_steps, ret = 0.0, 0, 0, 0.0
    dp_w_sum, wheel_work, tow_work = 0.0, 0.0, 0.0
    end_reason = "time_limit"
    while True:
        action = np.asarray(policy.act(obs, info), dtype=np.float32)
        if action.shape != env.action_space.shape or not np.all(np.isfinite(action)):
            raise AgentError(f"policy {label!r}: action {action!r}: expected {env.action_space.shape} finite values")
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        abs_slip = np.abs(np.asarray(info["slip"], dtype=np.float64))
        slip_sum += float(np.mean(abs_slip))
        excess_steps += int(np.any(abs_slip > threshold))
        n_steps += 1
        t.append(float(info["time_s"]))
        v.append(float(info["speed_mps"]))
        s.append(float(np.mean(abs_slip)))
        x.append(float(info["position_m"]))
        depth.append(float(np.max(info.get("depth_m", 0.0))))
        belly.append(float(info.get("belly_load_N", 0.0)))
        step_dt = t[-1] - t[-2]
        pull = float(np.sum(info["drawbar_pull_N"]))
        dp_w_sum += pull / _weight_N(info, gvw)
        wheel_work += pull * v[-1] * step_dt
        tow_work += float(info.get("tow_force_N", 0.0)) * v[-1] * step_dt
        if terminated or truncated:
            if terminated:
                end_reason = next((k for k in END_FLAGS if info.get(k)), "terminated")
            break
    distance, duration = float(info["position_m"]), float(info["time_s"])
    energy = float(info["drive_energy_J"])
    go = is_go(end_reason, t, x, float(reward_params.stuck_time), float(reward_params.stuck_distance))
    return Episode(policy=label, episode=episode, seed=seed, end_reason=end_reason, duration_s=duration,
                   distance_m=distance, mean_speed_mps=distance / duration if duration > 0 else math.nan,
                   mean_abs_slip=slip_sum / max(n_steps, 1), excess_slip_time_s=excess_steps * dt,
                   energy_per_m_J=energy / distance if distance >= MIN_DISTANCE_FOR_ENERGY else math.nan,
                   immobilised=bool(info.get("immobilised", False)), reached_goal=bool(info.get("reached_goal", False)),
                   episode_return=ret, gvw_klb=gvw, start_terrain=start_terrain,
                   dp_over_w=dp_w_sum / n_steps if n_steps else math.nan,
                   tractive_efficiency=wheel_work / energy if energy >= MIN_ENERGY_FOR_EFFICIENCY else 0.0,
                   drawbar_work_J=tow_work, go=go,
                   time_s=np.array(t), speed_mps=np.array(v), trace_mean_abs_slip=np.array(s),
                   trace_position_m=np.array(x), trace_max_depth_m=np.array(depth), trace_belly_load_N=np.array(belly))


def summarise(episodes: Sequence[Episode]) -> list[dict[str, Any]]:
    """Per policy (first-seen order): mean and sample std (ddof 1; 0 for one episode) of each metric, rates.

    The rows have the columns :data:`SUMMARY_COLUMNS`; a metric with no finite value is NaN.
    """
    names = list(dict.fromkeys(e.policy for e in episodes))
    rows: list[dict[str, Any]] = []
    for name in names:
        eps = [e for e in episodes if e.policy == name]
        row: dict[str, Any] = {"policy": name, "episodes": len(eps)}
        for key, *_ in (*METRICS, *MOBILITY_METRICS):
            vals = np.array([getattr(e, key) for e in eps], dtype=np.float64)
            vals = vals[np.isfinite(vals)]
            row[f"{key}_mean"] = float(np.mean(vals)) if vals.size else math.nan
            row[f"{key}_std"] = float(np.std(vals, ddof=1)) if vals.size > 1 else (0.0 if vals.size else math.nan)
        row["go_rate"] = float(np.mean([e.go for e in eps]))
        row["excess_slip_episodes"] = int(sum(e.excess_slip_time_s > 0.0 for e in eps))
        row["immobilised_rate"] = float(np.mean([e.immobilised for e in eps]))
        row["reached_goal_rate"] = float(np.mean([e.reached_goal for e in eps]))
        reasons: dict[str, int] = {}
        for e in eps:
            reasons[e.end_reason] = reasons.get(e.end_reason, 0) + 1
        row["end_reasons"] = " ".join(f"{k}:{n}" for k, n in sorted(reasons.items()))
        rows.append({k: row[k] for k in SUMMARY_COLUMNS})
    return rows
