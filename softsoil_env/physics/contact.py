"""The compiled contact kernel: one physics substep of any number of vehicles between pymunk's read and write.

Per slot of a :class:`KernelState` (the stacked arrays of
:class:`~softsoil_env.physics.backend.SimStorage`, one row per simulation), one substep
unpacks the body states pymunk wrote (:func:`unpack_state`), evaluates every wheel's
soil contact with the soil-tire model and updates the soil memory
(:func:`wheel_soil_step`, ``docs/model.md`` sec. 4 and 5), the hull belly's soil contact
(:func:`belly_contact`, sec. 8), the aerodynamic drag and the suspension spring-dampers
(:func:`spring_geometry`), and packs the body forces and torques for pymunk
(:func:`substep_kernel`). Nothing here imports pymunk: the records are plain arrays,
laid out as :mod:`~softsoil_env.layout`'s ``IO_*`` columns say; stepping pymunk is
:mod:`~softsoil_env.physics.backend`'s job.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba as nb
import numpy as np
import numpy.typing as npt
from numba import types
from numba.extending import intrinsic

from ..layout import (
    B_ANGLE,
    B_OMEGA,
    B_VX,
    B_VY,
    B_X,
    B_Y,
    BELLY_STRIP,
    FIRST_WHEEL,
    HULL,
    IO_ANGLE,
    IO_FORCE,
    IO_IN_STRIDE,
    IO_OUT_STRIDE,
    IO_POSITION,
    IO_SPIN,
    IO_TORQUE,
    IO_VELOCITY,
    K_DIR_LENGTH,
    K_DT,
    K_FADE,
    K_FLOOR,
    K_RELAX,
    KERNEL_PARAMS,
    M_COMPACTION,
    M_EXCAVATION,
    N_WHEELS,
    S_C,
    S_K,
    S_REST,
    S_X,
    S_Y,
    SC_BELLY_DAMP,
    SC_BELLY_LOAD,
    SC_BELLY_W,
    SC_BELLY_X0,
    SC_BELLY_X1,
    SC_BELLY_Y,
    SC_CELL,
    SC_DIRTY_HI,
    SC_DIRTY_LO,
    SC_DRAG,
    SC_ENERGY,
    SC_HULL_WEIGHT,
    SC_LOADS,
    SC_OFF_COURSE,
    SC_ORIGIN,
    SC_POWER,
    SC_SLOPE_COS,
    SC_SLOPE_SIN,
    SC_SLOPE_X0,
    SC_SLOPE_X1,
    SC_TOP_SPEED,
    SC_TOW_FORCE,
    SC_TOW_FORCE0,
    SC_TOW_HITCH_X,
    SC_TOW_HITCH_Y,
    SC_TOW_RATE,
    SC_TOW_WORK,
    SC_WHEEL_WEIGHT,
    W_DRIVE,
    W_FX,
    W_HYST_TORQUE,
    W_NET_TORQUE,
    W_SLIP,
    W_SLIP_UNLOADED,
    W_SPEED,
    W_SPIN,
    WF_TORQUE,
    WF_X,
    WF_Y,
    WS_CELL,
    WS_DEPTH,
    WS_DIG,
    WS_DIR,
    WS_RADIUS,
    WS_SHIFT,
    WS_SLIP,
)
from ..params import SimulationParams
from . import soil_tire as st

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Points along the belly at which its soil contact is evaluated.
N_BELLY = 8


class KernelState(NamedTuple):
    """The kernels' state: the stacked arrays of any number of simulations, by name.

    Every array but ``wheel_track`` and ``kp`` has a leading slot axis (row ``e`` is
    the simulation in slot ``e``); the columns are :mod:`~softsoil_env.layout`'s. numba
    takes the tuple as one typed argument, so a kernel reads ``ks.state[e]`` where it
    once took eighteen positional arrays.
    """

    raw_in: FloatArray
    """pymunk's read records per slot: positions, velocities, angles, spins in native body order."""
    native_row: IntArray
    """Native row of each body (hull, then wheels) per slot."""
    io_layout: IntArray
    """The ``IO_*`` strides and offsets of the records per slot."""
    state: FloatArray
    """Body rows per slot (``HULL``, then wheel w at ``FIRST_WHEEL + w``): the ``B_*`` columns."""
    suspension: FloatArray
    """Suspension rows per slot and wheel: the ``S_*`` columns."""
    wheel_track: IntArray
    """Track (soil-memory row) of each wheel, shared by the slots."""
    drive_torque: FloatArray
    """Drive torque per slot and wheel [N m], forward positive."""
    wheel_state: FloatArray
    """Per slot and wheel: the ``WS_*`` columns, carried from substep to substep."""
    memory: FloatArray
    """Soil memory per slot, track, cell and field (``M_*``) [m]."""
    cell_segment: IntArray
    """Course segment of each cell, per slot."""
    terrain_table: FloatArray
    """Packed terrain row (``soil_tire.T_*``) per slot and segment."""
    tire: FloatArray
    """Packed tire row (``soil_tire.R_*``) per slot and wheel."""
    scalars: FloatArray
    """The ``SC_*`` row per slot."""
    kp: FloatArray
    """Model settings (``K_*``), shared by the slots."""
    out: FloatArray
    """Soil-tire outputs (``soil_tire.O_*``) per slot and wheel."""
    extra: FloatArray
    """The ``W_*`` columns per slot and wheel."""
    force: FloatArray
    """The ``WF_*`` columns per slot and wheel: the soil's force and the net torque on the wheel."""
    raw_out: FloatArray
    """pymunk's write records per slot: forces and torques in native body order."""
    substep_count: IntArray
    """Physics substeps run per slot since the end of its settling."""


def _unmanaged_typing(typingctx: Any, arr: Any) -> Any:
    """The array ``arr`` without its reference count (a NULL meminfo): the same data, shape and
    strides, whose views and calls cost no atomic reference counting (numba's NRT increments
    and decrements, a lock-prefixed instruction each, shared between threads). Only for
    arrays that outlive the compiled call that makes the view (the storage's, here)."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        src = context.make_array(sig.args[0])(context, builder, value=args[0])
        dst = context.make_array(sig.return_type)(context, builder)
        context.populate_array(dst, data=src.data, shape=src.shape, strides=src.strides, itemsize=src.itemsize,
                               meminfo=None)
        return dst._getvalue()

    return arr(arr), codegen


_unmanaged: Any = intrinsic(_unmanaged_typing)


@nb.njit(cache=True, nogil=True)
def unmanaged(ks: KernelState) -> KernelState:
    """``ks`` with every array :func:`_unmanaged`: the state the substep kernels run on inside one
    compiled call (``advance_kernel``), where the storage's arrays outlive every view."""
    return KernelState(_unmanaged(ks.raw_in), _unmanaged(ks.native_row), _unmanaged(ks.io_layout),
                       _unmanaged(ks.state), _unmanaged(ks.suspension), _unmanaged(ks.wheel_track),
                       _unmanaged(ks.drive_torque), _unmanaged(ks.wheel_state), _unmanaged(ks.memory),
                       _unmanaged(ks.cell_segment), _unmanaged(ks.terrain_table), _unmanaged(ks.tire),
                       _unmanaged(ks.scalars), _unmanaged(ks.kp), _unmanaged(ks.out), _unmanaged(ks.extra),
                       _unmanaged(ks.force), _unmanaged(ks.raw_out), _unmanaged(ks.substep_count))


def kernel_params(params: SimulationParams) -> FloatArray:
    """The model-settings vector (``K_*`` entries, :attr:`KernelState.kp`) of the kernels for ``params``."""
    m = params.model
    kp = np.zeros(KERNEL_PARAMS)
    kp[K_DT] = params.physics_dt
    kp[K_RELAX] = m.relaxation_length
    kp[K_FLOOR] = m.slip_speed_floor
    kp[K_FADE] = m.resistance_fade_speed
    kp[K_DIR_LENGTH] = m.travel_direction_length
    return kp


def one_slot(kp: FloatArray, wheel_track: IntArray, **slot_arrays: npt.NDArray[Any]) -> KernelState:
    """A one-slot :class:`KernelState` of arrays without the slot axis, for a rig of its own (the single-wheel env).

    Each array of ``slot_arrays`` (by field name) is given the slot axis, as a view;
    the fields not given are empty: enough for :func:`wheel_soil_step`, which reads
    only the body rows, the wheel and soil arrays and the settings, not the pymunk records.
    """
    empty: dict[str, npt.NDArray[Any]] = {
        "raw_in": np.zeros((1, 0)), "native_row": np.zeros((1, 0), np.int64), "io_layout": np.zeros((1, 0), np.int64),
        "suspension": np.zeros((1, 0, 0)), "raw_out": np.zeros((1, 0)), "substep_count": np.zeros(1, np.int64)}
    return KernelState(kp=kp, wheel_track=wheel_track, **{**empty, **{k: v[None] for k, v in slot_arrays.items()}})


@nb.njit(cache=True)
def unpack_state(raw: FloatArray, native_row: IntArray, layout: IntArray, state: FloatArray) -> None:
    """Body rows (``B_*`` columns) of ``state`` from pymunk's read records ``raw`` (the ``IO_*`` ``layout``)."""
    stride = layout[IO_IN_STRIDE]
    for i in range(native_row.shape[0]):
        k = native_row[i] * stride
        state[i, B_X] = raw[k + layout[IO_POSITION]]
        state[i, B_Y] = raw[k + layout[IO_POSITION] + 1]
        state[i, B_VX] = raw[k + layout[IO_VELOCITY]]
        state[i, B_VY] = raw[k + layout[IO_VELOCITY] + 1]
        state[i, B_ANGLE] = raw[k + layout[IO_ANGLE]]
        state[i, B_OMEGA] = raw[k + layout[IO_SPIN]]


@nb.njit(cache=True)
def pack_state(state: FloatArray, native_row: IntArray, layout: IntArray, raw: FloatArray) -> None:
    """pymunk's records ``raw`` (the ``IO_*`` ``layout``: positions, velocities, angles, spins) from the
    body rows of ``state``: the inverse of :func:`unpack_state`, for a batch write of every body."""
    stride = layout[IO_IN_STRIDE]
    for i in range(native_row.shape[0]):
        k = native_row[i] * stride
        raw[k + layout[IO_POSITION]] = state[i, B_X]
        raw[k + layout[IO_POSITION] + 1] = state[i, B_Y]
        raw[k + layout[IO_VELOCITY]] = state[i, B_VX]
        raw[k + layout[IO_VELOCITY] + 1] = state[i, B_VY]
        raw[k + layout[IO_ANGLE]] = state[i, B_ANGLE]
        raw[k + layout[IO_SPIN]] = state[i, B_OMEGA]


@nb.njit(cache=True)
def spring_geometry(hull: FloatArray, wheel: FloatArray, susp: FloatArray
                    ) -> tuple[float, float, float, float, float, float]:
    """Anchor offset from the hull CG (rx, ry) [m], unit vector anchor -> wheel (nx, ny),
    length [m] and lengthening rate [m/s] of one suspension spring (``susp``: its ``S_*`` row)."""
    return _spring_geometry(hull, math.cos(hull[B_ANGLE]), math.sin(hull[B_ANGLE]), wheel, susp)


@nb.njit(cache=True, inline="always")
def _spring_geometry(hull: FloatArray, c: float, s: float, wheel: FloatArray, susp: FloatArray
                     ) -> tuple[float, float, float, float, float, float]:
    """:func:`spring_geometry` with the cosine ``c`` and sine ``s`` of the hull's pitch given (the
    same for every spring of a substep)."""
    rx = c * susp[S_X] - s * susp[S_Y]
    ry = s * susp[S_X] + c * susp[S_Y]
    dx = wheel[B_X] - (hull[B_X] + rx)
    dy = wheel[B_Y] - (hull[B_Y] + ry)
    length = math.sqrt(dx * dx + dy * dy)
    nx = dx / length if length > 0.0 else 0.0
    ny = dy / length if length > 0.0 else -1.0
    # Velocity of the anchor point: v_hull + omega x r.
    vax = hull[B_VX] - hull[B_OMEGA] * ry
    vay = hull[B_VY] + hull[B_OMEGA] * rx
    rate = (wheel[B_VX] - vax) * nx + (wheel[B_VY] - vay) * ny
    return rx, ry, nx, ny, length, rate


@nb.njit(cache=True)
def wheel_soil_step(e: int, ks: KernelState) -> None:
    """Soil contact of every wheel for one substep, and the soil memory update.

    How a wheel meets the soil memory (``docs/model.md``, sec. 4 and 5):

    * the surface it enters is read at its entry point, a chord ``r sin(theta_1)``
      ahead of the centre in its direction of travel. That direction is a state that
      follows the sign of the speed over ``K_DIR_LENGTH`` of travel and holds while
      the wheel stands: a wheel at rest keeps meeting the soil on the side it was
      going to, never its own rut on the other side;
    * the soil under it starts at the deepest of what earlier wheels dug out (plus one
      plastic reloading increment, :func:`~softsoil_env.physics.soil_tire.reload_increment`)
      and what it has dug itself (:func:`~softsoil_env.physics.soil_tire.advance_dig`); its
      history is the deepest of the earlier compaction (plus the same increment) and
      the wheel's own deepest sinkage since it entered that cell, so a wheel that lifts
      unloads along Wong's stiff line;
    * a cell is written (deepest compaction and deepest dig kept) when the centre
      leaves it, so a wheel never reads its own rut as the soil ahead; a wheel whose
      contact reaches past either end of the memory grid sets the slot's
      ``SC_OFF_COURSE`` flag (its cells are clamped, so its soil would be wrong).

    Reads slot ``e`` of ``ks``: the body rows, drive torques, terrain and tire tables,
    scalars (grid origin and cell size, engine power per wheel), the model settings and
    the last substep's outputs (its entry angle places the entry point); writes the
    slot's wheel states, soil memory, soil-tire outputs, ``W_*`` columns, wheel forces
    (``WF_*``) and off-course flag. The wheels are those of ``ks.wheel_track``.
    """
    state = ks.state[e]
    wheel_track = ks.wheel_track
    drive_torque = ks.drive_torque[e]
    wheel_state = ks.wheel_state[e]
    memory = ks.memory[e]
    cell_segment = ks.cell_segment[e]
    terrain_table = ks.terrain_table[e]
    tire = ks.tire[e]
    scalars = ks.scalars[e]
    kp = ks.kp
    out = ks.out[e]
    extra = ks.extra[e]
    force = ks.force[e]
    dt = kp[K_DT]
    fade_speed = kp[K_FADE]
    origin = scalars[SC_ORIGIN]
    cell_size = scalars[SC_CELL]
    wheel_power = scalars[SC_POWER]
    n_cells = memory.shape[1]
    off_course = False
    for w in range(wheel_track.shape[0]):
        row = state[FIRST_WHEEL + w]
        x = row[B_X]
        y = row[B_Y]
        vx = row[B_VX]
        spin = -row[B_OMEGA]
        comp = memory[wheel_track[w], :, M_COMPACTION]
        dug = memory[wheel_track[w], :, M_EXCAVATION]
        ws = wheel_state[w]
        o = out[w]
        r = tire[w, st.R_RADIUS]
        # Entry point ahead of and behind the centre, at least one cell away.
        reach = max(o[st.O_REACH], cell_size)  # r sin(theta_1) of the last substep
        c_raw = math.floor((x - origin) / cell_size)
        cf_raw = math.floor((x + reach - origin) / cell_size)
        cb_raw = math.floor((x - reach - origin) / cell_size)
        if not (cb_raw >= 0 and cf_raw <= n_cells - 1):  # also catches NaN positions
            off_course = True
        c = min(max(c_raw, 0), n_cells - 1)
        cf = min(max(cf_raw, 0), n_cells - 1)
        cb = min(max(cb_raw, 0), n_cells - 1)
        # Direction of travel: follows sign(vx) over K_DIR_LENGTH of travel, held at rest.
        d = ws[WS_DIR]
        if vx != 0.0 and d != math.copysign(1.0, vx):
            d += (math.copysign(1.0, vx) - d) * -math.expm1(-abs(vx) * dt / kp[K_DIR_LENGTH])
            ws[WS_DIR] = d
        wf = 0.5 * (1.0 + d)
        s_front = 0.0
        s_back = 0.0
        if wf > 0.0:
            tf = terrain_table[cell_segment[cf]]
            s_front = st.cell_surface(comp[cf], dug[cf], tf[st.T_N], tf[st.T_K], tf[st.T_K0], tf[st.T_AU])
        if wf < 1.0:
            tb = terrain_table[cell_segment[cb]]
            s_back = st.cell_surface(comp[cb], dug[cb], tb[st.T_N], tb[st.T_K], tb[st.T_K0], tb[st.T_AU])
        s_entry = wf * s_front + (1.0 - wf) * s_back
        base = wf * dug[cf] + (1.0 - wf) * dug[cb]  # top of the soil entering the contact
        prev_cell = int(ws[WS_CELL])
        crossed = prev_cell >= 0 and prev_cell != c
        if crossed and ws[WS_DEPTH] > 0.0:
            lo = min(prev_cell, c + 1) if c < prev_cell else prev_cell
            hi = prev_cell if c < prev_cell else c - 1
            for k in range(lo, hi + 1):
                if comp[k] < ws[WS_DEPTH]:
                    comp[k] = ws[WS_DEPTH]
                if dug[k] < ws[WS_SHIFT]:
                    dug[k] = ws[WS_SHIFT]
            scalars[SC_DIRTY_LO] = min(scalars[SC_DIRTY_LO], lo)
            scalars[SC_DIRTY_HI] = max(scalars[SC_DIRTY_HI], hi)
        ter = terrain_table[cell_segment[c]]
        reload = st.reload_increment(comp[c], dug[c], ter)
        shift = max(dug[c] + reload, ws[WS_DIG])
        z_hist = max(comp[c] + reload, ws[WS_DEPTH])
        ws[WS_SLIP] = st.relax_slip(ws[WS_SLIP], spin, vx, ws[WS_RADIUS], dt, kp[K_RELAX], kp[K_FLOOR])
        # The last substep's flat depth, relative to the soil's start, as the root finder's first guess.
        guess = o[st.O_DEPTH] - o[st.O_SHIFT] + shift
        st.wheel_point(y + s_entry, s_entry, z_hist, ws[WS_SLIP], ter, tire[w], o, shift, guess)
        r_eff = o[st.O_RADIUS_EFF]
        ws[WS_RADIUS] = r_eff
        ws[WS_CELL] = c
        contact = o[st.O_MODE] > 0.0
        if contact:
            ws[WS_DEPTH] = o[st.O_DEPTH] if crossed else max(ws[WS_DEPTH], o[st.O_DEPTH])
            ws[WS_SHIFT] = shift if crossed else max(ws[WS_SHIFT], shift)
        # Slip-sinkage: the slipping rim digs the soil under it (docs/model.md sec. 4).
        kappa = ter[st.T_DIG]
        if kappa > 0.0 or ws[WS_DIG] > base:
            slip_speed = abs(spin * r_eff - vx) if contact else 0.0
            ws[WS_DIG] = st.advance_dig(ws[WS_DIG], base, slip_speed, vx, o[st.O_LENGTH], kappa, dt)
        fade_v = math.tanh(vx / fade_speed)
        f_r = st.hysteresis_coefficient(o[st.O_DEFLECTION], tire[w])
        hyst = f_r * o[st.O_LOAD] * r * math.tanh(spin * r / fade_speed)
        fx = o[st.O_THRUST] - (o[st.O_RESISTANCE] + o[st.O_BULLDOZING]) * fade_v
        drive = drive_torque[w]
        if wheel_power > 0.0 and abs(drive * spin) > wheel_power:
            drive = math.copysign(wheel_power / abs(spin), drive)
        top = scalars[SC_TOP_SPEED]
        if top > 0.0 and drive * spin > 0.0:
            # The gearing's top speed: the drive fades out over the last 5 % of rim speed.
            drive *= min(max((1.0 - abs(spin) * r / top) * 20.0, 0.0), 1.0)
        net = drive - o[st.O_TORQUE] - hyst
        ex = extra[w]
        ex[W_SLIP] = ws[WS_SLIP]
        ex[W_SPIN] = spin
        ex[W_SPEED] = vx
        ex[W_FX] = fx
        ex[W_NET_TORQUE] = net
        ex[W_HYST_TORQUE] = hyst
        ex[W_DRIVE] = drive
        ex[W_SLIP_UNLOADED] = st.unloaded_slip(ws[WS_SLIP], r_eff, r)
        force[w, WF_X] = fx
        # Carcass damping, faded in with the load so that touch-down meets no step.
        damp = tire[w, st.R_DAMPING] * min(1.0, o[st.O_LOAD] / tire[w, st.R_DAMPING_LOAD])
        force[w, WF_Y] = o[st.O_LOAD] - damp * row[B_VY]
        force[w, WF_TORQUE] = net
    if off_course:
        scalars[SC_OFF_COURSE] = 1.0


@nb.njit(cache=True, nogil=True)
def belly_contact(hull: FloatArray, sc: FloatArray, cell_segment: npt.NDArray[np.int64], terrain_table: FloatArray,
                  strip: FloatArray, fade_speed: float) -> tuple[float, float, float, float]:
    """Soil force on the hull's belly: ``(fx [N], fy [N], torque about the CG [N m], load [N])``.

    The belly, a flat strip between the wheel tracks (``SC_BELLY_*``: height and ends
    in the hull frame, width), meets the undisturbed soil between the ruts at the
    original surface. At :data:`N_BELLY` points along it the soil law is the wheels'
    (``docs/model.md`` sec. 8): Bekker's pressure for a plate of the belly's width,
    ``p = (k_c / b_h + k_phi) z^n`` on fresh soil, and Wong's stiff unloading and
    reloading line below the deepest the belly has pressed it, kept per cell in the
    belly's own strip of the soil memory (``strip[:, M_COMPACTION]``), so that the hull
    does not bounce on the soil; a damping fades in over the first centimetre. The drag
    is the soil's shear strength on the contact, ``N tan(phi) + c A`` (the adhesion
    growing with the same fade), against the sliding, faded in over the fade speed so
    that it never pushes a hull at rest.
    """
    width = sc[SC_BELLY_W]
    if width <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    hx, hy, hvx, hvy, ang, om = hull[B_X], hull[B_Y], hull[B_VX], hull[B_VY], hull[B_ANGLE], hull[B_OMEGA]
    x0, x1, yb = sc[SC_BELLY_X0], sc[SC_BELLY_X1], sc[SC_BELLY_Y]
    # No point of the belly can be below the surface (|sin| <= |angle|, cos >= 1 - angle^2 / 2).
    if hy + yb - max(abs(x0), abs(x1)) * abs(ang) - abs(yb) * 0.5 * ang * ang > 0.0:
        return 0.0, 0.0, 0.0, 0.0
    ca = math.cos(ang)
    sa = math.sin(ang)
    piece = (x1 - x0) / N_BELLY
    area = width * piece
    origin, cell_size = sc[SC_ORIGIN], sc[SC_CELL]
    pressed = strip[:, M_COMPACTION]
    n_cells = pressed.shape[0]
    fx = 0.0
    fy = 0.0
    tq = 0.0
    load = 0.0
    for k in range(N_BELLY):
        u = x0 + (k + 0.5) * piece
        rx = ca * u - sa * yb
        ry = sa * u + ca * yb
        z = -(hy + ry)
        if not (z > 0.0):
            continue
        cell = min(max(math.floor((hx + rx - origin) / cell_size), 0), n_cells - 1)
        ter = terrain_table[cell_segment[cell]]
        p = st.soil_pressure(z, pressed[cell], ter[st.T_N], ter[st.T_K_BELLY], ter[st.T_K0], ter[st.T_AU])
        if z > pressed[cell]:
            pressed[cell] = z
            sc[SC_DIRTY_LO] = min(sc[SC_DIRTY_LO], cell)
            sc[SC_DIRTY_HI] = max(sc[SC_DIRTY_HI], cell)
        vpx = hvx - om * ry
        vpy = hvy + om * rx
        wz = min(1.0, z / 0.01)
        fn = max(p * area - sc[SC_BELLY_DAMP] * area * wz * vpy, 0.0)
        ft = -math.tanh(vpx / fade_speed) * (fn * ter[st.T_TAN_PHI] + ter[st.T_COHESION] * area * wz)
        fx += ft
        fy += fn
        tq += rx * fn - ry * ft
        load += fn
    return fx, fy, tq, load


@nb.njit(cache=True, nogil=True)
def substep_slot(e: int, ks: KernelState) -> None:
    """One physics substep of slot ``e`` between pymunk's read (in ``ks.raw_in``) and write (``ks.raw_out``).

    Unpack the body states, evaluate every wheel's soil contact and update the soil
    memory (:func:`wheel_soil_step`), the hull's belly contact (:func:`belly_contact`)
    and aerodynamic drag and the suspension spring-dampers, and the external loads
    (:func:`external_loads`: a slope, a towed sled), and pack the body forces and
    torques for pymunk (native body order); accumulate the drive energy.
    """
    state = ks.state[e]
    unpack_state(ks.raw_in[e], ks.native_row[e], ks.io_layout[e], state)
    sc = ks.scalars[e]
    wheel_soil_step(e, ks)
    kp = ks.kp
    extra = ks.extra[e]
    force = ks.force[e]
    suspension = ks.suspension[e]
    lay = ks.io_layout[e]
    stride = lay[IO_OUT_STRIDE]
    fo = lay[IO_FORCE]
    to = lay[IO_TORQUE]
    ro = ks.raw_out[e]
    nr = ks.native_row[e]
    hull = state[HULL]
    hfx, hfy, htq, belly_load = belly_contact(hull, sc, ks.cell_segment[e], ks.terrain_table[e],
                                              ks.memory[e, BELLY_STRIP], kp[K_FADE])
    sc[SC_BELLY_LOAD] = belly_load
    hfx -= sc[SC_DRAG] * hull[B_VX] * abs(hull[B_VX])  # aerodynamic drag (Wong ch. 3), still air
    loaded = sc[SC_LOADS] > 0.0
    energy = 0.0
    cos_pitch = math.cos(hull[B_ANGLE])
    sin_pitch = math.sin(hull[B_ANGLE])
    for w in range(N_WHEELS):
        susp = suspension[w]
        rx, ry, nx, ny, length, rate = _spring_geometry(hull, cos_pitch, sin_pitch, state[FIRST_WHEEL + w], susp)
        fs = susp[S_K] * (susp[S_REST] - length) - susp[S_C] * rate  # > 0 pushes hull and wheel apart
        f = force[w]
        k = nr[FIRST_WHEEL + w] * stride
        ro[k + fo] = f[WF_X] + fs * nx
        ro[k + fo + 1] = f[WF_Y] + fs * ny  # the force's y component follows its x
        ro[k + to] = -f[WF_TORQUE]  # forward spin is negative angular velocity
        if loaded:
            gx, gy = slope_gravity(sc, state[FIRST_WHEEL + w, B_X], sc[SC_WHEEL_WEIGHT])
            ro[k + fo] += gx
            ro[k + fo + 1] += gy
        hfx -= fs * nx
        hfy -= fs * ny
        htq -= rx * fs * ny - ry * fs * nx
        drive = extra[w, W_DRIVE]
        htq += drive  # reaction of the drive torque on the hull: nose up under drive
        energy += drive * extra[w, W_SPIN]
    if loaded:
        gx, gy = slope_gravity(sc, hull[B_X], sc[SC_HULL_WEIGHT])
        tow = tow_force(sc, hull[B_VX], kp[K_FADE])
        sc[SC_TOW_FORCE] = tow
        sc[SC_TOW_WORK] += tow * hull[B_VX] * kp[K_DT]
        hfx += gx - tow
        hfy += gy
        htq += tow_moment(sc, hull[B_ANGLE], tow)
    k = nr[HULL] * stride
    ro[k + fo] = hfx
    ro[k + fo + 1] = hfy
    ro[k + to] = htq
    sc[SC_ENERGY] += energy * kp[K_DT]


@nb.njit(cache=True, nogil=True)
def slope_gravity(sc: FloatArray, x: float, weight: float) -> tuple[float, float]:
    """Extra gravity [N] on a body of ``weight`` [N] at ``x`` [m] on the course's slope (``docs/model.md`` sec. 8).

    The course frame follows the soil surface (y = 0), and pymunk's gravity points down
    it; on the slope (``SC_SLOPE_X0 <= x < SC_SLOPE_X1``, grade ``a`` from its sine and
    cosine) gravity in that frame is ``W (-sin a, -cos a)``, so the extra force is
    ``W (-sin a, 1 - cos a)``, applied at the body's centre. The grade changes at the
    foot and the crest as a kink in gravity's direction (no vertical curve: the vehicle
    does not pitch over it).
    """
    if sc[SC_SLOPE_X0] <= x < sc[SC_SLOPE_X1]:
        return -weight * sc[SC_SLOPE_SIN], weight * (1.0 - sc[SC_SLOPE_COS])
    return 0.0, 0.0


@nb.njit(cache=True, nogil=True)
def tow_force(sc: FloatArray, speed: float, fade_speed: float) -> float:
    """Force [N] of a towed sled on the hull, against the motion: ``F_0 tanh(v / v_f) + c v``.

    The sled slides on the ground with Coulomb friction ``F_0`` (``SC_TOW_FORCE0``), faded
    in over the fade speed ``v_f`` so that it never pulls a vehicle at rest backwards
    (static friction holds the sled), plus a speed-proportional part ``c v`` (``SC_TOW_RATE``:
    the sled's ploughing, growing with speed); ``docs/model.md`` sec. 8.
    """
    return sc[SC_TOW_FORCE0] * math.tanh(speed / fade_speed) + sc[SC_TOW_RATE] * speed


@nb.njit(cache=True, nogil=True)
def tow_moment(sc: FloatArray, angle: float, force: float) -> float:
    """Pitching moment [N m] about the hull's CG (counter-clockwise, nose up, positive) of the
    sled's ``force`` [N], pulling back horizontally at the drawbar's hitch.

    The hitch sits at ``(SC_TOW_HITCH_X, SC_TOW_HITCH_Y)`` in the hull frame (x forward, y up
    from the CG [m]); with the hull pitched by ``angle`` [rad] its lever is ``r = R(angle) (x, y)``
    and the moment of the force ``(-F, 0)`` is ``r_y F``. A hitch below the CG pitches the nose
    down: it takes back part of the load transfer to the rear axles that the drive's reaction at
    the ground causes (``docs/model.md`` sec. 8). At the CG (the default) there is none.
    """
    x = sc[SC_TOW_HITCH_X]
    y = sc[SC_TOW_HITCH_Y]
    if x == 0.0 and y == 0.0:
        return 0.0
    return (x * math.sin(angle) + y * math.cos(angle)) * force


@nb.njit(cache=True, nogil=True)
def substep_kernel(slots: IntArray, ks: KernelState) -> None:
    """One physics substep (:func:`substep_slot`) of the simulations in ``slots``, between pymunk's read and write."""
    ks = unmanaged(ks)
    for j in range(slots.shape[0]):
        substep_slot(slots[j], ks)


#: The runtime guard's bounds (``out_of_bounds``): a body's speed [m/s] (a wheel's rim speed too),
#: far above any reachable one (the drive fades out at the vehicle's top speed, 27.8 m/s for the LAV).
MAX_BODY_SPEED = 100.0


@nb.njit(cache=True)
def out_of_bounds(bodies: FloatArray, radius: float) -> bool:
    """The runtime guard: whether a state has left physical bounds (the episode then ends).

    ``bodies``: rows of hull and wheels (x, y, vx, vy, angle, angular velocity, in the
    course frame, the original surface at y = 0). Out of bounds: any of these not
    finite; a body's speed, or a wheel's rim speed ``|omega| radius``, above
    :data:`MAX_BODY_SPEED`; or a body's centre (hull CG or wheel centre) more than the
    tire ``radius`` below the original surface.
    """
    for b in range(bodies.shape[0]):
        row = bodies[b]
        for k in range(B_OMEGA + 1):  # every column from B_X to B_OMEGA
            if not math.isfinite(row[k]):
                return True
        if math.hypot(row[B_VX], row[B_VY]) > MAX_BODY_SPEED or row[B_Y] < -radius:
            return True
        if b != HULL and abs(row[B_OMEGA]) * radius > MAX_BODY_SPEED:
            return True
    return False
