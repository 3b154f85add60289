"""Courses of soil segments and the per-track soil memory (ruts and loading history).

A :class:`Course` is a list of segments, each with its own terrain, laid along x from
0 to ``length``. Each wheel track (left and right) is a 1D grid of cells along x; a
cell holds the deepest compaction ``z_u`` that any wheel has pressed it to. Everything
else follows from ``z_u`` and the cell's terrain (``docs/model.md`` sec. 5):

* the surface left behind after elastic rebound: ``z_u - p_u / k_u`` (never above the
  original surface), with ``p_u = k z_u**n`` and ``k_u = k_0 + A_u z_u``;
* the reloading law of a later wheel: Wong's line up to ``p_u``, then the virgin
  Bekker curve (the multi-pass effect);
* a wheel lifting off its rut unloads along the same stiff line.

Storage is one fixed array per track, so the cost of a step does not depend on the
course length or on how far the vehicle has gone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise

import numba as nb
import numpy as np
import numpy.typing as npt

from ..layout import M_COMPACTION, M_EXCAVATION
from ..params import ModelParams, ParameterError, TerrainParams, check_range
from . import soil_tire as st


@dataclass(frozen=True)
class Segment:
    """A stretch of one terrain, ``start <= x < end`` [m]."""

    start: float
    end: float
    terrain: TerrainParams


@dataclass(frozen=True)
class Slope:
    """A grade on the course: uphill at ``grade`` [rad] from ``start`` to the crest at ``end`` [m].

    Level before and after; the grade acts through gravity's direction at each body's
    position (``contact.slope_gravity``, ``docs/model.md`` sec. 8).
    """

    start: float
    end: float
    grade: float

    def __post_init__(self) -> None:
        check_range("slope", "start", self.start, -1e4, 1e5, unit="[m]")
        check_range("slope", "end", self.end, self.start, 1e5, lo_open=True, unit="[m]")
        check_range("slope", "grade", self.grade, -math.radians(30.0), math.radians(30.0), unit="[rad]")


class Course:
    """A straight course of soil segments along x.

    Args:
        segments: Consecutive segments from x = ``segments[0].start``; gaps are not
            allowed.
        cell_size: Length of one memory cell [m].
        lead_in: Extra cells behind x = 0 [m] (the vehicle settles around x = 0 and its
            rear axles start behind it); they take the first segment's terrain.
        lead_out: Extra cells past the end [m] (the first axle's contact reaches ahead of
            it when it passes the end); they take the last segment's terrain.
        design_terrain: The terrain the vehicle is set up for on this course (its default
            tire pressure, ``TireParams.inflation_for``); default the first segment's.
        slope: A grade on the course (:class:`Slope`); default level.

    Raises:
        ParameterError: empty, overlapping or gapped segments, or a bad cell size.
    """

    def __init__(self, segments: Sequence[Segment], cell_size: float = 0.025, lead_in: float = 10.0,
                 lead_out: float = 2.0, design_terrain: TerrainParams | None = None,
                 slope: Slope | None = None) -> None:
        if not segments:
            raise ParameterError("course: expected at least one segment, got none")
        if not (0.001 <= cell_size <= 0.5):
            raise ParameterError(f"course.cell_size = {cell_size!r} m: expected 0.001..0.5 m")
        for name, val in (("lead_in", lead_in), ("lead_out", lead_out)):
            if not (0.0 <= val <= 1e4):
                raise ParameterError(f"course.{name} = {val!r} m: expected 0..1e4 m")
        for a, b in pairwise(segments):
            if abs(a.end - b.start) > 1e-9:
                raise ParameterError(f"course: segment ending at {a.end} m is followed by one starting at "
                                     f"{b.start} m: expected contiguous segments")
        for s in segments:
            if not (s.end > s.start):
                raise ParameterError(f"course: segment [{s.start}, {s.end}) m: expected end > start")
        self.segments = tuple(segments)
        #: The terrain the vehicle is set up for (its default tire pressure).
        self.design_terrain = design_terrain if design_terrain is not None else self.segments[0].terrain
        #: A grade on the course, or ``None`` (level).
        self.slope = slope
        self.start = float(segments[0].start)
        self.end = float(segments[-1].end)
        self.cell_size = float(cell_size)
        self.origin = self.start - float(lead_in)
        self.n_cells = int(np.ceil((self.end + float(lead_out) - self.origin) / self.cell_size)) + 2

    @cached_property
    def cell_segment(self) -> npt.NDArray[np.int64]:
        """Segment index of each memory cell (its centre's segment), built on first use."""
        out = np.zeros(self.n_cells, dtype=np.int64)
        if len(self.segments) > 1:
            self.write_cell_segments(out)
        return out

    def write_cell_segments(self, out: npt.NDArray[np.int64]) -> None:
        """Write :attr:`cell_segment` into ``out`` (one int64 per cell), with no array of its own."""
        _cell_segments(self.origin, self.cell_size, np.array([s.end for s in self.segments[:-1]]), out)

    @property
    def length(self) -> float:
        """Length of the course from its start to its end [m]."""
        return self.end - self.start

    @property
    def terrain_names(self) -> list[str]:
        """Terrain name of each segment."""
        return [s.terrain.name for s in self.segments]

    def terrain_table(self, tire_width: float, model: ModelParams | None = None,
                      belly_width: float | None = None) -> npt.NDArray[np.float64]:
        """Packed kernel rows, one per segment (see :func:`soil_tire.pack_terrain`); a terrain that
        several segments share is packed once."""
        rows: dict[int, npt.NDArray[np.float64]] = {}
        for s in self.segments:
            if id(s.terrain) not in rows:
                rows[id(s.terrain)] = st.pack_terrain(s.terrain, tire_width, model, belly_width)
        return np.stack([rows[id(s.terrain)] for s in self.segments])

    def segment_at(self, x: float) -> int:
        """Index of the segment under position ``x`` [m] (clamped to the course)."""
        if len(self.segments) == 1:
            return 0
        return int(self.cell_segment[self.cell_index(x)])

    def cell_index(self, x: float) -> int:
        """Index of the memory cell under position ``x`` [m] (clamped to the grid)."""
        return int(min(max(int(np.floor((x - self.origin) / self.cell_size)), 0), self.n_cells - 1))

    @classmethod
    def uniform(cls, terrain: TerrainParams, length: float = 300.0, cell_size: float = 0.025) -> Course:
        """A course of one terrain from x = 0 to ``length`` [m]."""
        if not (length > 0.0):
            raise ParameterError(f"course length = {length!r} m: expected > 0")
        return cls([Segment(0.0, float(length), terrain)], cell_size=cell_size)

    @classmethod
    def random_mixed(cls, rng: np.random.Generator, terrains: Sequence[TerrainParams], length: float = 300.0,
                     segment_length: tuple[float, float] = (10.0, 40.0), cell_size: float = 0.025) -> Course:
        """Segments of terrains drawn from ``terrains`` with lengths uniform in ``segment_length`` [m]; the
        vehicle is set up for the first of ``terrains`` (:attr:`design_terrain`), whatever the draw."""
        lo, hi = segment_length
        if not (0.0 < lo <= hi):
            raise ParameterError(f"segment_length = {segment_length!r} m: expected 0 < min <= max")
        segs: list[Segment] = []
        x = 0.0
        last = -1
        while x < length:
            choices = [i for i in range(len(terrains)) if i != last] or [0]
            k = int(choices[int(rng.integers(len(choices)))])
            seg_len = float(rng.uniform(lo, hi))
            end = min(x + seg_len, float(length))
            segs.append(Segment(x, end, terrains[k]))
            x, last = end, k
        return cls(segs, cell_size=cell_size, design_terrain=terrains[0])


#: Fields of a track memory cell: deepest compaction z_u [m], depth at which the soil starts [m].
COMPACTION, EXCAVATION = M_COMPACTION, M_EXCAVATION


class TrackMemory:
    """Soil history of ``n_tracks`` wheel tracks over one course.

    ``memory[t, c, COMPACTION]`` is the deepest compaction ``z_u`` [m] of cell c of
    track t; ``memory[t, c, EXCAVATION]`` the depth [m] at which its soil starts, soil
    above it having been dug out by slipping wheels or pressed down by plastic
    reloading increments (both from the original surface, ``docs/model.md`` sec. 4-5).
    """

    def __init__(self, course: Course, n_tracks: int = 2, memory: npt.NDArray[np.float64] | None = None) -> None:
        self.course = course
        shape = (n_tracks, course.n_cells, 2)
        if memory is not None and memory.shape != shape:
            raise ParameterError(f"soil memory storage of shape {memory.shape}: expected {shape}")
        self.memory = np.zeros(shape) if memory is None else memory

    @property
    def compaction(self) -> npt.NDArray[np.float64]:
        """Deepest compaction per track and cell [m] (a view)."""
        return self.memory[:, :, COMPACTION]

    @property
    def excavation(self) -> npt.NDArray[np.float64]:
        """Depth at which the soil starts per track and cell [m] (a view)."""
        return self.memory[:, :, EXCAVATION]

    def reset(self) -> None:
        """Virgin soil everywhere."""
        self.memory.fill(0.0)

    def rut_profile(self, terrain_table: npt.NDArray[np.float64], track: int, x0: float, x1: float
                    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Cell centres [m] and surface depths [m] of one track between x0 and x1."""
        c0, c1 = self.course.cell_index(x0), self.course.cell_index(x1) + 1
        x = self.course.origin + (np.arange(c0, c1, dtype=np.float64) + 0.5) * self.course.cell_size
        depth = np.empty(c1 - c0)
        m = self.memory[track]
        _surface_profile(m[c0:c1, COMPACTION], m[c0:c1, EXCAVATION], self.course.cell_segment[c0:c1],
                         terrain_table, depth)
        return x, depth


@nb.njit(cache=True)
def _cell_segments(origin: float, cell_size: float, bounds: npt.NDArray[np.float64],
                   out: npt.NDArray[np.int64]) -> None:
    """Segment of each cell's centre ``origin + (c + 0.5) cell_size`` [m]: the number of segment
    ends ``bounds`` (increasing) at or before it (``np.searchsorted(bounds, centre, side="right")``)."""
    k = 0
    for c in range(out.shape[0]):
        centre = origin + (c + 0.5) * cell_size
        while k < bounds.shape[0] and bounds[k] <= centre:
            k += 1
        out[c] = k


@nb.njit(cache=True)
def _surface_profile(z_u: npt.NDArray[np.float64], dug: npt.NDArray[np.float64], seg: npt.NDArray[np.int64],
                     table: npt.NDArray[np.float64], out: npt.NDArray[np.float64]) -> None:
    for c in range(z_u.shape[0]):
        row = table[seg[c]]
        out[c] = st.cell_surface(z_u[c], dug[c], row[st.T_N], row[st.T_K], row[st.T_K0], row[st.T_AU])
