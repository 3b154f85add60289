"""Drive-torque profiles: reusable, evaluable objects.

A profile maps time ``t`` [s] (from the start of the run, settling included) to the
drive torque of each of the eight wheels [N m]. Profiles are shared (every wheel the
same) unless built per wheel with :class:`PerWheel`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from ..layout import N_WHEELS
from ..params import PaperScenario, ParameterError

FloatArray = npt.NDArray[np.float64]


@runtime_checkable
class TorqueProfile(Protocol):
    """Anything that gives the eight wheel torques [N m] at time t [s]."""

    def __call__(self, t: float) -> FloatArray: ...


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r}: expected a finite number")
    return v


@dataclass(frozen=True)
class ConstantTorque:
    """The same torque [N m] on every wheel at all times (after ``start`` [s])."""

    torque: float
    start: float = 0.0

    def __post_init__(self) -> None:
        _finite("ConstantTorque.torque", self.torque)
        _finite("ConstantTorque.start", self.start)

    def __call__(self, t: float) -> FloatArray:
        return np.full(N_WHEELS, self.torque if t >= self.start else 0.0)


@dataclass(frozen=True)
class RampTorque:
    """Linear ramp from ``torque_start`` at ``t_start`` to ``torque_end`` at ``t_end`` [s], then held."""

    t_start: float
    t_end: float
    torque_start: float
    torque_end: float

    def __post_init__(self) -> None:
        for k in ("t_start", "t_end", "torque_start", "torque_end"):
            _finite(f"RampTorque.{k}", getattr(self, k))
        if not self.t_end > self.t_start:
            raise ParameterError(f"RampTorque: t_end = {self.t_end!r} s: expected > t_start = {self.t_start!r} s")

    def __call__(self, t: float) -> FloatArray:
        if t < self.t_start:
            v = 0.0
        else:
            f = min((t - self.t_start) / (self.t_end - self.t_start), 1.0)
            v = self.torque_start + f * (self.torque_end - self.torque_start)
        return np.full(N_WHEELS, v)


@dataclass(frozen=True)
class SteppedTorque:
    """Piecewise-constant torque: ``levels[k]`` [N m] from ``times[k]`` [s] on; zero before ``times[0]``."""

    times: tuple[float, ...]
    levels: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.levels) or not self.times:
            raise ParameterError(f"SteppedTorque: {len(self.times)} times and {len(self.levels)} levels: "
                                 "expected the same non-zero number")
        for i, (a, b) in enumerate(zip(self.times, self.times[1:])):
            if not b > a:
                raise ParameterError(f"SteppedTorque.times[{i + 1}] = {b!r} s: expected > {a!r} s (increasing)")
        for i, v in enumerate(self.levels):
            _finite(f"SteppedTorque.levels[{i}]", v)

    def __call__(self, t: float) -> FloatArray:
        k = int(np.searchsorted(np.asarray(self.times), t, side="right")) - 1
        return np.full(N_WHEELS, self.levels[k] if k >= 0 else 0.0)

    @property
    def max_torque(self) -> float:
        """Largest level [N m]."""
        return max(self.levels)


@dataclass(frozen=True)
class PerWheel:
    """One profile per wheel (eight of them, wheel ``2 * axle + side``)."""

    profiles: tuple[TorqueProfile, ...]

    def __post_init__(self) -> None:
        if len(self.profiles) != N_WHEELS:
            raise ParameterError(f"PerWheel: {len(self.profiles)} profiles: expected {N_WHEELS}")

    def __call__(self, t: float) -> FloatArray:
        return np.array([float(p(t)[w]) for w, p in enumerate(self.profiles)])


def peak_torque(profile: TorqueProfile) -> float:
    """The largest ``|torque|`` [N m] a profile asks of any wheel at any time (the profiles of this module:
    their levels and ends; another profile: ``inf``, not bounded here)."""
    if isinstance(profile, ConstantTorque):
        return abs(float(profile.torque))
    if isinstance(profile, RampTorque):
        return max(abs(float(profile.torque_start)), abs(float(profile.torque_end)))
    if isinstance(profile, SteppedTorque):
        return max(abs(float(v)) for v in profile.levels)
    if isinstance(profile, PerWheel):
        return max(peak_torque(p) for p in profile.profiles)
    return math.inf


def paper_profile(scenario: PaperScenario, gross_mass: float, terrain: str) -> SteppedTorque:
    """The paper's stepped profile (``scenario``) for a vehicle mass [kg] on a terrain, times from the run start."""
    t_max = scenario.max_torque(gross_mass, terrain)
    times = (scenario.settle_time, *scenario.step_times)
    levels = (scenario.negligible_fraction * t_max, *(f * t_max for f in scenario.step_fractions))
    if scenario.settle_time == scenario.step_times[0]:
        times, levels = times[1:], levels[1:]
    return SteppedTorque(tuple(times), tuple(levels))


def profile_from_spec(spec: Any, gross_mass: float, terrain: str, scenario: PaperScenario) -> TorqueProfile:
    """A profile from a command-line style spec.

    ``stepped`` (the paper's), ``constant:<N m>``, ``ramp:<t0>:<t1>:<T0>:<T1>``, or
    ``constant:<fraction>x`` / ``ramp:...:<fraction>x`` for fractions of T_max.

    Raises:
        ParameterError: an unknown name or unreadable numbers.
    """
    s = str(spec).strip()
    t_max = scenario.max_torque(gross_mass, terrain)

    def num(x: str) -> float:
        try:
            return float(x[:-1]) * t_max if x.endswith("x") else float(x)
        except ValueError:
            raise ParameterError(f"profile {s!r}: {x!r} is not a number (or <fraction>x)") from None

    if s == "stepped":
        return paper_profile(scenario, gross_mass, terrain)
    name, _, rest = s.partition(":")
    args: Sequence[str] = rest.split(":") if rest else []
    if name == "constant" and len(args) == 1:
        return ConstantTorque(num(args[0]), start=scenario.settle_time)
    if name == "ramp" and len(args) == 4:
        return RampTorque(num(args[0]), num(args[1]), num(args[2]), num(args[3]))
    raise ParameterError(f"unknown profile {s!r}: expected 'stepped', 'constant:<Nm or fraction x>' or "
                         "'ramp:<t0>:<t1>:<T0>:<T1>'")
