"""The 8x8 vehicle (``softsoil_env.physics.vehicle`` and its :class:`~softsoil_env.params.VehicleParams`):
the static spring closed form, and a reset restoring the pymunk model in place of building one."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from softsoil_env import config
from softsoil_env.layout import N_AXLES, N_WHEELS
from softsoil_env.params import G

from helpers import make_sim


@pytest.mark.parametrize("changes", [
    {},
    {"cg_station": 1.2},
    {"cg_station": 2.6, "axle_stations": (0.0, 1.0, 2.0, 4.0)},
    {"gross_mass": 20000.0, "wheel_mass": 150.0},
])
def test_static_spring_forces_balance_the_hull(changes: dict) -> None:
    """Static spring forces: per side they carry half the hull weight with no moment
    about the CG, and equal the closed form of a linear share under a rigid hull,
    ``F_k = H/n - H xbar (x_k - xbar) / sum (x - xbar)^2`` with x ahead of the CG."""
    veh = replace(config.load_vehicle(), **changes)
    f = veh.static_spring_forces()
    half = 0.5 * veh.hull_mass * G
    x = veh.cg_station - np.asarray(veh.axle_stations)
    assert f.shape == (N_AXLES,)
    assert np.sum(f) == pytest.approx(half, rel=1e-12)
    assert abs(float(np.dot(f, x))) <= 1e-10 * half * np.max(np.abs(x))
    xbar = x.mean()
    closed = half / len(x) - half * xbar * (x - xbar) / np.sum((x - xbar) ** 2)
    np.testing.assert_allclose(f, closed, rtol=1e-10)


def test_a_reset_reuses_the_vehicle_and_replays_bit_for_bit() -> None:
    """Reset restores the slot's vehicle (same bodies, its groove joints re-initialised in place) instead of
    building a new one: the joints carry no impulse into the next episode, which is bit-identical to
    the same episode of a vehicle built afresh."""
    rng = np.random.default_rng(11)
    torques = rng.uniform(-3000.0, 3000.0, size=(40, N_WHEELS))
    fresh = make_sim("dry_sand", settle_time=0.25)
    used = make_sim("dry_sand", settle_time=0.25)
    for tq in torques[::-1]:
        used.step(tq)  # a different history first
    vehicle = used.vehicle
    grooves = list(vehicle._grooves)
    assert any(g.impulse > 0.0 for g in grooves)  # the joints carry the wheels' loads
    vehicle.restore()
    assert vehicle._grooves == grooves and all(g.impulse == 0.0 for g in grooves)
    assert all(g in vehicle.space.constraints for g in grooves)
    used.reset()
    assert used.vehicle is vehicle  # restored, not rebuilt
    for tq in torques:
        fresh.step(tq)
        used.step(tq)
    np.testing.assert_array_equal(used.vehicle.state, fresh.vehicle.state)
    np.testing.assert_array_equal(used.wheel_state, fresh.wheel_state)
    np.testing.assert_array_equal(used.memory.memory, fresh.memory.memory)

