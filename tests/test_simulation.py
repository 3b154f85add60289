"""Physics checks of the planar 8x8 vehicle on soil through :class:`softsoil_env.physics.simulation.Simulation`.

Each test checks a property that follows from ``docs/model.md`` (sections 5,
7 and 8) and can fail: static equilibrium (the soil carries the weight, shared as the
static spring forces say), no drift without torque, no free energy while coasting,
left/right symmetry, rolling back on a grade, determinism, parameter validation,
placement at equilibrium, the default physics step's accuracy and the motion
resistance on sand. The multi-pass effect of the ruts is in ``test_terrain.py``, the
contact kernel's own rules in ``test_contact.py``, the vehicle's closed forms in
``test_vehicle.py`` and the storage and C stepping in ``test_backend.py``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from softsoil_env import config
from softsoil_env.layout import N_AXLES, N_WHEELS
from softsoil_env.params import G, ModelParams, ParameterError, SimulationParams
from softsoil_env.physics import terrain
from softsoil_env.physics.simulation import Simulation

from helpers import PHYSICS_DT, STEPS_PER_S, SUBSTEPS_PER_S, make_sim

TERRAINS = ("dry_sand", "lean_clay")


def energy_tolerance(e0: float) -> float:
    """Allowed energy rise [J]: rounding of the total plus pymunk's constraint-solver noise."""
    return 1e-6 * abs(e0) + 2.0


def contact_elastic_energy(sim: Simulation, dy: float = 2e-4) -> float:
    """Elastic energy [J] stored in the tires and the soil under all wheels.

    The work the contacts return if every wheel is lifted, with the soil history
    frozen, until it carries nothing: ``sum_w int W_w dy`` along the elastic branch
    (tire carcass deflection and Wong's unloading line from the deepest compaction,
    present depth included). ``W_w(y)`` is evaluated by the simulation's own substep
    with the pymunk step bypassed; every piece of simulation state is restored after,
    so the run is not disturbed (bit for bit).
    """
    veh = sim.vehicle
    state0 = veh.read_state().copy()
    saved = (sim.wheel_state.copy(), sim.memory.compaction.copy(), sim.out.copy(), sim.extra.copy(),
             sim.force.copy(), sim.storage.scalars[sim.slot].copy(), sim.storage.raw_out[sim.slot].copy())

    def restore() -> None:
        sim.wheel_state[:] = saved[0]
        sim.memory.compaction[:] = saved[1]
        sim.out[:] = saved[2]
        sim.extra[:] = saved[3]
        sim.force[:] = saved[4]
        sim.storage.scalars[sim.slot] = saved[5]
        sim.storage.raw_out[sim.slot] = saved[6]

    count = int(sim.storage.count[sim.slot])
    veh.push_and_step = lambda dt: None  # type: ignore[method-assign]
    try:
        def loads(lift: float, wheel_state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            lifted = state0.copy()
            lifted[1:, 1] += lift
            veh.write_state(lifted)
            restore()
            sim.wheel_state[:] = wheel_state
            sim.substep()
            return sim.wheel_load.copy(), sim.wheel_state.copy()

        # One evaluation in place records the present depth in each wheel's history,
        # so that lifting follows the unloading line; keep the slip state as it was.
        _, history = loads(0.0, saved[0])
        history[:, 0] = saved[0][:, 0]
        prev = loads(0.0, history)[0]
        total, lift = 0.0, 0.0
        while np.any(prev > 0.0):
            lift += dy
            assert lift < 0.5, "a wheel still carries load 0.5 m above its position"
            cur = loads(lift, history)[0]
            total += 0.5 * float(np.sum(prev + cur)) * dy
            prev = cur
    finally:
        veh._bind_fast_io()
        veh.write_state(state0)
        restore()
        sim.storage.count[sim.slot] = count
    return total


# --------------------------------------------------------------------------- static equilibrium


@pytest.mark.parametrize("terrain_name", TERRAINS)
@pytest.mark.parametrize("gvw_klb", [24, 28, 32])
def test_settled_vehicle_carries_its_weight(terrain_name: str, gvw_klb: float) -> None:
    """Static equilibrium: at rest the soil reactions of the 8 wheels sum to m g.

    Settling takes 6 s here, not the default 3 s: on dry sand the heave/pitch mode is
    lightly damped and at 32 klb still carries a 1.8 % load oscillation after 3 s
    (it halves about every 0.5 s; lean clay is settled to 0.2 % after 3 s). The sum
    is checked at the end and averaged over the last 0.5 s of settling. Each wheel
    must also carry its share as the static spring forces predict (spring force of
    its axle plus the unsprung weight): the spring preloads are set so that a level
    hull is in equilibrium, and unequal sinkage only tilts the hull slightly.
    """
    sim = make_sim(terrain_name, gvw_klb, settle_time=5.5)
    veh = sim.vehicle_params
    weight = veh.gross_mass * G
    totals = []
    for _ in range(SUBSTEPS_PER_S // 2):
        sim.substep()
        totals.append(float(np.sum(sim.wheel_load)))
    state = sim.vehicle.read_state()
    assert np.max(np.abs(state[:, 3])) < 5e-3, f"not at rest: vertical speeds {state[:, 3]} m/s"
    assert totals[-1] == pytest.approx(weight, rel=5e-3), f"sum W = {totals[-1]:.1f} N, m g = {weight:.1f} N"
    assert np.mean(totals) == pytest.approx(weight, rel=5e-3), \
        f"mean sum W over 0.5 s = {np.mean(totals):.1f} N, m g = {weight:.1f} N"
    # Measured: |sum W / m g - 1| <= 3e-4 (end) and 7e-4 (0.5 s mean) on dry sand, 4e-7 on lean clay.
    share = np.repeat(veh.static_spring_forces(), 2) + veh.wheel_mass * G
    # Measured: within 0.3 % on dry sand, 0.03 % on lean clay.
    np.testing.assert_allclose(sim.wheel_load, share, rtol=0.01,
                               err_msg="wheel loads differ from the static spring distribution")


@pytest.mark.parametrize("terrain_name", TERRAINS)
def test_no_torque_on_level_soil_stays_put(terrain_name: str) -> None:
    """No motion, no torque: a settled vehicle without drive torque on level soil stays put.

    The first axle drifts less than 1 cm in 10 s after settling (measured: 0.12 mm on
    dry sand, 5 um on lean clay).
    """
    sim = make_sim(terrain_name)
    x0 = sim.position
    drift = 0.0
    for _ in range(10 * STEPS_PER_S):
        sim.step(np.zeros(N_WHEELS))
        drift = max(drift, abs(sim.position - x0))
    assert drift < 0.01, f"drift {drift:.4g} m in 10 s without torque"
    assert abs(sim.speed) < 0.01, f"still moving at {sim.speed:.4g} m/s"


# --------------------------------------------------------------------------- energy


@pytest.mark.parametrize("terrain_name", TERRAINS)
def test_coasting_vehicle_never_gains_energy(terrain_name: str) -> None:
    """No free energy: an unpowered vehicle coasting on level soil only loses energy.

    From 6 m/s with zero torque, the mechanical energy (kinetic + gravity + springs)
    after every substep for 8 s never rises above its running minimum by more than
    rounding and constraint-solver noise, while the vehicle rolls (on dry sand its
    motion resistance, about 0.09 of its weight, stops it after about 7 s; after that
    sim.energy() alone may rise a little as the braking pitch relaxes and the tires and
    soil give back elastic energy that it does not count, which the next test checks
    with the contact elastic energy included).
    """
    sim = make_sim(terrain_name)
    sim.reset(initial_speed=6.0)
    e0 = sim.energy()
    kinetic0 = sim.vehicle.kinetic_energy()
    energy = [e0]
    speed = [sim.speed]
    for _ in range(8 * SUBSTEPS_PER_S):
        sim.substep()
        energy.append(sim.energy())
        speed.append(float(sim.vehicle.read_state()[0, 2]))
    e = np.array(energy)
    v = np.array(speed)
    rolling = np.flatnonzero(v <= 0.01)
    n_rolling = int(rolling[0]) if rolling.size else len(v)
    assert n_rolling > 4 * SUBSTEPS_PER_S, f"came to rest after only {n_rolling * PHYSICS_DT:.2f} s"
    e_roll = e[:n_rolling]
    rise = e_roll - np.minimum.accumulate(e_roll)
    k = int(np.argmax(rise))
    assert rise[k] <= energy_tolerance(e0), \
        f"energy rose {rise[k]:.4g} J above its running minimum at t = {k * PHYSICS_DT:.3f} s (E0 = {e0:.1f} J)"
    assert e[-1] < e0 - 0.2 * kinetic0, f"lost only {e0 - e[-1]:.1f} J of {kinetic0:.1f} J kinetic energy"
    assert v[-1] < 0.9 * 6.0, f"did not slow down: {v[-1]:.3f} m/s after 8 s"


def test_vehicle_coasting_to_rest_gains_no_energy_counting_contact_elasticity() -> None:
    """No free energy at rest: once a coasting vehicle has stopped, the energy of the
    vehicle plus the elastic energy stored in its tires and the soil under them does
    not rise.

    On dry sand the vehicle coasts to rest from 3 m/s in about 7.5 s. From then to
    10 s, sim.energy() alone rises by up to 28.4 J (the nose-down pitch of braking
    relaxes and load returns from the front tires, which are more deflected, to the
    rear), but with the contact elastic energy counted the largest rise measured is
    0.7 J.
    """
    sim = make_sim("dry_sand")
    sim.reset(initial_speed=3.0)
    e0 = sim.energy()
    while sim.time < 10.0 - 1e-9 and float(sim.vehicle.read_state()[0, 2]) > 0.01:
        sim.substep()
    assert sim.time < 9.0, f"still rolling at {sim.time:.2f} s: {sim.speed:.4g} m/s"
    total = []
    while sim.time < 10.0 - 1e-9:
        sim.substep()
        total.append(sim.energy() + contact_elastic_energy(sim))
    t = np.array(total)
    rise = t - np.minimum.accumulate(t)
    assert rise.max() <= energy_tolerance(e0), \
        f"energy incl. contact elasticity rose {rise.max():.4g} J after the vehicle came to rest"


# --------------------------------------------------------------------------- symmetry


@pytest.mark.parametrize("terrain_name", TERRAINS)
def test_left_and_right_wheels_agree_on_a_symmetric_course(terrain_name: str) -> None:
    """Left/right symmetry: with equal torques on a uniform course, wheels 2a and 2a+1
    carry the same load, sink the same and slip the same (to 1e-9 relative)."""
    sim = make_sim(terrain_name)
    for _ in range(3 * STEPS_PER_S):
        sim.step(np.full(N_WHEELS, 2500.0))
    assert sim.speed > 1.0, f"the vehicle hardly moved ({sim.speed:.3g} m/s)"
    for name, values in (("load", sim.wheel_load), ("sinkage", sim.wheel_sinkage), ("slip", sim.wheel_slip),
                         ("tire deflection", sim.tire_deflection), ("spin", sim.wheel_spin)):
        left, right = values[0::2], values[1::2]
        scale = np.max(np.abs(values))
        assert scale > 0.0, f"{name} is zero on every wheel"
        np.testing.assert_allclose(right, left, rtol=1e-9, atol=1e-12 * scale, err_msg=f"{name} left vs right")
    wheels = sim.vehicle.state[1:, :6]
    np.testing.assert_allclose(wheels[1::2], wheels[0::2], rtol=1e-9, atol=1e-9,
                               err_msg="wheel body states left vs right")


# --------------------------------------------------------------------------- grade


@pytest.mark.parametrize(("model", "holds", "rolls"), [(ModelParams(), 10.0, 20.0), (ModelParams.paper(), None, 10.0)],
                         ids=["extended", "paper"])
def test_unpowered_vehicle_on_a_grade(model: ModelParams, holds: float | None, rolls: float) -> None:
    """Grade: with zero torque the vehicle rolls back down a steep dry-sand slope, no faster than
    gravity alone would take it (soil resistance only brakes), while on level ground it does not
    move. With the model's full motion resistance (bulldozing and compaction out of the static
    sinkage, about 0.2 of the weight per wheel at the start) it stays put on 10 deg and rolls
    back on 20 deg; the paper's model, with less than half that resistance, rolls back on 10 deg."""
    level = make_sim("dry_sand", model=model)
    x_level = level.position
    for _ in range(2 * STEPS_PER_S):
        level.step(np.zeros(N_WHEELS))
    assert abs(level.position - x_level) < 0.01, f"level ground: moved {level.position - x_level:.4g} m"
    if holds is not None:
        sim = make_sim("dry_sand", grade=math.radians(holds), model=model)
        x0 = sim.position
        for _ in range(2 * STEPS_PER_S):
            sim.step(np.zeros(N_WHEELS))
        assert abs(sim.position - x0) < 0.5, f"{holds:g} deg slope: moved {sim.position - x0:.4g} m in 2 s"
    grade = math.radians(rolls)
    slope = make_sim("dry_sand", grade=grade, model=model)
    x_slope, v_slope = slope.position, slope.speed
    for _ in range(2 * STEPS_PER_S):
        slope.step(np.zeros(N_WHEELS))
    assert slope.position < x_slope - 1.0, f"{rolls:g} deg slope: moved {slope.position - x_slope:.4g} m in 2 s"
    assert slope.speed < 0.0
    accel = (slope.speed - v_slope) / 2.0
    assert -G * math.sin(grade) < accel < 0.0, \
        f"rolling back at {accel:.3f} m/s^2; gravity alone gives {-G * math.sin(grade):.3f} m/s^2"


# --------------------------------------------------------------------------- determinism


def test_identical_simulations_are_bit_identical() -> None:
    """Determinism: two simulations built identically and driven by the same torque
    sequence give bit-identical states, and so does a reset one replaying it."""
    rng = np.random.default_rng(7)
    torques = rng.uniform(1500.0, 3000.0, size=(60, N_WHEELS))
    a = make_sim("dry_sand")
    b = make_sim("dry_sand")

    def run(sim: Simulation) -> tuple[np.ndarray, ...]:
        for tq in torques:
            sim.step(tq)
        return sim.vehicle.state.copy(), sim.out.copy(), sim.memory.compaction.copy(), sim.wheel_state.copy()

    ra = run(a)
    rb = run(b)
    a.reset()
    rc = run(a)
    assert ra[0][1, 0] > 1.0, f"the vehicle hardly moved ({ra[0][1, 0]:.3g} m): a weak check"
    for name, x, y, z in zip(("state", "soil outputs", "compaction", "wheel state"), ra, rb, rc):
        assert np.array_equal(x, y), f"{name} differs between identical simulations"
        assert np.array_equal(x, z), f"{name} differs after reset and replay"


# --------------------------------------------------------------------------- parameter validation


def test_bad_parameters_raise_with_the_value() -> None:
    """Parameter validation: non-physical settings raise ParameterError naming the value."""
    with pytest.raises(ParameterError, match=r"control_dt = 0\.012"):
        SimulationParams(physics_dt=0.005, control_dt=0.012)
    with pytest.raises(ParameterError, match=r"physics_dt = 0\b"):
        SimulationParams(physics_dt=0)
    with pytest.raises(ParameterError, match=r"gvw_klb = -1\b"):
        config.load_vehicle(gvw_klb=-1)
    with pytest.raises(ParameterError, match=r"gvw_klb = nan"):
        config.load_vehicle(gvw_klb=float("nan"))
    with pytest.raises(ParameterError, match=r"'wheel_count'.*6"):
        config.load_vehicle(wheel_count=6)
    sim = make_sim("lean_clay", settle_time=0.0)
    tq = np.zeros(N_WHEELS)
    tq[3] = np.nan
    with pytest.raises(ValueError, match="nan"):
        sim.step(tq)


# --------------------------------------------------------------------------- placement and the physics step


@pytest.mark.parametrize("terrain_name", TERRAINS)
@pytest.mark.parametrize("gvw_klb", [24, 32])
def test_placement_is_static_equilibrium_without_settling(terrain_name: str, gvw_klb: float) -> None:
    """Reset places the vehicle at static equilibrium: with no settling at all the soil
    already carries m g (within 0.1 %), and in the next 0.5 s no body moves faster
    than 2 mm/s (measured: 1e-5 of m g; 0.7 mm/s at 32 klb on dry sand)."""
    sim = make_sim(terrain_name, gvw_klb, settle_time=0.0)
    weight = sim.vehicle_params.gross_mass * G
    assert float(np.sum(sim.wheel_load)) == pytest.approx(weight, rel=1e-3)
    peak = 0.0
    for _ in range(SUBSTEPS_PER_S // 2):
        sim.substep()
        peak = max(peak, float(np.max(np.abs(sim.vehicle.read_state()[:, 2:4]))))
    assert peak < 2e-3, f"a body reached {peak:.4g} m/s after placement"


def test_default_physics_step_is_within_one_percent_of_a_fine_step() -> None:
    """The accuracy study's criterion (``python -m softsoil_env.studies.accuracy``): the paper's
    40-s stepped run on lean clay (the stiffest case) at the default step is within 1 %
    of 1/8 of that step with 4x the solver iterations, in distance, final speed, DP/GVW
    and sinkage (measured: 0.02 %). At 10 ms it is not (6 % in DP, 38 % in sinkage),
    so the test can fail."""
    from softsoil_env.studies import accuracy

    default = SimulationParams()
    base = accuracy.Setting(default.physics_dt, default.solver_iterations)
    fine = accuracy.Setting(default.physics_dt / 8, 4 * default.solver_iterations)
    ref, got = accuracy.run("lean_clay", fine), accuracy.run("lean_clay", base)
    for key in accuracy.JUDGED:
        assert accuracy.relative_error(got[key], ref[key]) <= accuracy.TOLERANCE, \
            f"{key}: {got[key]:.6g} at the default step vs {ref[key]:.6g} at the fine step"


# --------------------------------------------------------------------------- motion resistance and dig-in


def test_coast_down_resistance_is_that_of_loose_sand() -> None:
    """Coast-down on dry sand at 28 klb from 10 m/s, zero torque: the motion resistance (from the
    deceleration over the first 2 s) is 0.06-0.20 of the weight, the handbook range for pneumatic
    tires on loose sand, and every rear axle meets some of it in the ruts of the one ahead."""
    sim = make_sim("dry_sand")
    sim.set_speed(10.0)
    v0 = sim.speed
    rear = []
    for _ in range(2 * STEPS_PER_S):
        sim.step(np.zeros(N_WHEELS))
        rear.append(sim.motion_resistance.reshape(N_AXLES, 2)[1:].copy())
    ratio = (v0 - sim.speed) / 2.0 / G
    assert 0.06 <= ratio <= 0.20, f"motion resistance {ratio:.3f} of the weight"
    assert np.all(np.mean(rear, axis=0) > 50.0), np.mean(rear, axis=0)
    paper = make_sim("dry_sand", model=ModelParams.paper())
    paper.set_speed(10.0)
    for _ in range(2 * STEPS_PER_S):
        paper.step(np.zeros(N_WHEELS))
    assert (10.0 - paper.speed) / 2.0 / G < 0.06  # the paper's model: a third of the handbook's


def test_full_power_on_dry_sand_stays_below_the_road_top_speed() -> None:
    """Full torque (power-capped at 205 kW) on level dry sand from 10 m/s, with the drive's top-speed
    governor off: after 120 s the vehicle has settled below the LAV-25's road top speed of 100 km/h,
    held there by the soil's resistance."""
    long = terrain.Course.uniform(config.load_terrain("dry_sand"), length=3000)
    sim = Simulation(replace(config.load_vehicle(gvw_klb=28), top_speed=0.0), long, SimulationParams())
    sim.set_speed(10.0)
    speeds = []
    for k in range(120 * STEPS_PER_S):
        sim.step(np.full(N_WHEELS, 3000.0))
        if k % STEPS_PER_S == 0:
            speeds.append(sim.speed)
    assert speeds[-1] < 100.0 / 3.6, f"{speeds[-1]:.1f} m/s on dry sand"
    assert abs(speeds[-1] - speeds[-11]) < 0.5, f"still accelerating: {speeds[-11]:.2f} -> {speeds[-1]:.2f} m/s"
