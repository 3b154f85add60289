"""The planar 8x8 vehicle in pymunk: hull, suspension sliders and wheels.

Side view, x forward, y up; the original soil surface is y = 0. One hull body
(surge, heave, pitch) and eight wheel bodies, two per axle (left and right share x
but each has its own spin, suspension travel, soil track and forces). Each wheel
rides a vertical :class:`pymunk.GrooveJoint` on the hull with a spring and damper
(evaluated with the soil forces in the compiled substep); the groove ends are the bump
and rebound stops. Wheels carry no collision shapes: ground forces come only from the
soil-tire model, applied at the wheel centre each physics substep.

pymunk conventions handled here: forces are cleared after every step (re-applied by
the caller each substep); with y up a wheel rolling forward has *negative* angular
velocity, so :meth:`Vehicle.spin` returns the forward spin ``-angular_velocity``; the
drive torque's reaction goes on the hull; bodies have no shapes, so no density
silently replaces a mass.

The vehicle's parameters are :class:`~softsoil_env.params.VehicleParams`. Its bodies are
read and written through :mod:`pymunk.batch` records; the faster paths through pymunk
internals (the C calls behind the batch API, and the C I/O block that lets compiled code
step the space) are :mod:`~softsoil_env.physics.backend`'s.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import numpy.typing as npt
import pymunk
import pymunk.batch as pb

from ..layout import (
    BODY_COLUMNS,
    FIRST_WHEEL,
    HULL,
    IO_ANGLE,
    IO_COLUMNS,
    IO_FORCE,
    IO_IN_STRIDE,
    IO_OUT_STRIDE,
    IO_POSITION,
    IO_SPIN,
    IO_TORQUE,
    IO_VELOCITY,
    LEFT,
    N_AXLES,
    N_WHEELS,
    RIGHT,
    S_C,
    S_K,
    S_REST,
    S_X,
    S_Y,
    SUSPENSION_COLUMNS,
)
from ..params import G, ParameterError, VehicleParams
from .backend import bind_c_io, body_address, fast_io, io_sizes, renew_grooves
from .contact import pack_state, spring_geometry, unpack_state


def wheel_index(axle: int, side: int) -> int:
    """Wheel number 0..7 of ``axle`` (0 = front) and ``side`` (0 = left, 1 = right)."""
    return 2 * axle + side


class Vehicle:
    """A pymunk model of the vehicle in its own :class:`pymunk.Space`.

    Each wheel body rides a :class:`pymunk.GrooveJoint` on the hull; the suspension
    spring-damper between the hull and the wheel is evaluated by the substep kernel
    (``suspension`` rows), with the soil forces, and written with them as body forces:
    one compiled pass instead of eight pymunk constraints more in the solver.

    State I/O goes through :mod:`pymunk.batch` into two fixed float64 arrays,
    :attr:`raw_in` (positions, velocities, angles, spins of all bodies in pymunk's
    native order) and :attr:`raw_out` (forces and torques); pass views of a larger
    array to place them in a batch.

    Args:
        params: Vehicle parameters.
        grade: Slope of the course [rad], positive uphill; gravity is rotated.
        x0: Initial x of the first axle [m].
        wheel_height: Initial wheel-centre height above the original surface [m].
        solver_iterations: pymunk constraint-solver iterations per step.
        raw_in, raw_out: Storage for the I/O records (default: own arrays); see
            :func:`~softsoil_env.physics.backend.io_sizes`.
    """

    def __init__(self, params: VehicleParams, grade: float = 0.0, x0: float = 0.0,
                 wheel_height: float | None = None, solver_iterations: int = 10,
                 raw_in: npt.NDArray[np.float64] | None = None,
                 raw_out: npt.NDArray[np.float64] | None = None) -> None:
        self.params = p = params
        self.grade = float(grade)
        self.solver_iterations = int(solver_iterations)
        self.space = space = pymunk.Space()
        space.gravity = (-G * math.sin(grade), -G * math.cos(grade))
        space.damping = 1.0
        space.iterations = int(solver_iterations)
        h0 = p.tire.radius if wheel_height is None else wheel_height
        self._build_bodies(x0, h0)
        self._build_io(raw_in, raw_out)
        self._bind_fast_io()
        self.read_state()
        self._built_state = self.state.copy()

    def _build_bodies(self, x0: float, h0: float) -> None:
        """The hull and the wheels in the space (the wheels on their grooves, at height ``h0`` [m]), and
        each wheel's suspension row."""
        p, space = self.params, self.space
        hull = pymunk.Body(p.hull_mass, p.hull_mass * p.pitch_radius_of_gyration**2)
        hull.position = (x0 - p.cg_station, h0 + p.cg_height)
        space.add(hull)
        self.hull = hull
        spring_force = p.static_spring_forces()
        self._grooves: list[pymunk.GrooveJoint] = []
        self.wheels: list[pymunk.Body] = []
        self.wheel_x_local = np.empty(N_WHEELS)
        self.suspension = np.empty((N_WHEELS, SUSPENSION_COLUMNS))
        for axle in range(N_AXLES):
            xl = p.cg_station - p.axle_stations[axle]
            for _side in (LEFT, RIGHT):
                i = len(self.wheels)
                w = pymunk.Body(p.wheel_mass, p.wheel_spin_inertia)
                w.position = (hull.position.x + xl, h0)
                groove = self._groove(w, xl)
                space.add(w, groove)
                self._grooves.append(groove)
                self.wheels.append(w)
                self.wheel_x_local[i] = xl
                # Spring top on the hull, spring_length above the static wheel centre;
                # its rest length carries the static preload.
                susp = self.suspension[i]
                susp[S_X] = xl
                susp[S_Y] = -p.cg_height + p.spring_length
                susp[S_REST] = p.spring_length + spring_force[axle] / p.suspension_stiffness
                susp[S_K] = p.suspension_stiffness
                susp[S_C] = p.suspension_damping

    def _build_io(self, raw_in: npt.NDArray[np.float64] | None, raw_out: npt.NDArray[np.float64] | None) -> None:
        """The batch I/O of the bodies: pymunk's record layouts, the raw buffers (``raw_in``, ``raw_out``:
        views of a batch's storage, or new), the native body order and the state arrays.

        Raises:
            ParameterError: raw buffers of the wrong shape.
        """
        space, hull = self.space, self.hull
        self.bodies = [hull, *self.wheels]
        n = len(self.bodies)
        self._flags_read = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGLE \
            | pb.BodyFields.ANGULAR_VELOCITY
        self._flags_write = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
        lay = pb.get_body_layout(self._flags_read)
        lay_w = pb.get_body_layout(self._flags_write)
        #: Read-record stride and columns, write-record stride and columns (see :data:`IO_*`).
        self.io_layout = io = np.zeros(IO_COLUMNS, dtype=np.int64)
        io[IO_IN_STRIDE] = lay.float_stride
        io[IO_POSITION] = lay[pb.BodyFields.POSITION][0]
        io[IO_VELOCITY] = lay[pb.BodyFields.VELOCITY][0]
        io[IO_ANGLE] = lay[pb.BodyFields.ANGLE][0]
        io[IO_SPIN] = lay[pb.BodyFields.ANGULAR_VELOCITY][0]
        io[IO_OUT_STRIDE] = lay_w.float_stride
        io[IO_FORCE] = lay_w[pb.BodyFields.FORCE][0]
        io[IO_TORQUE] = lay_w[pb.BodyFields.TORQUE][0]
        n_in, n_out = io_sizes()
        self.raw_in = np.zeros(n_in) if raw_in is None else raw_in
        self.raw_out = np.zeros(n_out) if raw_out is None else raw_out
        if self.raw_in.shape != (n_in,) or self.raw_out.shape != (n_out,):
            raise ParameterError(f"vehicle I/O storage of shapes {self.raw_in.shape}, {self.raw_out.shape}: "
                                 f"expected ({n_in},), ({n_out},)")
        # Native iteration order of the bodies in the space, mapped to ours.
        ids_buf = pb.Buffer()
        pb.get_space_bodies(space, pb.BodyFields.BODY_ID, ids_buf)
        ids = np.frombuffer(memoryview(ids_buf.int_buf()).cast("B"), dtype=np.uintp).copy()
        order = {b.id: i for i, b in enumerate(self.bodies)}
        native = np.array([order[int(i)] for i in ids])  # native row -> our body index
        #: Native row of each of our bodies (hull, then wheels 0..7).
        self.native_row = np.argsort(native).astype(np.int64)
        self._read_buf = pb.Buffer()
        self._read_buf.set_float_buf(self.raw_in)
        self._write_buf = pb.Buffer()
        self._write_buf.set_float_buf(self.raw_out[: n * lay_w.float_stride])
        self.state = np.zeros((n, BODY_COLUMNS))  # the B_* columns
        # One batch write of every body's state (write_state, restore), in the read records' layout.
        self._state_raw = np.zeros(n * lay.float_stride)
        self._state_buf = pb.Buffer()
        self._state_buf.set_float_buf(self._state_raw)
        self._no_forces_raw = np.zeros(n * lay_w.float_stride)
        self._no_forces = pb.Buffer()
        self._no_forces.set_float_buf(self._no_forces_raw)
        self._body_pointers: npt.NDArray[np.uint64] | None = None

    def _groove_geometry(self, xl: float) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """A wheel's groove on the hull (its two ends, hull frame [m]) and its anchor on the wheel."""
        p = self.params
        return (xl, -p.cg_height - p.suspension_travel), (xl, -p.cg_height + p.suspension_travel), (0.0, 0.0)

    def _groove(self, wheel: pymunk.Body, xl: float) -> pymunk.GrooveJoint:
        return pymunk.GrooveJoint(self.hull, wheel, *self._groove_geometry(xl))

    def matches(self, params: VehicleParams, grade: float, solver_iterations: int) -> bool:
        """Whether this vehicle is the one ``Vehicle(params, grade=grade, x0=0, solver_iterations=...)`` builds."""
        return (self.params == params and self.grade == float(grade)
                and self.solver_iterations == int(solver_iterations))

    def restore(self) -> None:
        """Back to the state it was built in: every body where the constructor put it, at rest, with
        no force, and new groove joints (no impulse carried over to warm-start the solver), so
        that it steps exactly as a newly built vehicle would; far cheaper than building one."""
        self._set_bodies(self._built_state)
        pb.set_space_bodies(self.space, self._flags_write, self._no_forces)
        geometry = [self._groove_geometry(float(xl)) for xl in self.wheel_x_local]
        if not renew_grooves(self.space, self._grooves, geometry):  # pragma: no cover - another pymunk build
            self.space.remove(*self._grooves)
            self._grooves = [self._groove(w, float(xl)) for w, xl in zip(self.wheels, self.wheel_x_local)]
            self.space.add(*self._grooves)
        self.read_state()

    def _set_bodies(self, state: npt.NDArray[np.float64]) -> None:
        """Set every body's position, velocity, angle and spin from ``state`` rows in one batch call
        (the C setters that setting each body's attributes calls)."""
        pack_state(state, self.native_row, self.io_layout, self._state_raw)
        pb.set_space_bodies(self.space, self._flags_read, self._state_buf)

    # ------------------------------------------------------------------ state I/O

    def _bind_fast_io(self) -> None:
        """Bind :meth:`fetch` and :meth:`push_and_step` to the C calls behind :mod:`pymunk.batch`
        (:func:`~softsoil_env.physics.backend.fast_io`, several times faster), or to the public path
        where that is refused."""
        self.fetch = self._fetch_public  # type: ignore[method-assign]
        self.push_and_step = self._push_and_step_public  # type: ignore[method-assign]
        fast = fast_io(self.space, self._flags_read, self._read_buf, self._flags_write, self._write_buf, self.raw_in,
                       self._fetch_public)
        if fast is not None:
            fetch, push_and_step = fast
            self.fetch = fetch  # type: ignore[method-assign]
            self.push_and_step = push_and_step  # type: ignore[method-assign, assignment]

    def _fetch_public(self) -> None:
        self._read_buf.clear()
        pb.get_space_bodies(self.space, self._flags_read, self._read_buf)

    def _push_and_step_public(self, dt: float) -> None:
        pb.set_space_bodies(self.space, self._flags_write, self._write_buf)
        self.space.step(dt)

    def bind_c_io(self, block: npt.NDArray[np.int64]) -> int:
        """Lay out this vehicle's C I/O structs in ``block`` (``C_IO_WORDS`` int64, kept alive by the
        caller) and return the address of its ``cpSpace`` (0: not available); see
        :func:`~softsoil_env.physics.backend.bind_c_io`."""
        return bind_c_io(self.space, self._flags_read, self.raw_in, self._flags_write, self._write_buf, self.raw_out,
                         block)

    def body_pointers(self) -> npt.NDArray[np.uint64]:
        """The address of each body's chipmunk struct, hull then wheels (0: not available), for the
        compiled step that reads and writes them in place (:class:`~softsoil_env.physics.backend.SimStorage`)."""
        if self._body_pointers is None:
            self._body_pointers = np.array([body_address(b) for b in self.bodies], dtype=np.uint64)
        return self._body_pointers

    def fetch(self) -> None:
        """Copy every body's position, velocity, angle and spin into :attr:`raw_in`."""
        self._fetch_public()

    def push_and_step(self, dt: float) -> None:
        """Set the forces and torques in :attr:`raw_out` on the bodies, then advance pymunk by ``dt`` [s]."""
        self._push_and_step_public(dt)

    def read_state(self) -> npt.NDArray[np.float64]:
        """Read all bodies into :attr:`state` rows (hull first): x, y, vx, vy, angle, omega."""
        self.fetch()
        unpack_state(self.raw_in, self.native_row, self.io_layout, self.state)
        return self.state

    def write_state(self, state: npt.NDArray[np.float64]) -> None:
        """Set positions, velocities, angles and spins of all bodies from ``state`` rows (hull first)."""
        rows = np.ascontiguousarray(state, dtype=np.float64)
        if rows.shape != self.state.shape:
            raise ValueError(f"state of shape {rows.shape}: expected {self.state.shape}")
        self._set_bodies(rows)
        self.read_state()

    # ------------------------------------------------------------------ readings

    def set_speed(self, speed: float, spin_radius: npt.NDArray[np.float64]) -> None:
        """Give every body forward speed ``speed`` [m/s]; wheels free-rolling on ``spin_radius`` [m]."""
        for b in self.bodies:
            b.velocity = (speed, 0.0)
        for w, r in zip(self.wheels, spin_radius):
            w.angular_velocity = -speed / r
        self.read_state()

    def kinetic_energy(self) -> float:
        """Total kinetic energy [J], translation and rotation of every body."""
        return float(sum(0.5 * b.mass * b.velocity.length_squared + 0.5 * b.moment * b.angular_velocity**2
                         for b in self.bodies))

    def potential_energy(self) -> float:
        """Gravity (in the space's gravity field) plus suspension spring energy [J]."""
        g = self.space.gravity
        e = -sum(b.mass * (g.x * b.position.x + g.y * b.position.y) for b in self.bodies)
        length = _spring_lengths(self.read_state(), self.suspension)
        e += float(np.sum(0.5 * self.suspension[:, S_K] * (length - self.suspension[:, S_REST]) ** 2))
        return float(e)


@nb.njit(cache=True)
def _spring_lengths(state: npt.NDArray[np.float64], susp: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    out = np.empty(susp.shape[0])
    for w in range(susp.shape[0]):
        _, _, _, _, length, _ = spring_geometry(state[HULL], state[FIRST_WHEEL + w], susp[w])
        out[w] = length
    return out
