"""The contact kernel (``softsoil_env.physics.contact``): its settings vector, the suspension spring's
geometry, what a wheel meets (the surface ahead of a stopped wheel), and the hull's belly contact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softsoil_env.layout import (
    B_ANGLE,
    B_OMEGA,
    B_VX,
    B_VY,
    B_X,
    B_Y,
    BODY_COLUMNS,
    K_DIR_LENGTH,
    K_DT,
    K_FADE,
    K_FLOOR,
    K_RELAX,
    N_WHEELS,
    S_X,
    S_Y,
    SUSPENSION_COLUMNS,
)
from softsoil_env.params import G, ModelParams, ParameterError, SimulationParams
from softsoil_env.physics import contact

from helpers import STEPS_PER_S, make_sim


def test_kernel_params_pack_the_simulation_settings() -> None:
    m = ModelParams(relaxation_length=0.3, slip_speed_floor=0.07, resistance_fade_speed=0.02,
                    travel_direction_length=0.04)
    kp = contact.kernel_params(SimulationParams(physics_dt=0.002, control_dt=0.05, model=m))
    assert kp[[K_DT, K_RELAX, K_FLOOR, K_FADE, K_DIR_LENGTH]].tolist() == [0.002, 0.3, 0.07, 0.02, 0.04]


def test_spring_geometry_length_and_rate() -> None:
    """The anchor rotates with the hull's pitch; the length is the anchor-wheel distance, the unit
    vector points from the anchor to the wheel, and the lengthening rate is the length's time
    derivative (a central difference of the bodies moved by their velocities)."""
    hull, wheel = np.zeros(BODY_COLUMNS), np.zeros(BODY_COLUMNS)
    hull[[B_X, B_Y, B_VX, B_VY, B_ANGLE, B_OMEGA]] = (1.0, 0.9, 2.0, -0.3, 0.1, 0.4)
    wheel[[B_X, B_Y, B_VX, B_VY]] = (-0.2, 0.45, 2.1, 0.2)
    susp = np.zeros(SUSPENSION_COLUMNS)
    susp[[S_X, S_Y]] = (-1.1, -0.3)
    rx, ry, nx, ny, length, rate = contact.spring_geometry(hull, wheel, susp)
    c, s = math.cos(0.1), math.sin(0.1)
    assert (rx, ry) == pytest.approx((c * -1.1 - s * -0.3, s * -1.1 + c * -0.3), rel=1e-14)
    dx, dy = -0.2 - (1.0 + rx), 0.45 - (0.9 + ry)
    assert length == pytest.approx(math.hypot(dx, dy), rel=1e-14)
    assert (nx, ny) == pytest.approx((dx / length, dy / length), rel=1e-14)

    def length_at(t: float) -> float:
        h, w = hull.copy(), wheel.copy()
        h[[B_X, B_Y, B_ANGLE]] += t * h[[B_VX, B_VY, B_OMEGA]]
        w[[B_X, B_Y]] += t * w[[B_VX, B_VY]]
        return contact.spring_geometry(h, w, susp)[4]

    dt = 1e-6
    assert rate == pytest.approx((length_at(dt) - length_at(-dt)) / (2 * dt), rel=1e-6)


def test_a_stopped_wheel_meets_the_soil_ahead() -> None:
    """Standstill after driving forward: each front wheel's sinkage is measured from the surface ahead
    (virgin soil), not from an average with its own rut behind, so it equals its depth below the
    original surface (before: 78 mm against a depth of 113 mm), and it meets the resistance of
    climbing out of its hole when it starts again."""
    sim = make_sim("dry_sand")
    for _ in range(2 * STEPS_PER_S):
        sim.step(np.full(N_WHEELS, 2500.0))
    for _ in range(6 * STEPS_PER_S):
        sim.step(np.zeros(N_WHEELS))
    assert abs(sim.speed) < 0.02 and sim.position > 2.0
    front = slice(0, 2)
    np.testing.assert_allclose(sim.wheel_sinkage[front], sim.wheel_depth[front], rtol=0.02)
    assert np.all(sim.wheel_depth[front] > 0.09)


def test_belly_carries_a_vehicle_the_wheels_cannot() -> None:
    """Snow cannot carry the 24 klb LAV on its wheels: they sink to their axles and the hull's belly
    meets the soil; settled, the wheels and the belly together carry the weight (static equilibrium).
    Without the hull contact the hull passes into the soil, and the settle is refused."""
    sim = make_sim("snow", gvw_klb=24)
    weight = sim.vehicle_params.gross_mass * G
    assert sim.belly_load > 0.2 * weight
    assert float(np.sum(sim.wheel_load) + sim.belly_load) == pytest.approx(weight, rel=0.01)
    assert np.all(sim.wheel_depth > 0.9 * sim.vehicle_params.tire.radius)
    with pytest.raises(ParameterError, match="left physical bounds"):
        make_sim("snow", gvw_klb=24, model=ModelParams(hull_contact=False))

