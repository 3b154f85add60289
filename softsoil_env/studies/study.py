"""Run a torque profile on a course and record what the paper plots.

Used by ``agents.studies.paper_study`` and by anyone who evaluates fixed torque profiles on
chosen terrains and vehicle weights.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from .. import config
from ..layout import B_VX, FIRST_WHEEL, WS_RADIUS
from ..params import SimulationParams, VehicleParams
from ..physics.simulation import Simulation
from ..physics.terrain import Course
from .profiles import TorqueProfile

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Trace:
    """Time series of one run, one row per control step (SI units).

    Per-wheel arrays have shape (steps, 8), wheel ``2 * axle + side``.
    """

    time: FloatArray
    """Time since the start of the run, settling included [s]."""
    position: FloatArray
    """x of the first axle [m]."""
    speed: FloatArray
    """Hull forward speed [m/s]."""
    pitch: FloatArray
    """Hull pitch [rad]."""
    drive_torque: FloatArray
    """Drive torque applied per wheel, after the engine-power cap [N m]."""
    drawbar_pull: FloatArray
    """DP = F - R per wheel [N]."""
    slip: FloatArray
    """Slip per wheel against the effective radius r - delta [-]."""
    slip_unloaded: FloatArray
    """Slip per wheel against the unloaded radius, 1 - V / (w r) [-]."""
    tractive_efficiency: FloatArray
    """Tractive efficiency of the vehicle, sum DP V / sum T w (0 unpowered) [-], shape (steps,)."""
    belly_load: FloatArray
    """Soil force on the hull's belly [N], shape (steps,)."""
    sinkage: FloatArray
    """Sinkage per wheel below the surface it meets [m]."""
    depth: FloatArray
    """Depth of each wheel's lowest point below the original surface [m]."""
    tire_deflection: FloatArray
    """Tire deflection per wheel [m]."""
    load: FloatArray
    """Vertical soil reaction per wheel [N]."""
    wheel_speed: FloatArray
    """Forward spin times effective rolling radius per wheel [m/s]."""
    wheel_velocity: FloatArray
    """Translational speed of each wheel centre [m/s]."""
    gross_mass: float
    """Vehicle mass [kg]."""

    def window(self, t0: float, t1: float) -> npt.NDArray[np.bool_]:
        """Rows with ``t0 <= time <= t1``."""
        return (self.time >= t0 - 1e-9) & (self.time <= t1 + 1e-9)

    def summary(self, t0: float, t1: float) -> dict[str, float]:
        """Averages over ``[t0, t1]`` [s] and the speed at the end.

        ``mean_depth_m`` is what the paper calls sinkage: the depth of the tire's lowest
        point below the undeformed ground, averaged over wheels and time;
        ``mean_sinkage_below_met_surface_m`` is the sinkage of the env's ``info`` and
        observation, below the surface each wheel meets (the rut of the wheels ahead, for
        the rear axles).

        ``drawbar_pull_N`` is the vehicle's drawbar pull: the sum over the eight wheels of
        the paper's per-tire DP = F - R (eq. 4, R with bulldozing), averaged over the
        window. ``mean_slip`` is against the effective radius (the model's), and
        ``mean_slip_unloaded`` against the unloaded radius (most published figures').
        """
        m = self.window(t0, t1)
        dp = float(np.mean(self.drawbar_pull[m].sum(axis=1)))
        return {
            "gvw_klb": config.kg_to_klb(self.gross_mass),
            "dp_over_gvw": dp / (self.gross_mass * 9.80665),
            "drawbar_pull_N": dp,
            "speed_at_end_mps": float(self.speed[-1]),
            "distance_m": float(self.position[-1] - self.position[0]),
            "mean_depth_m": float(np.mean(self.depth[m])),
            "mean_sinkage_below_met_surface_m": float(np.mean(self.sinkage[m])),
            "mean_tire_deflection_m": float(np.mean(self.tire_deflection[m])),
            "mean_slip": float(np.mean(self.slip[m])),
            "mean_slip_unloaded": float(np.mean(self.slip_unloaded[m])),
            "mean_tractive_efficiency": float(np.mean(self.tractive_efficiency[m])),
        }


class RunStopped(Exception):
    """:func:`run_profile` was asked to stop (its ``stop`` returned true) before the run's end."""


def run_profile(vehicle: VehicleParams, course: Course, profile: TorqueProfile, duration: float,
                settle_time: float = 4.0, params: SimulationParams | None = None,
                inflation_pressure: float | None = None, stop: Callable[[], bool] | None = None) -> Trace:
    """Settle the vehicle, then drive it with ``profile`` until ``duration`` [s].

    Time runs from the start of the settling phase (the paper's convention: settling
    for ``settle_time`` s is part of the run); the profile is evaluated at the start
    of each control step. ``stop``, asked before every control step: when it returns true
    the run is abandoned (:class:`RunStopped`), so that a stop signal ends a long run
    within one step.

    Raises:
        RunStopped: ``stop`` returned true.
    """
    p = replace(params or SimulationParams(), settle_time=settle_time)
    sim = Simulation(vehicle, course, p, inflation_pressure=inflation_pressure)
    n = round((duration - settle_time) / p.control_dt)
    rows: dict[str, list[FloatArray | float]] = {k: [] for k in (
        "time", "position", "speed", "pitch", "drive_torque", "drawbar_pull", "slip", "slip_unloaded",
        "tractive_efficiency", "belly_load", "sinkage", "depth", "tire_deflection", "load", "wheel_speed",
        "wheel_velocity")}
    t = settle_time
    for _ in range(n):
        if stop is not None and stop():
            raise RunStopped(f"stopped at {t:g} of {duration:g} s")
        sim.step(profile(t))
        t += p.control_dt
        rows["time"].append(t)
        rows["position"].append(sim.position)
        rows["speed"].append(sim.speed)
        rows["pitch"].append(sim.pitch)
        rows["drive_torque"].append(sim.applied_torque.copy())
        rows["drawbar_pull"].append(sim.drawbar_pull.copy())
        rows["slip"].append(sim.wheel_slip.copy())
        rows["slip_unloaded"].append(sim.wheel_slip_unloaded.copy())
        rows["tractive_efficiency"].append(sim.vehicle_tractive_efficiency)
        rows["belly_load"].append(sim.belly_load)
        rows["sinkage"].append(sim.wheel_sinkage.copy())
        rows["depth"].append(sim.wheel_depth.copy())
        rows["tire_deflection"].append(sim.tire_deflection.copy())
        rows["load"].append(sim.wheel_load.copy())
        rows["wheel_speed"].append(sim.wheel_spin * sim.wheel_state[:, WS_RADIUS])
        rows["wheel_velocity"].append(sim.vehicle.state[FIRST_WHEEL:, B_VX].copy())
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in rows.items()}
    return Trace(gross_mass=vehicle.gross_mass, **arrays)
