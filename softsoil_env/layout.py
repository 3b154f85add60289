"""The column layout of the compiled kernels' arrays: one home for every index.

The kernels work on stacked arrays (:class:`~softsoil_env.physics.backend.SimStorage`,
one row per episode slot) whose columns are named here and nowhere else; other modules
index them only through these names. The soil-tire model's own tables (terrain, tire,
outputs: ``T_*``, ``R_*``, ``O_*``) are laid out in :mod:`~softsoil_env.physics.soil_tire`,
which defines them beside the functions that read them.
"""

from __future__ import annotations

#: Axles and wheels of the vehicle; wheel ``2 * axle + side`` (axle 0 in front, side 0 left).
N_AXLES = 4
N_WHEELS = 8
LEFT, RIGHT = 0, 1

# Bodies of a vehicle's state rows (SimStorage.state[slot, body]): the hull, then wheel w at row FIRST_WHEEL + w.
HULL = 0
FIRST_WHEEL = 1
N_BODIES = N_WHEELS + 1
#: Columns of a body's state row, in the course frame (the original surface at y = 0):
#: position [m], velocity [m/s], angle [rad] (pitch for the hull, nose up positive) and
#: angular velocity [rad/s] (negative for a wheel rolling forward).
B_X, B_Y, B_VX, B_VY, B_ANGLE, B_OMEGA = range(6)
BODY_COLUMNS = 7  # one spare column

#: Suspension columns per wheel: anchor on the hull in the hull frame [m], rest length [m],
#: stiffness [N/m], damping [N s/m].
S_X, S_Y, S_REST, S_K, S_C = range(5)
SUSPENSION_COLUMNS = 5

# Columns of SimStorage.scalars: grid origin [m] and cell size [m], engine power per wheel
# [W], drive energy [J], off-course flag, the hull belly's geometry in the hull frame
# (height, rear and front ends [m], width [m], damping [N s/m^3]) and its soil load [N],
# the road top speed [m/s] (0: none), the drag coefficient 0.5 rho C_d A [kg/m], the
# range of soil-memory cells written since the last reset (cleared at the next); then the
# external loads: a flag (1: a slope or a towed load acts), the slope's start and crest [m]
# and the sine and cosine of its grade, the hull's and one wheel's weight [N], the towed
# sled's Coulomb force [N] and speed coefficient [N s/m], its present force [N], the
# work done against it since the episode began [J] and the drawbar's hitch point in the hull
# frame (x forward, y up from the hull's CG [m]).
(SC_ORIGIN, SC_CELL, SC_POWER, SC_ENERGY, SC_OFF_COURSE, SC_BELLY_Y, SC_BELLY_X0, SC_BELLY_X1, SC_BELLY_W,
 SC_BELLY_DAMP, SC_BELLY_LOAD, SC_TOP_SPEED, SC_DRAG, SC_DIRTY_LO, SC_DIRTY_HI,
 SC_LOADS, SC_SLOPE_X0, SC_SLOPE_X1, SC_SLOPE_SIN, SC_SLOPE_COS, SC_HULL_WEIGHT, SC_WHEEL_WEIGHT,
 SC_TOW_FORCE0, SC_TOW_RATE, SC_TOW_FORCE, SC_TOW_WORK, SC_TOW_HITCH_X, SC_TOW_HITCH_Y) = range(28)
SCALARS = 28

# Per-wheel diagnostic columns (SimStorage.extra) written by the contact kernel besides the
# soil-tire outputs: slip [-], forward spin [rad/s], wheel speed [m/s], net horizontal soil
# force [N], net and hysteresis torques [N m], drive torque after the engine's limits [N m],
# slip on the unloaded radius [-].
W_SLIP, W_SPIN, W_SPEED, W_FX, W_NET_TORQUE, W_HYST_TORQUE, W_DRIVE, W_SLIP_UNLOADED = range(8)
WHEEL_EXTRA = 8
# Per-wheel force columns (SimStorage.force) written by the contact kernel: the soil's force
# on the wheel centre, fx and fy [N], and the net forward torque on the wheel [N m].
WF_X, WF_Y, WF_TORQUE = range(3)
WHEEL_FORCE = 3
# Per-wheel state columns (SimStorage.wheel_state), carried from substep to substep: slip
# state [-], effective rolling radius [m], soil-memory cell, depth [m], travel direction,
# dig-in depth [m], soil-law shift [m].
WS_SLIP, WS_RADIUS, WS_CELL, WS_DEPTH, WS_DIR, WS_DIG, WS_SHIFT = range(7)
WHEEL_STATE = 7
# Entries of the model-settings vector handed to the kernels (SimStorage.kernel_params):
# physics step [s], relaxation length [m], slip speed floor [m/s], resistance fade speed
# [m/s], travel-direction length [m].
K_DT, K_RELAX, K_FLOOR, K_FADE, K_DIR_LENGTH = range(5)
KERNEL_PARAMS = 5
# Fields of the soil memory (SimStorage.memory[slot, track, cell, field]) [m]: the deepest
# compaction and the excavated depth; tracks 0 and 1 are the left and right wheel tracks,
# BELLY_STRIP the soil between them under the belly.
M_COMPACTION, M_EXCAVATION = 0, 1
MEMORY_FIELDS = 2
BELLY_STRIP = 2
MEMORY_TRACKS = 3

# Fields of a chipmunk body that the compiled step reads and writes in place (SimStorage.body_fields:
# each one's byte offset in the C struct): the transform's a, b, c, d, tx and ty (from which chipmunk
# computes the position), velocity x and y, angle, angular velocity, force x and y, torque.
BF_TA, BF_TB, BF_TC, BF_TD, BF_TX, BF_TY, BF_VX, BF_VY, BF_ANGLE, BF_SPIN, BF_FX, BF_FY, BF_TORQUE = range(13)
BODY_FIELDS = 13

# Columns of a vehicle's pymunk I/O layout (Vehicle.io_layout): read stride and the offsets
# of position, velocity, angle and spin in a read record; write stride and the offsets of
# force and torque in a write record.
IO_IN_STRIDE, IO_POSITION, IO_VELOCITY, IO_ANGLE, IO_SPIN, IO_OUT_STRIDE, IO_FORCE, IO_TORQUE = range(8)
IO_COLUMNS = 8
