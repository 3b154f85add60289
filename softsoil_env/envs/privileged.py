"""The episode's hidden parameters, for privileged teachers and critics (``privileged=True``).

A policy that drives the vehicle sees its observation: slips, sinkages, speeds, loads. What
the episode was drawn from (the soil's Bekker-Wong constants, the weight, the grade, the towed
load, the tire pressures) it must infer. Training methods that learn with more than the policy
sees (an asymmetric critic, a privileged teacher distilled into a student) need those values:
with ``privileged=True`` every LAV env (single and batched) adds them to ``info`` under
:data:`INFO_KEY`, a float64 vector of :data:`SIZE` entries in SI units laid out as
:data:`NAMES` (off by default; the observation does not change).

Layout (:func:`layout_table` prints it): for each wheel ``w = 2 * axle + side`` the constants
of the soil under its contact (the course segment of the soil-memory cell under the wheel's centre:
the scattered or drawn soil of this episode, :data:`SOIL_FIELDS`), then the vehicle's
(:data:`VEHICLE_FIELDS`): its gross weight [N], the grade of the ground under its first axle
[rad] (the course's ``grade_deg`` plus a slope's grade where the axle is on it), the towed
sled's sliding force [N] and speed coefficient [N s/m] and the hitch's place behind and below
the hull's CG [m], and each axle's tire pressure [Pa] (the fixed pressure without inflation
control). The values are the simulation's own, not estimates: ``tests/test_privileged.py``
checks them against the episode's course, vehicle and towed load.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ..layout import (
    B_X,
    FIRST_WHEEL,
    N_AXLES,
    N_WHEELS,
    SC_CELL,
    SC_ORIGIN,
    SC_SLOPE_COS,
    SC_SLOPE_SIN,
    SC_SLOPE_X0,
    SC_SLOPE_X1,
    SC_TOW_FORCE0,
    SC_TOW_HITCH_X,
    SC_TOW_HITCH_Y,
    SC_TOW_RATE,
)
from ..params import TerrainParams

FloatArray = npt.NDArray[np.float64]

#: The key of ``info`` that holds the vector.
INFO_KEY = "privileged"
#: Per-wheel soil constants: (TerrainParams field, unit).
SOIL_FIELDS: tuple[tuple[str, str], ...] = (
    ("n", "-"), ("k_c", "N/m^(n+1)"), ("k_phi", "N/m^(n+2)"), ("cohesion", "Pa"), ("friction_angle", "rad"),
    ("shear_modulus", "m"), ("k_0", "N/m^3"), ("A_u", "N/m^4"), ("unit_weight", "N/m^3"), ("slip_sinkage", "-"),
    ("reload_loss", "-"),
)
#: The vehicle's entries after the wheels': (name, unit).
VEHICLE_FIELDS: tuple[tuple[str, str], ...] = (
    ("gross_weight", "N"), ("grade", "rad"), ("tow_force", "N"), ("tow_rate", "N s/m"), ("tow_hitch_behind", "m"),
    ("tow_hitch_below", "m"), *((f"inflation_axle{a}", "Pa") for a in range(N_AXLES)),
)
N_SOIL = len(SOIL_FIELDS)
#: Every entry's name, in order: ``wheel<w>.<field>`` for the soil, then the vehicle's.
NAMES: tuple[str, ...] = (*(f"wheel{w}.{f}" for w in range(N_WHEELS) for f, _ in SOIL_FIELDS),
                          *(f for f, _ in VEHICLE_FIELDS))
UNITS: tuple[str, ...] = (*(u for _ in range(N_WHEELS) for _, u in SOIL_FIELDS), *(u for _, u in VEHICLE_FIELDS))
SIZE = len(NAMES)
#: Index of the first vehicle entry.
VEHICLE_START = N_WHEELS * N_SOIL
GROSS_WEIGHT, GRADE, TOW_FORCE, TOW_RATE, TOW_BEHIND, TOW_BELOW = range(VEHICLE_START, VEHICLE_START + 6)
INFLATION = slice(VEHICLE_START + 6, VEHICLE_START + 6 + N_AXLES)


def soil_row(terrain: TerrainParams) -> FloatArray:
    """A terrain's :data:`SOIL_FIELDS` in SI units, in order."""
    return np.array([float(getattr(terrain, f)) for f, _ in SOIL_FIELDS])


def layout_table() -> str:
    """The vector's layout as a Markdown table (index, name, unit), for the docs."""
    rows = ["| index | entry | unit |", "|---|---|---|"]
    for w in range(N_WHEELS):
        i = w * N_SOIL
        rows.append(f"| {i}-{i + N_SOIL - 1} | wheel {w}: " + ", ".join(f for f, _ in SOIL_FIELDS)
                    + " | " + ", ".join(u for _, u in SOIL_FIELDS) + " |")
    for k, (f, u) in enumerate(VEHICLE_FIELDS):
        rows.append(f"| {VEHICLE_START + k} | {f} | {u} |")
    return "\n".join(rows)


class PrivilegedTable:
    """Per slot of a batch, the soil rows of its course's segments, set at each episode's start;
    :meth:`values` reads the rest from the storage at each step."""

    def __init__(self, n: int, max_segments: int) -> None:
        self.segments = np.zeros((n, max_segments, N_SOIL))
        self.gross_weight = np.zeros(n)
        self.grade = np.zeros(n)
        """The course-wide grade [rad] (``grade_deg``), under any slope."""

    def begin(self, slot: int, segments: Any, gross_weight: float, grade: float) -> None:
        """Record the soils of ``segments`` (the course's, in order), the weight [N] and the course grade [rad]."""
        for k, seg in enumerate(segments):
            self.segments[slot, k] = soil_row(seg.terrain)
        self.gross_weight[slot] = gross_weight
        self.grade[slot] = grade

    def values(self, slots: Any, state: FloatArray, cell_segment: npt.NDArray[np.int64], scalars: FloatArray,
               pressure: FloatArray) -> FloatArray:
        """The vectors of ``slots`` (an index or an index array), shape ``(len(slots), SIZE)`` or ``(SIZE,)``.

        ``pressure``: each slot's tire pressure per axle [Pa].
        """
        idx = np.atleast_1d(np.asarray(slots, dtype=np.int64))
        out = np.empty((len(idx), SIZE))
        n_cells = cell_segment.shape[1]
        sc = scalars[idx]
        x_w = state[idx, FIRST_WHEEL:FIRST_WHEEL + N_WHEELS, B_X]
        cells = np.floor((x_w - sc[:, SC_ORIGIN, None]) / sc[:, SC_CELL, None])
        cells = np.clip(cells, 0, n_cells - 1).astype(np.int64)
        seg = np.take_along_axis(cell_segment[idx], cells, axis=1)
        out[:, :VEHICLE_START] = self.segments[idx[:, None], seg].reshape(len(idx), VEHICLE_START)
        x = state[idx, FIRST_WHEEL, B_X]
        on_slope = (x >= sc[:, SC_SLOPE_X0]) & (x <= sc[:, SC_SLOPE_X1]) & (sc[:, SC_SLOPE_X1] > sc[:, SC_SLOPE_X0])
        slope = np.arctan2(sc[:, SC_SLOPE_SIN], sc[:, SC_SLOPE_COS])
        out[:, GROSS_WEIGHT] = self.gross_weight[idx]
        out[:, GRADE] = self.grade[idx] + np.where(on_slope, slope, 0.0)
        out[:, TOW_FORCE] = sc[:, SC_TOW_FORCE0]
        out[:, TOW_RATE] = sc[:, SC_TOW_RATE]
        # The hitch in the hull frame (x forward, y up from the CG): behind and below are its negatives.
        out[:, TOW_BEHIND] = -sc[:, SC_TOW_HITCH_X] + 0.0
        out[:, TOW_BELOW] = -sc[:, SC_TOW_HITCH_Y] + 0.0
        out[:, INFLATION] = pressure[idx]
        return out if np.ndim(slots) else out[0]

