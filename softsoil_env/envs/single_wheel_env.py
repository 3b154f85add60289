"""``SoftSoil/SingleWheel-v1``: one driven wheel under a load carriage (a soil-bin rig)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import pymunk
from gymnasium import spaces

from .. import config
from ..layout import (
    B_ANGLE,
    B_OMEGA,
    B_VX,
    B_VY,
    B_X,
    B_Y,
    BODY_COLUMNS,
    HULL,
    SC_CELL,
    SC_ENERGY,
    SC_ORIGIN,
    SC_POWER,
    SC_TOP_SPEED,
    SCALARS,
    W_DRIVE,
    W_SLIP,
    W_SPIN,
    WHEEL_EXTRA,
    WHEEL_STATE,
    WS_CELL,
    WS_DIR,
    WS_RADIUS,
)
from ..params import G, ParameterError, RewardParams, check_number_or_range
from ..physics import soil_tire as st
from ..physics.contact import kernel_params, one_slot, out_of_bounds, wheel_soil_step
from ..physics.terrain import Course, TrackMemory
from . import task
from .batch import StepRecord, action_array, pressure_step, scale_actions
from .spec import (
    CTIS_RANGE_KPA,
    CTIS_RATE_KPA_S,
    MAX_SETTLE_TIME,
    MAX_TIME_LIMIT,
    PHYSICS_DT_RANGE,
    GeneratorSnapshot,
    TerrainArg,
    allowed_speed,
    check_inflation_kpa,
    check_numbers,
    check_torque_range,
    inflation_settings,
    inflation_target,
    portable_spec,
    restore,
    simulation_params,
    snapshot,
    torque_action_map,
)
from .spec import NUMBER_ARGS as VEHICLE_NUMBER_ARGS
from .spec import NUMBER_NOTES as VEHICLE_NUMBER_NOTES

#: Wheel loads [kN] the env accepts: where the robustness script (``python -m softsoil_env.studies.robustness``,
#: mixed action kinds) finds the wheel carried on every shipped soil that carries it at all; at 25 kN a
#: wheel held under reversing torque sank through dry sand. Snow and heavy clay cannot carry loads near it
#: (refused at reset).
LOAD_KN_RANGE = (1.0, 20.0)
LOAD_NOTE = "above, a wheel under reversing torque sinks through dry sand"
#: The rig's largest torque scale [N m] (``max_torque``): twice its default. The rig's drive has no engine
#: to cap its power (the vehicle's 205 kW does), and above about 6 kN m a wheel spinning at the drive's top
#: speed digs itself a wheel's depth into dry sand within one control step.
MAX_TORQUE = 6000.0
#: The longest soil track [m] (``track_length``): 0.6 MB of soil memory per km.
MAX_TRACK_LENGTH = 10_000.0
#: The rig's wheel mass [kg] and spin inertia [kg m^2] (``wheel_mass``, ``wheel_spin_inertia``): about the
#: LAV's own (180 kg, 20 kg m^2, ``configs/vehicles/lav25.yaml``), within a factor of 2.5 either way.
WHEEL_MASS_RANGE = (72.0, 450.0)
SPIN_INERTIA_RANGE = (8.0, 50.0)
#: The rig's control rates [Hz] (``control_hz``): at 2 Hz a wheel at full torque with the immobilisation
#: test's timer off dug itself a wheel's depth into dry sand within one control step, between two of the
#: sinkage test's looks; from 5 Hz the test ends the episode first (``python -m softsoil_env.studies.robustness``).
CONTROL_HZ_RANGE = (5.0, 100.0)
#: The rig's numeric arguments with a fixed range: ``(low, high, unit, low end open)`` (as the vehicle env's
#: :data:`softsoil_env.envs.spec.NUMBER_ARGS`, whose reward and immobilisation entries it shares).
NUMBER_ARGS: dict[str, tuple[float, float, str, bool]] = {
    "max_torque": (0.0, MAX_TORQUE, "N m", True),
    "track_length": (0.0, MAX_TRACK_LENGTH, "m", True),
    "control_hz": (*CONTROL_HZ_RANGE, "Hz", False),
    "physics_dt": (*PHYSICS_DT_RANGE, "s", False),
    "settle_time": (0.0, MAX_SETTLE_TIME, "s", False),
    "time_limit": (0.0, MAX_TIME_LIMIT, "s", True),
    "wheel_mass": (*WHEEL_MASS_RANGE, "kg", False),
    "wheel_spin_inertia": (*SPIN_INERTIA_RANGE, "kg m^2", False),
    **{k: VEHICLE_NUMBER_ARGS[k] for k in ("slip_threshold", "slip_weight", "energy_weight", "stuck_time",
                                            "stuck_distance", "stuck_min_time", "stuck_depth", "stuck_penalty")},
}
NUMBER_NOTES = {**VEHICLE_NUMBER_NOTES, "track_length": f"its soil memory is kept in full; at most "
                                                         f"{MAX_TRACK_LENGTH:g} m"}

#: The rig's body observation: the carriage's speed (the wheel's blocks come first, one entry each).
_BODY = ("carriage_speed",)
_LAYOUT = task.observation_layout(1, _BODY)
_SLOT = np.zeros(1, dtype=np.int64)
_ONE_WHEEL = np.zeros(1, dtype=np.int64)  # the rig's one wheel takes action 0 (batch.scale_actions)


class SingleWheelEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    """## Description

    The soil-bin test rig as an environment: one wheel of the LAV's 11.00-16 tire
    under a load carriage that is free in surge and heave (no pitch), on a straight
    soil track with the full soil-tire model and soil memory. One torque drives the
    wheel; the task is the vehicle task in miniature.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``, clipped (NaN raises ``ValueError``): with
    ``torque_range=(low, high)`` (torque fractions, -1 <= low < high <= 1, default (0, 1): drive
    only) the actions -1 and 1 ask for ``low`` and ``high`` times ``max_torque`` [N m], linear
    between (``(-1, 1)``: the action is the torque over ``max_torque``, braking included), as on
    the LAV8x8 ids.

    ## Observation Space

    ``Box(low, high, ({obs_size},), float32)``, clipped to its bounds (the vehicle env's
    layout for one wheel, the load ratio against the rig's load):

    {observation_table}

    ## Rewards

    The vehicle env's task (the one compiled :mod:`softsoil_env.envs.task`, as a one-slot
    batch of one wheel), per control step the sum of:

    {reward_table}

    with the rig's load as the weight and its positive drive work per substep as the
    energy.

    ## Starting State

    Virgin soil, the wheel settled under the load for ``settle_time`` s. The load
    is drawn from ``load_kn`` if it is a (low, high) range.

    ## Episode End

    Terminated at the end of the track (``reached_goal``), when immobilised
    (``immobilised``: less than ``stuck_distance`` in ``stuck_time`` s after
    ``stuck_min_time`` s, or sunk past ``stuck_depth`` of the radius) or on leaving the
    soil memory backwards (``left_course``, more than 10 m behind the start), or its state
    left physical bounds (``out_of_bounds``, the runtime guard of the 8x8 env: a state not
    finite, a speed or rim speed above 100 m/s, a centre more than the tire radius below
    the original surface); truncated
    at ``time_limit`` s.

    ## Arguments

    ``terrain`` (a preset name, a ``.yaml`` path, a mapping of a preset file's keys or a
    :class:`~softsoil_env.params.TerrainParams`; default ``"dry_sand"``), ``load_kn`` (1..20 kN, default 15.6,
    or a range), ``inflation_kpa`` (default per terrain), ``max_torque`` (default 3000 N m, at most 6000:
    the rig's drive has no engine to cap its power, and fades out at the LAV's top speed, 27.8 m/s of
    rim speed), ``track_length`` (m, default 100, at most 10 000), ``control_hz`` (5..100 Hz), ``physics_dt``,
    ``settle_time``, ``time_limit`` (s, default 40, at most 600), ``wheel_mass`` (72..450 kg) and
    ``wheel_spin_inertia`` (8..50 kg m^2), reward weights as in
    :class:`~softsoil_env.envs.env.SoftSoilEnv`, the immobilisation test's ``stuck_time`` (s, default
    3), ``stuck_distance`` (m, 0.1), ``stuck_min_time`` (s, 20), ``stuck_depth`` (fraction of
    the radius, 0.9) and ``stuck_penalty`` (default 0: paid once, negated, on the step that ends
    the episode immobilised; ``reward_stuck`` in ``info``), as in the vehicle env,
    ``render_mode`` (``rgb_array`` only), and
    ``inflation_control`` (default False; True: a second action sets the target tire
    pressure in ``inflation_range_kpa``, reached at ``inflation_rate_kpa_s``, as in the
    vehicle env; the pressure [MPa] joins the observation after the load ratio and
    ``info["inflation_Pa"]``, and the tire's allowed speed caps the drive).

    ## Version History

    * v1: drive-only torques by default (``torque_range=(0, 1)``; ``(-1, 1)`` brakes too), and
      this release's soil-tire model; ``SoftSoil/SingleWheel-v0`` is refused with that message
      (:mod:`softsoil_env.envs.retired`).
    * v0: initial release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, terrain: TerrainArg = "dry_sand", load_kn: float | tuple[float, float] = 15.6,
                 inflation_kpa: float | None = None, max_torque: float = 3000.0, track_length: float = 100.0,
                 control_hz: float = 20.0, physics_dt: float = 0.005, settle_time: float = 2.0,
                 time_limit: float = 40.0, slip_threshold: float = 0.2, slip_weight: float = 1.0,
                 energy_weight: float = 0.5, wheel_mass: float = 180.0, wheel_spin_inertia: float = 20.0,
                 inflation_control: bool = False, inflation_range_kpa: tuple[float, float] = CTIS_RANGE_KPA,
                 inflation_rate_kpa_s: float = CTIS_RATE_KPA_S, torque_range: tuple[float, float] = (0.0, 1.0),
                 stuck_time: float = 3.0, stuck_distance: float = 0.1, stuck_min_time: float = 20.0,
                 stuck_depth: float = 0.9, stuck_penalty: float = 0.0, render_mode: str | None = None) -> None:
        args = dict(locals())
        del args["self"]
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        n = check_numbers(args, NUMBER_ARGS, NUMBER_NOTES)
        lo, hi = check_number_or_range("load_kn", load_kn, *LOAD_KN_RANGE, unit="kN", note=LOAD_NOTE)
        check_inflation_kpa(inflation_kpa)
        #: The torques [fraction of max_torque] that the torque action -1 and 1 ask for.
        self.torque_range = check_torque_range(torque_range)
        self._torque_centre, self._torque_half = torque_action_map(self.torque_range)
        self._torque_out = np.zeros((1, 1))  # the drive torque [N m] of a step
        infl = inflation_settings(inflation_control, "vehicle", inflation_range_kpa, inflation_rate_kpa_s,
                                  inflation_kpa)
        self.terrain = config.terrain_params(terrain)
        #: The constructor's arguments, the terrain as its parameters (a copy carries the soil, not a path).
        self._init_kwargs: dict[str, Any] = {**args, "terrain": self.terrain}
        #: Tire inflation as the second action (``inflation_control=True``): its range [Pa] and rate [Pa/s].
        self.inflation_control = bool(inflation_control)
        self.inflation_range: tuple[float, float] = infl["inflation_range"]
        self.inflation_rate: float = infl["inflation_rate"]
        self._layout = task.observation_layout(1, _BODY, inflation=self.inflation_control)
        self.render_mode = render_mode
        self._load_range = (config.kn_to_n(lo), config.kn_to_n(hi))
        self.tire = config.load_tire()
        #: The rig drive's top rim speed [m/s]: the LAV's drive line (``configs/vehicles/lav25.yaml``), whose
        #: torque fades out over its last 5 %, as on the vehicle.
        self.top_speed = float(config.load_vehicle().top_speed)
        p_i = self.tire.inflation_for(self.terrain.name) if inflation_kpa is None else config.kpa_to_pa(inflation_kpa)
        self.params = simulation_params(n["physics_dt"], n["control_hz"], n["settle_time"],
                                        given=(control_hz, physics_dt))
        self.tire_row = st.pack_tire(self.tire, p_i, self.params.model)[None, :]
        self._p0 = p_i
        self.reward_params = RewardParams(slip_threshold=n["slip_threshold"], slip_weight=n["slip_weight"],
                                          energy_weight=n["energy_weight"], stuck_time=n["stuck_time"],
                                          stuck_distance=n["stuck_distance"], stuck_min_time=n["stuck_min_time"],
                                          stuck_depth=n["stuck_depth"], stuck_penalty=n["stuck_penalty"])
        self.max_torque = n["max_torque"]
        self.time_limit = n["time_limit"]
        self.wheel_mass = n["wheel_mass"]
        self.wheel_spin_inertia = n["wheel_spin_inertia"]
        self.course = Course.uniform(self.terrain, n["track_length"])
        self.terrain_table = self.course.terrain_table(self.tire.width, self.params.model)
        self._kp = kernel_params(self.params)
        self._scalars = np.zeros(SCALARS)
        self._scalars[SC_ORIGIN] = self.course.origin
        self._scalars[SC_CELL] = self.course.cell_size
        self.action_space = spaces.Box(-1.0, 1.0, (2 if self.inflation_control else 1,), np.float32)
        obs_lo, obs_hi = task.observation_bounds(self._layout)
        self.observation_space = spaces.Box(obs_lo, obs_hi, (obs_lo.shape[0],), np.float32)
        self.metadata = {**self.metadata, "render_fps": round(n["control_hz"])}
        self._space: pymunk.Space | None = None
        # What rebuilds the episode in a copy: the generator it began with and its actions since (__getstate__),
        # at most one per control step of the time limit.
        self._episode_start: GeneratorSnapshot | None = None
        self._actions = StepRecord(self.action_space.shape[0],
                                   math.ceil(self.time_limit / self.params.control_dt - 1e-9))

    def __getstate__(self) -> dict[str, Any]:
        """What :meth:`__setstate__` needs to rebuild this env in the same state, bit for bit.

        As the vehicle env's (:meth:`softsoil_env.envs.env.SoftSoilEnv.__getstate__`): pymunk does not copy
        its joints' accumulated impulses, so the state is the constructor's arguments (the terrain as
        its parameters), the generator the episode began with, the episode's actions (at most one per
        control step of ``time_limit``) and the generator as it is now; unpickling replays them.
        """
        return {"init_kwargs": self._init_kwargs, "np_random": self.np_random, "np_random_seed": self._np_random_seed,
                "spec": portable_spec(self.spec, self._init_kwargs), "episode_start": self._episode_start,
                "actions": self._actions.rows()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild from :meth:`__getstate__`: construct, restart the episode and replay its actions."""
        self.__init__(**state["init_kwargs"])  # type: ignore[misc]
        self.spec = state["spec"]
        if state["episode_start"] is not None:
            self.np_random = restore(state["episode_start"])
            self._begin_episode()
            for a in state["actions"]:
                self._advance(a)
        self.np_random = state["np_random"]
        self._np_random_seed = state["np_random_seed"]

    def _build(self, load: float) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, -G)
        r = self.tire.radius
        carriage = pymunk.Body(max(load / G - self.wheel_mass, 1.0), math.inf)
        carriage.position = (0.0, r + 0.5)
        wheel = pymunk.Body(self.wheel_mass, self.wheel_spin_inertia)
        wheel.position = (0.0, r)
        groove = pymunk.GrooveJoint(carriage, wheel, (0, -1.0), (0, 0.0), (0, 0))
        spring = pymunk.DampedSpring(carriage, wheel, (0, 0), (0, 0), 0.5 + carriage.mass * G / 2e5, 2e5, 2e4)
        space.add(carriage, wheel, groove, spring)
        self._space, self._carriage, self._wheel = space, carriage, wheel
        self.memory = TrackMemory(self.course, n_tracks=1)
        self.wheel_state = np.zeros((1, WHEEL_STATE))
        self.wheel_state[0, WS_RADIUS] = r
        self.wheel_state[0, WS_CELL] = -1.0
        self.wheel_state[0, WS_DIR] = 1.0
        self._scalars[SC_POWER:] = 0.0  # no engine cap, flags and belly cleared (the top speed set below)
        self.out = np.zeros((1, st.OUT_COLUMNS))
        self.extra = np.zeros((1, WHEEL_EXTRA))
        self.force = np.zeros((1, 3))
        self.state = np.zeros((2, BODY_COLUMNS))  # the carriage (as the hull), then the wheel
        self._torque = np.zeros(1)
        self._ks = one_slot(self._kp, np.zeros(1, np.int64), state=self.state, drive_torque=self._torque,
                            wheel_state=self.wheel_state, memory=self.memory.memory,
                            cell_segment=self.course.cell_segment, terrain_table=self.terrain_table,
                            tire=self.tire_row, scalars=self._scalars, out=self.out, extra=self.extra,
                            force=self.force)
        self.time = 0.0
        self.energy = 0.0
        self.load = load
        # The task's one slot: the rig's bodies (after each control step), the wheel's
        # kernel rows as views, the time and the task's own arrays.
        self._bodies = np.zeros((1, 2, BODY_COLUMNS))
        self._time = np.zeros(1)
        self._task_in = task.TaskInputs(self._bodies, self.extra[None], self.out[None], self.wheel_state[None],
                                        self._scalars[None], self._time, self.tire_row[None])
        ts = self._task = task.task_state(1, self.reward_params, self.params.control_dt, self._layout, _BODY)
        self.tire_row[0, st.R_INFLATION] = self._p0  # every episode starts at the tire's setting
        self._scalars[SC_TOP_SPEED] = min(allowed_speed(self._p0), self.top_speed) if self.inflation_control \
            else self.top_speed
        ts.static_load[0] = ts.weight[0] = load
        ts.course_end[0] = self.course.end
        ts.radius[0] = self.tire.radius

    @property
    def bodies(self) -> npt.NDArray[np.float64]:
        """The carriage's and the wheel's state after the last reset or step (2 rows: x, y, vx, vy, angle,
        angular velocity, in the course frame; the carriage's angular velocity 0), a copy."""
        return self._bodies[0].copy()

    @property
    def dt(self) -> float:
        """The control period [s]: simulated time per step."""
        return float(self.params.control_dt)

    def _substep(self, torque: float) -> None:
        w = self._wheel
        self._read(self.state)
        p = self.params
        self._torque[0] = torque
        wheel_soil_step(0, self._ks)
        fx, fy, tq = self.force[0]
        w.apply_force_at_world_point((fx, fy), w.position)
        w.torque = -tq
        assert self._space is not None
        self._space.step(p.physics_dt)
        self.energy += max(self.extra[0, W_DRIVE] * self.extra[0, W_SPIN], 0.0) * p.physics_dt
        self.time += p.physics_dt

    def _info(self) -> dict[str, Any]:
        """This step's ``info``: numeric only, as the vehicle env's (``np.float64``; the flags 0-d bool
        arrays, :data:`~softsoil_env.envs.batch.BOOL_KEYS`); the
        wheel's ``sinkage_m`` below the surface it meets and ``depth_m`` below the original ground."""
        o = self.out[0]
        t = self._task
        f = np.float64
        terms = {key: f(t.terms[0, k]) for k, (key, _, _) in enumerate(task.REWARD_TERMS)}
        flags = t.flags[0]
        return {**terms, "time_s": f(self.time), "position_m": f(self._wheel.position.x),
                "speed_mps": f(self._carriage.velocity.x), "slip": f(self.extra[0, W_SLIP]),
                "sinkage_m": f(o[st.O_SINKAGE]), "depth_m": f(o[st.O_DEPTH]),
                "tire_deflection_m": f(o[st.O_DEFLECTION]),
                "load_N": f(o[st.O_LOAD]), "drawbar_pull_N": f(o[st.O_DRAWBAR]),
                "torque_Nm": f(self.extra[0, W_DRIVE]),
                **({"inflation_Pa": f(self.tire_row[0, st.R_INFLATION])} if self.inflation_control else {}),
                **{key: np.asarray(flags[k]) for k, key in enumerate(task.FLAG_KEYS) if key != "pitched_over"}}

    def _read(self, rows: npt.NDArray[np.float64]) -> None:
        """The carriage's and the wheel's states from pymunk into ``rows`` (``B_*`` columns)."""
        for row, b in zip(rows, (self._carriage, self._wheel)):
            row[B_X], row[B_Y] = b.position.x, b.position.y
            row[B_VX], row[B_VY] = b.velocity.x, b.velocity.y
            row[B_ANGLE], row[B_OMEGA] = b.angle, b.angular_velocity

    def _read_bodies(self) -> None:
        """The task's slot: the bodies (``B_*`` columns) from pymunk, the time and the drive energy."""
        self._read(self._bodies[0])
        self._bodies[0, HULL, B_OMEGA] = 0.0  # the carriage cannot rotate (infinite moment): only the rim speed counts
        self._time[0] = self.time
        self._scalars[SC_ENERGY] = self.energy

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        if seed is not None and not (isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_))
                                     and seed >= 0):
            raise ParameterError(f"seed = {seed!r}: expected None or an integer >= 0")
        if options:
            raise ParameterError(f"reset options = {options!r}: expected none (the rig's load is drawn from load_kn)")
        super().reset(seed=seed)
        self._begin_episode()
        return self._task.obs[0].copy(), self._info()

    def _begin_episode(self) -> None:
        """Start an episode from :attr:`np_random` as it is (and record how, for copies)."""
        start = snapshot(self.np_random)
        self._episode_start = None
        self._actions.clear()
        lo, hi = self._load_range
        load = lo if lo == hi else float(self.np_random.uniform(lo, hi))
        self._build(load)
        for _ in range(round(self.params.settle_time / self.params.physics_dt)):
            self._substep(0.0)
        self._read_bodies()
        if out_of_bounds(self._bodies[0], self.tire.radius):
            self._space = None
            raise ParameterError(f"load {load / 1e3:.4g} kN on {self.terrain.name!r}: the wheel's settle for "
                                 f"{self.params.settle_time:g} s left physical bounds (its centre "
                                 f"{self._wheel.position.y:.3g} m against the tire radius {self.tire.radius:g} m): "
                                 "the soil cannot carry this load; expected a lighter load_kn")
        self.time = 0.0
        self.energy = 0.0
        self._read_bodies()
        task.begin(_SLOT, self._task_in, self._task)
        self._episode_start = start

    def step(self, action: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if self._space is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        n = 2 if self.inflation_control else 1
        try:
            a = action_array(action).reshape(-1)
        except ValueError as err:
            raise ValueError(f"{err} (action space {self.action_space})") from None
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action = {action!r}: expected {n} finite value(s) in [-1, 1]")
        if self._actions.full:
            raise gym.error.ResetNeeded(f"the episode reached its time limit ({self.time_limit:g} s): call reset()")
        self._advance(a)
        terminated = bool(self._task.flags[0].any())
        truncated = bool(not terminated and self.time >= self.time_limit - 1e-9)
        return self._task.obs[0].copy(), float(self._task.reward[0]), terminated, truncated, \
            self._info()

    def _advance(self, a: npt.NDArray[np.float64]) -> None:
        """One control step with the checked action ``a`` (recorded, for copies)."""
        self._actions.append(a)
        scale_actions(a[None, :1], _ONE_WHEEL, self.max_torque, self._torque_centre, self._torque_half,
                      self._torque_out)
        torque = float(self._torque_out[0, 0])
        if self.inflation_control:  # toward the target pressure at the CTIS rate; the speed cap follows
            target = float(inflation_target(a[1], self.inflation_range))
            p = pressure_step(float(self.tire_row[0, st.R_INFLATION]), target,
                              self.inflation_rate * self.params.control_dt)
            self.tire_row[0, st.R_INFLATION] = p
            self._scalars[SC_TOP_SPEED] = min(allowed_speed(p), self.top_speed)
        for _ in range(self.params.substeps):
            self._substep(torque)
        self._read_bodies()
        task.step(_SLOT, self._task_in, self._task)

    def render(self) -> npt.NDArray[np.uint8] | None:
        if self.render_mode != "rgb_array":
            gym.logger.warn("render() needs render_mode='rgb_array'")
            return None
        # A simple plot-free side view: soil, rut and the wheel, drawn with numpy.
        h, wpx, scale = 200, 400, 150.0
        img = np.full((h, wpx, 3), (200, 225, 255), np.uint8)
        x0 = self._wheel.position.x
        ground = int(h * 0.7)
        xs = x0 + (np.arange(wpx) - wpx / 2) / scale
        _, depth = self.memory.rut_profile(self.terrain_table, 0, xs[0], xs[-1])
        depth = np.interp(np.arange(wpx), np.linspace(0, wpx - 1, len(depth)), depth)
        for col in range(wpx):
            img[ground + int(depth[col] * scale * 3):, col] = (194, 160, 100)
        cy = ground - (self._wheel.position.y) * scale
        yy, xx = np.ogrid[:h, :wpx]
        mask = (xx - wpx / 2) ** 2 + (yy - cy) ** 2 <= (self.tire.radius * scale) ** 2
        img[mask] = (40, 40, 40)
        return img


SingleWheelEnv.__doc__ = task.fill_tables(SingleWheelEnv.__doc__, _LAYOUT)
