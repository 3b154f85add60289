"""The pymunk C backend: stacked storage of many simulations, stepped with pymunk's C calls.

:class:`SimStorage` holds the kernels' arrays of any number of simulations, one row
per slot (:class:`~softsoil_env.physics.contact.KernelState` names them). Each slot's vehicle
(:class:`~softsoil_env.physics.vehicle.Vehicle`) reads and writes its bodies through
:mod:`pymunk.batch` records in the slot's rows of :attr:`SimStorage.raw_in` and
:attr:`SimStorage.raw_out`. :meth:`SimStorage.advance` runs whole control steps in one
compiled call (:func:`advance_kernel`): pymunk's batch read, the contact kernel
(:func:`~softsoil_env.physics.contact.substep_slot`), pymunk's batch write and ``cpSpaceStep``,
substep after substep, with no Python and no GIL in between. That needs pymunk
internals (the C entry points, :class:`CFunctions`, and the C structs behind
:mod:`pymunk.batch`, :func:`bind_c_io` and :func:`fast_io`), checked against pymunk's
own layout; where they are missing, the same C calls run from Python, in the same
order, so the results are the same.
"""

from __future__ import annotations

import ctypes
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numba as nb
import numpy as np
import numpy.typing as npt
import pymunk
import pymunk.batch as pb
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ..layout import (
    BF_ANGLE,
    BF_FX,
    BF_FY,
    BF_SPIN,
    BF_TA,
    BF_TB,
    BF_TC,
    BF_TD,
    BF_TORQUE,
    BF_TX,
    BF_TY,
    BF_VX,
    BF_VY,
    BODY_COLUMNS,
    BODY_FIELDS,
    IO_ANGLE,
    IO_COLUMNS,
    IO_FORCE,
    IO_IN_STRIDE,
    IO_OUT_STRIDE,
    IO_POSITION,
    IO_SPIN,
    IO_TORQUE,
    IO_VELOCITY,
    K_DT,
    M_COMPACTION,
    M_EXCAVATION,
    MEMORY_FIELDS,
    MEMORY_TRACKS,
    N_BODIES,
    N_WHEELS,
    SCALARS,
    SUSPENSION_COLUMNS,
    WHEEL_EXTRA,
    WHEEL_FORCE,
    WHEEL_STATE,
)
from ..params import ParameterError, SimulationParams
from . import soil_tire as st
from .contact import KernelState, kernel_params, substep_kernel, substep_slot, unmanaged, unpack_state

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
UIntArray = npt.NDArray[np.uint64]

#: Spare floats past the read records, so that pymunk never needs to grow the buffer.
_READ_SPARE = 64


def specialised(dispatcher: Any, *args: Any) -> Callable[..., Any]:
    """The compiled code of numba ``dispatcher`` for the types of ``args``, to be called directly.

    A call through the dispatcher works out the type of every argument first; for a
    tuple (the kernel and task states) numba does that in Python, field by field, which
    costs 2-3 us per call, a few per cent of a control step. The control step's calls
    therefore go to the compiled code for the states' types, found once here
    (``Dispatcher.get_overload``). Every later call must pass arguments of the same types:
    the same states, and slot lists as contiguous int64 arrays.
    """
    sig = tuple(nb.typeof(a) for a in args)
    dispatcher.compile(sig)
    return dispatcher.get_overload(sig)


def io_sizes() -> tuple[int, int]:
    """Lengths of a vehicle's read and write records (floats): all bodies, plus a spare margin."""
    lay = pb.get_body_layout(pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGLE
                             | pb.BodyFields.ANGULAR_VELOCITY)
    lay_w = pb.get_body_layout(pb.BodyFields.FORCE | pb.BodyFields.TORQUE)
    return N_BODIES * lay.float_stride + _READ_SPARE, N_BODIES * lay_w.float_stride


# --------------------------------------------------------------------------- C-level stepping

#: Words (int64) of a vehicle's C I/O block (see :func:`bind_c_io`).
C_IO_WORDS = 12
_C_READ_ARRAY, _C_WRITE_ARRAY, _C_INT_ARRAY = 0, 2, 4
#: Word offsets of the read and the write ``pmBatchedData`` in a C I/O block.
C_READ_DATA, C_WRITE_DATA = 6, 9
#: int32 index of the read and the write float arrays' ``num`` in a C I/O block.
C_READ_NUM, C_WRITE_NUM = 2 * _C_READ_ARRAY, 2 * _C_WRITE_ARRAY


class CFunctions:
    """pymunk's C entry points, callable from compiled code (``None`` where unavailable).

    Addresses, as ``uint64``: ``each_address`` of ``cpSpaceEachBody(space, iterator, data)``,
    ``step_address`` of ``cpSpaceStep(space, dt)`` (called from compiled code by
    ``_call_each`` and ``_call_step``), and ``get_iterator`` / ``set_iterator`` of the
    iterators behind :func:`pymunk.batch.get_space_bodies` / ``set_space_bodies``.
    Pointers are passed as 64-bit integers (the same registers as a pointer in the
    platform's C ABI).
    """

    def __init__(self) -> None:
        import ctypes

        import pymunk._chipmunk as chipmunk  # the compiled extension holding Chipmunk

        lib = ctypes.CDLL(chipmunk.__file__)

        def address(name: str) -> int:
            return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0)

        self.each_address = np.uint64(address("cpSpaceEachBody"))
        self.step_address = np.uint64(address("cpSpaceStep"))
        self.get_iterator = np.uint64(address("pmSpaceBodyGetIteratorFuncBatched"))
        self.set_iterator = np.uint64(address("pmSpaceBodySetIteratorFuncBatched"))
        self.ffi = pb.ffi


_C_FUNCTIONS: list[CFunctions | None] = []


def c_functions() -> CFunctions | None:
    """The C entry points (loaded once), or ``None`` if this pymunk does not export them."""
    if not _C_FUNCTIONS:
        try:
            _C_FUNCTIONS.append(CFunctions())
        except (OSError, AttributeError, ImportError):  # pragma: no cover - another pymunk build
            _C_FUNCTIONS.append(None)
    return _C_FUNCTIONS[0]


def renew_grooves(space: pymunk.Space, grooves: list[pymunk.GrooveJoint],
                  geometry: list[tuple[tuple[float, float], tuple[float, float], tuple[float, float]]]) -> bool:
    """Re-initialise ``grooves`` (in ``space``) in place, as ``pymunk.GrooveJoint`` builds them: the same
    bodies, each groove's ``(groove_a, groove_b, anchor_b)`` from ``geometry``, no accumulated impulse;
    removed from and added back to the space in their order, as removing them and adding new ones
    does. ``False`` (nothing done) where this pymunk does not export the C call.
    """
    lib, ffi = pb.lib, pb.ffi
    init = getattr(lib, "cpGrooveJointInit", None)
    if init is None:  # pragma: no cover - another pymunk build
        return False
    for g in grooves:
        lib.cpSpaceRemoveConstraint(space._space, g._constraint)
    for g, (groove_a, groove_b, anchor_b) in zip(grooves, geometry):
        c = g._constraint
        init(ffi.cast("cpGrooveJoint *", c), g.a._body, g.b._body, groove_a, groove_b, anchor_b)
        lib.cpConstraintSetUserData(c, g._data_handle)
        lib.cpSpaceAddConstraint(space._space, c)
    return True


#: Bytes of a chipmunk body searched for its fields (they lie in its first 184 in chipmunk 7).
_BODY_SCAN_BYTES = 256
_BODY_FIELDS: list[UIntArray | None] = []


def body_address(body: pymunk.Body) -> int:
    """The address of ``body``'s chipmunk struct (0: not available in this pymunk)."""
    try:
        return int(pb.ffi.cast("uintptr_t", body._body))
    except (AttributeError, TypeError):  # pragma: no cover - another pymunk build
        return 0


def body_fields() -> UIntArray | None:
    """The byte offsets of the ``BF_*`` fields in chipmunk's body struct (found once), or ``None``.

    pymunk does not publish the struct, so the fields are found on a scratch body: values
    set through pymunk's API are looked up in its memory (each must be found exactly once,
    the transform as its six entries in a row), then a second set of values is read back at
    the offsets found, and a force and torque written there are read through the API; any
    mismatch and nothing is used (``None``). With the offsets, :func:`queue_kernel` reads and
    writes the bodies in place, with chipmunk's getters' arithmetic (:func:`read_bodies`).
    """
    if not _BODY_FIELDS:
        try:
            _BODY_FIELDS.append(_find_body_fields())
        except (AttributeError, TypeError, ValueError, OSError):  # pragma: no cover - another pymunk build
            _BODY_FIELDS.append(None)
    return _BODY_FIELDS[0]


def _set_body(body: pymunk.Body, values: Sequence[float]) -> None:
    angle, x, y, vx, vy, w, fx, fy, t = values
    body.angle = angle
    body.position = (x, y)
    body.velocity = (vx, vy)
    body.angular_velocity = w
    body.force = (fx, fy)
    body.torque = t


def _find_body_fields() -> UIntArray | None:
    """:func:`body_fields`, searched for."""
    body = pymunk.Body(7.25, 3.5)
    _set_body(body, (0.3, 1234.5678125, -876.54321875, 31.25, -17.0625, 5.4375, 111.5, -222.75, 333.125))
    address = body_address(body)
    if address == 0 or math.isinf(pymunk.Space().sleep_time_threshold) is False:
        return None  # pragma: no cover - another pymunk build, or sleeping bodies (the setters wake them)
    words = np.frombuffer(ctypes.string_at(address, _BODY_SCAN_BYTES), dtype=np.float64)

    def at(*values: float) -> int:
        hits = [i for i in range(len(words) - len(values) + 1)
                if all(words[i + k] == v for k, v in enumerate(values))]
        if len(hits) != 1:
            raise ValueError(f"body fields {values}: found at {hits}")
        return 8 * hits[0]

    rot, pos = body.rotation_vector, body.position
    t = at(rot.x, rot.y, -rot.y, rot.x, pos.x, pos.y)
    fields = np.zeros(BODY_FIELDS, dtype=np.uint64)
    for k, f in enumerate((BF_TA, BF_TB, BF_TC, BF_TD, BF_TX, BF_TY)):
        fields[f] = t + 8 * k
    v = at(body.velocity.x, body.velocity.y)
    f = at(body.force.x, body.force.y)
    fields[BF_VX], fields[BF_VY] = v, v + 8
    fields[BF_ANGLE], fields[BF_SPIN], fields[BF_TORQUE] = at(body.angle), at(body.angular_velocity), at(body.torque)
    fields[BF_FX], fields[BF_FY] = f, f + 8
    # A second set of values, read at the offsets found with the getters' arithmetic; a force and torque written.
    _set_body(body, (-1.1, -55.5, 0.1875, -2.5, 7.75, -0.0625, 9.5, 8.25, -7.125))
    read = np.zeros(6)
    _body_record(np.uint64(address), fields, read)
    expected = (body.position.x, body.position.y, body.angle, body.velocity.x, body.velocity.y, body.angular_velocity)
    _write_force(np.uint64(address), fields, 41.5, -42.25, 43.125)
    if tuple(read) != expected or (body.force.x, body.force.y, body.torque) != (41.5, -42.25, 43.125):
        return None  # pragma: no cover - another struct layout
    return fields


def fast_io(space: pymunk.Space, flags_read: pb.BodyFields, read_buf: pb.Buffer, flags_write: pb.BodyFields,
            write_buf: pb.Buffer, raw_in: FloatArray, fetch_public: Callable[[], None]
            ) -> tuple[Callable[[], None], Callable[[float], None]] | None:
    """A vehicle's ``fetch`` and ``push_and_step`` made of the C calls behind :mod:`pymunk.batch`
    (``None``: keep the public path).

    ``pymunk.batch.get_space_bodies`` / ``set_space_bodies`` and ``Space.step``
    spend most of their ~2-3 us per call in Python (a new C struct, enum
    look-ups, bookkeeping for shapes added during a step). The same C calls with
    prebuilt structs cost ~0.6 us. This uses pymunk internals (``Space._space``,
    ``Buffer._float_arr``), so it is checked against the public path (``fetch_public``,
    which reads ``space`` through ``read_buf`` into ``raw_in``) and refused if anything
    differs; the space must never gain or lose bodies, shapes or callbacks after
    construction, which is what ``Space.step`` guards.
    """
    try:
        lib, ffi = pb.lib, pb.ffi
        space_ptr = space._space
        rd = ffi.new("pmBatchedData *")
        rd.fields = flags_read.value
        rd.floatArray = read_buf._float_arr
        rd.intArray = read_buf._int_arr
        wd = ffi.new("pmBatchedData *")
        wd.fields = flags_write.value
        wd.floatArray = write_buf._float_arr
        wd.intArray = write_buf._int_arr
        get_fn = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        set_fn = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")
        each, step = lib.cpSpaceEachBody, lib.cpSpaceStep
        rarr, warr = read_buf._float_arr, write_buf._float_arr
    except (AttributeError, TypeError):  # pragma: no cover - a pymunk without these internals
        return None
    n_w = warr.num
    keep = (rd, wd)

    def fetch() -> None:
        rarr.num = 0
        each(space_ptr, get_fn, keep[0])

    def push_and_step(dt: float) -> None:
        warr.num = 0
        each(space_ptr, set_fn, keep[1])
        warr.num = n_w
        step(space_ptr, dt)

    fetch_public()
    reference = raw_in.copy()
    raw_in[:] = 0.0
    fetch()
    same_memory = int(ffi.cast("uintptr_t", rarr.arr)) == raw_in.ctypes.data
    if same_memory and np.array_equal(reference, raw_in):
        return fetch, push_and_step
    raw_in[:] = reference  # pragma: no cover
    return None  # pragma: no cover


def bind_c_io(space: pymunk.Space, flags_read: pb.BodyFields, raw_in: FloatArray, flags_write: pb.BodyFields,
              write_buf: pb.Buffer, raw_out: FloatArray, block: IntArray) -> int:
    """Lay out a vehicle's C I/O structs in ``block`` (``C_IO_WORDS`` int64, kept alive
    by the caller) and return the address of its ``cpSpace`` (0: not available).

    The block holds two ``pmFloatArray`` (read into ``raw_in``, write from ``raw_out``,
    the records of ``write_buf``), an empty ``pmIntArray`` and the two ``pmBatchedData``
    that ``cpSpaceEachBody`` hands to pymunk's batch iterators: what
    :mod:`pymunk.batch` builds per call, built once, so that compiled code can read,
    write and step the space with no Python in between (:func:`advance_kernel`). The
    layout is checked against pymunk's own struct offsets.
    """
    c = c_functions()
    ffi = pb.ffi
    layout_ok = (ffi.sizeof("pmFloatArray") == 16 and ffi.offsetof("pmFloatArray", "num") == 0
                 and ffi.offsetof("pmFloatArray", "max") == 4 and ffi.offsetof("pmFloatArray", "arr") == 8
                 and ffi.sizeof("pmBatchedData") == 24 and ffi.offsetof("pmBatchedData", "intArray") == 0
                 and ffi.offsetof("pmBatchedData", "floatArray") == 8
                 and ffi.offsetof("pmBatchedData", "fields") == 16)
    if c is None or not layout_ok or block.shape != (C_IO_WORDS,) or block.dtype != np.int64 \
            or not block.flags.c_contiguous:
        return 0
    base = block.ctypes.data
    words = block.view(np.int32)
    block[:] = 0
    words[2 * _C_READ_ARRAY + 1] = raw_in.shape[0]  # max
    block[_C_READ_ARRAY + 1] = raw_in.ctypes.data
    n_out = write_buf._float_arr.num
    words[2 * _C_WRITE_ARRAY] = n_out  # num
    words[2 * _C_WRITE_ARRAY + 1] = n_out  # max
    block[_C_WRITE_ARRAY + 1] = raw_out.ctypes.data
    for data, array, fields in ((C_READ_DATA, _C_READ_ARRAY, flags_read),
                                (C_WRITE_DATA, _C_WRITE_ARRAY, flags_write)):
        block[data] = base + 8 * _C_INT_ARRAY
        block[data + 1] = base + 8 * array
        block[data + 2] = int(fields.value)
    return int(ffi.cast("uintptr_t", space._space))


# --------------------------------------------------------------------------- storage


class SlotVehicle(Protocol):
    """What :class:`SimStorage` needs of a slot's vehicle (:class:`~softsoil_env.physics.vehicle.Vehicle`)."""

    @property
    def native_row(self) -> IntArray:
        """Native row of each body (hull, then wheels) in the vehicle's pymunk records."""

    @property
    def io_layout(self) -> IntArray:
        """The records' ``IO_*`` strides and offsets."""

    @property
    def suspension(self) -> FloatArray:
        """The ``S_*`` row of each wheel."""

    def bind_c_io(self, block: IntArray) -> int:
        """Lay out the C I/O structs in ``block``; the ``cpSpace`` address (0: not available)."""

    def body_pointers(self) -> UIntArray:
        """The chipmunk address of each body (hull, then wheels; 0: not available)."""

    def fetch(self) -> None:
        """pymunk's batch read into the vehicle's read records."""

    def push_and_step(self, dt: float) -> None:
        """pymunk's batch write from the vehicle's write records, then a step of ``dt`` [s]."""

    def read_state(self) -> FloatArray:
        """Read and unpack the body rows."""


class SimStorage:
    """Stacked kernel arrays of ``n`` simulations (row i belongs to the simulation in slot i).

    Args:
        n: Number of slots.
        n_cells: Soil-memory cells per track (every slot's course must have this many).
        max_segments: Most course segments a slot may hold.
    """

    def __init__(self, n: int, n_cells: int, max_segments: int) -> None:
        if n < 1 or n_cells < 1 or max_segments < 1:
            raise ParameterError(f"storage of {n} slots, {n_cells} cells, {max_segments} segments: expected >= 1 each")
        announce_compile()
        n_in, n_out = io_sizes()
        self.n = n
        self.n_cells = n_cells
        self.max_segments = max_segments
        self.raw_in = np.zeros((n, n_in))
        self.raw_out = np.zeros((n, n_out))
        self.native_row = np.zeros((n, N_BODIES), dtype=np.int64)
        self.io_layout = np.zeros((n, IO_COLUMNS), dtype=np.int64)
        self.state = np.zeros((n, N_BODIES, BODY_COLUMNS))
        self.suspension = np.zeros((n, N_WHEELS, SUSPENSION_COLUMNS))
        self.drive_torque = np.zeros((n, N_WHEELS))
        self.wheel_state = np.zeros((n, N_WHEELS, WHEEL_STATE))
        #: Soil memory: [slot, track (left, right, belly strip), cell, field (M_COMPACTION, M_EXCAVATION)] [m]:
        #: a cell's fields side by side, in one cache line.
        self.memory = np.zeros((n, MEMORY_TRACKS, n_cells, MEMORY_FIELDS))
        self.cell_segment = np.zeros((n, n_cells), dtype=np.int64)
        #: Whether a slot's ``cell_segment`` row is a one-segment course's (all zeros).
        self.uniform = np.ones(n, dtype=np.bool_)
        self.terrain_table = np.zeros((n, max_segments, st.TERRAIN_COLUMNS))
        self.tire_table = np.zeros((n, N_WHEELS, st.TIRE_COLUMNS))
        self.scalars = np.zeros((n, SCALARS))
        self.out = np.zeros((n, N_WHEELS, st.OUT_COLUMNS))
        self.extra = np.zeros((n, N_WHEELS, WHEEL_EXTRA))
        self.force = np.zeros((n, N_WHEELS, WHEEL_FORCE))
        self.wheel_track = np.array([w % 2 for w in range(N_WHEELS)], dtype=np.int64)
        #: Physics substeps run since the end of each slot's settling.
        self.count = np.zeros(n, dtype=np.int64)
        #: Each slot's C I/O block and cpSpace address (0: step it from Python).
        self.c_io = np.zeros((n, C_IO_WORDS), dtype=np.int64)
        self.c_io32 = self.c_io.view(np.int32)
        self._c = c_functions()
        self.space_ptr = np.zeros(n, dtype=np.uint64)
        #: Each slot's chipmunk body addresses (body order) and whether the compiled step reads
        #: and writes them in place (1; :func:`body_fields`, checked per vehicle in :meth:`bind`).
        self.body_ptr = np.zeros((n, N_BODIES), dtype=np.uint64)
        self.in_place = np.zeros(n, dtype=np.int64)
        fields = body_fields() if self._c is not None else None
        self._fields = fields if fields is not None else np.zeros(BODY_FIELDS, dtype=np.uint64)
        self._fields_found = fields is not None
        self.vehicles: list[SlotVehicle | None] = [None] * n
        self._kernel_states: dict[SimulationParams, KernelState] = {}
        self._advance: Callable[..., None] | None = None
        self._queue: Callable[..., int] | None = None
        self._advance_args: dict[SimulationParams, tuple[Any, ...]] = {}
        self._last_kernel_state: tuple[SimulationParams, KernelState] | None = None
        self._last_args: tuple[SimulationParams, tuple[Any, ...]] | None = None

    @property
    def compaction(self) -> FloatArray:
        """Deepest compaction per slot, track and cell [m] (a view of :attr:`memory`)."""
        return self.memory[:, :, :, M_COMPACTION]

    @property
    def excavation(self) -> FloatArray:
        """Depth at which the soil starts per slot, track and cell [m]: soil dug out by
        slipping wheels and plastic reloading increments (a view of :attr:`memory`)."""
        return self.memory[:, :, :, M_EXCAVATION]

    def bind(self, slot: int, vehicle: SlotVehicle) -> None:
        """Make ``vehicle`` (built on this slot's I/O rows) the one slot ``slot`` steps.

        Its bodies are read and written in place (:attr:`in_place`) when the field offsets were
        found (:func:`body_fields`) and reading its bodies that way gives what pymunk's batch
        read gives, bit for bit.
        """
        if self.vehicles[slot] is vehicle:
            return  # bound already (a vehicle restored in its slot): its records and handles are the same
        self.vehicles[slot] = vehicle
        self.native_row[slot] = vehicle.native_row
        self.io_layout[slot] = vehicle.io_layout
        self.suspension[slot] = vehicle.suspension
        self.space_ptr[slot] = vehicle.bind_c_io(self.c_io[slot]) if self._c is not None else 0
        self.in_place[slot] = 0
        if not self._fields_found or self.space_ptr[slot] == 0:
            return
        self.body_ptr[slot] = vehicle.body_pointers()
        if not self.body_ptr[slot].all():
            return  # pragma: no cover - another pymunk build
        vehicle.fetch()
        reference = self.raw_in[slot].copy()
        read_bodies(self.body_ptr[slot], self._fields, self.raw_in[slot], self.native_row[slot], self.io_layout[slot])
        self.in_place[slot] = int(np.array_equal(reference.view(np.int64), self.raw_in[slot].view(np.int64)))

    def compiled(self, slots: IntArray) -> bool:
        """Whether ``slots`` are stepped in compiled code (every one has its C handles): then any
        number of threads may run :meth:`advance` or :meth:`run_queue` on distinct slots at once."""
        return self._c is not None and (bool(self.space_ptr.all()) or bool(np.all(self.space_ptr[slots])))

    def _kernel_args(self, params: SimulationParams) -> tuple[Any, ...]:
        """The compiled kernels' arguments after the slots (C entry points, I/O blocks, kernel state)."""
        last = self._last_args
        if last is not None and last[0] is params:
            return last[1]
        c = self._c
        assert c is not None
        found = self._advance_args.get(params)
        args = found if found is not None else self._advance_args.setdefault(params, (
            c.each_address, c.step_address, c.get_iterator, c.set_iterator, np.uint64(self.c_io.ctypes.data),
            self.c_io32, self.space_ptr, self.body_ptr, self._fields, self.in_place, self.kernel_state(params)))
        self._last_args = (params, args)
        return args

    def advance(self, slots: IntArray, n_substeps: int, params: SimulationParams) -> None:
        """Run ``n_substeps`` physics substeps of ``slots``, then read their bodies into :attr:`state`.

        In one compiled call (:func:`advance_kernel`, no Python and no GIL between
        substeps) when every slot has its C handles; otherwise from Python through
        each vehicle's batch I/O: the same C calls in the same order, so the same results.
        """
        if self.compiled(slots):
            slots = np.ascontiguousarray(slots, dtype=np.int64)
            args = self._kernel_args(params)
            if self._advance is None:
                self._advance = specialised(advance_kernel, slots, int(n_substeps), *args)
            self._advance(slots, int(n_substeps), *args)
            return
        ks = self.kernel_state(params)
        vehicles = [v for v in (self.vehicles[i] for i in slots) if v is not None]
        fetches = [v.fetch for v in vehicles]
        pushes = [v.push_and_step for v in vehicles]
        dt = params.physics_dt
        for _ in range(n_substeps):
            for f in fetches:
                f()
            substep_kernel(slots, ks)
            for push in pushes:
                push(dt)
        self.count[slots] += n_substeps
        for v in vehicles:
            v.read_state()

    def run_queue(self, items: IntArray, substeps: IntArray, ranges: IntArray, thread: int,
                  params: SimulationParams, taken: IntArray, limit: int = -1) -> int:
        """Work through a queue: ``substeps[j]`` substeps of slot ``items[j]`` (as :meth:`advance`) for
        each item ``j`` that thread ``thread`` takes from the :func:`queue_ranges` ``ranges`` (its own
        range first, then the others'), until none is left or ``limit`` items are taken (< 0: no
        limit); the slots this call took are written to ``taken`` (as long as ``items``), their
        number returned.

        With the C handles (:meth:`compiled`) several threads may run the same queue at once
        (:func:`queue_kernel`: each item is taken once, atomically, with no GIL held);
        without them, only one thread may.
        """
        if self.compiled(items):
            args = self._kernel_args(params)
            if self._queue is None:
                self._queue = specialised(queue_kernel, items, substeps, ranges, 0, taken, -1, *args)
            return int(self._queue(items, substeps, ranges, int(thread), taken, int(limit), *args))
        k = 0
        while k != limit:
            j = int(_take_item(ranges, int(thread)))
            if j < 0:
                break
            self.advance(items[j:j + 1], int(substeps[j]), params)
            taken[k] = items[j]
            k += 1
        return k

    def kernel_state(self, params: SimulationParams) -> KernelState:
        """The kernels' view of this storage for ``params``: ``substep_kernel(slots, ks)``
        (built once per set of parameters)."""
        last = self._last_kernel_state
        if last is not None and last[0] is params:  # the same parameters as the last call: no hashing
            return last[1]
        ks = self._kernel_states.get(params)
        if ks is None:
            ks = self._kernel_states[params] = KernelState(
                raw_in=self.raw_in, native_row=self.native_row, io_layout=self.io_layout, state=self.state,
                suspension=self.suspension, wheel_track=self.wheel_track, drive_torque=self.drive_torque,
                wheel_state=self.wheel_state, memory=self.memory, cell_segment=self.cell_segment,
                terrain_table=self.terrain_table, tire=self.tire_table, scalars=self.scalars,
                kp=kernel_params(params), out=self.out, extra=self.extra, force=self.force, raw_out=self.raw_out,
                substep_count=self.count)
        self._last_kernel_state = (params, ks)
        return ks


def _call_each_typing(typingctx: Any, fn: Any, space: Any, iterator: Any, data: Any) -> Any:
    """``cpSpaceEachBody(space, iterator, data)`` through its address ``fn`` (all four ``uint64``): a
    plain indirect call, where a ctypes function argument would be unboxed (~5 us) at every call."""
    sig = types.void(types.uint64, types.uint64, types.uint64, types.uint64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [i64, i64, i64])
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
        return context.get_dummy_value()

    return sig, codegen


def _call_step_typing(typingctx: Any, fn: Any, space: Any, dt: Any) -> Any:
    """``cpSpaceStep(space, dt)`` through its address ``fn`` (``uint64``; ``dt`` a double)."""
    sig = types.void(types.uint64, types.uint64, types.float64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(64), ir.DoubleType()])
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
        return context.get_dummy_value()

    return sig, codegen


def _load_word_typing(typingctx: Any, words: Any, i: Any) -> Any:
    """``words[i]`` (an int64 array), read atomically: a word that other threads change."""
    if not (isinstance(words, types.Array) and words.dtype == types.int64 and isinstance(i, types.Integer)):
        return None
    sig = types.int64(words, types.intp)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        return builder.load_atomic(builder.gep(ary.data, [args[1]]), "monotonic", 8)

    return sig, codegen


def _swap_word_typing(typingctx: Any, words: Any, i: Any, expected: Any, new: Any) -> Any:
    """Set ``words[i]`` to ``new`` if it still holds ``expected``, in one atomic instruction
    (compare-and-swap); whether it did."""
    if not (isinstance(words, types.Array) and words.dtype == types.int64 and isinstance(i, types.Integer)):
        return None
    sig = types.boolean(words, types.intp, types.int64, types.int64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        pair = builder.cmpxchg(builder.gep(ary.data, [args[1]]), args[2], args[3], "monotonic", "monotonic")
        return builder.extract_value(pair, 1)

    return sig, codegen


def _load_typing(typingctx: Any, address: Any) -> Any:
    """The double at ``address`` (``uint64``): a field of a chipmunk struct, read in place."""
    sig = types.float64(types.uint64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.load(builder.inttoptr(args[0], ir.DoubleType().as_pointer()), align=8)

    return sig, codegen


def _store_typing(typingctx: Any, address: Any, value: Any) -> Any:
    """Write the double ``value`` at ``address`` (``uint64``): a field of a chipmunk struct, in place."""
    sig = types.void(types.uint64, types.float64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        builder.store(args[1], builder.inttoptr(args[0], ir.DoubleType().as_pointer()), align=8)
        return context.get_dummy_value()

    return sig, codegen


_call_each: Any = intrinsic(_call_each_typing)
_call_step: Any = intrinsic(_call_step_typing)
_load_word: Any = intrinsic(_load_word_typing)
_swap_word: Any = intrinsic(_swap_word_typing)
_load: Any = intrinsic(_load_typing)
_store: Any = intrinsic(_store_typing)


@nb.njit(cache=True, nogil=True)
def _body_record(address: np.uint64, fields: UIntArray, out: FloatArray) -> None:
    """Position x and y, angle, velocity x and y and angular velocity of the chipmunk body at
    ``address`` into ``out``, as chipmunk's getters compute them: the position is the transform
    applied to the origin (``a 0 + c 0 + tx``, ``b 0 + d 0 + ty``), bit for bit."""
    out[0] = _load(address + fields[BF_TA]) * 0.0 + _load(address + fields[BF_TC]) * 0.0 \
        + _load(address + fields[BF_TX])
    out[1] = _load(address + fields[BF_TB]) * 0.0 + _load(address + fields[BF_TD]) * 0.0 \
        + _load(address + fields[BF_TY])
    out[2] = _load(address + fields[BF_ANGLE])
    out[3] = _load(address + fields[BF_VX])
    out[4] = _load(address + fields[BF_VY])
    out[5] = _load(address + fields[BF_SPIN])


@nb.njit(cache=True, nogil=True)
def _write_force(address: np.uint64, fields: UIntArray, fx: float, fy: float, torque: float) -> None:
    """Set the force [N] and torque [N m] of the chipmunk body at ``address``, as ``cpBodySetForce``
    and ``cpBodySetTorque`` do (their wake-up of a sleeping body aside: the spaces never sleep)."""
    _store(address + fields[BF_FX], fx)
    _store(address + fields[BF_FY], fy)
    _store(address + fields[BF_TORQUE], torque)


@nb.njit(cache=True, nogil=True)
def read_bodies(body_ptr: UIntArray, fields: UIntArray, raw: FloatArray, native_row: IntArray,
                layout: IntArray) -> None:
    """A vehicle's bodies (addresses ``body_ptr``, in body order) read in place into its read records
    ``raw``, as pymunk's batch read writes them: the getters' arithmetic, in native order
    (``native_row``, the ``IO_*`` ``layout``)."""
    stride = layout[IO_IN_STRIDE]
    for i in range(native_row.shape[0]):
        a = body_ptr[i]
        k = native_row[i] * stride
        raw[k + layout[IO_POSITION]] = _load(a + fields[BF_TA]) * 0.0 + _load(a + fields[BF_TC]) * 0.0 \
            + _load(a + fields[BF_TX])
        raw[k + layout[IO_POSITION] + 1] = _load(a + fields[BF_TB]) * 0.0 + _load(a + fields[BF_TD]) * 0.0 \
            + _load(a + fields[BF_TY])
        raw[k + layout[IO_ANGLE]] = _load(a + fields[BF_ANGLE])
        raw[k + layout[IO_VELOCITY]] = _load(a + fields[BF_VX])
        raw[k + layout[IO_VELOCITY] + 1] = _load(a + fields[BF_VY])
        raw[k + layout[IO_SPIN]] = _load(a + fields[BF_SPIN])


@nb.njit(cache=True, nogil=True)
def write_forces(body_ptr: UIntArray, fields: UIntArray, raw: FloatArray, native_row: IntArray,
                 layout: IntArray) -> None:
    """A vehicle's write records ``raw`` (forces and torques, native order) set on its bodies in
    place, as pymunk's batch write sets them."""
    stride = layout[IO_OUT_STRIDE]
    fo = layout[IO_FORCE]
    to = layout[IO_TORQUE]
    for i in range(native_row.shape[0]):
        k = native_row[i] * stride
        _write_force(body_ptr[i], fields, raw[k + fo], raw[k + fo + 1], raw[k + to])


@nb.njit(cache=True, nogil=True)
def _advance_slot(e: int, n_substeps: int, each: np.uint64, step: np.uint64, get_iterator: np.uint64,
                  set_iterator: np.uint64, c_io_base: np.uint64, c_io32: npt.NDArray[np.int32],
                  space_ptr: UIntArray, body_ptr: UIntArray, fields: UIntArray, in_place: IntArray,
                  ks: KernelState) -> None:
    """``n_substeps`` whole physics substeps of slot ``e``, pymunk included (see :func:`advance_kernel`)."""
    words = c_io32.shape[1] // 2
    dt = ks.kp[K_DT]
    space = space_ptr[e]
    block = c_io_base + np.uint64(8 * words * e)
    read_data = block + np.uint64(8 * C_READ_DATA)
    write_data = block + np.uint64(8 * C_WRITE_DATA)
    direct = in_place[e] != 0
    ptrs = body_ptr[e]
    raw_in = ks.raw_in[e]
    raw_out = ks.raw_out[e]
    native_row = ks.native_row[e]
    layout = ks.io_layout[e]
    for _ in range(n_substeps):
        if direct:
            read_bodies(ptrs, fields, raw_in, native_row, layout)
        else:
            c_io32[e, C_READ_NUM] = 0
            _call_each(each, space, get_iterator, read_data)
        substep_slot(e, ks)
        if direct:
            write_forces(ptrs, fields, raw_out, native_row, layout)
        else:
            c_io32[e, C_WRITE_NUM] = 0
            _call_each(each, space, set_iterator, write_data)
        _call_step(step, space, dt)
    ks.substep_count[e] += n_substeps
    if direct:
        read_bodies(ptrs, fields, raw_in, native_row, layout)
    else:
        c_io32[e, C_READ_NUM] = 0
        _call_each(each, space, get_iterator, read_data)
    unpack_state(raw_in, native_row, layout, ks.state[e])


@nb.njit(cache=True, nogil=True)
def advance_kernel(slots: IntArray, n_substeps: int, each: np.uint64, step: np.uint64, get_iterator: np.uint64,
                   set_iterator: np.uint64, c_io_base: np.uint64, c_io32: npt.NDArray[np.int32],
                   space_ptr: UIntArray, body_ptr: UIntArray, fields: UIntArray, in_place: IntArray,
                   ks: KernelState) -> None:
    """``n_substeps`` whole physics substeps of every slot, pymunk included, in compiled code.

    Per slot and substep: pymunk's batch read (``cpSpaceEachBody`` with the read
    iterator, into ``ks.raw_in``), :func:`~softsoil_env.physics.contact.substep_slot`, pymunk's
    batch write (the write iterator, from ``ks.raw_out``) and ``cpSpaceStep``; then a
    last read, unpacked into ``ks.state``. The C structs the iterators use live in the
    slot's C I/O block (:func:`bind_c_io`) at ``c_io_base``; ``space_ptr`` holds each
    slot's ``cpSpace`` address. A slot whose ``in_place`` flag is set reads and writes its
    bodies in place instead (:func:`read_bodies`, :func:`write_forces`, at ``body_ptr`` and the
    field offsets ``fields``): the same values, without the iterators' calls.
    """
    ks = unmanaged(ks)  # no reference counting in the loops below (the storage outlives this call)
    for j in range(slots.shape[0]):
        _advance_slot(slots[j], n_substeps, each, step, get_iterator, set_iterator, c_io_base, c_io32, space_ptr,
                      body_ptr, fields, in_place, ks)


#: Bits of a queue range's word (:func:`queue_ranges`) that hold its back; the front is above them.
_RANGE_BITS = 32
_RANGE_MASK = (1 << _RANGE_BITS) - 1


def queue_ranges(n_items: int, n_threads: int) -> IntArray:
    """The ranges of a work queue of ``n_items`` items among ``n_threads`` threads: thread ``k`` owns
    the items ``[front, back)`` of word ``k`` (its front above :data:`_RANGE_BITS` bits, its back
    below), consecutive items in equal shares, so that two threads rarely work on neighbouring
    slots at once (whose rows of the storage's arrays share cache lines)."""
    if not 0 <= n_items <= _RANGE_MASK or n_threads < 1:
        raise ValueError(f"a queue of {n_items} items among {n_threads} threads: expected 0..{_RANGE_MASK} and >= 1")
    cuts = [k * n_items // n_threads for k in range(n_threads + 1)]
    return np.array([(cuts[k] << _RANGE_BITS) | cuts[k + 1] for k in range(n_threads)], dtype=np.int64)


@nb.njit(cache=True, nogil=True)
def _take_item(ranges: IntArray, k: int) -> int:
    """The next item for thread ``k``: the front of its own range, or else the back of another's
    (stolen, the threads after it first); -1 when none is left. Each item is taken once: a range
    changes only by compare-and-swap of its whole word."""
    n = ranges.shape[0]
    for d in range(n):
        r = (k + d) % n
        while True:
            word = _load_word(ranges, r)
            front = word >> _RANGE_BITS
            back = word & _RANGE_MASK
            if front >= back:
                break
            if d == 0:
                if _swap_word(ranges, r, word, ((front + 1) << _RANGE_BITS) | back):
                    return front
            elif _swap_word(ranges, r, word, (front << _RANGE_BITS) | (back - 1)):
                return back - 1
    return -1


@nb.njit(cache=True, nogil=True)
def queue_kernel(items: IntArray, substeps: IntArray, ranges: IntArray, thread: int, taken: IntArray, limit: int,
                 each: np.uint64, step: np.uint64, get_iterator: np.uint64, set_iterator: np.uint64,
                 c_io_base: np.uint64, c_io32: npt.NDArray[np.int32], space_ptr: UIntArray, body_ptr: UIntArray,
                 fields: UIntArray, in_place: IntArray, ks: KernelState) -> int:
    """:func:`advance_kernel` of a work queue: ``substeps[j]`` substeps of slot ``items[j]`` for each
    item ``j`` this thread (number ``thread`` of the :func:`queue_ranges` ``ranges``) takes
    (:func:`_take_item`), until none is left or it has taken ``limit`` (< 0: no limit); the slots it
    took are written to ``taken``, their number returned.

    Any number of threads may run it on the same queue at once: each item is taken by
    exactly one, and the slots never interact, so the results do not depend on which
    thread takes which item, or in what order.
    """
    ks = unmanaged(ks)
    k = 0
    while k != limit:
        j = _take_item(ranges, thread)
        if j < 0:
            break
        _advance_slot(items[j], substeps[j], each, step, get_iterator, set_iterator, c_io_base, c_io32,
                      space_ptr, body_ptr, fields, in_place, ks)
        taken[k] = items[j]
        k += 1
    return k

_ANNOUNCED: list[bool] = []


def kernels_cached() -> bool | None:
    """Whether numba's cache holds the compiled physics kernels for these sources and this numba
    (``None``: this numba does not say). numba keeps them beside the package's sources, or, where
    those are not writable (a system-wide install), under the user's cache directory
    (``~/.cache/numba``), or under ``NUMBA_CACHE_DIR`` if set."""
    kernels: tuple[Any, ...] = (queue_kernel, advance_kernel, substep_kernel, st.wheel_point)
    try:
        return all(bool(d._cache._cache_file._load_index()) for d in kernels)
    except (AttributeError, OSError, ValueError, EOFError, ImportError):  # pragma: no cover - another numba
        return None


def kernels_cache_path() -> str | None:
    """Where numba caches the physics kernels (``None``: this numba does not say)."""
    kernel: Any = queue_kernel
    try:
        return str(kernel._cache.cache_path)
    except AttributeError:  # pragma: no cover - another numba
        return None


def announce_compile() -> None:
    """Say so on stderr, in one line and once per process, when the physics kernels are about to be
    compiled (their first use after an install or an upgrade), rather than wait in silence."""
    if _ANNOUNCED:
        return
    _ANNOUNCED.append(True)
    if kernels_cached() is False:
        print(f"softsoil_env: compiling the physics kernels for this machine, once (about 30 s; later runs load them "
              f"from {kernels_cache_path()}; python -m softsoil_env.studies.precompile does it ahead)",
              file=sys.stderr, flush=True)
