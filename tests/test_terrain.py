"""Courses and the soil memory (``softsoil_env.physics.terrain``): segments and cells, the drawn mixed course,
the rut profile left in the track memory, and the rear axles running in the front axles' ruts."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from softsoil_env.layout import N_AXLES, N_WHEELS
from softsoil_env.params import ParameterError
from softsoil_env.physics import soil_tire as sk
from softsoil_env.physics.terrain import Course, Segment, TrackMemory

from helpers import STEPS_PER_S, TERRAINS, TIRE, make_sim

SAND, CLAY = TERRAINS["dry_sand"], TERRAINS["lean_clay"]


@pytest.mark.parametrize(("segments", "kwargs", "needle"), [
    ([], {}, "at least one segment"),
    ([Segment(0.0, 5.0, SAND), Segment(6.0, 9.0, CLAY)], {}, "ending at 5.0 m is followed by one starting at 6.0"),
    ([Segment(0.0, 5.0, SAND), Segment(4.0, 9.0, CLAY)], {}, "starting at 4.0"),
    ([Segment(3.0, 3.0, SAND)], {}, r"\[3.0, 3.0\) m: expected end > start"),
    ([Segment(0.0, 5.0, SAND)], {"cell_size": 1.0}, "cell_size = 1.0"),
    ([Segment(0.0, 5.0, SAND)], {"lead_in": -1.0}, "lead_in = -1.0"),
])
def test_bad_courses_are_refused(segments: list[Segment], kwargs: dict, needle: str) -> None:
    with pytest.raises(ParameterError, match=needle):
        Course(segments, **kwargs)


def test_cells_and_segments_along_the_course() -> None:
    """Cells of ``cell_size`` from ``start - lead_in`` past ``end + lead_out``; a position's cell and
    segment, clamped to the grid: the lead-in takes the first segment's terrain, the lead-out the last's."""
    c = Course([Segment(0.0, 3.0, SAND), Segment(3.0, 5.0, CLAY), Segment(5.0, 8.0, SAND)], cell_size=0.5,
               lead_in=2.0, lead_out=1.0)
    assert c.origin == -2.0 and c.length == 8.0 and c.n_cells == 24  # ceil(11 / 0.5) + 2 spare
    assert c.terrain_names == ["dry_sand", "lean_clay", "dry_sand"]
    assert [c.cell_index(x) for x in (-2.0, -1.99, -1.5, 0.0, 7.99)] == [0, 0, 1, 4, 19]
    assert c.cell_index(-1e9) == 0 and c.cell_index(1e9) == c.n_cells - 1
    assert [c.segment_at(x) for x in (-1.0, 0.1, 2.9, 3.1, 4.9, 5.1, 8.5, 1e9)] == [0, 0, 0, 1, 1, 2, 2, 2]
    assert c.terrain_table(TIRE.width).shape[0] == 3


def test_a_random_mixed_course_is_contiguous_and_seeded() -> None:
    """Segments from 0 to the length, lengths in the range (the last cut at the end), no terrain twice
    in a row, and the same course from the same seed."""
    def draw(seed: int) -> Course:
        return Course.random_mixed(np.random.default_rng(seed), [SAND, CLAY, TERRAINS["snow"]], 300.0, (10.0, 40.0))

    c = draw(3)
    segs = c.segments
    assert segs[0].start == 0.0 and segs[-1].end == 300.0 and len(segs) >= 8
    assert all(10.0 <= s.end - s.start <= 40.0 for s in segs[:-1]) and segs[-1].end - segs[-1].start <= 40.0
    assert all(a.terrain.name != b.terrain.name for a, b in pairwise(segs))
    again = draw(3)
    assert [(s.start, s.end, s.terrain.name) for s in again.segments] == [(s.start, s.end, s.terrain.name)
                                                                           for s in segs]
    assert [s.end for s in draw(4).segments] != [s.end for s in segs]


def test_rut_profile_is_each_cells_rebounded_surface() -> None:
    """The depth of the surface left in each cell: the rebound of the cell's own terrain from its
    compaction, below the excavated depth; on virgin soil zero. Dry sand keeps a rut, lean clay
    springs back to the excavated depth."""
    c = Course([Segment(0.0, 2.0, SAND), Segment(2.0, 4.0, CLAY)], cell_size=0.1)
    mem = TrackMemory(c)
    table = c.terrain_table(TIRE.width)
    mem.compaction[0, :] = 0.08
    mem.excavation[0, :] = 0.01
    x, depth = mem.rut_profile(table, 0, 0.5, 3.5)
    np.testing.assert_allclose(np.diff(x), 0.1, rtol=1e-9)
    assert x[0] == pytest.approx(0.55) and x[-1] == pytest.approx(3.55)
    sand, clay = depth[x < 2.0], depth[x > 2.0]
    row_s = table[0]
    expected_s = sk.cell_surface(0.08, 0.01, row_s[sk.T_N], row_s[sk.T_K], row_s[sk.T_K0], row_s[sk.T_AU])
    np.testing.assert_allclose(sand, expected_s, rtol=1e-12)
    np.testing.assert_allclose(clay, 0.01, rtol=1e-12)
    assert expected_s > 0.02
    assert np.all(mem.rut_profile(table, 1, 0.5, 3.5)[1] == 0.0)
    mem.reset()
    assert not mem.memory.any()
    with pytest.raises(ParameterError, match="soil memory storage of shape"):
        TrackMemory(c, memory=np.zeros((2, c.n_cells + 1, 2)))


def test_rear_axles_run_in_the_front_axles_ruts() -> None:
    """Multi-pass: the rear axles run in the ruts of the front axle, so they sink less
    (below the surface they meet) and meet less motion resistance than the front
    wheels, and the track memory holds the ruts under the path.

    Constant 2500 N m per wheel on dry sand for 30 m (about 6 s); sinkage and motion
    resistance (compaction and bulldozing) averaged over the last second of control
    steps (by then the engine power cap holds the applied torque near 1.3 kN m at
    8.9 m/s). Measured: front sinkage 105 mm and resistance 2.86 kN per wheel; the rear
    axles 18, 17 and 17 mm (ratio 0.18-0.16) and 224, 190 and 181 N (the lossy
    reloading and the bulldozing of their ruts: not zero, as a loss-free reload was).
    """
    sim = make_sim("dry_sand")
    sinkage, resistance = [], []
    for _ in range(20 * STEPS_PER_S):
        sim.step(np.full(N_WHEELS, 2500.0))
        sinkage.append(sim.wheel_sinkage.copy())
        resistance.append(sim.motion_resistance.copy())
        if sim.position >= 30.0:
            break
    assert sim.position >= 20.0, f"drove only {sim.position:.2f} m"
    z = np.mean(sinkage[-STEPS_PER_S:], axis=0).reshape(N_AXLES, 2)
    r = np.mean(resistance[-STEPS_PER_S:], axis=0).reshape(N_AXLES, 2)
    assert np.all(z[0] > 0.0) and np.all(r[0] > 0.0), f"front wheels: sinkage {z[0]} m, resistance {r[0]} N"
    for axle in range(1, N_AXLES):
        assert np.all(z[axle] < z[0]), f"axle {axle} sinks {z[axle]} m, the front axle {z[0]} m"
        assert np.all(r[axle] < r[0]), f"axle {axle} resistance {r[axle]} N, the front axle {r[0]} N"
        assert np.all(r[axle] > 0.01 * r[0]), f"axle {axle} meets no resistance in the rut ({r[axle]} N)"
    c = sim.course
    rear_start = -sim.vehicle_params.axle_stations[-1]
    # A cell is written when a wheel centre leaves it, at the next substep: stop short of
    # the front axle by more than one substep of travel (about 5 cm at 9 m/s).
    travelled = slice(c.cell_index(rear_start + 0.1), c.cell_index(sim.position - 0.25))
    comp = sim.memory.compaction[:2, travelled]  # the wheel tracks (track 2 is the belly's strip)
    assert np.all(comp > 0.0), \
        f"{int(np.sum(comp <= 0.0))} travelled cells hold no compaction (of {comp.size})"
    ahead = sim.memory.compaction[:, c.cell_index(sim.position + 1.0):]
    assert np.all(ahead == 0.0), "soil ahead of the front axle is already compacted"

