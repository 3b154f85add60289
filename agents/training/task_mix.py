"""Training tasks drawn over the whole range the LAV envs accept, for the generalist policies.

A :class:`MixSettings` names the task families and their share; :func:`draw_groups` draws,
from a seeded generator, a set of env configurations (*groups*), each a native batched env
(``gym.make_vec``) of ``envs_per_group`` sub-envs. Within a group every episode draws its own
weight, slope grade, initial speed and soil (the env's own per-episode randomisation); between
groups the families draw what an env fixes for its life: the terrain or terrains, the
course-wide grade, the towed load and its hitch, the starting tire pressure, the inflation
rate. The trainer draws a new set every few updates (``regroup_every``), so over a run the
policy meets many more configurations than are stepped at once.

The ranges are the env's documented ones (:mod:`softsoil_env.spec`): weights 16..40 klb,
grades and slope grades -15..15 deg (the family ranges below use parts of it), tow forces
0..60 kN and 0..10 kN s/m, hitches (0..5, -1..1) m (drawn from the LAV's plausible part),
starting pressures 60..400 kPa, inflation rates 0.1..50 kPa/s. The soils are the presets that
carry the LAV and are not held out by the benchmark (:data:`TRAIN_PRESETS`) and the
Randomised draws of ``configs/randomisation/default.yaml`` at every weight; heavy clay, LETE
sand, Rubicon sandy loam and ``configs/randomisation/heldout.yaml`` stay out
(:data:`agents.evaluation.policy_table.HELDOUT_TASKS`); snow cannot carry the LAV.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from softsoil_env import config
from softsoil_env.envs.spec import GRADE_DEG_RANGE, INFLATION_KPA_RANGE

from ..common import AgentError

#: The presets a generalist trains on: those that carry the LAV, less the benchmark's held-out ones.
TRAIN_PRESETS = ("dry_sand", "lean_clay", "sandy_loam", "clayey_soil")
#: The families of training tasks (:func:`family_kwargs`).
FAMILIES = ("randomised", "preset", "mixed", "hill", "tow", "benchmark")
#: The benchmark's training-side ids that the ``benchmark`` family runs as registered (seeds below 9000).
BENCHMARK_IDS = ("SoftSoil/LAV8x8-SandSlope-v1", "SoftSoil/LAV8x8-Tow-v1", "SoftSoil/LAV8x8-MixedEval-v1",
                 "SoftSoil/LAV8x8-Randomised-v1")
BASE_ID = "SoftSoil/LAV8x8-v1"
WEIGHT_KLB = (16.0, 40.0)
"""The LAV's accepted weights [klb] (``gvw_klb``), drawn per episode in every family."""
TRAIN_SEED_LIMIT = 9000
"""Training episodes are seeded below this (evaluation uses 9000.. for validation, 10000.. for the benchmark)."""


@dataclass(frozen=True)
class MixSettings:
    """The training mixture (plain data: a config's ``mix`` mapping)."""

    groups: int = 12
    """Env configurations stepped at once."""
    envs_per_group: int = 8
    """Sub-envs of each (the batch is ``groups * envs_per_group``)."""
    regroup_every: int = 8
    """Updates between two draws of the groups."""
    shares: Mapping[str, float] = dataclasses.field(default_factory=lambda: {
        "randomised": 3.0, "preset": 2.0, "mixed": 1.0, "hill": 2.0, "tow": 2.0, "benchmark": 2.0})
    """Relative share of each family (:data:`FAMILIES`) among the groups."""
    inflation: bool = False
    """Inflation control on every env (the pressures as actions)."""
    env_kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    """Env arguments over every group's (the reward settings, for instance)."""

    def __post_init__(self) -> None:
        for name in ("groups", "envs_per_group", "regroup_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 10_000:
                raise AgentError(f"mix.{name} = {v!r}: expected a whole number in 1..10000")
        unknown = sorted(set(self.shares) - set(FAMILIES))
        if unknown:
            raise AgentError(f"mix.shares: unknown famil(ies) {unknown}; expected any of {list(FAMILIES)}")
        if any(not (isinstance(v, (int, float)) and v >= 0) for v in self.shares.values()) \
                or sum(self.shares.values()) <= 0:
            raise AgentError(f"mix.shares = {dict(self.shares)!r}: expected shares >= 0, not all 0")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MixSettings:
        allowed = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise AgentError(f"mix: unknown key(s) {unknown}; expected any of {sorted(allowed)}")
        return cls(**dict(data))

    def as_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "shares": dict(self.shares), "env_kwargs": dict(self.env_kwargs)}


@dataclass(frozen=True)
class Group:
    """One drawn env configuration."""

    family: str
    env_id: str
    env_kwargs: dict[str, Any]
    seed: int
    """The seed of its first reset (sub-env i: ``seed + i``)."""
    n_envs: int = 1
    """Its sub-envs."""


def _u(rng: np.random.Generator, lo: float, hi: float, digits: int = 3) -> float:
    return round(float(rng.uniform(lo, hi)), digits)


def _pressure(rng: np.random.Generator) -> dict[str, Any]:
    """The starting pressure: the tire's own for the soil half the time, else one of the accepted range."""
    if rng.random() < 0.5:
        return {}
    return {"inflation_kpa": _u(rng, *INFLATION_KPA_RANGE, digits=1)}


def _randomisation(grade: tuple[float, float]) -> Any:
    """``configs/randomisation/default.yaml`` at every accepted weight and over ``grade`` [deg]."""
    rz = config.load_randomisation("default")
    return dataclasses.replace(rz, name="default_whole_range", gvw_klb=WEIGHT_KLB,
                               grade=(math.radians(grade[0]), math.radians(grade[1])))


def family_kwargs(family: str, rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
    """A drawn env (id and keyword arguments) of ``family``."""
    g_lo, g_hi = GRADE_DEG_RANGE
    kw: dict[str, Any] = {"gvw_klb": WEIGHT_KLB}
    if rng.random() < 0.15:  # a rolling start now and then, up to 15 m/s
        kw["initial_speed"] = (0.0, 15.0)
    if family == "randomised":
        lo = _u(rng, g_lo, 10.0, 1)
        return BASE_ID, {**kw, "randomisation": _randomisation((lo, min(lo + 5.0, g_hi))),
                                             **_pressure(rng)}
    terrain = TRAIN_PRESETS[int(rng.integers(len(TRAIN_PRESETS)))]
    if family == "preset":
        grade = 0.0 if rng.random() < 0.4 else _u(rng, g_lo, g_hi, 1)
        return BASE_ID, {**kw, "terrain": terrain, "grade_deg": grade, "soil_scatter": _u(rng, 0.0, 0.2),
                         **_pressure(rng)}
    if family == "mixed":
        k = int(rng.integers(2, len(TRAIN_PRESETS) + 1))
        soils = tuple(str(t) for t in rng.permutation(TRAIN_PRESETS)[:k])
        seg_lo = _u(rng, 5.0, 30.0, 1)
        return BASE_ID, {**kw, "mixed_terrains": soils, "segment_length": (seg_lo, seg_lo + _u(rng, 0.0, 30.0, 1)),
                         **_pressure(rng)}
    if family == "hill":
        lo = _u(rng, 0.0, 13.0, 1)
        return BASE_ID, {**kw, "terrain": terrain, "slope_deg": (lo, min(lo + 3.0, g_hi)),
                         "run_up": _u(rng, -40.0, 10.0, 1), "slope_length": _u(rng, 50.0, 100.0, 1),
                         "time_limit": 60.0, **_pressure(rng)}
    if family == "tow":
        hitch = (0.0, 0.0) if rng.random() < 0.5 else (_u(rng, 0.0, 3.0, 2), _u(rng, -0.5, 0.5, 2))
        return BASE_ID, {**kw, "terrain": terrain, "tow_force_kn": _u(rng, 0.0, 60.0, 1),
                         "tow_rate_kn_s_per_m": _u(rng, 0.0, 10.0, 2), "tow_hitch_m": hitch,
                         "course_length": 200.0, "time_limit": 60.0,
                         "grade_deg": 0.0 if rng.random() < 0.6 else _u(rng, -5.0, 5.0, 1), **_pressure(rng)}
    if family == "benchmark":
        return BENCHMARK_IDS[int(rng.integers(len(BENCHMARK_IDS)))], {}
    raise AgentError(f"unknown task family {family!r}: expected one of {list(FAMILIES)}")


def _inflation_kwargs(rng: np.random.Generator, kw: Mapping[str, Any]) -> dict[str, Any]:
    """Inflation control's arguments: the default range and rate mostly, the accepted ones now and then;
    the range widened to hold a drawn starting pressure."""
    out: dict[str, Any] = {"inflation_control": True}
    lo, hi = (100.0, 350.0) if rng.random() < 0.7 else INFLATION_KPA_RANGE
    p0 = kw.get("inflation_kpa")
    if p0 is not None:
        lo, hi = min(lo, float(p0)), max(hi, float(p0))
    out["inflation_range_kpa"] = (lo, hi)
    if rng.random() < 0.3:
        out["inflation_rate_kpa_s"] = round(float(math.exp(rng.uniform(math.log(0.1), math.log(50.0)))), 3)
    return out


def draw_groups(settings: MixSettings, seed: int, generation: int) -> list[Group]:
    """The groups of ``generation`` of a run of ``seed``: the families in proportion to their shares (largest
    remainders, then shuffled), each group's env drawn from ``np.random.default_rng([seed, generation, g])``."""
    names = [f for f in FAMILIES if settings.shares.get(f, 0.0) > 0]
    w = np.array([float(settings.shares[f]) for f in names])
    quota = w / w.sum() * settings.groups
    count = np.floor(quota).astype(int)
    for i in np.argsort(-(quota - count), kind="stable")[:settings.groups - int(count.sum())]:
        count[i] += 1
    families = [f for f, c in zip(names, count) for _ in range(c)]
    order = np.random.default_rng([seed, generation]).permutation(len(families))
    groups = []
    for g, k in enumerate(order):
        rng = np.random.default_rng([seed, generation, g])
        env_id, kw = family_kwargs(families[k], rng)
        if settings.inflation:
            kw.update(_inflation_kwargs(rng, kw))
        kw = {**kw, **dict(settings.env_kwargs)}
        start = int(rng.integers(0, TRAIN_SEED_LIMIT - settings.envs_per_group))
        groups.append(Group(families[k], env_id, kw, start, settings.envs_per_group))
    return groups


def describe(groups: Sequence[Group]) -> list[str]:
    """One line per group, for the run's log (a randomisation by its name, weight and grade range)."""
    def short(v: Any) -> Any:
        if hasattr(v, "soil") and hasattr(v, "grade"):
            return f"<{v.name}: {v.gvw_klb} klb, {tuple(round(math.degrees(g), 1) for g in v.grade)} deg>"
        return v
    return [f"{g.family:10s} {g.env_id} seed {g.seed} " + str({k: short(v) for k, v in g.env_kwargs.items()})
            for g in groups]
