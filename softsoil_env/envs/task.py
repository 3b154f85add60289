"""The traction task, written once: observation, reward terms and episode end, compiled.

Every env runs this task: the 8x8 envs over their batch of vehicles
(:class:`~softsoil_env.envs.batch.EpisodeBatch`), the single-wheel rig as a one-slot batch
of one wheel. The task reads the simulation's kernel arrays (:class:`TaskInputs`: body
states, the contact kernel's per-wheel outputs, the slots' scalars and times) and keeps
its own per-slot state (:class:`TaskState`: the position history of the immobilisation
test, the last step's position and energy, the observations, reward terms and
end flags). Its parameters are packed beside their dataclass
(:meth:`~softsoil_env.params.RewardParams.packed`).

The observation layout (:func:`observation_layout`) and the reward terms
(:data:`REWARD_TERMS`) are data: the envs' docstring tables are generated from them
(:func:`observation_table`, :func:`reward_table`), so the docs cannot drift from the
code. Knows nothing of pymunk.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
import numpy.typing as npt

from ..layout import (
    B_ANGLE,
    B_OMEGA,
    B_VX,
    B_X,
    FIRST_WHEEL,
    HULL,
    N_WHEELS,
    SC_ENERGY,
    SC_OFF_COURSE,
    W_SLIP,
    W_SPIN,
    WS_RADIUS,
)
from ..params import (
    P_ENERGY_W,
    P_PITCH_LIMIT,
    P_PROGRESS_W,
    P_SLIP_MODE,
    P_SLIP_THR,
    P_SLIP_W,
    P_STUCK_DEPTH,
    P_STUCK_DIST,
    P_STUCK_MIN_T,
    P_STUCK_PENALTY,
    RewardParams,
)
from ..physics import soil_tire as st
from ..physics.contact import out_of_bounds

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Float32Array = npt.NDArray[np.float32]

#: Per-wheel observations: (name, low, high, unit, description), one block of ``n_wheels`` entries each.
WHEEL_OBSERVATIONS: tuple[tuple[str, float, float, str, str], ...] = (
    ("slip", -1.0, 1.0, "-", "slip of each wheel (transient slip state)"),
    ("sinkage", 0.0, 1.0, "m", "sinkage below the surface each wheel meets"),
    ("wheel_speed", -50.0, 50.0, "m/s", "wheel spin times effective rolling radius"),
    ("tire_deflection", 0.0, 0.5, "m", "tire deflection"),
    ("load_ratio", 0.0, 10.0, "-", "vertical load / static load per wheel"),
)
#: Observations of the body that carries the wheels (the hull, or the rig's carriage): name ->
#: (column of its state row, low, high, unit, description).
BODY_OBSERVATIONS: dict[str, tuple[int, float, float, str, str]] = {
    "hull_speed": (B_VX, -50.0, 50.0, "m/s", "hull forward speed"),
    "pitch": (B_ANGLE, -math.pi, math.pi, "rad", "hull pitch, nose up positive"),
    "pitch_rate": (B_OMEGA, -20.0, 20.0, "rad/s", "hull pitch rate"),
    "carriage_speed": (B_VX, -50.0, 50.0, "m/s", "carriage forward speed"),
}
#: The 8x8 vehicle's body observations, in order.
VEHICLE_BODY = ("hull_speed", "pitch", "pitch_rate")

#: Reward terms, in the order of :attr:`TaskState.terms`: (``info`` key, formula, meaning).
REWARD_TERMS: tuple[tuple[str, str, str], ...] = (
    ("reward_progress", "progress_weight * dx",
     "metres advanced by the first axle (the rig's wheel) over the step"),
    ("reward_slip", "-slip_weight * S",
     "S, with ``slip_penalty=\"mean\"``: the mean over wheels of ``max(|slip| - slip_threshold, 0)``; "
     "``\"max\"``: the largest wheel's excess; ``\"any\"``: 1 if any wheel's ``|slip|`` exceeds "
     "``slip_threshold`` (so the penalty counts time in excess slip)"),
    ("reward_energy", "-energy_weight * max(dE, 0) / (W g)",
     "drive work of the step [J] per newton of weight (a height in metres)"),
    ("reward_stuck", "-stuck_penalty * immobilised",
     "paid once, on the step whose ``immobilised`` flag ends the episode (not when the same step "
     "reaches the goal); 0 unless ``stuck_penalty`` is set"),
)
T_PROGRESS, T_SLIP, T_ENERGY, T_STUCK = range(4)
#: Episode-end flags, by their ``info`` key, in the column order of :attr:`TaskState.flags`.
FLAG_KEYS = ("reached_goal", "immobilised", "pitched_over", "left_course", "out_of_bounds")
F_REACHED, F_STUCK, F_PITCHED, F_OFF_COURSE, F_OUT_OF_BOUNDS = range(5)


class ObservationEntry(NamedTuple):
    """One block of the observation vector."""

    name: str
    size: int
    low: float
    high: float
    unit: str
    description: str


#: The per-wheel block that inflation control adds (after :data:`WHEEL_OBSERVATIONS`), in MPa.
INFLATION_OBSERVATION = ("inflation", 0.0, 1.0, "MPa", "tire inflation pressure")
#: Pa to the inflation observation's MPa.
OBS_PRESSURE_SCALE = 1e-6


def observation_layout(n_wheels: int, body: tuple[str, ...] = VEHICLE_BODY, inflation: bool = False
                       ) -> tuple[ObservationEntry, ...]:
    """The observation vector's blocks: the per-wheel ones (``n_wheels`` each; with ``inflation``
    the tire pressures too), then ``body``'s."""
    per_wheel = WHEEL_OBSERVATIONS + ((INFLATION_OBSERVATION,) if inflation else ())
    wheels = tuple(ObservationEntry(n, n_wheels, lo, hi, u, d) for n, lo, hi, u, d in per_wheel)
    return wheels + tuple(ObservationEntry(n, 1, *BODY_OBSERVATIONS[n][1:]) for n in body)


def observation_bounds(layout: tuple[ObservationEntry, ...]) -> tuple[Float32Array, Float32Array]:
    """Low and high bounds of the observation vector of ``layout``."""
    lo = np.concatenate([np.full(e.size, e.low) for e in layout]).astype(np.float32)
    hi = np.concatenate([np.full(e.size, e.high) for e in layout]).astype(np.float32)
    return lo, hi


#: The 8x8 vehicle's observation layout, and its size.
VEHICLE_LAYOUT = observation_layout(N_WHEELS)
OBS_SIZE = sum(e.size for e in VEHICLE_LAYOUT)
#: ... and with inflation control.
VEHICLE_INFLATION_LAYOUT = observation_layout(N_WHEELS, inflation=True)


def vehicle_layout(inflation: bool) -> tuple[ObservationEntry, ...]:
    """The 8x8 vehicle's observation layout, with the tire pressures when ``inflation``."""
    return VEHICLE_INFLATION_LAYOUT if inflation else VEHICLE_LAYOUT


def body_columns(body: tuple[str, ...]) -> IntArray:
    """State-row columns of the body observations ``body``, for the compiled task."""
    return np.array([BODY_OBSERVATIONS[n][0] for n in body], dtype=np.int64)


def _bound(x: float) -> str:
    for v, s in ((math.pi, "pi"), (-math.pi, "-pi")):
        if x == v:
            return s
    return f"{x:g}"


def observation_table(layout: tuple[ObservationEntry, ...]) -> str:
    """The observation vector as a markdown table (index, observation, unit, bounds), for docstrings."""
    rows = ["| index | observation | unit | bounds |", "|---|---|---|---|"]
    i = 0
    for e in layout:
        index = str(i) if e.size == 1 else f"{i}-{i + e.size - 1}"
        rows.append(f"| {index} | {e.description} | {e.unit} | [{_bound(e.low)}, {_bound(e.high)}] |")
        i += e.size
    return "\n    ".join(rows)


def reward_table() -> str:
    """The reward terms as a markdown list, for docstrings."""
    return "\n    ".join(f"* ``{key} = {formula}``: {meaning};" for key, formula, meaning in REWARD_TERMS)


def fill_tables(doc: str | None, layout: tuple[ObservationEntry, ...]) -> str:
    """An env docstring with ``{obs_size}``, ``{observation_table}`` and ``{reward_table}`` generated from
    ``layout`` and :data:`REWARD_TERMS` (the one layout, so the docs cannot drift from the code)."""
    size = sum(e.size for e in layout)
    return (doc or "").replace("{obs_size}", str(size)).replace(
        "{observation_table}", observation_table(layout)).replace("{reward_table}", reward_table())


class TaskInputs(NamedTuple):
    """What the task reads of a batch of simulations, one row per slot (the kernel arrays, by reference)."""

    bodies: FloatArray
    """Body state rows per slot (``HULL`` first, then the wheels; ``B_*`` columns)."""
    extra: FloatArray
    """The contact kernel's per-wheel diagnostics (``W_*`` columns)."""
    out: FloatArray
    """The soil-tire outputs per wheel (``soil_tire.O_*`` columns)."""
    wheel_state: FloatArray
    """Per-wheel state (``WS_*`` columns; the rolling radius is read)."""
    scalars: FloatArray
    """Per-slot scalars (``SC_*``; the drive energy [J] and the off-course flag are read)."""
    time: FloatArray
    """Time into each slot's episode [s]."""
    tire: FloatArray
    """The tire rows per wheel (``soil_tire.R_*``; the inflation pressure is read)."""


class TaskState(NamedTuple):
    """The task's own per-slot arrays and its packed parameters."""

    params: FloatArray
    """:meth:`RewardParams.packed`."""
    body_columns: IntArray
    """State-row columns of the body observations (:func:`body_columns`)."""
    inflation_obs: bool
    """Whether the observation holds the tire pressures (:data:`INFLATION_OBSERVATION`)."""
    low: Float32Array
    high: Float32Array
    static_load: FloatArray
    """Static load per wheel [N], the reference of the load ratio."""
    weight: FloatArray
    """Weight [N] that the energy term divides by."""
    course_end: FloatArray
    """Position of the course's end [m]."""
    radius: FloatArray
    """Tire radius [m] (high-centring and the runtime guard)."""
    history: FloatArray
    """Ring of the last ``window + 1`` positions [m] per slot."""
    history_len: IntArray
    x_prev: FloatArray
    """Position after the last step [m]."""
    e_prev: FloatArray
    """Drive energy after the last step [J]."""
    obs: Float32Array
    terms: FloatArray
    """Reward terms of the last step (:data:`REWARD_TERMS` order)."""
    reward: FloatArray
    """Reward of the last step: the sum of its terms."""
    flags: npt.NDArray[np.bool_]
    """Episode-end flags of the last step (:data:`FLAG_KEYS` order)."""


def task_state(n: int, params: RewardParams, control_dt: float, layout: tuple[ObservationEntry, ...],
               body: tuple[str, ...]) -> TaskState:
    """Zeroed task arrays for ``n`` slots."""
    low, high = observation_bounds(layout)
    window = params.stuck_window(control_dt)
    inflation = any(e.name == INFLATION_OBSERVATION[0] for e in layout)
    return TaskState(params=params.packed(), body_columns=body_columns(body), inflation_obs=inflation,
                     low=low, high=high,
                     static_load=np.ones(n), weight=np.ones(n), course_end=np.zeros(n), radius=np.ones(n),
                     history=np.zeros((n, window + 1)), history_len=np.zeros(n, dtype=np.int64),
                     x_prev=np.zeros(n), e_prev=np.zeros(n), obs=np.zeros((n, low.shape[0]), dtype=np.float32),
                     terms=np.zeros((n, len(REWARD_TERMS))), reward=np.zeros(n),
                     flags=np.zeros((n, len(FLAG_KEYS)), dtype=np.bool_))


@nb.njit(cache=True)
def observe(slots: IntArray, sim: TaskInputs, ts: TaskState) -> None:
    """Observation rows of ``slots`` (:func:`observation_layout`), clipped to the bounds."""
    n = sim.extra.shape[1]
    for j in range(slots.shape[0]):
        e = slots[j]
        o = ts.obs[e]
        for w in range(n):
            o[w] = sim.extra[e, w, W_SLIP]
            o[n + w] = sim.out[e, w, st.O_SINKAGE]
            o[2 * n + w] = sim.extra[e, w, W_SPIN] * sim.wheel_state[e, w, WS_RADIUS]
            o[3 * n + w] = sim.out[e, w, st.O_DEFLECTION]
            o[4 * n + w] = sim.out[e, w, st.O_LOAD] / ts.static_load[e]
        blocks = 5
        if ts.inflation_obs:
            for w in range(n):
                o[5 * n + w] = sim.tire[e, w, st.R_INFLATION] * OBS_PRESSURE_SCALE
            blocks = 6
        for k in range(ts.body_columns.shape[0]):
            o[blocks * n + k] = sim.bodies[e, HULL, ts.body_columns[k]]
        for k in range(o.shape[0]):
            o[k] = min(max(o[k], ts.low[k]), ts.high[k])


@nb.njit(cache=True)
def begin(slots: IntArray, sim: TaskInputs, ts: TaskState) -> None:
    """Start the episodes of ``slots``: history, last position and energy, zero terms and flags, observations."""
    for j in range(slots.shape[0]):
        e = slots[j]
        x = sim.bodies[e, FIRST_WHEEL, B_X]
        ts.history[e, 0] = x
        ts.history_len[e] = 1
        ts.x_prev[e] = x
        ts.e_prev[e] = sim.scalars[e, SC_ENERGY]
        ts.terms[e, :] = 0.0
        ts.reward[e] = 0.0
        ts.flags[e, :] = False
    observe(slots, sim, ts)


@nb.njit(cache=True)
def step(slots: IntArray, sim: TaskInputs, ts: TaskState) -> None:
    """After a control step of ``slots``: observations, reward terms (:data:`REWARD_TERMS`) and end flags.

    Flags (:data:`FLAG_KEYS`): reached the course end; immobilised (less than
    ``stuck_distance`` either way in the last ``stuck_time`` after ``stuck_min_time``,
    or mean wheel depth past ``stuck_depth`` radii); pitched past the limit; left the
    course (a wheel's contact reached past an end of the soil memory); out of bounds
    (the runtime guard, :func:`~softsoil_env.physics.contact.out_of_bounds`).
    """
    observe(slots, sim, ts)
    p = ts.params
    n = sim.extra.shape[1]
    window = ts.history.shape[1] - 1
    for j in range(slots.shape[0]):
        e = slots[j]
        x = sim.bodies[e, FIRST_WHEEL, B_X]
        energy = sim.scalars[e, SC_ENERGY]
        excess = 0.0
        worst = 0.0
        depth = 0.0
        for w in range(n):
            x_w = max(abs(sim.extra[e, w, W_SLIP]) - p[P_SLIP_THR], 0.0)
            excess += x_w
            worst = max(worst, x_w)
            depth += sim.out[e, w, st.O_DEPTH]
        mode = p[P_SLIP_MODE]
        if mode == 1.0:
            slip_measure = worst
        elif mode == 2.0:
            slip_measure = 1.0 if worst > 0.0 else 0.0
        else:
            slip_measure = excess / n
        ts.terms[e, T_PROGRESS] = p[P_PROGRESS_W] * (x - ts.x_prev[e])
        ts.terms[e, T_SLIP] = -p[P_SLIP_W] * slip_measure
        ts.terms[e, T_ENERGY] = -p[P_ENERGY_W] * max(energy - ts.e_prev[e], 0.0) / ts.weight[e]
        ts.x_prev[e] = x
        ts.e_prev[e] = energy
        # Position history: a ring of window + 1 entries, the newest at index len - 1 (mod).
        k = ts.history_len[e]
        ts.history[e, k % (window + 1)] = x
        ts.history_len[e] = k + 1
        crawling = False
        if sim.time[e] >= p[P_STUCK_MIN_T] and k + 1 > window:
            oldest = ts.history[e, (k - window) % (window + 1)]
            crawling = abs(x - oldest) < p[P_STUCK_DIST]  # reversing is moving, not stuck
        sunk = depth / n > p[P_STUCK_DEPTH] * ts.radius[e]
        ts.flags[e, F_REACHED] = x >= ts.course_end[e]
        ts.flags[e, F_STUCK] = crawling or sunk
        ts.flags[e, F_PITCHED] = abs(sim.bodies[e, HULL, B_ANGLE]) > p[P_PITCH_LIMIT]
        ts.flags[e, F_OFF_COURSE] = sim.scalars[e, SC_OFF_COURSE] > 0.0
        ts.flags[e, F_OUT_OF_BOUNDS] = out_of_bounds(sim.bodies[e], ts.radius[e])
        stuck_now = ts.flags[e, F_STUCK] and not ts.flags[e, F_REACHED]
        ts.terms[e, T_STUCK] = -p[P_STUCK_PENALTY] if stuck_now else 0.0
        ts.reward[e] = ts.terms[e, T_PROGRESS] + ts.terms[e, T_SLIP] + ts.terms[e, T_ENERGY] + ts.terms[e, T_STUCK]
