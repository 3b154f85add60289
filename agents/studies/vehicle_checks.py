"""Vehicle-level checks of the motion resistance: coast-down and top speed on each terrain.

::

    python -m agents.studies.vehicle_checks
    python -m agents.studies.vehicle_checks --terrain dry_sand lean_clay --gvw-klb 28 --paper-model

For each terrain, the LAV (28 klb by default) on level ground:

* **coast-down**: from 10 m/s with zero torque, the motion resistance as a fraction of
  the weight, from the deceleration over the first 2 s, and each axle's soil motion
  resistance (compaction and bulldozing) averaged over that time: the rear axles run in
  the ruts of the axles ahead;
* **top speed**: full torque (capped by the engine's 205 kW) from 10 m/s for 120 s with
  the drive's road top-speed limit off, so that only the resistance holds the vehicle;
  the speed reached and its change over the last 10 s.

With ``--paper-model`` the same on the reference paper's model
(``ModelParams.paper()``). Prints a table; bad input prints one
``vehicle_checks: error: ...`` line and exits with code 2.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from softsoil_env import config
from softsoil_env.cli import exit_code
from softsoil_env.layout import N_AXLES, N_WHEELS
from softsoil_env.params import G, ModelParams, ParameterError, SimulationParams
from softsoil_env.physics.simulation import Simulation
from softsoil_env.physics.terrain import Course

from ..common import CliParser, cli_error, command_name
from ..reports import text_table

PROG = "vehicle_checks"
COAST_SPEED = 10.0
"""Start of the coast-down and of the top-speed run [m/s]."""
COAST_TIME = 2.0
"""Span over which the coast-down deceleration is measured [s]."""
TOP_SPEED_TIME = 120.0
"""Length of the full-power run [s]."""
ROAD_TOP_SPEED = config.kmh_to_mps(100.0)
"""The LAV-25's road top speed [m/s], the bar the soil must hold the vehicle under."""


@dataclass(frozen=True)
class Checks:
    """What one terrain gives (SI units)."""

    terrain: str
    resistance_ratio: float
    """Motion resistance over the weight in the coast-down [-]."""
    axle_resistance: tuple[float, ...]
    """Mean soil motion resistance per wheel of each axle, front first [N]."""
    top_speed: float
    """Speed after the full-power run [m/s]."""
    top_speed_drift: float
    """Its change over the last 10 s [m/s]."""


def run_checks(terrain: str, gvw_klb: float, model: ModelParams) -> Checks:
    """Coast-down and top speed on one terrain (see the module docstring)."""
    ter = config.load_terrain(terrain)
    vehicle = replace(config.load_vehicle(gvw_klb=gvw_klb), top_speed=0.0)
    params = SimulationParams(model=model)
    steps_per_s = round(1.0 / params.control_dt)
    sim = Simulation(vehicle, Course.uniform(ter, 400.0), params)
    sim.set_speed(COAST_SPEED)
    v0 = sim.speed
    axles = np.zeros(N_AXLES)
    n = round(COAST_TIME * steps_per_s)
    for _ in range(n):
        sim.step(np.zeros(N_WHEELS))
        axles += sim.motion_resistance.reshape(N_AXLES, 2).mean(axis=1) / n
    ratio = (v0 - sim.speed) / COAST_TIME / G
    fast = Simulation(vehicle, Course.uniform(ter, 4000.0), params)
    fast.set_speed(COAST_SPEED)
    speeds = []
    for k in range(round(TOP_SPEED_TIME * steps_per_s)):
        fast.step(np.full(N_WHEELS, 3000.0))
        if k % steps_per_s == steps_per_s - 1:
            speeds.append(fast.speed)
    return Checks(terrain=terrain, resistance_ratio=float(ratio), axle_resistance=tuple(float(a) for a in axles),
                  top_speed=float(speeds[-1]), top_speed_drift=float(speeds[-1] - speeds[-11]))


def format_table(rows: Sequence[Checks]) -> str:
    """The checks as an aligned text table."""
    head = ("terrain", "coast-down resistance / weight", "soil resistance per wheel, axles 1-4 [N]",
            "top speed [km/h]", "change over the last 10 s [km/h]")
    cells = [(r.terrain, f"{r.resistance_ratio:.3f}", " / ".join(f"{a:.0f}" for a in r.axle_resistance),
              f"{config.mps_to_kmh(r.top_speed):.1f}", f"{config.mps_to_kmh(r.top_speed_drift):+.2f}") for r in rows]
    return text_table(head, cells, left=len(head))


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code (0 ok, 2 bad input)."""
    p = CliParser(prog=command_name("studies.vehicle_checks"), description=__doc__.split("\n\n")[0])
    p.add_argument("--terrain", nargs="+", default=["dry_sand", "lean_clay"], help="terrain presets or YAML paths")
    p.add_argument("--gvw-klb", type=float, default=28.0, help="gross vehicle weight [klb] (default 28)")
    p.add_argument("--paper-model", action="store_true", help="the reference paper's model")
    try:
        args = p.parse_args(argv)
    except SystemExit as ex:  # --help
        return exit_code(ex)
    except ValueError as err:
        return cli_error(PROG, str(err))
    if not (math.isfinite(args.gvw_klb) and args.gvw_klb > 0.0):
        return cli_error(PROG, f"--gvw-klb = {args.gvw_klb!r}: expected a finite weight > 0 klb")
    model = ModelParams.paper() if args.paper_model else ModelParams()
    rows = []
    for name in args.terrain:
        try:
            rows.append(run_checks(name, args.gvw_klb, model))
        except ParameterError as err:
            return cli_error(PROG, str(err))
    print(f"LAV at {args.gvw_klb:g} klb, {'the paper' if args.paper_model else 'the full'} model; coast-down from "
          f"{COAST_SPEED:g} m/s over {COAST_TIME:g} s; full power from {COAST_SPEED:g} m/s for {TOP_SPEED_TIME:g} s, "
          f"top-speed limit off (road top speed {config.mps_to_kmh(ROAD_TOP_SPEED):.0f} km/h)")
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
