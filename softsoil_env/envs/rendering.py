"""Side-view drawing of the vehicle on the soil, for ``render_mode`` "rgb_array" and "human".

This is the only module of the package that imports pygame, and it does so lazily, in
:class:`Renderer`'s constructor: importing :mod:`softsoil_env.envs.rendering` works without
pygame installed (``pip install softsoil_env[render]`` adds it).

The picture is a side view that follows the vehicle: sky, the soil of each course
segment below the left track's rut surface, the original surface (y = 0) as a dashed
line, a ground scale with a tick every metre, the hull (pitched) and the four left
wheels with spokes that turn with the wheel. Soil depths are small next to the vehicle
(ruts of 1-10 cm under a 2.7 m tall vehicle), so everything below the original surface
is drawn with a vertical exaggeration (``depth_exaggeration``, default 3): rut depths
are scaled by it, and so is the depth of each wheel's lowest point, so that a sunk
wheel sits in its rut; the hull is lowered by the mean of the same wheel offsets. The
scaling is linear for ruts of a few centimetres and flattens smoothly
(``D tanh(k d / D)``, D the soil band of the frame) so that a vehicle sunk a metre
still stays in the picture.

Rendering only reads the simulation: it never steps it nor changes its state.
"""

from __future__ import annotations

import math
import os
import zlib
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import gymnasium.error
import numpy as np
import numpy.typing as npt

from .. import config
from ..layout import B_ANGLE, B_X, B_Y, FIRST_WHEEL
from ..layout import HULL as HULL_ROW

if TYPE_CHECKING:
    import pygame

    from ..physics.simulation import Simulation

__all__ = ["RENDER_MODES", "DependencyNotInstalled", "Renderer", "terrain_colour"]

RENDER_MODES = ("human", "rgb_array")

Colour = tuple[int, int, int]
FloatArray = npt.NDArray[np.float64]

SKY_TOP: Colour = (120, 170, 225)
SKY_HORIZON: Colour = (196, 218, 240)
HULL: Colour = (92, 106, 62)
HULL_DARK: Colour = (52, 62, 34)
TURRET: Colour = (80, 94, 54)
TIRE: Colour = (34, 34, 36)
TIRE_EDGE: Colour = (12, 12, 12)
RIM: Colour = (150, 150, 140)
HUB: Colour = (70, 70, 66)
SPOKE: Colour = (40, 40, 38)
MARK: Colour = (230, 60, 40)
TEXT: Colour = (15, 15, 20)
SURFACE_LINE: Colour = (250, 250, 250)

# Known presets (configs/terrains); other names fall back on keywords, then on PALETTE.
TERRAIN_COLOURS: dict[str, Colour] = {
    "dry_sand": (228, 202, 138),
    "lete_sand": (214, 186, 118),
    "sandy_loam": (178, 142, 92),
    "rubicon_sandy_loam": (163, 128, 86),
    "clayey_soil": (142, 100, 64),
    "lean_clay": (156, 112, 76),
    "heavy_clay": (112, 74, 48),
    "snow": (240, 244, 250),
}
PALETTE: tuple[Colour, ...] = ((120, 128, 90), (150, 120, 100), (110, 110, 120), (170, 150, 110), (100, 90, 70))


class DependencyNotInstalled(gymnasium.error.DependencyNotInstalled, ImportError):
    """pygame is missing (both a Gymnasium ``DependencyNotInstalled`` and an ``ImportError``)."""


def terrain_colour(name: str) -> Colour:
    """Soil colour of a terrain: sand yellowish, clay brown, snow white, others from a palette."""
    if name in TERRAIN_COLOURS:
        return TERRAIN_COLOURS[name]
    low = name.lower()
    if "snow" in low:
        return (238, 242, 248)
    if "loam" in low:
        return (170, 136, 90)
    if "sand" in low:
        return (220, 194, 128)
    if "clay" in low:
        return (136, 94, 60)
    return PALETTE[zlib.crc32(name.encode("utf-8")) % len(PALETTE)]


def _shade(c: Colour, f: float) -> Colour:
    """``c`` darkened (f < 1) or lightened towards white (f > 1)."""
    if f <= 1.0:
        return (int(c[0] * f), int(c[1] * f), int(c[2] * f))
    g = min(f - 1.0, 1.0)
    return (int(c[0] + (255 - c[0]) * g), int(c[1] + (255 - c[1]) * g), int(c[2] + (255 - c[2]) * g))


def _label_colour(background: Colour) -> Colour:
    """Dark text on light soil, light text on dark soil."""
    lum = 0.299 * background[0] + 0.587 * background[1] + 0.114 * background[2]
    return _shade(background, 0.42) if lum > 120 else _shade(background, 1.75)


def _runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return [(int(a), int(b)) for a, b in zip(starts, ends) if b > a]


class Renderer:
    """Draws a :class:`~softsoil_env.physics.simulation.Simulation` from the side.

    Args:
        mode: ``"rgb_array"`` (an offscreen surface; :meth:`render` returns the frame)
            or ``"human"`` (a window; :meth:`render` shows the frame at ``fps``).
        width, height: Frame size [px].
        fps: Frame rate of the "human" window [1/s].
        pixels_per_metre: Horizontal and vertical scale [px/m].
        depth_exaggeration: Vertical scale of everything below the original surface
            (rut depths, wheel sinkage), so that centimetre ruts are visible; it
            flattens for depths that would leave the frame.
        lookahead: Camera centre ahead of the hull centre [m].

    Raises:
        ValueError: unknown mode or non-positive sizes.
        DependencyNotInstalled: pygame is not installed.
    """

    metadata: Mapping[str, Any] = {"render_modes": RENDER_MODES}

    def __init__(self, mode: str, width: int = 960, height: int = 400, fps: int = 20,
                 pixels_per_metre: float = 80.0, depth_exaggeration: float = 3.0, lookahead: float = 1.0) -> None:
        if mode not in RENDER_MODES:
            raise ValueError(f"render mode {mode!r}: expected one of {list(RENDER_MODES)}")
        if int(width) < 16 or int(height) < 16:
            raise ValueError(f"frame size {width!r} x {height!r} px: expected at least 16 x 16")
        if not (pixels_per_metre > 0.0 and math.isfinite(pixels_per_metre)):
            raise ValueError(f"pixels_per_metre = {pixels_per_metre!r}: expected a finite value > 0")
        if not (depth_exaggeration >= 1.0 and math.isfinite(depth_exaggeration)):
            raise ValueError(f"depth_exaggeration = {depth_exaggeration!r}: expected a finite value >= 1")
        if not (int(fps) > 0):
            raise ValueError(f"fps = {fps!r}: expected > 0")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        try:
            import pygame
        except ImportError as exc:
            raise DependencyNotInstalled(
                "pygame is not installed, run `pip install softsoil_env[render]`") from exc
        self._pg = pygame
        self.mode = mode
        self.width = int(width)
        self.height = int(height)
        self.fps = int(fps)
        self.ppm = float(pixels_per_metre)
        self.depth_exaggeration = float(depth_exaggeration)
        self.lookahead = float(lookahead)
        self.ground_row = round(0.70 * self.height)
        """Pixel row of the original surface y = 0."""
        self.max_drawn_depth = max(self.height - self.ground_row - 34, 8) / self.ppm
        """Drawn depth [m] that an infinitely deep rut tends to."""
        self._x_cam = 0.0
        self._closed = False
        self._window: pygame.Surface | None = None
        self._clock: pygame.time.Clock | None = None
        if mode == "human":
            pygame.display.init()
            self._window = pygame.display.set_mode((self.width, self.height))
            pygame.display.set_caption("softsoil_env")
            self._clock = pygame.time.Clock()
            self._canvas = self._window
        else:
            self._canvas = pygame.Surface((self.width, self.height))
        self._sky = self._make_sky()
        self._font: pygame.font.Font | None = None
        self._small: pygame.font.Font | None = None
        try:
            if not pygame.font.get_init():
                pygame.font.init()
            self._font = pygame.font.Font(None, max(12, self.height // 19))
            self._small = pygame.font.Font(None, max(10, self.height // 25))
        except Exception:
            self._font = self._small = None

    # ------------------------------------------------------------------ public

    def render(self, sim: Simulation, info: Mapping[str, Any] | None = None) -> npt.NDArray[np.uint8] | None:
        """Draw the current state of ``sim``.

        Args:
            sim: The simulation (only read).
            info: Optional readings for the overlay (``time_s``, ``speed_mps``,
                ``position_m``, ``mean_slip``, ``sinkage_m``: the wheels' sinkage below the
                surface each meets, averaged; ``mean_depth_m``: their depth below the original
                ground), the env's ``info`` names; missing ones are read from ``sim``.

        Returns:
            The frame as a ``(height, width, 3)`` uint8 array in "rgb_array" mode, else None.
        """
        if self._closed:
            raise RuntimeError("Renderer.render() called after close()")
        pg = self._pg
        surf = self._canvas
        state = np.array(sim.vehicle.state, dtype=np.float64)  # a copy: nothing below can touch the sim
        vp = sim.vehicle_params
        r = float(vp.tire.radius)
        self._x_cam = float(state[HULL_ROW, B_X]) + self.lookahead
        surf.blit(self._sky, (0, 0))
        self._draw_soil(surf, sim)
        self._draw_course_marks(surf, sim)
        self._draw_vehicle(surf, sim, state, r)
        self._draw_overlay(surf, sim, state, info)
        if self.mode == "human":
            pg.event.pump()
            pg.display.flip()
            assert self._clock is not None
            self._clock.tick(self.fps)
            return None
        pixels = pg.surfarray.pixels3d(surf)
        try:
            frame = np.array(np.transpose(pixels, (1, 0, 2)), dtype=np.uint8, copy=True)
        finally:
            del pixels  # unlock the surface
        return frame

    def close(self) -> None:
        """Close the window ("human" mode); further :meth:`render` calls raise. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self.mode == "human" and self._pg.display.get_init():
            self._pg.display.quit()
        self._window = None
        self._clock = None

    # ------------------------------------------------------------------ coordinates

    @property
    def view_range(self) -> tuple[float, float]:
        """World x [m] at the left and right edges of the last frame."""
        half = 0.5 * self.width / self.ppm
        return self._x_cam - half, self._x_cam + half

    def _px(self, x: Any) -> Any:
        return self.width / 2 + (np.asarray(x) - self._x_cam) * self.ppm

    def _py(self, y: Any) -> Any:
        return self.ground_row - np.asarray(y) * self.ppm

    def _pt(self, x: float, y: float) -> tuple[float, float]:
        return float(self._px(x)), float(self._py(y))

    def drawn_depth(self, depth: Any) -> Any:
        """Drawn depth [m] of a true depth below the original surface [m] (>= 0)."""
        d_max = self.max_drawn_depth
        return d_max * np.tanh(self.depth_exaggeration * np.maximum(np.asarray(depth, dtype=np.float64), 0.0) / d_max)

    def drawn_wheel_height(self, y_centre: Any, radius: float) -> Any:
        """Drawn height [m] of a wheel centre: its lowest point goes as deep as a rut of that depth."""
        y = np.asarray(y_centre, dtype=np.float64)
        return np.where(y < radius, radius - self.drawn_depth(radius - y), y)

    # ------------------------------------------------------------------ layers

    def _make_sky(self) -> pygame.Surface:
        pg = self._pg
        sky = pg.Surface((self.width, self.height))
        rows = max(self.ground_row, 1)
        for j in range(self.height):
            f = min(j / rows, 1.0)
            c = tuple(int(a + (b - a) * f) for a, b in zip(SKY_TOP, SKY_HORIZON))
            pg.draw.line(sky, c, (0, j), (self.width, j))
        return sky

    def _surface_profile(self, sim: Simulation, x0: float, x1: float) -> tuple[FloatArray, FloatArray]:
        """Left-track surface depth [m] (positive down) at x over [x0, x1]; 0 off the memory grid."""
        course = sim.course
        a = max(x0, course.origin)
        b = min(x1, course.origin + course.n_cells * course.cell_size)
        if b - a <= 2 * course.cell_size:
            return np.array([x0, x1]), np.zeros(2)
        x, d = sim.memory.rut_profile(sim.terrain_table, 0, a, b)
        x = np.asarray(x, dtype=np.float64)
        d = np.asarray(d, dtype=np.float64)
        d0 = d[0] if a <= x0 else 0.0
        d1 = d[-1] if b >= x1 else 0.0
        return np.concatenate(([min(x0, x[0])], x, [max(x1, x[-1])])), np.concatenate(([d0], d, [d1]))

    def _segment_spans(self, sim: Simulation, x0: float, x1: float) -> list[tuple[float, float, int]]:
        """Visible (start, end, segment index); the first segment extends behind, the last beyond."""
        segs = sim.course.segments
        spans = []
        for i, s in enumerate(segs):
            a = -math.inf if i == 0 else s.start
            b = math.inf if i == len(segs) - 1 else s.end
            lo, hi = max(a, x0), min(b, x1)
            if hi > lo:
                spans.append((lo, hi, i))
        return spans

    def _draw_soil(self, surf: pygame.Surface, sim: Simulation) -> None:
        pg = self._pg
        x0, x1 = self.view_range
        xs, depth = self._surface_profile(sim, x0 - 0.1, x1 + 0.1)
        ytop = -self.drawn_depth(depth)
        bottom = self.height + 2
        segs = sim.course.segments
        for lo, hi, i in self._segment_spans(sim, x0 - 0.1, x1 + 0.1):
            col = terrain_colour(segs[i].terrain.name)
            inner = (xs > lo) & (xs < hi)
            px = np.concatenate(([lo], xs[inner], [hi]))
            py = np.concatenate(([np.interp(lo, xs, ytop)], ytop[inner], [np.interp(hi, xs, ytop)]))
            top = list(zip(self._px(px).tolist(), self._py(py).tolist()))
            poly = [*top, (top[-1][0], bottom), (top[0][0], bottom)]
            pg.draw.polygon(surf, col, poly)
            # Strata: a few darker lines deeper down (only under the surface), so the soil reads as a volume.
            top_px = np.array(top)
            for k, depth_px in enumerate((40, 75)):
                yy = self.ground_row + depth_px
                if yy >= self.height:
                    continue
                below = top_px[:, 1] < yy - 3
                for i0, i1 in _runs(below):
                    pg.draw.line(surf, _shade(col, 0.93 - 0.03 * k), (top_px[i0, 0], yy), (top_px[i1, 0], yy), 2)
            # Compacted soil under the rut: a darker skin along the surface where it is sunk.
            if len(top) >= 2:
                pg.draw.lines(surf, _shade(col, 0.72), False, top, 3)
        # Segment boundaries (and the terrain name of each visible segment).
        for lo, hi, i in self._segment_spans(sim, x0, x1):
            if i > 0 and lo == segs[i].start:
                xb = float(self._px(lo))
                pg.draw.line(surf, (60, 45, 30), (xb, self.ground_row - 4), (xb, self.height), 3)
                for yy in range(self.ground_row - 60, self.ground_row - 4, 8):  # a dashed post above ground
                    pg.draw.line(surf, (90, 70, 50), (xb, yy), (xb, yy + 4), 2)
            if self._small is not None and hi - lo > 1.0:
                name = segs[i].terrain.name.replace("_", " ")
                img = self._small.render(name, True, _label_colour(terrain_colour(segs[i].terrain.name)))
                tx = float(self._px(lo)) + 6
                surf.blit(img, (tx, self.height - img.get_height() - 26))
        # The original surface y = 0, dashed.
        y0 = self.ground_row
        dash = 10
        start = math.floor(float(self._px(math.floor(x0))))
        for xpix in range(start, self.width, 2 * dash):
            pg.draw.line(surf, SURFACE_LINE, (xpix, y0), (xpix + dash, y0), 1)
        self._draw_scale(surf, x0, x1)

    def _draw_scale(self, surf: pygame.Surface, x0: float, x1: float) -> None:
        """Ticks every metre on the original surface and a ruler along the bottom, labelled every 5 m."""
        pg = self._pg
        y0 = self.ground_row
        ruler = self.height - 14
        strip = pg.Surface((self.width, self.height - ruler + 8), pg.SRCALPHA)
        strip.fill((255, 255, 255, 110))
        surf.blit(strip, (0, ruler - 8))
        pg.draw.line(surf, (60, 50, 40), (0, ruler), (self.width, ruler), 1)
        for m in range(math.floor(x0), math.ceil(x1) + 1):
            xp = float(self._px(m))
            major = m % 5 == 0
            pg.draw.line(surf, SURFACE_LINE, (xp, y0 - 3), (xp, y0 + 3), 2 if major else 1)
            pg.draw.line(surf, (60, 50, 40), (xp, ruler), (xp, ruler - (8 if major else 4)), 2 if major else 1)
            if major and self._small is not None:
                img = self._small.render(f"{m} m", True, (50, 40, 30))
                surf.blit(img, (xp - img.get_width() / 2, ruler + 2))

    def _draw_course_marks(self, surf: pygame.Surface, sim: Simulation) -> None:
        """Start and finish posts of the course."""
        pg = self._pg
        x0, x1 = self.view_range
        for xm, label in ((sim.course.start, "START"), (sim.course.end, "FINISH")):
            if not (x0 - 1.0 <= xm <= x1 + 1.0):
                continue
            xp = float(self._px(xm))
            top = float(self._py(2.2))
            pg.draw.line(surf, (80, 80, 80), (xp, self.ground_row), (xp, top), 3)
            flag = [(xp, top), (xp + 34, top + 9), (xp, top + 18)]
            if label == "FINISH":
                for k in range(4):  # chequered
                    for j in range(2):
                        c = (20, 20, 20) if (k + j) % 2 == 0 else (245, 245, 245)
                        pg.draw.rect(surf, c, (xp + 1 + 8 * k, top + 9 * j, 8, 9))
            else:
                pg.draw.polygon(surf, (220, 60, 40), flag)
            if self._small is not None:
                img = self._small.render(label, True, TEXT)
                surf.blit(img, (xp + 4, top - img.get_height() - 2))

    def _draw_vehicle(self, surf: pygame.Surface, sim: Simulation, state: FloatArray, r: float) -> None:
        pg = self._pg
        vp = sim.vehicle_params
        n_axles = len(vp.axle_stations)
        left = [2 * a for a in range(n_axles)]
        wy = state[[FIRST_WHEEL + w for w in left], B_Y]
        wy_draw = self.drawn_wheel_height(wy, r)
        dy = float(np.mean(wy_draw - wy))  # the hull follows its wheels down
        # Hull: local frame at the CG, x forward; the belly at the wheel-centre line
        # (the CG is cg_height above the wheel centres), the wheels overlap its side.
        hx, hy, pitch = float(state[HULL_ROW, B_X]), float(state[HULL_ROW, B_Y]) + dy, float(state[HULL_ROW, B_ANGLE])
        length, height = float(vp.hull_length), float(vp.hull_height)
        front_axle = vp.cg_station - vp.axle_stations[0]
        rear_axle = vp.cg_station - vp.axle_stations[-1]
        xc = 0.5 * (front_axle + rear_axle)
        xf, xr = xc + 0.5 * length, xc - 0.5 * length
        yb, yt = -vp.cg_height, -vp.cg_height + height
        body = [(xr, yb + 0.30 * height), (xr + 0.06 * length, yb), (xf - 0.14 * length, yb),
                (xf, yb + 0.40 * height), (xf - 0.20 * length, yt), (xr + 0.02 * length, yt),
                (xr, yt - 0.08 * height)]
        c, s = math.cos(pitch), math.sin(pitch)

        def world(points: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
            return [self._pt(hx + c * u - s * v, hy + s * u + c * v) for u, v in points]

        pg.draw.polygon(surf, HULL, world(body))
        pg.draw.polygon(surf, HULL_DARK, world(body), 2)
        # A side stripe (the hull's chine line) and a turret with its gun.
        chine = yb + 0.55 * height
        pg.draw.line(surf, HULL_DARK, *world([(xr + 0.01 * length, chine), (xf - 0.08 * length, chine)]), 1)
        tx0, tx1 = xc - 0.02 * length, xc + 0.24 * length
        th = 0.38 * height
        turret = [(tx0, yt), (tx0 + 0.03 * length, yt + th), (tx1 - 0.04 * length, yt + th), (tx1, yt)]
        gun_y = yt + 0.6 * th
        gun = [(tx1 - 0.02 * length, gun_y - 0.03), (tx1 + 0.30 * length, gun_y - 0.03),
               (tx1 + 0.30 * length, gun_y + 0.03), (tx1 - 0.02 * length, gun_y + 0.03)]
        pg.draw.polygon(surf, HULL_DARK, world(gun))
        pg.draw.polygon(surf, TURRET, world(turret))
        pg.draw.polygon(surf, HULL_DARK, world(turret), 2)
        # Left wheels, drawn over the hull.
        rp = max(2, round(r * self.ppm))
        for a, w in enumerate(left):
            x, ang = float(state[FIRST_WHEEL + w, B_X]), float(state[FIRST_WHEEL + w, B_ANGLE])
            cx, cy = self._pt(x, float(wy_draw[a]))
            centre = (round(cx), round(cy))
            pg.draw.circle(surf, TIRE, centre, rp)
            pg.draw.circle(surf, TIRE_EDGE, centre, rp, 2)
            # Tread blocks on the sidewall edge, turning with the wheel.
            for j in range(16):
                t = ang + j * 2 * math.pi / 16
                p0 = (cx + (rp - 2) * math.cos(t), cy - (rp - 2) * math.sin(t))
                p1 = (cx + (rp - 7) * math.cos(t), cy - (rp - 7) * math.sin(t))
                pg.draw.line(surf, (62, 62, 64), p0, p1, 2)
            rim = max(2, int(0.58 * rp))
            pg.draw.circle(surf, RIM, centre, rim)
            for j in range(5):
                t = ang + j * 2 * math.pi / 5
                p1 = (cx + (rim - 2) * math.cos(t), cy - (rim - 2) * math.sin(t))
                pg.draw.line(surf, SPOKE, centre, p1, 3)
            pg.draw.circle(surf, HUB, centre, max(2, int(0.2 * rp)))
            mark = (cx + (rp - 4) * math.cos(ang), cy - (rp - 4) * math.sin(ang))
            pg.draw.circle(surf, MARK, (round(mark[0]), round(mark[1])), max(2, rp // 9))

    def _draw_overlay(self, surf: pygame.Surface, sim: Simulation, state: FloatArray,
                      info: Mapping[str, Any] | None) -> None:
        if self._font is None:
            return
        pg = self._pg
        info = info or {}

        def get(key: str, default: Any) -> float:
            v = info.get(key)
            try:
                return float(np.mean(v)) if v is not None else float(default())
            except (TypeError, ValueError):
                return float(default())

        t = get("time_s", lambda: sim.time)
        v = get("speed_mps", lambda: sim.speed)
        x = get("position_m", lambda: sim.position)
        slip = get("mean_slip", lambda: float(np.mean(sim.wheel_slip)))
        sink = get("sinkage_m", lambda: float(np.mean(sim.wheel_sinkage)))  # below the surface met
        depth = get("mean_depth_m", lambda: float(np.mean(sim.wheel_depth)))  # below the original ground
        terrain = sim.course.segments[sim.course.segment_at(float(state[FIRST_WHEEL, B_X]))].terrain.name
        lines = [
            f"time {t:.2f} s,  distance {x:.2f} m",
            f"speed {config.mps_to_kmh(v):.1f} km/h ({v:.2f} m/s)",
            f"slip {slip:+.3f},  sinkage {sink * 100:.1f} cm,  depth {depth * 100:.1f} cm",
            f"{terrain.replace('_', ' ')},  pitch {config.rad_to_deg(state[HULL_ROW, B_ANGLE]):+.1f} deg",
        ]
        imgs = [self._font.render(s, True, TEXT) for s in lines]
        pad = 6
        w = max(i.get_width() for i in imgs) + 2 * pad
        h = sum(i.get_height() for i in imgs) + 2 * pad
        panel = pg.Surface((w, h), pg.SRCALPHA)
        panel.fill((255, 255, 255, 170))
        surf.blit(panel, (8, 8))
        yy = 8 + pad
        for img in imgs:
            surf.blit(img, (8 + pad, yy))
            yy += img.get_height()
        if self._small is not None:
            note = self._small.render(f"depths below the surface x{self.depth_exaggeration:g}", True, (60, 60, 70))
            surf.blit(note, (self.width - note.get_width() - 8, 8))

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
