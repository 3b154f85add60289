"""Physics checks of the soil-tire kernel (``softsoil_env.physics.soil_tire``): the paper's model.

Each test checks a property that follows from the formulation in ``docs/model.md``
(sections 1-3) and can fail: closed forms against an independent numerical quadrature
of the paper's eqs. 1-5, Bekker's elastic and rigid limits, zero-slip and braking
symmetries, multi-pass compaction and rebound, the soil law, and finiteness over
extreme inputs. These run on the reference paper's model (``ModelParams.paper()``),
which stays available; the closed forms, the zero-slip state and finiteness are also
checked with every extension on, and the extensions themselves (slip-sinkage,
bulldozing, lossy reloading, rim stop, deflection hysteresis, arc kinematics) in
``test_soil_tire_extensions.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from softsoil_env.params import ModelParams, TerrainParams
from softsoil_env.physics import soil_tire as sk

from helpers import FULL, PAPER, R_TIRE, TERRAIN_NAMES, TERRAINS, TIRE

PEAK = ModelParams(peak_stress_shift=True)
"""Every extension on, with Wong and Reece's angle of maximum stress."""

B_TIRE = TIRE.width
RIGID_INFLATION = 5e6  # [Pa]: far above any soil pressure reached here, so the tire stays rigid


def bekker_k(ter: TerrainParams, b: float = B_TIRE) -> float:
    """Bekker's combined modulus k = k_c / b + k_phi, computed here from the parameters."""
    return ter.k_c / b + ter.k_phi


def packed(name: str, inflation: float | None = None, model: ModelParams = PAPER) -> tuple[np.ndarray, np.ndarray]:
    """Packed terrain and tire rows for a shipped terrain (inflation default: the tire's for it;
    model default: the paper's)."""
    infl = TIRE.inflation_for(name) if inflation is None else inflation
    return sk.pack_terrain(TERRAINS[name], B_TIRE, model), sk.pack_tire(TIRE, infl, model)


def one(height: float, slip: float, name: str, inflation: float | None = None, s: float = 0.0,
        z_u: float = 0.0, model: ModelParams = PAPER, shift: float = 0.0) -> sk.WheelForces:
    ter, tir = packed(name, inflation, model)
    return sk.evaluate(height, slip, ter, tir, surface_depth=s, compaction_depth=z_u, shift=shift)


# --------------------------------------------------------------------------- reference quadrature


def quadrature_forces(theta_1: float, theta_2: float, theta_c: float, p_m: float, slip: float, r: float,
                      b: float, ter: TerrainParams, arc_kinematics: bool = False, theta_p: float | None = None
                      ) -> tuple[float, float, float, float]:
    """W, R, F, T_e by numerical quadrature of eqs. 1-5 with the stress shapes of docs/model.md sec. 3.

    Written independently of the kernel: the stress distributions are built from their
    definitions (piecewise linear normal stress, Janosi-Hanamoto shear with j = i s) and
    integrated with ``scipy.integrate.quad``; only the geometry (angles) and the peak
    pressure are taken from the model. With ``arc_kinematics`` (braking only), each
    arc's slip is the minmod of the wheel's slip and the arc's own ramp-weighted sliding
    ``1 - (1 - i) (r_e / r) <cos>``, the mean cosine integrated numerically here. ``theta_p``
    (default ``theta_c``): where the entry ramp of the normal stress reaches p_m, which it keeps
    from there back to the flat portion (Wong and Reece's angle of maximum stress).
    """
    i = slip
    t_p = theta_c if theta_p is None else max(theta_p, theta_c)
    c, tan_phi, shear_k = ter.cohesion, math.tan(ter.friction_angle), ter.shear_modulus
    a = theta_1 - theta_c  # span of the entry arc BC
    e = theta_2 - theta_c  # span of the exit arc AD
    l_ab = 2.0 * r * math.sin(theta_c)
    tau_max = c + p_m * tan_phi

    def integral(f, lo: float, hi: float) -> float:
        if not hi > lo:
            return 0.0
        return quad(f, lo, hi, epsabs=1e-300, epsrel=1e-12, limit=200)[0]

    def tau(j: float) -> float:  # Janosi-Hanamoto, odd in the shear displacement j
        return tau_max * math.copysign(-math.expm1(-abs(j) / shear_k), j)

    def arc_slip(end: float) -> float:  # ramp-weighted sliding slip of the arc from theta_c to end
        span = end - theta_c
        mean_cos = integral(lambda t: (end - t) / span * math.cos(t), theta_c, end) / (0.5 * span)
        return 1.0 - (1.0 - i) * (r - r * (1.0 - math.cos(theta_c))) / r * mean_cos

    i_front, j_scale = i, 1.0
    if arc_kinematics and i < 0.0:
        if a > 0.0:
            i_front = min(arc_slip(theta_1), 0.0)
        if e > 0.0:
            j_scale = min(max(arc_slip(theta_2) / i, 0.0), 1.0)
    j_b = i_front * r * a  # slip times the arc length from C to B
    tau_b = tau(j_b)
    tau_a = tau((j_b + i * l_ab) * j_scale)

    def p_bc(t: float) -> float:  # 0 at C (theta_1) -> p_m at theta_p, p_m from there to B (theta_c)
        return p_m if t <= t_p else p_m * (theta_1 - t) / (theta_1 - t_p)

    def t_bc(t: float) -> float:  # 0 at C -> tau_B at B
        return tau_b * (theta_1 - t) / a

    def p_ad(t: float) -> float:  # p_m at A (theta_c behind) -> 0 at D (theta_2 behind)
        return p_m * (theta_2 - t) / e

    def t_ad(t: float) -> float:  # tau_A at A -> 0 at D
        return tau_a * (theta_2 - t) / e

    def t_ab(x: float) -> float:  # flat portion, x from B towards A
        return tau(j_b + i * x)

    cos, sin = math.cos, math.sin
    def front(f) -> float:  # over the entry arc, split at the kink theta_p
        return integral(f, theta_c, t_p) + integral(f, t_p, theta_1)

    front_w = front(lambda t: p_bc(t) * cos(t) + t_bc(t) * sin(t))
    rear_w = integral(lambda t: p_ad(t) * cos(t) - t_ad(t) * sin(t), theta_c, theta_2)
    load = b * r * front_w + b * r * rear_w + p_m * b * l_ab  # eq. 1
    resistance = r * b * (front(lambda t: p_bc(t) * sin(t))
                          - integral(lambda t: p_ad(t) * sin(t), theta_c, theta_2))  # eq. 2
    flat = integral(t_ab, 0.0, l_ab)
    thrust = r * b * (integral(lambda t: t_bc(t) * cos(t), theta_c, theta_1)
                      + integral(lambda t: t_ad(t) * cos(t), theta_c, theta_2)) + b * flat  # eq. 3
    torque = (b * r * r * (integral(t_bc, theta_c, theta_1) + integral(t_ad, theta_c, theta_2))
              + b * r * cos(theta_c) * flat)  # eq. 5
    return load, resistance, thrust, torque


def random_states(rng: np.random.Generator, per_terrain: int) -> list[dict]:
    """Random wheel states over every terrain: rigid and elastic, touching to axle-deep, histories."""
    r = R_TIRE
    states = []
    for name in TERRAIN_NAMES:
        ter = TERRAINS[name]
        k = bekker_k(ter)
        for m in range(per_terrain):
            u = rng.random()
            if u < 0.45:
                infl = TIRE.inflation_for(name)
            elif u < 0.75:
                infl = 10 ** rng.uniform(math.log10(5e3), math.log10(2e6))
            else:
                infl = RIGID_INFLATION
            u = rng.random()
            if u < 0.35:  # barely touching: angles down to ~1e-6 rad
                pen = r * 10 ** rng.uniform(-12, -2)
            else:
                pen = r * rng.uniform(0.0, 1.0)
            u = rng.random()
            if u < 0.5:
                slip = rng.uniform(-1.0, 1.0)
            elif u < 0.6:
                slip = 0.0
            elif u < 0.85:
                slip = float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-12, -6))
            else:
                slip = float(rng.choice([-1.0, 1.0]))
            u = rng.random()
            if u < 0.4:  # virgin soil
                s, z_u = 0.0, 0.0
            elif u < 0.7:  # the rebounded rut of an earlier wheel
                z_u = rng.uniform(0.0, 0.3)
                s = sk.surface_depth(z_u, ter.n, k, ter.k_0, ter.A_u)
            else:  # arbitrary (also inconsistent) histories
                s, z_u = rng.uniform(0.0, 0.2), rng.uniform(0.0, 0.5)
            if m % 10 == 0:
                # Just past the rigid -> elastic switch on virgin soil: a tiny flat portion.
                p_g0 = infl + TIRE.carcass_pressure
                pen = min((p_g0 / k) ** (1.0 / ter.n) * (1.0 + 10 ** rng.uniform(-10, -3)), r)
                s, z_u = 0.0, 0.0
            states.append(dict(name=name, inflation=infl, height=r - pen, slip=slip, s=s, z_u=z_u))
    return states


@pytest.mark.parametrize("model", [PAPER, FULL], ids=["paper", "extended"])
def test_closed_forms_match_quadrature(model):
    """Closed-form W, R, F, T_e agree with quadrature of eqs. 1-5 (rel. 1e-6) over random states.

    Covers all terrains, rigid and elastic mode, wheels barely touching (angles ~1e-6 rad
    where naive closed forms cancel), axle-deep wheels, exact zero, tiny and full slips,
    and compaction histories; for the paper's model and with every extension on (the
    braking arcs' kinematic bound, the rim stop shaping the geometry).
    """
    rng = np.random.default_rng(20240611)
    states = random_states(rng, per_terrain=160)
    assert len(states) >= 1000
    modes = {sk.MODE_RIGID: 0, sk.MODE_ELASTIC: 0, sk.MODE_NONE: 0}
    tiny = tiny_flat = 0
    failures = []
    for st_ in states:
        o = one(st_["height"], st_["slip"], st_["name"], st_["inflation"], st_["s"], st_["z_u"], model=model)
        mode = int(o.mode[0])
        modes[mode] += 1
        th1, th2, thc, p_m = o.theta_1[0], o.theta_2[0], o.theta_c[0], o.peak_pressure[0]
        tiny += th1 < 1e-3
        tiny_flat += 0.0 < thc < 1e-3
        ref = quadrature_forces(th1, th2, thc, p_m, st_["slip"], R_TIRE, B_TIRE, TERRAINS[st_["name"]],
                                arc_kinematics=model.arc_kinematics)
        ref = (max(ref[0], 0.0), *ref[1:])  # the model clamps W >= 0: soil pushes, never pulls
        got = (o.load[0], o.rolling_resistance[0], o.thrust[0], o.torque[0])
        scales = (p_m * B_TIRE * R_TIRE * 1e-3,) * 3 + (p_m * B_TIRE * R_TIRE**2 * 1e-3,)
        for label, g, q, scale in zip(("W", "R", "F", "T_e"), got, ref, scales):
            if not abs(g - q) <= 1e-6 * max(abs(q), scale):
                failures.append((label, g, q, st_, mode))
    assert not failures, f"{len(failures)} mismatches, first: {failures[:3]}"
    # The sample must really cover the regimes it claims to.
    assert modes[sk.MODE_RIGID] > 100 and modes[sk.MODE_ELASTIC] > 100, modes
    assert tiny > 50 and tiny_flat > 20, (tiny, tiny_flat)


def test_geometry_follows_definitions():
    """Angles and depths follow docs/model.md sec. 2: theta_1 = acos(h/r), theta_c = acos((r-delta)/r), ...

    Also penetration = sinkage + deflection, and theta_2 = acos((h + z_D)/r) clipped to
    [theta_c, theta_1] with z_D = rut - surface ahead.
    """
    rng = np.random.default_rng(7)
    r = R_TIRE
    for st_ in random_states(rng, per_terrain=40):
        h = st_["height"]
        pen = r - h
        if pen < 1e-6 * r:  # acos is ill-conditioned there; the quadrature test covers it
            continue
        o = one(h, st_["slip"], st_["name"], st_["inflation"], st_["s"], st_["z_u"])
        s = st_["s"]
        if o.mode[0] == sk.MODE_NONE:
            # Only a wheel inside the rebound of its history, on soil that carries nothing.
            assert o.peak_pressure[0] == 0.0 and o.load[0] == 0.0 and o.thrust[0] == 0.0
            continue
        assert o.sinkage[0] + o.tire_deflection[0] == pytest.approx(pen, rel=1e-12, abs=1e-15)
        assert o.depth[0] == pytest.approx(s + o.sinkage[0], rel=1e-12, abs=1e-15)
        assert o.theta_1[0] == pytest.approx(math.acos(h / r), abs=1e-9)
        assert o.theta_c[0] == pytest.approx(math.acos((r - o.tire_deflection[0]) / r), abs=1e-7)
        z_d = o.rut_depth[0] - s
        th2 = min(max(math.acos(min((h + z_d) / r, 1.0)), o.theta_c[0]), o.theta_1[0])
        assert o.theta_2[0] == pytest.approx(th2, abs=1e-7)
        assert o.rolling_radius[0] == pytest.approx(r - o.tire_deflection[0], rel=1e-14)
        if o.mode[0] == sk.MODE_RIGID:
            assert o.tire_deflection[0] == 0.0 and o.theta_c[0] == 0.0


# --------------------------------------------------------------------------- elastic and rigid limits


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_elastic_flat_sinkage_on_virgin_soil(name):
    """Elastic mode on virgin soil: the flat portion sits where Bekker's p(z) equals p_gr.

    z_A = (p_gr / k)**(1/n), p_gr = p_i + p_c0 + k_carcass * delta, k = k_c/b + k_phi.
    """
    ter = TERRAINS[name]
    k = bekker_k(ter)
    checked = 0
    for infl in (20e3, TIRE.inflation_for(name), 400e3):
        p_g0 = infl + TIRE.carcass_pressure
        z_switch = (p_g0 / k) ** (1.0 / ter.n)  # rigid-wheel depth at which p = p_gr
        if z_switch * 1.01 >= R_TIRE:  # this soil carries p_gr only below the axle: never elastic
            continue
        for pen in np.linspace(z_switch * 1.01, R_TIRE, 9):
            o = one(R_TIRE - pen, 0.3, name, infl)
            assert o.mode[0] == sk.MODE_ELASTIC
            delta = o.tire_deflection[0]
            assert delta > 0.0
            p_gr = infl + TIRE.carcass_pressure + TIRE.carcass_stiffness * delta
            assert o.peak_pressure[0] == pytest.approx(p_gr, rel=1e-12)
            assert o.sinkage[0] == pytest.approx((p_gr / k) ** (1.0 / ter.n), rel=1e-9)
            checked += 1
    assert checked > 0


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_rigid_load_rises_strictly_with_sinkage(name):
    """Rigid mode (stiff tire): the vertical soil reaction rises strictly with sinkage.

    This is what makes the vertical equilibrium a unique root in the wheel height.
    """
    ter, tir = packed(name, RIGID_INFLATION)
    pen = np.concatenate([R_TIRE * np.logspace(-9, -2, 50), np.linspace(0.01 * R_TIRE, R_TIRE, 1500)[1:]])
    for slip in (0.0, 1e-6, 0.3, 1.0):
        o = sk.evaluate(R_TIRE - pen, slip, ter, tir)
        assert np.all(o.mode == sk.MODE_RIGID)
        assert np.all(o.load > 0.0)
        assert np.all(np.diff(o.load) > 0.0), f"load not strictly increasing with sinkage at slip {slip}"
        assert np.all(np.diff(o.sinkage) > 0.0)


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_braking_load_positive_and_rising_with_sinkage(name):
    """A braking wheel too: the soil pushes up (W >= 0) and pushes harder the deeper the wheel sinks.

    At micro-sinkage on snow the vertical part of cohesive shear on a braking wheel would
    exceed the tiny normal stress; the model clamps W at 0 there (the soil never pulls),
    so W is never negative. Above 1 N (1e-4 of a wheel load) it rises strictly with
    sinkage; below that, on braking snow, the shear artefact can dip it back to 0.

    Checked on virgin soil and on consistent ruts (surface = rebounded surface of z_u),
    rigid and elastic tire, over micro- to axle-deep sinkage.
    """
    ter_p = TERRAINS[name]
    k = bekker_k(ter_p)
    pen = R_TIRE * np.logspace(-12, 0, 3000)
    bad = []
    for infl in (TIRE.inflation_for(name), RIGID_INFLATION):
        ter, tir = packed(name, infl)
        for z_u in (0.0, 0.01, 0.1, 0.3):
            s = sk.surface_depth(z_u, ter_p.n, k, ter_p.k_0, ter_p.A_u)
            for slip in (-1e-3, -0.05, -0.3, -1.0):
                o = sk.evaluate(R_TIRE - pen, slip, ter, tir, surface_depth=s, compaction_depth=z_u)
                above = o.load[:-1] > 1.0
                if not (np.all(o.load >= 0.0) and np.all(np.diff(o.load)[above] > 0.0)
                        and np.all(o.load[1:][above] > 1.0) and o.load[-1] > 0.0):
                    worst = int(np.argmin(o.load))
                    bad.append(dict(inflation=infl, z_u=z_u, slip=slip, min_load=o.load[worst],
                                    at_penetration=pen[worst]))
    assert not bad, bad


# Bekker's rigid-wheel formula integrates p = k z**n over the front arc only, with
# z(x) ~ z0 - x**2 / D (a parabola in x): the pressure is high over most of the arc. The
# model's normal stress is instead linear in the angle from 0 at entry to p_m at the
# bottom (less support at mid-arc: more sinkage), and it adds a rear contact on the
# rebounding soil (full rebound on stiff-unloading soils gives a symmetric contact: less
# sinkage). Measured over the cases below, the model/Bekker sinkage ratio lies in
# 0.79..1.10 (it reaches ~1.25 at 20 kN on clayey soil and Rubicon loam, sinkage near
# or beyond D/6, and ~2 near the capacity of heavy clay); the bound 0.7..1.4 is the honest "same order" check.
BEKKER_CASES = [(name, w) for name in ("dry_sand", "sandy_loam", "lete_sand", "rubicon_sandy_loam",
                                       "clayey_soil", "lean_clay")
                for w in (1e3, 3e3, 5e3, 10e3)] + [("heavy_clay", 1e3), ("heavy_clay", 3e3)]


@pytest.mark.parametrize(("name", "load"), BEKKER_CASES)
def test_rigid_sinkage_of_order_bekker(name, load):
    """Rigid-mode equilibrium sinkage is of the order of Bekker's rigid-wheel z0.

    z0 = [3W / ((3 - n)(k_c + b k_phi) sqrt(D))]**(2/(2n+1)), D = 2r; only where the
    formula's small-sinkage assumption holds (z0 <= D/6) and well within capacity.
    """
    ter_p = TERRAINS[name]
    ter, tir = packed(name, RIGID_INFLATION)
    n = ter_p.n
    d = 2.0 * R_TIRE
    z0 = (3.0 * load / ((3.0 - n) * (ter_p.k_c + B_TIRE * ter_p.k_phi) * math.sqrt(d))) ** (2.0 / (2.0 * n + 1.0))
    capacity = sk.evaluate(0.0, 0.0, ter, tir).load[0]
    assert z0 <= d / 6.0 and load <= 0.5 * capacity  # inside the formula's small-sinkage range
    h = sk.equilibrium_height(load, 0.0, ter, tir)
    o = sk.evaluate(h, 0.0, ter, tir)
    assert o.mode[0] == sk.MODE_RIGID
    assert o.load[0] == pytest.approx(load, rel=1e-6)
    ratio = o.sinkage[0] / z0
    assert 0.7 < ratio < 1.4, f"{name} W={load}: sinkage {o.sinkage[0]:.5f} m vs Bekker {z0:.5f} m"


# --------------------------------------------------------------------------- slip


def working_load(name: str) -> float:
    """A load the terrain carries comfortably: min(15 kN, 40 % of the axle-deep capacity)."""
    ter, tir = packed(name)
    return min(15e3, 0.4 * sk.evaluate(0.0, 0.0, ter, tir).load[0])


@pytest.mark.parametrize("model", [PAPER, FULL], ids=["paper", "extended"])
@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_zero_slip_no_thrust_and_dp_is_minus_r(name, model):
    """Zero slip: no shear displacement, so no thrust and no torque; DP = -R <= 0 at equilibrium
    (R the motion resistance: compaction, plus bulldozing with the extensions on)."""
    ter, tir = packed(name, model=model)
    load = working_load(name)
    h = sk.equilibrium_height(load, 0.0, ter, tir)
    o = sk.evaluate(h, 0.0, ter, tir)
    assert o.load[0] == pytest.approx(load, rel=1e-6)
    assert o.thrust[0] == 0.0
    assert o.torque[0] == 0.0
    assert o.rolling_resistance[0] >= 0.0 and o.bulldozing[0] >= 0.0
    assert (o.bulldozing[0] > 0.0) == (model.bulldozing and o.sinkage[0] > 0.0)
    assert o.drawbar_pull[0] == -o.rolling_resistance[0] - o.bulldozing[0]
    assert o.drawbar_pull[0] <= 0.0


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_drawbar_pull_rises_with_slip_and_saturates(name):
    """At a fixed load, DP rises monotonically with slip on [0, 1] and saturates.

    Janosi-Hanamoto shear saturates with shear displacement: the DP gained from 0.6 to
    1.0 slip is a small fraction of the DP gained from 0 to 0.2.
    """
    ter, tir = packed(name)
    load = working_load(name)
    slips = np.linspace(0.0, 1.0, 51)
    dp = np.empty_like(slips)
    for m, slip in enumerate(slips):
        h = sk.equilibrium_height(load, slip, ter, tir)
        o = sk.evaluate(h, slip, ter, tir)
        assert o.load[0] == pytest.approx(load, rel=1e-6)
        dp[m] = o.drawbar_pull[0]
    span = dp[-1] - dp[0]
    assert span > 0.0
    # Non-decreasing up to the root finder's resolution (the tail is flat to ~1e-9).
    assert np.all(np.diff(dp) >= -1e-7 * span), np.diff(dp).min()
    # Strictly rising where the shear is not yet saturated.
    assert np.all(np.diff(dp[:6]) > 0.0)
    gain_low = np.interp(0.2, slips, dp) - dp[0]
    gain_high = dp[-1] - np.interp(0.6, slips, dp)
    assert gain_high < 0.2 * gain_low, (gain_low, gain_high)


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_braking_mirrors_driving(name):
    """At fixed geometry, thrust and torque are exactly odd in slip, R even; braking pulls backwards."""
    ter, tir = packed(name)
    pen = R_TIRE * np.concatenate([np.logspace(-10, -2, 9), np.linspace(0.02, 1.0, 30)])
    slips = np.concatenate([[1e-12, 1e-9, 1e-6], np.linspace(0.01, 1.0, 12)])
    h, i = np.meshgrid(R_TIRE - pen, slips)
    fwd = sk.evaluate(h, i, ter, tir)
    rev = sk.evaluate(h, -i, ter, tir)
    np.testing.assert_array_equal(rev.thrust, -fwd.thrust)
    np.testing.assert_array_equal(rev.torque, -fwd.torque)
    np.testing.assert_array_equal(rev.rolling_resistance, fwd.rolling_resistance)
    np.testing.assert_array_equal(rev.sinkage, fwd.sinkage)
    assert np.all(fwd.thrust > 0.0) and np.all(fwd.torque > 0.0)
    assert np.all(rev.thrust < 0.0) and np.all(rev.torque < 0.0)
    assert np.all(rev.drawbar_pull < 0.0)


def test_no_horizontal_force_at_rest():
    """A wheel neither moving nor spinning has zero slip, hence zero thrust and torque."""
    for floor in (1e-3, 0.05, 1.0):
        assert sk.slip_ratio(0.0, 0.0, R_TIRE, floor) == 0.0
        assert sk.relax_slip(0.0, 0.0, 0.0, R_TIRE, 0.01, 0.25, floor) == 0.0
    for name in TERRAIN_NAMES:
        ter, tir = packed(name)
        h = sk.equilibrium_height(working_load(name), 0.0, ter, tir)
        o = sk.evaluate(h, sk.slip_ratio(0.0, 0.0, R_TIRE, 0.05), ter, tir)
        assert o.thrust[0] == 0.0 and o.torque[0] == 0.0


def test_slip_ratio_definition():
    """slip = (w r_e - V) / max(|w r_e|, |V|, v_eps): driving > 0, braking < 0, locked wheel -1, spin +1."""
    r, eps = R_TIRE, 0.05
    assert sk.slip_ratio(10.0 / r, 10.0, r, eps) == pytest.approx(0.0, abs=1e-15)  # free rolling
    assert sk.slip_ratio(12.0 / r, 10.0, r, eps) == pytest.approx(2.0 / 12.0, rel=1e-14)
    assert sk.slip_ratio(8.0 / r, 10.0, r, eps) == pytest.approx(-0.2, rel=1e-14)
    assert sk.slip_ratio(0.0, 3.0, r, eps) == pytest.approx(-1.0, rel=1e-15)  # locked, skidding
    assert sk.slip_ratio(5.0, 0.0, r, eps) == pytest.approx(1.0, rel=1e-15)  # spinning in place
    # Continuous through V = 0 and w = 0: the floor caps the ratio's slope.
    assert sk.slip_ratio(0.0, 1e-4, r, eps) == pytest.approx(-1e-4 / eps, rel=1e-12)


# --------------------------------------------------------------------------- multi-pass and rebound


def two_passes(name: str, load: float, slip: float = 0.1) -> tuple[sk.WheelForces, sk.WheelForces]:
    ter, tir = packed(name)
    h1 = sk.equilibrium_height(load, slip, ter, tir)
    p1 = sk.evaluate(h1, slip, ter, tir)
    s2, z2 = float(p1.rut_depth[0]), float(p1.depth[0])
    h2 = sk.equilibrium_height(load, slip, ter, tir, surface_depth=s2, compaction_depth=z2)
    p2 = sk.evaluate(h2, slip, ter, tir, surface_depth=s2, compaction_depth=z2)
    assert p1.load[0] == pytest.approx(load, rel=1e-6)
    assert p2.load[0] == pytest.approx(load, rel=1e-6)
    return p1, p2


@pytest.mark.parametrize("load", [2e3, 5e3, 10e3, 15e3])
def test_second_pass_on_dry_sand_sinks_less_and_resists_less(load):
    """Multi-pass on dry sand: a wheel in the rut of an equal wheel sinks less and resists less.

    The compacted sand reloads along Wong's stiff line, so the second wheel makes less new
    sinkage below the surface it meets and less compaction resistance. Further passes
    keep deepening the rut, by less each time (diminishing multi-pass effect).
    """
    p1, p2 = two_passes("dry_sand", load)
    assert p1.rut_depth[0] > 0.0  # dry sand keeps a rut
    assert p2.sinkage[0] < p1.sinkage[0]
    assert p2.rolling_resistance[0] < p1.rolling_resistance[0]
    assert p2.rut_depth[0] >= p1.rut_depth[0]


def test_repeated_passes_on_dry_sand_diminish():
    """Four equal passes on dry sand: sinkage and R fall pass after pass; the rut deepens by less each time."""
    ter, tir = packed("dry_sand")
    s = z_u = 0.0
    sinkage, resistance, rut = [], [], [0.0]
    for _ in range(4):
        h = sk.equilibrium_height(8e3, 0.1, ter, tir, surface_depth=s, compaction_depth=z_u)
        o = sk.evaluate(h, 0.1, ter, tir, surface_depth=s, compaction_depth=z_u)
        sinkage.append(o.sinkage[0])
        resistance.append(o.rolling_resistance[0])
        rut.append(o.rut_depth[0])
        s, z_u = float(o.rut_depth[0]), float(o.depth[0])
    assert np.all(np.diff(sinkage) < 0.0), sinkage
    assert np.all(np.diff(resistance) < 0.0), resistance
    increments = np.diff(rut)
    assert np.all(increments >= 0.0) and np.all(np.diff(increments) <= 0.0), rut


@pytest.mark.parametrize(("name", "load"), [("lean_clay", 15e3), ("lete_sand", 10e3), ("sandy_loam", 10e3)])
def test_second_pass_never_worse(name, load):
    """On soils that rebound (fully or partly), a second pass sinks and resists no more than the first."""
    p1, p2 = two_passes(name, load)
    assert p2.sinkage[0] <= p1.sinkage[0] * (1 + 1e-9) + 1e-12
    assert p2.rolling_resistance[0] <= p1.rolling_resistance[0] * (1 + 1e-9) + 1e-9


def test_lean_clay_rebounds_fully():
    """Lean clay (stiff unloading, n = 0.2) springs back to its surface: no rut and, at equilibrium, no R."""
    p1, _ = two_passes("lean_clay", 15e3)
    assert p1.rut_depth[0] == 0.0
    assert p1.theta_2[0] == p1.theta_1[0]


def test_rebound_leaves_z_d():
    """The rut left behind is z_u - k z_u**n / (k_0 + A_u z_u), clamped at >= 0 (and at the surface met).

    z_u is the deepest compaction after the pass: max(previous compaction, flat depth).
    """
    rng = np.random.default_rng(3)
    checked_positive = 0
    for st_ in random_states(rng, per_terrain=60):
        ter = TERRAINS[st_["name"]]
        o = one(st_["height"], st_["slip"], st_["name"], st_["inflation"], st_["s"], st_["z_u"])
        if o.mode[0] == sk.MODE_NONE:
            continue
        k = bekker_k(ter)
        z_u = max(st_["z_u"], st_["s"], o.depth[0])
        rebound = k * z_u**ter.n / (ter.k_0 + ter.A_u * z_u)
        expected = max(z_u - rebound, 0.0, st_["s"])
        assert o.rut_depth[0] == pytest.approx(expected, rel=1e-12, abs=1e-15), st_
        checked_positive += expected > 0.0 and st_["s"] == 0.0
    assert checked_positive > 50


def test_airborne_wheel_has_no_force():
    """A wheel above the surface touches nothing: every force is zero and the rut is untouched."""
    o = one(R_TIRE * 1.01, 0.5, "dry_sand", s=0.03, z_u=0.05)
    assert o.mode[0] == sk.MODE_NONE
    for f in (o.load, o.rolling_resistance, o.thrust, o.drawbar_pull, o.torque, o.sinkage):
        assert f[0] == 0.0
    assert o.rut_depth[0] == 0.03


@pytest.mark.parametrize("slip", [-0.3, 0.3])
def test_contact_without_normal_stress_transmits_no_shear(slip):
    """Where the soil carries no normal stress on the whole contact, it transmits no traction and never pulls.

    W >= 0 always (soil cannot pull a tire down), and p_m = 0 over the contact means no thrust.
    """
    tp = TERRAINS["heavy_clay"]
    z_u = 0.05
    assert sk.surface_depth(z_u, tp.n, bekker_k(tp), tp.k_0, tp.A_u) > 0.02  # the bottom is in the gap
    o = one(R_TIRE - 0.02, slip, "heavy_clay", s=0.0, z_u=z_u)
    assert o.peak_pressure[0] == 0.0
    assert o.load[0] >= 0.0 and o.thrust[0] == 0.0, (o.load[0], o.thrust[0], o.torque[0])


# --------------------------------------------------------------------------- soil law


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_soil_pressure_law(name):
    """Soil law: virgin Bekker curve on fresh soil and below z_u, Wong's reloading line above z_u.

    The pressure is continuous at z_u and non-decreasing in depth for every history.
    """
    ter = TERRAINS[name]
    k = bekker_k(ter)
    n, k0, au = ter.n, ter.k_0, ter.A_u
    for d in (0.0, 1e-9, 1e-3, 0.05, 0.3, 1.0):
        assert sk.soil_pressure(d, 0.0, n, k, k0, au) == pytest.approx(k * d**n, rel=1e-13)
    assert sk.soil_pressure(-0.1, 0.0, n, k, k0, au) == 0.0  # above the original surface
    for z_u in (1e-4, 0.01, 0.05, 0.2, 0.6):
        p_u = k * z_u**n
        k_u = max(k0 + au * z_u, p_u / z_u) if z_u > 0 else k0  # full rebound ends at (0, 0)
        d = np.linspace(-0.05, 2.0 * z_u, 4001)
        p = np.array([sk.soil_pressure(x, z_u, n, k, k0, au) for x in d])
        assert np.all(np.diff(p) >= 0.0)
        below = d < z_u
        np.testing.assert_allclose(p[below], np.maximum(p_u - k_u * (z_u - d[below]), 0.0),
                                   rtol=1e-12, atol=1e-9 * p_u)
        np.testing.assert_allclose(p[~below], k * d[~below] ** n, rtol=1e-12)
        eps = 1e-12 * z_u
        lo = sk.soil_pressure(z_u - eps, z_u, n, k, k0, au)
        hi = sk.soil_pressure(z_u + eps, z_u, n, k, k0, au)
        assert abs(hi - lo) <= 1e-8 * p_u
        # The rebounded surface is where the reloading line reaches zero pressure.
        sd = sk.surface_depth(z_u, n, k, k0, au)
        assert sd == pytest.approx(max(z_u - p_u / k_u, 0.0), rel=1e-12, abs=1e-15)
        if sd > 0.0:  # partial rebound; the fully rebounded case is test_free_surface_...
            assert sk.soil_pressure(sd, z_u, n, k, k0, au) <= 1e-9 * p_u


def test_free_surface_carries_no_pressure_after_full_rebound():
    """After any history, the soil at the surface the next wheel meets carries no pressure.

    A free (unloaded) soil surface is stress-free, so the reloading law must start at
    p = 0 at the rebounded surface, also when the rebound is clamped at the original surface.
    """
    ter, tir = packed("lean_clay")
    p1 = sk.evaluate(sk.equilibrium_height(15e3, 0.1, ter, tir), 0.1, ter, tir)
    tp = TERRAINS["lean_clay"]
    k = bekker_k(tp)
    z_u, s = float(p1.depth[0]), float(p1.rut_depth[0])
    assert s == 0.0  # full rebound
    p_surface = sk.soil_pressure(s, z_u, tp.n, k, tp.k_0, tp.A_u)
    p_u = k * z_u**tp.n
    assert p_surface <= 1e-9 * p_u, f"surface pressure {p_surface:.6g} Pa (p_u = {p_u:.6g} Pa, z_u = {z_u:.4g} m)"


# --------------------------------------------------------------------------- finiteness


_HEIGHTS = st.floats(-10 * R_TIRE, 10 * R_TIRE, allow_nan=False)
_SLIPS = st.one_of(st.floats(-1e3, 1e3, allow_nan=False), st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0]))
_DEPTHS = st.one_of(st.floats(0.0, 2.0, allow_nan=False), st.just(0.0))


@settings(max_examples=400, deadline=None)
@given(name=st.sampled_from(TERRAIN_NAMES), height=_HEIGHTS, slip=_SLIPS, s=_DEPTHS, z_u=_DEPTHS,
       inflation=st.floats(1e3, 2e6, allow_nan=False), shift=_DEPTHS, extended=st.booleans())
def test_outputs_finite_for_extreme_inputs(name, height, slip, s, z_u, inflation, shift, extended):
    """Every state the environment can reach gives finite forces, depths and angles (either model,
    any dug-out depth)."""
    o = one(height, slip, name, inflation, s, z_u, model=FULL if extended else PAPER, shift=shift)
    for field, values in vars(o).items():
        assert np.all(np.isfinite(values)), (field, values)
    assert o.rolling_resistance[0] >= -1e-9 * max(o.load[0], 1.0)
    assert o.sinkage[0] >= 0.0 and o.tire_deflection[0] >= 0.0 and o.rut_depth[0] >= 0.0
    assert o.bulldozing[0] >= 0.0 and o.depth[0] >= 0.0
    if extended:
        assert o.tire_deflection[0] <= TIRE.section_height


_SPEEDS = st.one_of(st.floats(-1e4, 1e4, allow_nan=False), st.sampled_from([0.0, -0.0, 1e-12, -1e-12]))


@settings(max_examples=400, deadline=None)
@given(omega=_SPEEDS, speed=_SPEEDS, slip0=st.floats(-1.0, 1.0), r_e=st.floats(0.05, 1.0),
       dt=st.floats(0.0, 10.0), sigma=st.floats(0.0, 10.0), floor=st.floats(1e-3, 1.0))
def test_slip_models_finite(omega, speed, slip0, r_e, dt, sigma, floor):
    """slip_ratio and relax_slip stay finite for spins and speeds across +-1e4 (zeros included)."""
    steady = sk.slip_ratio(omega, speed, r_e, floor)
    relaxed = sk.relax_slip(slip0, omega, speed, r_e, dt, sigma, floor)
    assert math.isfinite(steady) and math.isfinite(relaxed)
    assert -1.0 <= relaxed <= 1.0
    assert abs(steady) <= 2.0 + 1e-12  # |w r - V| <= 2 max(|w r|, |V|)


@settings(max_examples=200, deadline=None)
@given(omega=_SPEEDS, speed=_SPEEDS, slip0=st.floats(-1.0, 1.0), sigma=st.floats(1e-3, 10.0),
       floor=st.floats(1e-3, 1.0))
def test_relax_slip_converges_to_steady_slip(omega, speed, slip0, sigma, floor):
    """relax_slip moves monotonically towards the (clipped) steady slip as dt grows and reaches it.

    With relaxation_length = 0 it returns the steady slip at once.
    """
    r_e = R_TIRE
    target = min(max(sk.slip_ratio(omega, speed, r_e, floor), -1.0), 1.0)
    assert sk.relax_slip(slip0, omega, speed, r_e, 0.01, 0.0, floor) == target
    assert sk.relax_slip(slip0, omega, speed, r_e, 0.0, sigma, floor) == pytest.approx(slip0, abs=1e-15)
    t_relax = sigma / floor  # slowest possible time constant
    errs = [abs(sk.relax_slip(slip0, omega, speed, r_e, f * t_relax, sigma, floor) - target)
            for f in (0.0, 0.1, 0.5, 1.0, 3.0, 10.0, 100.0)]
    assert np.all(np.diff(errs) <= 1e-12), errs
    assert errs[-1] <= 1e-12


def test_evaluate_rejects_non_finite_input():
    """evaluate() refuses NaN/inf inputs loudly instead of returning garbage."""
    ter, tir = packed("dry_sand")
    with pytest.raises(ValueError, match="height"):
        sk.evaluate(np.nan, 0.0, ter, tir)
    with pytest.raises(ValueError, match="slip"):
        sk.evaluate(0.4, np.inf, ter, tir)


def test_equilibrium_height_rejects_impossible_load():
    """A load the soil cannot carry even axle-deep, or a non-positive load, raises ValueError."""
    ter, tir = packed("snow")
    with pytest.raises(ValueError, match="cannot carry"):
        sk.equilibrium_height(1e6, 0.0, ter, tir)
    with pytest.raises(ValueError):
        sk.equilibrium_height(0.0, 0.0, ter, tir)
