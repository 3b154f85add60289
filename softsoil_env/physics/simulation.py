"""The vehicle on a course, advanced in control steps of physics substeps, and its readings in SI units.

One :class:`Simulation` owns a :class:`~softsoil_env.physics.vehicle.Vehicle`, a
:class:`~softsoil_env.physics.terrain.Course` and its :class:`~softsoil_env.physics.terrain.TrackMemory`.
It places the vehicle at its static equilibrium on virgin soil, lets it settle, and
advances it in control steps of whole physics substeps; each substep reads all body
states from pymunk, evaluates the suspension and every wheel's soil contact and updates
the soil memory in one compiled call (:func:`~softsoil_env.physics.contact.substep_kernel`),
writes all forces and steps pymunk (:meth:`~softsoil_env.physics.backend.SimStorage.advance`).
Its properties read the state: hull motion, per-wheel slip, sinkage, loads and forces
(``docs/model.md``), tractive efficiency (:func:`tractive_efficiency`), and the runtime
guard's bounds (:func:`out_of_bounds`).

The arrays live in a :class:`~softsoil_env.physics.backend.SimStorage`, stacked arrays of any
number of simulations: a single :class:`Simulation` owns a storage of one, a batch
(:mod:`~softsoil_env.envs.batch`) binds many simulations to the rows of one storage and
advances them all with one kernel call. Each simulation's arithmetic is the same either
way, so a simulation in a batch follows the same trajectory, bit for bit, as on its own.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import numpy.typing as npt

from ..layout import (
    B_ANGLE,
    B_OMEGA,
    B_VX,
    B_VY,
    B_X,
    B_Y,
    FIRST_WHEEL,
    HULL,
    MEMORY_TRACKS,
    N_WHEELS,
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
    W_SLIP,
    W_SLIP_UNLOADED,
    W_SPEED,
    W_SPIN,
    WS_CELL,
    WS_DEPTH,
    WS_DIG,
    WS_DIR,
    WS_RADIUS,
    WS_SHIFT,
    WS_SLIP,
)
from ..params import G, ParameterError, SimulationParams, TowParams, VehicleParams, check_range
from . import soil_tire as st
from .backend import SimStorage
from .contact import out_of_bounds, substep_kernel
from .terrain import Course, TrackMemory
from .vehicle import Vehicle

FloatArray = npt.NDArray[np.float64]


#: Air density for the aerodynamic drag [kg/m^3] (ISA sea level, rounded).
AIR_DENSITY = 1.2
#: Drive power per wheel [W] below which the tractive efficiency reads 0 (unpowered).
POWER_FLOOR = 1.0


def tractive_efficiency(extra: FloatArray) -> FloatArray:
    """Tractive efficiency per wheel, ``DP V / (T w)`` [-], from the ``W_*`` columns (any leading shape).

    DP is the wheel's net horizontal soil force, V its speed, ``T w`` the drive power:
    the share of the drive power delivered as drawbar power. 0 where the drive power is
    below :data:`POWER_FLOOR` (coasting or braking) or the wheel delivers no drawbar
    power (its pull does not overcome its own resistance).
    """
    power = extra[..., W_DRIVE] * extra[..., W_SPIN]
    useful = np.maximum(extra[..., W_FX] * extra[..., W_SPEED], 0.0)
    return np.where(power > POWER_FLOOR, useful / np.maximum(power, POWER_FLOOR), 0.0)


def vehicle_tractive_efficiency(extra: FloatArray) -> float | FloatArray:
    """Tractive efficiency of a vehicle, ``sum DP V / sum T w`` over its wheels [-] (0 when unpowered or
    when the wheels together deliver no drawbar power)."""
    power = np.sum(extra[..., W_DRIVE] * extra[..., W_SPIN], axis=-1)
    useful = np.maximum(np.sum(extra[..., W_FX] * extra[..., W_SPEED], axis=-1), 0.0)
    te = np.where(power > POWER_FLOOR, useful / np.maximum(power, POWER_FLOOR), 0.0)
    return float(te) if np.ndim(te) == 0 else te


def _static_wheel_heights(sim: Simulation) -> npt.NDArray[np.float64]:
    """Wheel-centre heights [m] at which virgin soil carries each wheel's static load at zero slip."""
    vp = sim.vehicle_params
    loads = (np.repeat(vp.static_spring_forces(), 2) + vp.wheel_mass * G) * math.cos(sim.params.grade)
    x = sim.vehicle.state[FIRST_WHEEL:, B_X]
    course = sim.course
    cells = sim.storage.cell_segment[sim.slot]  # the course's cell_segment, written in place
    segments = np.array([cells[course.cell_index(float(x[w]))] if len(course.segments) > 1 else 0
                         for w in range(N_WHEELS)], dtype=np.int64)
    return _bisect_heights(loads, segments, sim.terrain_table, sim.tire_table)


@nb.njit(cache=True)
def _bisect_heights(loads: FloatArray, segments: npt.NDArray[np.int64], terrain_table: FloatArray,
                    tire_table: FloatArray) -> FloatArray:
    """:func:`_bisect_height` of each wheel: its load [N] on its segment's terrain row, on its tire row
    (a wheel with the same three as the one before it, as the two of an axle, takes its height)."""
    heights = np.empty(loads.shape[0])
    for w in range(loads.shape[0]):
        if w > 0 and loads[w] == loads[w - 1] and segments[w] == segments[w - 1] \
                and np.all(terrain_table[segments[w]] == terrain_table[segments[w - 1]]) \
                and np.all(tire_table[w] == tire_table[w - 1]):
            heights[w] = heights[w - 1]
        else:
            heights[w] = _bisect_height(loads[w], terrain_table[segments[w]], tire_table[w])
    return heights


@nb.njit(cache=True)
def _bisect_height(load: float, terrain: FloatArray, tire: FloatArray) -> float:
    """Centre height above virgin soil [m] where the soil reaction equals ``load`` [N];
    the axle height (0) if even that cannot carry it. The reaction falls as the wheel rises.

    Regula falsi with the Illinois modification on the bracket [0, r] (a dozen
    evaluations instead of bisection's 48), to 1e-14 m.
    """
    out = np.empty(st.OUT_COLUMNS)
    lo, hi = 0.0, tire[st.R_RADIUS]
    st.wheel_point(lo, 0.0, 0.0, 0.0, terrain, tire, out)
    g_lo = out[st.O_LOAD] - load
    if g_lo <= 0.0:
        return lo
    g_hi = -load  # a wheel whose centre is a radius above the soil carries nothing
    side = 0
    for _ in range(200):
        if hi - lo <= 1e-14:
            break
        mid = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        if not (lo < mid < hi):
            mid = 0.5 * (lo + hi)
        st.wheel_point(mid, 0.0, 0.0, 0.0, terrain, tire, out)
        g = out[st.O_LOAD] - load
        if g == 0.0:
            return mid
        if g > 0.0:
            lo, g_lo = mid, g
            if side == 1:
                g_hi *= 0.5
            side = 1
        else:
            hi, g_hi = mid, g
            if side == -1:
                g_lo *= 0.5
            side = -1
    return 0.5 * (lo + hi)


class Simulation:
    """The vehicle on a course, advanced in control steps of whole physics substeps.

    Args:
        vehicle: Vehicle parameters.
        course: The course to drive.
        params: Time stepping, grade and model settings.
        inflation_pressure: Tire inflation [Pa]; default the tire's setting for the
            course's design terrain (:attr:`Course.design_terrain`: the first segment's, or the
            first of the terrains a mixed course was drawn from).
        storage, slot: Place the kernel arrays in row ``slot`` of a shared
            :class:`SimStorage` (for batches); default a storage of its own.
        tow: The towed load on the drawbar (default none).
        settle: Settle the vehicle here (:meth:`reset`); ``False`` places it and leaves
            its :attr:`settle_substeps` to the caller, who runs them on the slot
            (:meth:`SimStorage.advance <softsoil_env.physics.backend.SimStorage.advance>`, in any
            thread) and then calls :meth:`finish_reset`: the same episode, bit for bit.
    """

    def __init__(self, vehicle: VehicleParams, course: Course, params: SimulationParams | None = None,
                 inflation_pressure: float | None = None, storage: SimStorage | None = None,
                 slot: int = 0, tow: TowParams | None = None, settle: bool = True) -> None:
        self.vehicle_params = vehicle
        self.course = course
        self.params = params or SimulationParams()
        self.substeps = self.params.substeps
        m = self.params.model
        tire = vehicle.tire
        p_i = tire.inflation_for(course.design_terrain.name) if inflation_pressure is None \
            else float(inflation_pressure)
        check_range("simulation", "inflation_pressure", p_i, 0.0, 2e6, lo_open=True, unit="[Pa]")
        self.inflation_pressure = p_i
        n_seg = len(course.segments)
        if storage is None:
            storage = SimStorage(1, course.n_cells, n_seg)
        if not 0 <= slot < storage.n:
            raise ParameterError(f"slot = {slot!r}: expected 0..{storage.n - 1}")
        if course.n_cells != storage.n_cells or n_seg > storage.max_segments:
            raise ParameterError(f"course of {course.n_cells} cells and {n_seg} segments does not fit a storage of "
                                 f"{storage.n_cells} cells and at most {storage.max_segments} segments")
        self.storage = storage
        self.slot = slot
        self._ks = storage.kernel_state(self.params)
        self._slots = np.array([slot], dtype=np.int64)
        i = slot
        self.terrain_table = storage.terrain_table[i, :n_seg]
        self.terrain_table[:] = course.terrain_table(tire.width, m, belly_width=vehicle.belly_width)
        if n_seg > 1 or not storage.uniform[i]:  # a one-segment course's row is zeros: kept from the last
            if n_seg > 1:
                course.write_cell_segments(storage.cell_segment[i])
            else:
                storage.cell_segment[i] = 0
            storage.uniform[i] = n_seg == 1
        self.tire_table = storage.tire_table[i]
        self.tire_table[:] = st.pack_tire(tire, p_i, m)
        self.wheel_track = storage.wheel_track
        self.memory = TrackMemory(course, n_tracks=MEMORY_TRACKS, memory=storage.memory[i])
        self.out = storage.out[i]
        self.extra = storage.extra[i]
        self.force = storage.force[i]
        self.drive_torque = storage.drive_torque[i]
        self.wheel_state = storage.wheel_state[i]
        self._scalars = storage.scalars[i]
        self._scalars[SC_ORIGIN] = course.origin
        self._scalars[SC_CELL] = course.cell_size
        self._scalars[SC_POWER] = vehicle.engine_power / N_WHEELS
        belly_y, belly_rear, belly_front = vehicle.belly_geometry()
        self._scalars[SC_BELLY_Y] = belly_y
        self._scalars[SC_BELLY_X0] = belly_rear
        self._scalars[SC_BELLY_X1] = belly_front
        self._scalars[SC_BELLY_W] = vehicle.belly_width if m.hull_contact else 0.0
        self._scalars[SC_BELLY_DAMP] = vehicle.belly_damping
        self._scalars[SC_TOP_SPEED] = vehicle.top_speed if m.top_speed_limit else 0.0
        self._scalars[SC_DRAG] = 0.5 * AIR_DENSITY * vehicle.drag_area if m.aerodynamic_drag else 0.0
        #: The towed load on the drawbar (none by default).
        self.tow = tow if tow is not None else TowParams()
        slope = course.slope
        sc = self._scalars
        sc[SC_LOADS] = 1.0 if slope is not None or self.tow.active else 0.0
        sc[SC_SLOPE_X0], sc[SC_SLOPE_X1] = (slope.start, slope.end) if slope is not None else (0.0, 0.0)
        sc[SC_SLOPE_SIN] = math.sin(slope.grade) if slope is not None else 0.0
        sc[SC_SLOPE_COS] = math.cos(slope.grade) if slope is not None else 1.0
        sc[SC_HULL_WEIGHT] = vehicle.hull_mass * G
        sc[SC_WHEEL_WEIGHT] = vehicle.wheel_mass * G
        sc[SC_TOW_FORCE0] = self.tow.force
        sc[SC_TOW_RATE] = self.tow.rate
        sc[SC_TOW_HITCH_X] = -self.tow.hitch_behind
        sc[SC_TOW_HITCH_Y] = -self.tow.hitch_below
        self.vehicle: Vehicle
        #: Settling substeps left to run before :meth:`finish_reset` (``settle=False``).
        self.settle_substeps = 0
        if settle:
            self.reset()
        else:
            self.settle_substeps = self.begin_reset()

    # ------------------------------------------------------------------ lifecycle

    @property
    def slots(self) -> npt.NDArray[np.int64]:
        """The simulation's storage slot as a one-entry int64 array (what the storage's calls take)."""
        return self._slots

    @property
    def time(self) -> float:
        """Time since the end of settling [s] (whole substeps)."""
        return float(self.storage.count[self.slot]) * self.params.physics_dt

    @property
    def energy_drive(self) -> float:
        """Drive energy spent since the end of settling [J] (positive and negative work of the drive torques)."""
        return float(self._scalars[SC_ENERGY])

    def reset(self, initial_speed: float = 0.0, settle: bool = True) -> None:
        """Virgin soil and a new vehicle at rest on it, settled under gravity.

        With ``settle``, each wheel is placed at the height where virgin soil carries
        its static load (the static spring force of its axle plus its own weight) at
        zero slip, as if lowered slowly, with its sinkage recorded in the soil memory;
        the hull sits level over the wheels with its springs at their static
        preload; then the vehicle settles for ``params.settle_time`` s with no torque,
        which damps the small residual of unequal sinkage. Without ``settle`` the
        wheels just touch the surface and nothing is run.

        Args:
            initial_speed: Forward speed given to every body after settling [m/s]
                (wheels free rolling).
            settle: Place the vehicle at static equilibrium and run the settling phase.
        """
        n = self.begin_reset(settle)
        if n > 0:
            self.storage.advance(self._slots, n, self.params)
        self.finish_reset(initial_speed, settle)

    def begin_reset(self, settle: bool = True) -> int:
        """The first part of :meth:`reset`, up to the settling: virgin soil, the vehicle restored
        and (with ``settle``) placed at its static equilibrium. Returns the settling substeps to
        run on the slot before :meth:`finish_reset` (0 without ``settle``)."""
        p = self.params
        s = self.storage
        i = self.slot
        self._clear_memory()
        # The slot's vehicle of the last episode, restored to as-built, when it is the same vehicle.
        last = s.vehicles[i]
        if isinstance(last, Vehicle) and last.matches(self.vehicle_params, p.grade, p.solver_iterations):
            last.restore()
            self.vehicle = last
        else:
            self.vehicle = Vehicle(self.vehicle_params, grade=p.grade, x0=0.0, solver_iterations=p.solver_iterations,
                                   raw_in=s.raw_in[i], raw_out=s.raw_out[i])
        s.bind(i, self.vehicle)
        s.state[i] = self.vehicle.state
        self.vehicle.state = s.state[i]
        self.wheel_state[:] = 0.0
        self.wheel_state[:, WS_RADIUS] = self.vehicle_params.tire.radius
        self.wheel_state[:, WS_CELL] = -1
        self.wheel_state[:, WS_DIR] = 1.0  # placed facing forward: the soil ahead is the soil met
        self._scalars[SC_OFF_COURSE] = 0.0
        self._scalars[SC_BELLY_LOAD] = 0.0
        self.out[:] = 0.0
        self.extra[:] = 0.0
        self.drive_torque[:] = 0.0
        if not settle:
            return 0
        self._place_on_soil()
        return max(round(p.settle_time / p.physics_dt), 0)

    def finish_reset(self, initial_speed: float = 0.0, settle: bool = True) -> None:
        """The last part of :meth:`reset`, after the settling substeps: the settled state checked
        (with ``settle``), the clock, the energy and the towed work zeroed, the initial speed given."""
        self.settle_substeps = 0
        if settle:
            self._check_settled()
        self.storage.count[self.slot] = 0
        self._scalars[SC_ENERGY] = 0.0
        self._scalars[SC_TOW_FORCE] = 0.0
        self._scalars[SC_TOW_WORK] = 0.0
        if initial_speed != 0.0:
            self.set_speed(initial_speed)

    def _check_settled(self) -> None:
        """Refuse a vehicle whose settling left physical bounds (the runtime guard's bounds).

        Raises:
            ParameterError: the settled state is out of bounds (:func:`out_of_bounds`, the
                runtime guard's rule): the soil is too stiff for ``physics_dt`` or cannot
                carry the vehicle.
        """
        st = self.storage.state[self.slot]
        radius = self.vehicle_params.tire.radius
        if not out_of_bounds(st, radius):
            return
        with np.errstate(invalid="ignore"):
            speed = float(np.hypot(st[:, B_VX], st[:, B_VY]).max())
            lowest = float(st[:, B_Y].min())
        terrains = sorted({seg.terrain.name for seg in self.course.segments})
        raise ParameterError(
            f"vehicle {self.vehicle_params.name!r} at {self.vehicle_params.gross_weight_klb:.4g} klb on {terrains}: "
            f"settling for {self.params.settle_time:g} s left physical bounds (fastest body {speed:.3g} m/s, "
            f"lowest centre {lowest:.3g} m against the tire radius {radius:g} m): the soil is too stiff for "
            f"physics_dt = {self.params.physics_dt:g} s or cannot carry the vehicle; expected soil and weight "
            "within the documented ranges")

    def _clear_memory(self) -> None:
        """Virgin soil: zero the cells the slot's last episodes wrote (``SC_DIRTY_*``), not the
        whole grid (1.9 MB on a 1 km course)."""
        sc = self._scalars
        lo, hi = int(sc[SC_DIRTY_LO]), int(sc[SC_DIRTY_HI])
        if hi >= lo:
            self.storage.memory[self.slot, :, max(lo, 0):hi + 1, :] = 0.0
        sc[SC_DIRTY_LO] = self.course.n_cells
        sc[SC_DIRTY_HI] = -1.0

    def set_speed(self, speed: float) -> None:
        """Give every body forward speed ``speed`` [m/s], wheels free rolling (zero slip)."""
        self.vehicle.set_speed(speed, self.wheel_state[:, WS_RADIUS])
        self.wheel_state[:, WS_SLIP] = 0.0
        if speed != 0.0:
            self.wheel_state[:, WS_DIR] = math.copysign(1.0, speed)

    def _place_on_soil(self) -> None:
        """Put each wheel at its static height on virgin soil and the hull on a line fitted to them.

        The static spring forces are linear along the hull, and so nearly are the
        sinkages: the hull pose (height and pitch) is the least-squares fit of the
        wheel heights along it, each wheel sits on its slider at its own height, and
        what is left over is a residual of a fraction of a millimetre per spring.
        """
        v = self.vehicle
        vp = self.vehicle_params
        heights = _static_wheel_heights(self)
        state = v.read_state().copy()
        xl = v.wheel_x_local
        # Least-squares line through the wheel heights along the hull, in closed form.
        xm, hm = float(np.mean(xl)), float(np.mean(heights))
        slope = float(np.sum((xl - xm) * (heights - hm)) / np.sum((xl - xm) ** 2))
        intercept = hm - slope * xm
        pitch = math.atan(slope)
        c, s_ = math.cos(pitch), math.sin(pitch)
        hull_y = intercept + vp.cg_height * c
        hull_x = state[HULL, B_X]
        state[HULL, B_Y] = hull_y
        state[HULL, B_ANGLE] = pitch
        for w in range(N_WHEELS):
            # On the slider (hull-local x = xl) at the wheel's own height.
            y_local = (heights[w] - hull_y - xl[w] * s_) / c
            state[FIRST_WHEEL + w, B_X] = hull_x + xl[w] * c - y_local * s_
            state[FIRST_WHEEL + w, B_Y] = heights[w]
            state[FIRST_WHEEL + w, B_ANGLE] = 0.0
        v.write_state(state)
        # One evaluation in place records each wheel's static sinkage as its own history.
        for w in range(N_WHEELS):
            self.wheel_state[w, WS_CELL] = self.course.cell_index(float(state[FIRST_WHEEL + w, B_X]))
        v.fetch()
        substep_kernel(self._slots, self._ks)
        self.wheel_state[:, WS_DEPTH] = self.out[:, st.O_DEPTH]
        self.wheel_state[:, WS_SLIP] = 0.0
        self.wheel_state[:, WS_DIG] = 0.0
        self.wheel_state[:, WS_SHIFT] = 0.0

    def substep(self) -> None:
        """One physics substep with the current :attr:`drive_torque`."""
        v = self.vehicle
        v.fetch()
        substep_kernel(self._slots, self._ks)
        v.push_and_step(self.params.physics_dt)
        self.storage.count[self.slot] += 1

    def step(self, drive_torque: npt.ArrayLike) -> None:
        """One control step: hold ``drive_torque`` [N m] per wheel for all substeps."""
        self.set_torque(drive_torque)
        self.storage.advance(self._slots, self.substeps, self.params)

    def set_torque(self, drive_torque: npt.ArrayLike) -> None:
        """Set the drive torque [N m] per wheel (a scalar for all) held until changed."""
        tq = np.asarray(drive_torque, dtype=np.float64)
        if tq.shape != (N_WHEELS,):
            tq = np.broadcast_to(tq, (N_WHEELS,))
        if not np.all(np.isfinite(tq)):
            raise ValueError(f"drive_torque = {tq!r}: expected finite values [N m]")
        self.drive_torque[:] = tq

    # ------------------------------------------------------------------ readings (SI)

    @property
    def hull(self) -> FloatArray:
        """Hull row: x [m], y [m], vx [m/s], vy [m/s], pitch [rad], pitch rate [rad/s]."""
        return self.vehicle.state[HULL]

    @property
    def position(self) -> float:
        """x of the first axle [m] (0 at the start)."""
        return float(self.vehicle.state[FIRST_WHEEL, B_X])

    @property
    def speed(self) -> float:
        """Hull forward speed [m/s]."""
        return float(self.vehicle.state[HULL, B_VX])

    @property
    def pitch(self) -> float:
        """Hull pitch [rad], nose up positive."""
        return float(self.vehicle.state[HULL, B_ANGLE])

    @property
    def pitch_rate(self) -> float:
        """Hull pitch rate [rad/s]."""
        return float(self.vehicle.state[HULL, B_OMEGA])

    @property
    def applied_torque(self) -> FloatArray:
        """Drive torque per wheel after the engine-power cap [N m]."""
        return self.extra[:, W_DRIVE]

    @property
    def wheel_slip(self) -> FloatArray:
        """Slip per wheel [-] (the transient slip state)."""
        return self.extra[:, W_SLIP]

    @property
    def wheel_spin(self) -> FloatArray:
        """Forward spin per wheel [rad/s]."""
        return self.extra[:, W_SPIN]

    @property
    def wheel_load(self) -> FloatArray:
        """Vertical soil reaction per wheel [N]."""
        return self.out[:, st.O_LOAD]

    @property
    def wheel_sinkage(self) -> FloatArray:
        """Sinkage per wheel below the surface it meets [m]."""
        return self.out[:, st.O_SINKAGE]

    @property
    def wheel_depth(self) -> FloatArray:
        """Depth of each wheel's lowest point below the original surface [m]."""
        return self.out[:, st.O_DEPTH]

    @property
    def tire_deflection(self) -> FloatArray:
        """Tire deflection per wheel [m]."""
        return self.out[:, st.O_DEFLECTION]

    @property
    def drawbar_pull(self) -> FloatArray:
        """Drawbar pull per wheel, DP = F - R [N] (the paper's eq. 4)."""
        return self.out[:, st.O_DRAWBAR]

    @property
    def rolling_resistance_force(self) -> FloatArray:
        """Soil motion resistance per wheel [N]."""
        return self.out[:, st.O_RESISTANCE]

    @property
    def effective_torque(self) -> FloatArray:
        """Soil torque T_e per wheel [N m] (the paper's eq. 5)."""
        return self.out[:, st.O_TORQUE]

    @property
    def wheel_slip_unloaded(self) -> FloatArray:
        """Slip per wheel against the unloaded radius, ``1 - V / (w r)`` [-]."""
        return self.extra[:, W_SLIP_UNLOADED]

    @property
    def bulldozing_force(self) -> FloatArray:
        """Bulldozing resistance per wheel [N]."""
        return self.out[:, st.O_BULLDOZING]

    @property
    def motion_resistance(self) -> FloatArray:
        """Soil motion resistance per wheel [N]: compaction (eq. 2) plus bulldozing."""
        return self.out[:, st.O_RESISTANCE] + self.out[:, st.O_BULLDOZING]

    @property
    def wheel_horizontal_force(self) -> FloatArray:
        """Net horizontal soil force on each wheel [N] (thrust less the motion resistance,
        faded in with speed): the drawbar pull the wheel delivers."""
        return self.extra[:, W_FX]

    @property
    def tractive_efficiency(self) -> FloatArray:
        """Tractive efficiency per wheel, ``DP V / (T w)`` [-] (0 where the drive power is not positive)."""
        return tractive_efficiency(self.extra)

    @property
    def vehicle_tractive_efficiency(self) -> float:
        """Tractive efficiency of the vehicle, ``sum DP V / sum T w`` over the wheels [-] (0 unpowered)."""
        return float(vehicle_tractive_efficiency(self.extra))

    @property
    def belly_load(self) -> float:
        """Vertical soil force on the hull's belly [N] (high-centred when it carries the weight)."""
        return float(self._scalars[SC_BELLY_LOAD])

    @property
    def off_course(self) -> bool:
        """A wheel's contact reached past an end of the soil memory (the course and its lead-in)."""
        return bool(self._scalars[SC_OFF_COURSE] > 0.0)

    @property
    def wheel_mode(self) -> npt.NDArray[np.int64]:
        """Contact mode per wheel (0 airborne, 1 rigid, 2 elastic)."""
        return self.out[:, st.O_MODE].astype(np.int64)

    def energy(self) -> float:
        """Mechanical energy of the vehicle: kinetic + gravity + springs [J]."""
        return self.vehicle.kinetic_energy() + self.vehicle.potential_energy()
