"""The side-view renderer: frames, determinism, read-only access, lazy pygame import."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from softsoil_env import config
from softsoil_env.envs.rendering import DependencyNotInstalled, Renderer, terrain_colour
from softsoil_env.params import SimulationParams
from softsoil_env.physics import terrain
from softsoil_env.physics.simulation import Simulation

pytest.importorskip("pygame")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _headless(monkeypatch: pytest.MonkeyPatch) -> None:
    """No display on the test machines."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")


def make_sim(name: str = "dry_sand") -> Simulation:
    return Simulation(config.load_vehicle(gvw_klb=28), terrain.Course.uniform(config.load_terrain(name)),
                      SimulationParams(settle_time=1.0))


@pytest.fixture
def renderer() -> Iterator[Renderer]:
    r = Renderer("rgb_array")
    yield r
    r.close()


def test_rgb_array_frame(renderer: Renderer) -> None:
    frame = renderer.render(make_sim())
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (400, 960, 3)
    assert frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10  # not a single colour


def test_custom_size() -> None:
    r = Renderer("rgb_array", width=320, height=200, pixels_per_metre=30.0)
    try:
        frame = r.render(make_sim())
        assert frame is not None and frame.shape == (200, 320, 3)
    finally:
        r.close()


def test_deterministic(renderer: Renderer) -> None:
    sim = make_sim()
    a = renderer.render(sim)
    b = renderer.render(sim)
    assert a is not None and b is not None
    assert np.array_equal(a, b)
    other = Renderer("rgb_array")
    try:
        c = other.render(sim)
        assert c is not None and np.array_equal(a, c)
    finally:
        other.close()


def test_render_only_reads(renderer: Renderer) -> None:
    sim = make_sim()
    for _ in range(10):
        sim.step([2000.0] * 8)
    state = sim.vehicle.state.copy()
    compaction = sim.memory.compaction.copy()
    out, wheel_state, t = sim.out.copy(), sim.wheel_state.copy(), sim.time
    renderer.render(sim)
    renderer.render(sim, {"time_s": 1.0, "speed_mps": 2.0})
    assert np.array_equal(sim.vehicle.state, state)
    assert np.array_equal(sim.vehicle.read_state(), state)  # the pymunk bodies did not move either
    assert np.array_equal(sim.memory.compaction, compaction)
    assert np.array_equal(sim.out, out)
    assert np.array_equal(sim.wheel_state, wheel_state)
    assert sim.time == t


def test_picture_changes_when_driving(renderer: Renderer) -> None:
    sim = make_sim()
    before = renderer.render(sim)
    for _ in range(40):
        sim.step([2000.0] * 8)
    assert sim.position > 1.0
    after = renderer.render(sim)
    assert before is not None and after is not None
    assert not np.array_equal(before, after)
    assert np.mean(np.any(before != after, axis=2)) > 0.01


def test_info_overrides_overlay(renderer: Renderer) -> None:
    sim = make_sim()
    a = renderer.render(sim)
    b = renderer.render(sim, {"time_s": 123.0, "speed_mps": 9.9, "position_m": 42.0, "mean_slip": 0.5,
                              "sinkage_m": np.full(8, 0.07), "mean_depth_m": 0.1})
    assert a is not None and b is not None
    assert not np.array_equal(a, b)


def test_ruts_and_sunk_wheels_are_drawn(renderer: Renderer) -> None:
    sim = make_sim()
    for _ in range(40):
        sim.step([2000.0] * 8)
    _, depth = sim.memory.rut_profile(sim.terrain_table, 0, -2.0, 0.0)
    assert depth.max() > 0.02  # there is a rut behind the vehicle
    renderer.render(sim)
    # The drawn rut is at least (almost) the exaggerated depth, and sunk wheels reach below y = 0.
    assert renderer.drawn_depth(0.05) == pytest.approx(0.05 * renderer.depth_exaggeration, rel=0.05)
    r = sim.vehicle_params.tire.radius
    y = sim.vehicle.state[1:9:2, 1]
    assert np.all(renderer.drawn_wheel_height(y, r) - r < y - r)
    # Deep sinkage stays in the frame.
    assert renderer.drawn_depth(10.0) < (renderer.height - renderer.ground_row) / renderer.ppm


def test_mixed_course_and_course_end() -> None:
    t = config.load_terrain
    course = terrain.Course([terrain.Segment(0.0, 3.0, t("dry_sand")), terrain.Segment(3.0, 5.0, t("snow")),
                             terrain.Segment(5.0, 8.0, t("heavy_clay"))])
    sim = Simulation(config.load_vehicle(gvw_klb=28), course, SimulationParams(settle_time=0.5))
    r = Renderer("rgb_array")
    try:
        frame = r.render(sim)
        assert frame is not None and frame.shape == (400, 960, 3)
        # The snow segment (x = 3..5 m) shows its colour just below the surface.
        col = int(r._px(4.0))
        row = r.ground_row + 10
        assert np.abs(frame[row, col].astype(int) - terrain_colour("snow")).max() <= 12
    finally:
        r.close()


def test_terrain_colours() -> None:
    sand, clay, snow = terrain_colour("dry_sand"), terrain_colour("heavy_clay"), terrain_colour("snow")
    assert sand[0] > sand[2] and sand[1] > sand[2]  # yellowish
    assert sum(clay) < sum(sand) < sum(snow)
    assert min(snow) > 220
    assert terrain_colour("my_gravel") == terrain_colour("my_gravel")


def test_human_mode_headless() -> None:
    r = Renderer("human", fps=1000)
    try:
        assert r.render(make_sim()) is None
    finally:
        r.close()
    r.close()  # idempotent
    with pytest.raises(RuntimeError):
        r.render(make_sim())


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="render mode"):
        Renderer("ansi")
    with pytest.raises(ValueError):
        Renderer("rgb_array", pixels_per_metre=0.0)
    with pytest.raises(ValueError):
        Renderer("rgb_array", depth_exaggeration=0.5)


def _python(code: str, **env: str) -> str:
    e = {**os.environ, "SDL_VIDEODRIVER": "dummy", **env}
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=e, capture_output=True, text=True, timeout=120,
                         check=True)
    return res.stdout.strip()


def test_import_does_not_import_pygame() -> None:
    assert _python("import softsoil_env.envs.rendering, sys; print('pygame' in sys.modules)") == "False"


def test_missing_pygame_message() -> None:
    code = ("import sys; sys.modules['pygame'] = None\n"
            "from softsoil_env.envs.rendering import Renderer, DependencyNotInstalled\n"
            "import gymnasium.error\n"
            "try:\n"
            "    Renderer('rgb_array')\n"
            "except ImportError as e:\n"
            "    print(isinstance(e, gymnasium.error.DependencyNotInstalled), e)\n")
    out = _python(code)
    assert out.startswith("True")
    assert "pip install softsoil_env[render]" in out
    assert issubclass(DependencyNotInstalled, ImportError)


def test_save_frame(renderer: Renderer, tmp_path: Path) -> None:
    import pygame

    sim = make_sim()
    for _ in range(40):
        sim.step([2000.0] * 8)
    frame = renderer.render(sim)
    assert frame is not None
    path = tmp_path / "frame.png"
    pygame.image.save(pygame.surfarray.make_surface(np.ascontiguousarray(frame.transpose(1, 0, 2))), str(path))
    back = pygame.surfarray.array3d(pygame.image.load(str(path))).transpose(1, 0, 2)
    assert np.array_equal(back, frame)
