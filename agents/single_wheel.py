"""Single-wheel test rig: steady-state drawbar pull, torque and sinkage against slip.

The engineer's first tool. One tire under a fixed vertical load on one terrain: for
each slip of a sweep the wheel centre is lowered until the soil carries the load
(:func:`softsoil_env.soil_tire.equilibrium_height`), and the soil-tire model is
evaluated there (:func:`softsoil_env.soil_tire.evaluate`)::

    python -m agents.single_wheel --terrain dry_sand --load-kn 15.6 --out DIR
    python -m agents.single_wheel --terrain all --load-kn 15.6 --out DIR      # DIR/<terrain>/
    python -m agents.single_wheel --terrain dry_sand --load-kn 15.6 --passes 3 --out DIR

Outputs (per terrain):

* ``single_wheel.csv``: slip, drawbar_pull_N, thrust_N, rolling_resistance_N,
  torque_Nm, sinkage_m, tire_deflection_m, mode (SI units; mode ``rigid``/``elastic``).
* ``single_wheel.png``: DP/W and T_e/(W r) against slip (r the unloaded radius),
  and sinkage and tire deflection [mm] against slip.
* with ``--passes N`` (N > 1): ``single_wheel_passes.csv`` (pass, sinkage_m,
  rut_depth_m, rolling_resistance_N, drawbar_pull_N, tire_deflection_m), also printed
  as a table. Pass 1 runs on virgin soil; pass k meets the rut of pass k-1 and soil
  compacted to the deepest depth of the passes before it. Sinkage is measured below
  the surface the wheel meets, rut depth below the original surface.

Rolling resistance here is the soil's motion resistance of eq. (2) only; the tire's
own hysteresis (``f_r W r``) is a resisting torque in the vehicle model, not a soil
force, and is not in these curves.

Bad input (unknown terrain or tire, a non-positive or non-finite load or inflation, a
load the soil cannot carry, passes < 1) prints one ``single_wheel: error: ...`` line
to stderr and exits with code 2. With ``--terrain all`` a terrain that fails is
reported and skipped; the exit code is then 2 although the others were written.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from agents.common import cli_error
from softsoil_env import config, soil_tire
from softsoil_env.params import ParameterError, TerrainParams, TireParams, replace_checked

PROG = "single_wheel"
SLIP_MIN, SLIP_MAX = -0.3, 0.6
"""Range of the slip sweep [-]."""
DEFAULT_TIRE = "lav_11.00-16"

SWEEP_CSV = "single_wheel.csv"
SWEEP_PNG = "single_wheel.png"
PASSES_CSV = "single_wheel_passes.csv"
SWEEP_COLUMNS = ("slip", "drawbar_pull_N", "thrust_N", "rolling_resistance_N", "torque_Nm", "sinkage_m",
                 "tire_deflection_m", "mode")
PASS_COLUMNS = ("pass", "sinkage_m", "rut_depth_m", "rolling_resistance_N", "drawbar_pull_N", "tire_deflection_m")

FloatArray = npt.NDArray[np.float64]


class RigError(ValueError):
    """Bad input to the rig: reported as one line on stderr, exit code 2."""


# --------------------------------------------------------------------------- computation


@dataclass(frozen=True)
class Rig:
    """One tire on one terrain under one vertical load, packed for the kernel."""

    terrain: TerrainParams
    tire: TireParams
    load: float
    """Vertical load W [N]."""
    inflation: float
    """Inflation pressure p_i [Pa]."""
    terrain_row: FloatArray
    tire_row: FloatArray

    @classmethod
    def build(cls, terrain: TerrainParams, tire: TireParams, load: float, inflation: float | None = None) -> Rig:
        """Pack terrain and tire; ``inflation`` [Pa] defaults to ``tire.inflation_for(terrain.name)``."""
        p_i = tire.inflation_for(terrain.name) if inflation is None else inflation
        return cls(terrain, tire, load, p_i, soil_tire.pack_terrain(terrain, tire.width),
                   soil_tire.pack_tire(tire, p_i))

    def height(self, slip: float, surface_depth: float = 0.0, compaction_depth: float = 0.0) -> float:
        """Equilibrium wheel-centre height [m]; :class:`RigError` if the soil cannot carry the load."""
        try:
            return soil_tire.equilibrium_height(self.load, slip, self.terrain_row, self.tire_row,
                                                surface_depth, compaction_depth)
        except ValueError as err:
            raise RigError(f"terrain {self.terrain.name!r} at slip {slip:g}: {err}") from None


@dataclass(frozen=True)
class Sweep:
    """Steady states of a slip sweep, one entry per slip, SI units."""

    slip: FloatArray
    drawbar_pull: FloatArray
    thrust: FloatArray
    rolling_resistance: FloatArray
    torque: FloatArray
    sinkage: FloatArray
    tire_deflection: FloatArray
    load: FloatArray
    """Soil reaction at equilibrium [N] (the rig's load, to the solver's tolerance)."""
    mode: npt.NDArray[np.int64]


@dataclass(frozen=True)
class PassResult:
    """Steady state of one pass over the same track."""

    index: int
    sinkage: float
    """Below the surface the wheel meets [m]."""
    rut_depth: float
    """Surface left behind, below the original surface [m]."""
    depth: float
    """Lowest tire point below the original surface [m]."""
    rolling_resistance: float
    drawbar_pull: float
    tire_deflection: float


def slip_grid(step: float, lo: float = SLIP_MIN, hi: float = SLIP_MAX) -> FloatArray:
    """Slips from ``lo`` to ``hi`` in steps of ``step``, anchored at 0 so that slip 0 is a point.

    Raises:
        RigError: ``step`` not a finite value in [1e-4, hi - lo].
    """
    if not (math.isfinite(step) and 1e-4 <= step <= hi - lo):
        raise RigError(f"--slip-step = {step!r}: expected a finite step in [0.0001, {hi - lo:g}]")
    k_lo = math.floor(-lo / step + 1e-9)
    k_hi = math.floor(hi / step + 1e-9)
    return np.round(np.arange(-k_lo, k_hi + 1) * step, 10)


def run_sweep(rig: Rig, slips: npt.ArrayLike) -> Sweep:
    """Steady state under the rig's load at each slip (virgin soil)."""
    i = np.asarray(slips, dtype=np.float64).ravel()
    h = np.array([rig.height(float(s)) for s in i])
    f = soil_tire.evaluate(h, i, rig.terrain_row, rig.tire_row)
    return Sweep(slip=i, drawbar_pull=f.drawbar_pull, thrust=f.thrust, rolling_resistance=f.rolling_resistance,
                 torque=f.torque, sinkage=f.sinkage, tire_deflection=f.tire_deflection, load=f.load, mode=f.mode)


def run_passes(rig: Rig, slip: float, passes: int) -> list[PassResult]:
    """The same wheel ``passes`` times over the same track at a fixed slip.

    Pass 1 meets virgin soil; pass k meets the rut of pass k-1 (``surface_depth``)
    over soil compacted to the deepest depth reached by the passes before it
    (``compaction_depth``).
    """
    if passes < 1:
        raise RigError(f"--passes = {passes!r}: expected an integer >= 1")
    surface, compaction = 0.0, 0.0
    out: list[PassResult] = []
    for k in range(1, passes + 1):
        try:
            h = rig.height(slip, surface, compaction)
        except RigError as err:
            raise RigError(f"pass {k}: {err}") from None
        f = soil_tire.evaluate(h, slip, rig.terrain_row, rig.tire_row, surface, compaction)
        out.append(PassResult(index=k, sinkage=float(f.sinkage[0]), rut_depth=float(f.rut_depth[0]),
                              depth=float(f.depth[0]), rolling_resistance=float(f.rolling_resistance[0]),
                              drawbar_pull=float(f.drawbar_pull[0]), tire_deflection=float(f.tire_deflection[0])))
        surface = float(f.rut_depth[0])
        compaction = max(compaction, float(f.depth[0]))
    return out


def self_propelled_slip(sw: Sweep) -> float | None:
    """Smallest slip >= 0 at which DP reaches 0 (linear interpolation); None if never."""
    return _first_crossing(sw, 0.0)


def slip_at_fraction(sw: Sweep, fraction: float) -> float | None:
    """Smallest slip >= 0 at which DP reaches ``fraction`` of its peak over slip >= 0; None if never."""
    pos = sw.slip >= 0.0
    if not np.any(pos):
        return None
    peak = float(np.max(sw.drawbar_pull[pos]))
    return _first_crossing(sw, fraction * peak) if peak > 0.0 else None


def _first_crossing(sw: Sweep, level: float) -> float | None:
    """Smallest slip >= 0 at which DP reaches ``level`` [N] (linear interpolation); None if never."""
    pos = sw.slip >= 0.0
    s, dp = sw.slip[pos], sw.drawbar_pull[pos] - level
    if dp.size == 0:
        return None
    if dp[0] >= 0.0:
        return float(s[0])
    up = np.nonzero(dp >= 0.0)[0]
    if up.size == 0:
        return None
    k = int(up[0])
    return float(s[k - 1] + (s[k] - s[k - 1]) * (-dp[k - 1]) / (dp[k] - dp[k - 1]))


# --------------------------------------------------------------------------- output


def write_sweep_csv(sw: Sweep, path: Path) -> None:
    """Write the sweep with the columns :data:`SWEEP_COLUMNS` (SI units)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(SWEEP_COLUMNS)
        for k in range(sw.slip.size):
            w.writerow([float(sw.slip[k]), float(sw.drawbar_pull[k]), float(sw.thrust[k]),
                        float(sw.rolling_resistance[k]), float(sw.torque[k]), float(sw.sinkage[k]),
                        float(sw.tire_deflection[k]), soil_tire.MODE_NAMES[int(sw.mode[k])]])


def write_passes_csv(results: Sequence[PassResult], path: Path) -> None:
    """Write the multi-pass table with the columns :data:`PASS_COLUMNS` (SI units)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(PASS_COLUMNS)
        for p in results:
            w.writerow([p.index, p.sinkage, p.rut_depth, p.rolling_resistance, p.drawbar_pull, p.tire_deflection])


def format_passes(results: Sequence[PassResult]) -> str:
    """The multi-pass results as an aligned text table (mm and N)."""
    head = ("pass", "sinkage [mm]", "rut depth [mm]", "rolling res. [N]", "drawbar pull [N]", "deflection [mm]")
    rows = [(f"{p.index:d}", f"{p.sinkage * 1e3:.2f}", f"{p.rut_depth * 1e3:.2f}", f"{p.rolling_resistance:.1f}",
             f"{p.drawbar_pull:.1f}", f"{p.tire_deflection * 1e3:.2f}") for p in results]
    widths = [max(len(h), *(len(r[c]) for r in rows)) for c, h in enumerate(head)]
    lines = ["  ".join(h.rjust(wd) for h, wd in zip(head, widths))]
    lines += ["  ".join(v.rjust(wd) for v, wd in zip(r, widths)) for r in rows]
    return "\n".join(lines)


def plot_sweep(sw: Sweep, rig: Rig, path: Path) -> None:
    """Two panels against slip: DP/W and T_e/(W r); sinkage and tire deflection [mm]."""
    from matplotlib.figure import Figure  # no pyplot: no display, no global state (Agg canvas)

    w, r = rig.load, rig.tire.radius
    fig = Figure(figsize=(7.5, 7.5), layout="constrained")
    top, bot = fig.subplots(2, 1, sharex=True)
    top.plot(sw.slip, sw.drawbar_pull / w, color="C0", label=r"drawbar pull $DP\,/\,W$")
    top.plot(sw.slip, sw.torque / (w * r), color="C1", label=rf"torque $T_e\,/\,(W r)$,  $r$ = {r:.3f} m")
    pos = sw.slip >= 0.0
    if np.any(pos):
        k = int(np.argmax(np.where(pos, sw.drawbar_pull, -np.inf)))
        top.plot(sw.slip[k], sw.drawbar_pull[k] / w, "o", color="C0",
                 label=f"peak DP/W = {sw.drawbar_pull[k] / w:.3f} at slip {sw.slip[k]:.2f}")
    top.axhline(0.0, color="0.5", lw=0.8)
    top.axvline(0.0, color="0.5", lw=0.8)
    top.set_ylabel(r"$DP/W$,  $T_e/(W r)$  [-]")
    top.legend(loc="lower right", fontsize=8)
    top.grid(alpha=0.3)

    bot.plot(sw.slip, sw.sinkage * 1e3, color="C2", label="sinkage")
    bot.plot(sw.slip, sw.tire_deflection * 1e3, color="C3", label="tire deflection")
    rigid = sw.mode == soil_tire.MODE_RIGID
    if np.any(rigid):
        bot.fill_between(sw.slip, 0.0, 1.0, where=rigid, transform=bot.get_xaxis_transform(), color="0.92",
                         label="rigid mode (no flat portion)")
    bot.axvline(0.0, color="0.5", lw=0.8)
    bot.set_ylim(bottom=0.0)
    bot.set_xlabel("slip $i$ [-]")
    bot.set_ylabel("sinkage, tire deflection [mm]")
    bot.legend(loc="best", fontsize=8)
    bot.grid(alpha=0.3)
    fig.suptitle(f"Single wheel on {rig.terrain.name}: W = {w / 1e3:.3g} kN, "
                 f"inflation {rig.inflation / 1e3:.4g} kPa ({rig.tire.name})")
    fig.savefig(path, dpi=110)


def summarize(sw: Sweep, rig: Rig) -> list[str]:
    """Summary lines: peak DP/W and its slip, the state at zero slip, the self-propelled slip."""
    w = rig.load
    lines = [f"{rig.terrain.name}: tire {rig.tire.name}, W = {w / 1e3:.4g} kN, inflation {rig.inflation / 1e3:.4g} kPa"]
    pos = np.nonzero(sw.slip >= 0.0)[0]
    if pos.size:
        k = int(pos[np.argmax(sw.drawbar_pull[pos])])
        note = " (the end of the sweep)" if k == sw.slip.size - 1 else ""
        lines.append(f"  peak DP/W = {sw.drawbar_pull[k] / w:.3f} at slip {sw.slip[k]:.2f}{note}")
        s90 = slip_at_fraction(sw, 0.9)
        if s90 is not None:
            lines.append(f"  DP/W reaches 90 % of its peak ({0.9 * sw.drawbar_pull[k] / w:.3f}) at slip {s90:.3f}")
    zero = np.nonzero(sw.slip == 0.0)[0]
    if zero.size:
        k = int(zero[0])
        lines.append(f"  zero slip: sinkage {sw.sinkage[k] * 1e3:.1f} mm, tire deflection "
                     f"{sw.tire_deflection[k] * 1e3:.1f} mm, rolling resistance {sw.rolling_resistance[k]:.0f} N "
                     f"(DP/W = {sw.drawbar_pull[k] / w:.3f}), {soil_tire.MODE_NAMES[int(sw.mode[k])]} mode")
    sp = self_propelled_slip(sw)
    lines.append("  self-propelled (DP = 0) at slip " + ("n/a" if sp is None else f"{sp:.3f}"))
    return lines


# --------------------------------------------------------------------------- command line


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=f"python -m agents.{PROG}",
        description="Single-wheel test rig: steady-state drawbar pull, torque, sinkage and tire deflection "
                    f"against slip ({SLIP_MIN:g} to {SLIP_MAX:g}) under a fixed vertical load.")
    p.add_argument("--terrain", required=True,
                   help=f"terrain preset ({', '.join(config.list_presets('terrains'))}), a terrain .yaml path, "
                        "or 'all' for every shipped preset (into OUT/<terrain>/)")
    p.add_argument("--load-kn", type=float, required=True,
                   help="vertical load on the wheel [kN] (15.6 kN is one eighth of a 28 klb vehicle)")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--tire", default=DEFAULT_TIRE, help=f"tire preset or .yaml path (default {DEFAULT_TIRE})")
    p.add_argument("--inflation-kpa", type=float, default=None,
                   help="inflation pressure [kPa] (default: the tire's setting for the terrain)")
    p.add_argument("--slip-step", type=float, default=0.01, help="slip step of the sweep (default 0.01)")
    p.add_argument("--passes", type=int, default=1,
                   help=f"number of passes over the same track at --pass-slip (default 1); N > 1 writes {PASSES_CSV}")
    p.add_argument("--pass-slip", type=float, default=0.2, help="slip of the multi-pass runs (default 0.2)")
    return p


def run_terrain(terrain: TerrainParams, tire: TireParams, load: float, inflation: float | None, slips: FloatArray,
                passes: int, pass_slip: float, out_dir: Path) -> list[str]:
    """Sweep (and multi-pass runs) for one terrain into ``out_dir``; returns the summary lines.

    Raises:
        RigError: the soil cannot carry the load.
    """
    rig = Rig.build(terrain, tire, load, inflation)
    sw = run_sweep(rig, slips)
    results = run_passes(rig, pass_slip, passes) if passes > 1 else []
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [out_dir / SWEEP_CSV, out_dir / SWEEP_PNG]
    write_sweep_csv(sw, written[0])
    plot_sweep(sw, rig, written[1])
    lines = summarize(sw, rig)
    if results:
        written.append(out_dir / PASSES_CSV)
        write_passes_csv(results, written[-1])
        lines.append(f"  {passes} passes at slip {pass_slip:g}:")
        lines += ["    " + row for row in format_passes(results).splitlines()]
    lines.append("  wrote " + ", ".join(str(p) for p in written))
    return lines


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code (0 ok, 2 bad input)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as ex:  # argparse's own errors (exit 2) and --help (exit 0)
        return int(ex.code) if isinstance(ex.code, int) else (0 if ex.code is None else 2)

    load_kn: float = args.load_kn
    if not (math.isfinite(load_kn) and load_kn > 0.0):
        return cli_error(PROG, f"--load-kn = {load_kn!r}: expected a finite load > 0 kN")
    if args.inflation_kpa is not None and not (math.isfinite(args.inflation_kpa) and args.inflation_kpa > 0.0):
        return cli_error(PROG, f"--inflation-kpa = {args.inflation_kpa!r}: expected a finite pressure > 0 kPa")
    if args.passes < 1:
        return cli_error(PROG, f"--passes = {args.passes!r}: expected an integer >= 1")
    if not (math.isfinite(args.pass_slip) and -1.0 <= args.pass_slip <= 1.0):
        return cli_error(PROG, f"--pass-slip = {args.pass_slip!r}: expected a finite slip in [-1, 1]")
    load = load_kn * 1e3
    inflation = None if args.inflation_kpa is None else args.inflation_kpa * 1e3
    try:
        slips = slip_grid(args.slip_step)
        tire = config.load_tire(args.tire)
        names = config.list_presets("terrains") if args.terrain == "all" else [args.terrain]
        terrains: list[TerrainParams] = [config.load_terrain(n) for n in names]
    except ParameterError as err:
        return cli_error(PROG, str(err))
    if inflation is not None:
        try:  # the tire's own range check (upper limit)
            replace_checked(tire, inflation_pressure=inflation)
        except ParameterError as err:
            return cli_error(PROG, f"--inflation-kpa = {args.inflation_kpa!r}: {err}")

    failed: list[str] = []
    for terrain in terrains:
        out_dir = args.out / terrain.name if args.terrain == "all" else args.out
        try:
            lines = run_terrain(terrain, tire, load, inflation, slips, args.passes, args.pass_slip, out_dir)
        except (RigError, ParameterError) as err:
            cli_error(PROG, str(err))
            failed.append(terrain.name)
            continue
        except OSError as err:
            cli_error(PROG, f"--out = {str(args.out)!r}: cannot write ({err})")
            failed.append(terrain.name)
            continue
        print("\n".join(lines))
    if len(terrains) > 1:
        print(f"{len(terrains) - len(failed)} of {len(terrains)} terrains done"
              + (f"; failed: {', '.join(failed)}" if failed else ""))
    return 2 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
