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
from ..params import G, ParameterError, RewardParams, SimulationParams, value_range
from ..physics import soil_tire as st
from ..physics.contact import kernel_params, one_slot, out_of_bounds, wheel_soil_step
from ..physics.terrain import Course, TrackMemory
from . import task
from .spec import (
    CTIS_RANGE_KPA,
    CTIS_RATE_KPA_S,
    TerrainArg,
    allowed_speed,
    check_inflation_kpa,
    check_max_torque,
    check_physics_dt,
    check_torque_range,
    inflation_settings,
    inflation_target,
    torque_action_map,
)

#: Wheel loads [kN] the env accepts: over 800 random and bang-bang steps on dry sand, lete
#: sand, sandy loam and clayey soil the guard never fired up to 25 kN; at 30 kN a wheel fell
#: through dry sand. Snow and heavy clay cannot carry loads near it (refused at reset).
LOAD_KN_RANGE = (1.0, 25.0)

#: The rig's body observation: the carriage's speed (the wheel's blocks come first, one entry each).
_BODY = ("carriage_speed",)
_LAYOUT = task.observation_layout(1, _BODY)
_SLOT = np.zeros(1, dtype=np.int64)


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
    :class:`~softsoil_env.params.TerrainParams`; default ``"dry_sand"``), ``load_kn`` (default 15.6 kN, or a range),
    ``inflation_kpa`` (default per terrain), ``max_torque`` (default 3000 N m),
    ``track_length`` (m, default 100), ``control_hz``, ``physics_dt``,
    ``settle_time``, ``time_limit`` (s, default 40), reward weights as in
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
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        lo, hi = value_range("load_kn", load_kn, positive=True)
        if not (LOAD_KN_RANGE[0] <= lo and hi <= LOAD_KN_RANGE[1]):
            raise ParameterError(f"load_kn = {load_kn!r}: expected {LOAD_KN_RANGE[0]:g}..{LOAD_KN_RANGE[1]:g} kN "
                                 "(above, the wheel falls through dry sand under full torque)")
        check_inflation_kpa(inflation_kpa)
        if not (isinstance(control_hz, (int, float)) and math.isfinite(control_hz) and control_hz > 0.0):
            raise ParameterError(f"control_hz = {control_hz!r}: expected a finite rate > 0 Hz")
        check_physics_dt(physics_dt)
        check_max_torque(max_torque)
        #: The torques [fraction of max_torque] that the torque action -1 and 1 ask for.
        self.torque_range = check_torque_range(torque_range)
        self._torque_centre, self._torque_half = torque_action_map(self.torque_range)
        for name, val in (("max_torque", max_torque), ("track_length", track_length), ("time_limit", time_limit),
                          ("wheel_mass", wheel_mass), ("wheel_spin_inertia", wheel_spin_inertia)):
            if not (math.isfinite(val) and val > 0.0):
                raise ParameterError(f"{name} = {val!r}: expected a finite value > 0")
        infl = inflation_settings(inflation_control, "vehicle", inflation_range_kpa, inflation_rate_kpa_s,
                                  inflation_kpa)
        #: Tire inflation as the second action (``inflation_control=True``): its range [Pa] and rate [Pa/s].
        self.inflation_control = bool(inflation_control)
        self.inflation_range: tuple[float, float] = infl["inflation_range"]
        self.inflation_rate: float = infl["inflation_rate"]
        self._layout = task.observation_layout(1, _BODY, inflation=self.inflation_control)
        self.render_mode = render_mode
        self._load_range = (config.kn_to_n(lo), config.kn_to_n(hi))
        self.terrain = config.terrain_params(terrain)
        self.tire = config.load_tire()
        p_i = self.tire.inflation_for(self.terrain.name) if inflation_kpa is None else config.kpa_to_pa(inflation_kpa)
        self.params = SimulationParams(physics_dt=physics_dt, control_dt=config.hz_to_period(control_hz),
                                       settle_time=settle_time)
        self.tire_row = st.pack_tire(self.tire, p_i, self.params.model)[None, :]
        self._p0 = p_i
        self.reward_params = RewardParams(slip_threshold=slip_threshold, slip_weight=slip_weight,
                                          energy_weight=energy_weight, stuck_time=stuck_time,
                                          stuck_distance=stuck_distance, stuck_min_time=stuck_min_time,
                                          stuck_depth=stuck_depth, stuck_penalty=stuck_penalty)
        self.max_torque = float(max_torque)
        self.time_limit = float(time_limit)
        self.wheel_mass = float(wheel_mass)
        self.wheel_spin_inertia = float(wheel_spin_inertia)
        self.course = Course.uniform(self.terrain, track_length)
        self.terrain_table = self.course.terrain_table(self.tire.width, self.params.model)
        self._kp = kernel_params(self.params)
        self._scalars = np.zeros(SCALARS)
        self._scalars[SC_ORIGIN] = self.course.origin
        self._scalars[SC_CELL] = self.course.cell_size
        self.action_space = spaces.Box(-1.0, 1.0, (2 if self.inflation_control else 1,), np.float32)
        obs_lo, obs_hi = task.observation_bounds(self._layout)
        self.observation_space = spaces.Box(obs_lo, obs_hi, (obs_lo.shape[0],), np.float32)
        self.metadata = {**self.metadata, "render_fps": round(control_hz)}
        self._space: pymunk.Space | None = None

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
        self._scalars[SC_POWER:] = 0.0  # no engine cap, flags and belly cleared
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
        if self.inflation_control:
            self._scalars[SC_TOP_SPEED] = allowed_speed(self._p0)
        ts.static_load[0] = ts.weight[0] = load
        ts.course_end[0] = self.course.end
        ts.radius[0] = self.tire.radius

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
        super().reset(seed=seed)
        lo, hi = self._load_range
        load = lo if lo == hi else float(self.np_random.uniform(lo, hi))
        self._build(load)
        for _ in range(round(self.params.settle_time / self.params.physics_dt)):
            self._substep(0.0)
        self._read_bodies()
        if out_of_bounds(self._bodies[0], self.tire.radius):
            raise ParameterError(f"load {load / 1e3:.4g} kN on {self.terrain.name!r}: the wheel's settle for "
                                 f"{self.params.settle_time:g} s left physical bounds (its centre "
                                 f"{self._wheel.position.y:.3g} m against the tire radius {self.tire.radius:g} m): "
                                 "the soil cannot carry this load; expected a lighter load_kn")
        self.time = 0.0
        self.energy = 0.0
        self._read_bodies()
        task.begin(_SLOT, self._task_in, self._task)
        return self._task.obs[0].copy(), self._info()

    def step(self, action: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if self._space is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        n = 2 if self.inflation_control else 1
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action = {action!r}: expected {n} finite value(s) in [-1, 1]")
        x = float(np.clip(a[0], -1.0, 1.0))
        torque = (x if self._torque_half == 1.0 and self._torque_centre == 0.0
                  else self._torque_centre + self._torque_half * x) * self.max_torque
        if self.inflation_control:  # toward the target pressure at the CTIS rate; the speed cap follows
            target = float(inflation_target(a[1], self.inflation_range))
            p = float(self.tire_row[0, st.R_INFLATION])
            step = self.inflation_rate * self.params.control_dt
            p += min(max(target - p, -step), step)
            self.tire_row[0, st.R_INFLATION] = p
            self._scalars[SC_TOP_SPEED] = allowed_speed(p)
        for _ in range(self.params.substeps):
            self._substep(torque)
        self._read_bodies()
        task.step(_SLOT, self._task_in, self._task)
        terminated = bool(self._task.flags[0].any())
        truncated = bool(not terminated and self.time >= self.time_limit - 1e-9)
        return self._task.obs[0].copy(), float(self._task.reward[0]), terminated, truncated, \
            self._info()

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
