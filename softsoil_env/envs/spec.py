"""The episode spec: everything an 8x8 episode is drawn from, frozen, between the env and the batch.

:func:`make_spec` checks the env's keyword arguments (each refusal a
:class:`~softsoil_env.params.ParameterError` naming the value and the range) and turns
them into an :class:`EpisodeSpec` in SI units (the user's units are converted by
:mod:`softsoil_env.config`). :meth:`EpisodeSpec.draw` draws one episode (weight, soil
scatter, initial speed, course) from a seeded generator, and :meth:`EpisodeSpec.start`
builds and settles its :class:`~softsoil_env.physics.simulation.Simulation` in a slot of a
storage. The batch (:class:`~softsoil_env.envs.batch.EpisodeBatch`) is built from a spec and
a count; the single env is a batch of one, the vector env a batch of N driven by N
generators.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import config
from ..layout import N_AXLES, N_WHEELS
from ..params import (
    MAX_SOILS,
    ModelParams,
    ParameterError,
    Randomisation,
    RewardParams,
    SimulationParams,
    TerrainParams,
    TowParams,
    VehicleParams,
    replace_checked,
    value_range,
)
from ..physics.backend import SimStorage
from ..physics.simulation import Simulation
from ..physics.terrain import Course, Segment, Slope

#: Actions per action mode.
ACTION_MODES = {"per_wheel": N_WHEELS, "per_axle": N_AXLES, "shared": 1}
#: The wheels each action drives, per action mode (wheel ``2 * axle + side``).
ACTION_GROUPS: dict[str, tuple[tuple[int, ...], ...]] = {
    "per_wheel": tuple((w,) for w in range(N_WHEELS)),
    "per_axle": tuple((2 * a, 2 * a + 1) for a in range(N_AXLES)),
    "shared": (tuple(range(N_WHEELS)),),
}


def action_of_wheel(action_mode: str) -> npt.NDArray[np.int64]:
    """The action index that drives each wheel, for the compiled torque scaling."""
    out = np.zeros(N_WHEELS, dtype=np.int64)
    for i, group in enumerate(ACTION_GROUPS[action_mode]):
        out[list(group)] = i
    return out


#: The physics substep range [s] the env accepts: the accuracy study (``python -m
#: softsoil_env.studies.accuracy``) shows 10 ms already failing on lean clay; coarser steps pitch the vehicle over.
PHYSICS_DT_RANGE = (1e-3, 0.01)
#: Control rates [Hz] the env accepts: the robustness script's extremes.
CONTROL_HZ_RANGE = (2.0, 100.0)
#: Largest ``|initial_speed|`` [m/s] (above the LAV's top speed of 27.8 m/s).
MAX_INITIAL_SPEED = 30.0
#: Largest ``max_torque`` [N m] per wheel.
MAX_TORQUE = 20000.0
#: Inflation pressures [kPa] the env accepts: the range the robustness script
#: (``python -m softsoil_env.studies.robustness``) runs at its extremes; the presets use 100-350.
INFLATION_KPA_RANGE = (60.0, 400.0)
#: Course grades [deg] the env accepts, positive uphill: the range the robustness script runs at its extremes.
GRADE_DEG_RANGE = (-15.0, 15.0)
#: Weights the env accepts, as shares of the vehicle preset's own (16..40 klb for the 28-klb
#: LAV, the paper's 24-32 inside): outside, a light LAV pitches over under full torque
#: and above 100 klb its hull is pressed below the surface (``python -m softsoil_env.studies.robustness``
#: runs the extremes).
GVW_SHARE_RANGE = (4.0 / 7.0, 10.0 / 7.0)
#: Slope grades [deg] the env accepts (``slope_deg``): as the course grade.
SLOPE_DEG_RANGE = GRADE_DEG_RANGE
#: Towed loads the env accepts: the sled's force [kN] (half the LAV's weight) and speed coefficient [kN s/m].
TOW_FORCE_KN_RANGE = (0.0, 60.0)
TOW_RATE_KN_RANGE = (0.0, 10.0)
#: Where the drawbar may be hitched: behind the hull's CG along the hull [m] and below it [m]
#: (negative: above). The LAV's CG rides about 1.05 m above the ground and 2.1 m ahead of the
#: hull's rear end (``configs/vehicles``); (0, 0), the default, puts the drawbar's line through
#: the CG.
TOW_HITCH_RANGE_M = ((0.0, 5.0), (-1.0, 1.0))
#: Inflation actions per inflation mode (``inflation_control=True``): a target pressure per axle, or one.
INFLATION_MODES = {"per_axle": N_AXLES, "vehicle": 1}
#: The central tire inflation system's default pressure range [kPa]: the presets' own settings
#: (100 kPa dry sand .. 350 kPa lean clay) inside the env's accepted 60..400.
CTIS_RANGE_KPA = (100.0, 350.0)
#: Its default rate of pressure change [kPa/s], inflating or deflating: the one published CTIS rate
#: found. No military figure was found (TM 9-2320-364-10 and TM 9-2320-386-10 give the settings and
#: the overspeed behaviour, no times); the one published rate is civil and compressor-limited: a
#: prototype CTI system on 10-wheel logging trucks inflated "from 45 to 75 psi in 4 to 5 minutes"
#: and from 45 to 100 psi in about 13 minutes (US Forest Service / US Army study, 1987, "A Study of
#: the Use of Lowered Tire Pressure on Forest Product Transportation Vehicles"), 0.69-0.86 and
#: 0.49 kPa/s. 0.7 kPa/s is that study's faster figure, taken for deflating too (venting is not
#: compressor-limited, but no published deflation rate was found, so the model stays symmetric and
#: on the slow side). A 40-s episode changes the pressure by 28 kPa at it; the study adds that
#: "larger air compressors, or reserve air tanks, would improve these times", which a user can
#: model with ``inflation_rate_kpa_s`` (accepted: 0.1..50 kPa/s; the default until 2026-12 was an
#: uncited 5 kPa/s, which the policies ``ppo_generalist_inflation`` and
#: ``ppo_generalist_mix_inflation`` were trained at and their configs pin).
CTIS_RATE_KPA_S = 0.7
CTIS_RATE_RANGE_KPA_S = (0.1, 50.0)
#: The tire's allowed speed against its pressure: (pressure [kPa], speed [km/h]) points,
#: linear between them and held beyond. CTIS manuals tie a top speed to each pressure
#: setting (the settings of TM 9-2320-364-10, Table 2-7: emergency 103, mud-sand-snow 138,
#: cross-country 234, highway 448 kPa front) and raise the pressure of a vehicle that
#: overspeeds (TM 9-2320-364-10, p. 2-214: on the average speed over one minute, to the next higher
#: setting; TM 9-2320-363-10: at 10 mph over the setting's top speed); no published speed per
#: setting was found, so the speeds here are documented defaults for the LAV's 11.00-16 tire
#: over the presets' 100..350 kPa (30 km/h at the dry-sand 100 kPa, the vehicle's own 100 km/h
#: at the lean-clay 350 kPa). Above the allowed speed the drive fades out, as at the vehicle's
#: top speed.
CTIS_SPEED_LIMITS = ((100.0, 30.0), (150.0, 50.0), (250.0, 80.0), (350.0, 100.0))
#: How far [m] a randomised course's slope reaches past its soil memory at either end (:meth:`EpisodeSpec.draw`).
RANDOMISED_SLOPE_MARGIN = 10.0
#: What a terrain argument may be (:func:`~softsoil_env.config.terrain_params`): a preset name, a
#: ``.yaml`` path, a mapping of a preset file's keys or a :class:`~softsoil_env.params.TerrainParams`.
TerrainArg = str | Path | Mapping[str, Any] | TerrainParams
#: The options ``reset(options=...)`` accepts.
RESET_OPTIONS = ("gvw_klb", "initial_speed", "soil_scatter")


def model_params(model: str | Mapping[str, Any] | ModelParams | None) -> ModelParams:
    """The soil-tire model's settings from an env argument.

    ``None`` or ``"full"``: every extension on (the default); ``"paper"``: the reference
    paper's model (:meth:`ModelParams.paper`); a mapping: the default with those fields
    changed (e.g. ``{"slip_sinkage": False}``); a :class:`ModelParams` as it is.

    Raises:
        ParameterError: another string, an unknown field or a bad value.
    """
    if model is None or model == "full":
        return ModelParams()
    if model == "paper":
        return ModelParams.paper()
    if isinstance(model, ModelParams):
        return model
    if isinstance(model, Mapping):
        return replace_checked(ModelParams(), **dict(model))
    raise ParameterError(f"model = {model!r}: expected 'full', 'paper', a mapping of ModelParams fields or a "
                         "ModelParams")


def check_physics_dt(physics_dt: Any) -> None:
    """Refuse a physics step [s] outside :data:`PHYSICS_DT_RANGE` (both envs)."""
    lo, hi = PHYSICS_DT_RANGE
    if not (isinstance(physics_dt, (int, float)) and not isinstance(physics_dt, bool)
            and lo <= physics_dt <= hi):
        raise ParameterError(f"physics_dt = {physics_dt!r}: expected {lo:g}..{hi:g} s (coarser steps are "
                             "inaccurate or unstable: python -m softsoil_env.studies.accuracy)")


def check_max_torque(max_torque: Any) -> None:
    """Refuse a torque scale [N m] above :data:`MAX_TORQUE` (both envs)."""
    if not (isinstance(max_torque, (int, float)) and max_torque <= MAX_TORQUE):
        raise ParameterError(f"max_torque = {max_torque!r}: expected 0..{MAX_TORQUE:g} N m")


def check_inflation_kpa(inflation_kpa: Any) -> None:
    """Refuse an inflation pressure [kPa] outside :data:`INFLATION_KPA_RANGE` (``None``: the tire's own)."""
    lo, hi = INFLATION_KPA_RANGE
    if inflation_kpa is not None and not (isinstance(inflation_kpa, (int, float)) and lo <= inflation_kpa <= hi):
        raise ParameterError(f"inflation_kpa = {inflation_kpa!r}: expected None (the tire's setting for the "
                             f"terrain) or {lo:g}..{hi:g} kPa")


def _check_speed_range(speed_range: tuple[float, float], initial_speed: Any) -> None:
    if not (-MAX_INITIAL_SPEED <= speed_range[0] and speed_range[1] <= MAX_INITIAL_SPEED):
        raise ParameterError(f"initial_speed = {initial_speed!r}: expected "
                             f"-{MAX_INITIAL_SPEED:g}..{MAX_INITIAL_SPEED:g} m/s")


def _check_scatter(sigma: Any, what: str = "") -> None:
    if not (isinstance(sigma, (int, float)) and 0.0 <= sigma <= 0.5):
        raise ParameterError(f"soil_scatter = {sigma!r}: expected 0..0.5{what}")


def _check_door(physics_dt: float, max_torque: float, speed_range: tuple[float, float], initial_speed: Any,
                segment_length: Any, mixed_terrains: Any) -> None:
    """The constructor's range checks (each a :class:`ParameterError` naming the value and the range)."""
    check_physics_dt(physics_dt)
    check_max_torque(max_torque)
    _check_speed_range(speed_range, initial_speed)
    try:
        seg_lo, seg_hi = (float(v) for v in segment_length)
    except (TypeError, ValueError):
        seg_lo = seg_hi = math.nan
    if not (math.isfinite(seg_lo) and math.isfinite(seg_hi) and 0.0 < seg_lo <= seg_hi):
        raise ParameterError(f"segment_length = {segment_length!r}: expected a (min, max) pair of lengths in m "
                             "with 0 < min <= max")
    if isinstance(mixed_terrains, (str, bytes)):
        raise ParameterError(f"mixed_terrains = {mixed_terrains!r}: expected a sequence of terrain names, "
                             f"e.g. [{mixed_terrains!r}], not a string")


def _check_weight(gvw_klb: Any, lohi: tuple[float, float], ref: float, vehicle_name: str) -> None:
    lo_klb, hi_klb = GVW_SHARE_RANGE[0] * ref, GVW_SHARE_RANGE[1] * ref
    if not (lo_klb - 1e-9 <= lohi[0] and lohi[1] <= hi_klb + 1e-9):
        raise ParameterError(f"gvw_klb = {gvw_klb!r}: expected weights {lo_klb:.4g}..{hi_klb:.4g} klb for vehicle "
                             f"{vehicle_name!r} ({GVW_SHARE_RANGE[0]:g}..{GVW_SHARE_RANGE[1]:g} of its "
                             f"{ref:.4g} klb: the range the robustness script runs at its extremes)")


@dataclass(frozen=True)
class EpisodeDraw:
    """One episode's draw from an :class:`EpisodeSpec`."""

    vehicle: VehicleParams
    """The vehicle at the drawn weight."""
    course: Course
    """The course, its soil scattered."""
    initial_speed: float
    """Speed given after settling [m/s]."""
    inflation_pressure: float | None
    """Tire inflation [Pa]; ``None``: the tire's setting for the course's design terrain (decided by
    :class:`~softsoil_env.physics.simulation.Simulation`)."""
    slope_grade: float | None = None
    """The grade of the course's slope [rad] (:class:`~softsoil_env.physics.terrain.Slope`), or ``None``."""


@dataclass(frozen=True)
class EpisodeSpec:
    """What the 8x8 episodes of an env are drawn from (SI units, checked by :func:`make_spec`)."""

    terrains: tuple[TerrainParams, ...]
    """The terrain, or the terrains a mixed course draws its segments from."""
    mixed: bool
    """Draw a course of random segments of :attr:`terrains` at each episode."""
    segment_length: tuple[float, float]
    """Range of a mixed course's segment lengths [m]."""
    course_length: float
    """Course length [m]."""
    vehicle: VehicleParams
    """The vehicle (its mass replaced by each episode's draw)."""
    vehicle_name: str
    """The vehicle's preset name, for messages."""
    reference_weight_klb: float
    """The preset's own weight [klb], the reference of :data:`GVW_SHARE_RANGE`."""
    gvw_klb: tuple[float, float]
    """Range of the gross vehicle weight [klb] (drawn in the user's unit, so that a draw's mass is the
    same as the one a config of that weight gives)."""
    initial_speed: tuple[float, float]
    """Range of the initial speed [m/s]."""
    soil_scatter: float
    """Relative scatter of k_phi, cohesion and friction angle [-]."""
    inflation_pressure: float | None
    """Tire inflation [Pa]; ``None``: the tire's setting for the (first) terrain."""
    sim: SimulationParams
    """Time stepping, grade and model settings."""
    reward: RewardParams
    """Reward and episode-end settings."""
    action_mode: str
    """``per_wheel``, ``per_axle`` or ``shared`` (:data:`ACTION_MODES`)."""
    max_torque: float
    """Drive torque per unit action [N m]."""
    time_limit: float
    """Episode length [s] of simulated time."""
    slope: tuple[float, float] | None = None
    """Range of the slope's grade [rad], drawn per episode; ``None``: a level course."""
    run_up: float = 0.0
    """Level run-up from the start to the slope's foot [m]; negative: the vehicle starts on the
    grade, that far above its foot (a hill start)."""
    slope_length: float = 0.0
    """Length of the slope, from its foot to the crest [m]."""
    tow: TowParams = field(default_factory=TowParams)
    """The towed load on the drawbar (none by default)."""
    layout_seed: int | None = None
    """A mixed course's layout drawn from this seed, the same every episode (the soils still
    scattered per episode); ``None``: a new layout each episode, from the episode's generator."""
    inflation_mode: str | None = None
    """Tire inflation as an action: ``"per_axle"`` (a target per axle) or ``"vehicle"`` (one);
    ``None``: the pressure is fixed."""
    inflation_range: tuple[float, float] = (config.kpa_to_pa(CTIS_RANGE_KPA[0]), config.kpa_to_pa(CTIS_RANGE_KPA[1]))
    """The inflation actions' pressure range [Pa] (action -1 .. 1)."""
    inflation_rate: float = config.kpa_to_pa(CTIS_RATE_KPA_S)
    """The pressure's largest rate of change [Pa/s]."""
    torque_range: tuple[float, float] = (-1.0, 1.0)
    """The torques [fraction of :attr:`max_torque`] that the torque actions -1 and 1 ask for, linear
    between (:func:`torque_range`): ``(-1, 1)`` drives and brakes, ``(0, 1)`` drives only."""

    fixed_course: tuple[tuple[int, float], ...] | None = None
    """A fixed, ordered course (``course=`` of :func:`make_spec`): each segment's terrain (an index
    into :attr:`terrains`) and its end [m], in order from x = 0; the last ends at
    :attr:`course_length`. ``None``: the course is one terrain, or drawn (:attr:`mixed`)."""

    randomisation: Randomisation | None = None
    """Soils, layout and grade drawn whole per episode from these distributions (:meth:`draw`); then
    :attr:`terrains` only stand for the course in the storage's size, :attr:`gvw_klb` and
    :attr:`segment_length` are the randomisation's and :attr:`mixed` is True."""

    @property
    def n_torque_actions(self) -> int:
        """Torque actions per step."""
        return ACTION_MODES[self.action_mode]

    @property
    def n_inflation_actions(self) -> int:
        """Inflation actions per step (after the torque actions); 0 without inflation control."""
        return 0 if self.inflation_mode is None else INFLATION_MODES[self.inflation_mode]

    @property
    def n_actions(self) -> int:
        """Actions per step: the torques, then the target pressures."""
        return self.n_torque_actions + self.n_inflation_actions

    @property
    def n_cells(self) -> int:
        """Soil-memory cells per track (the same for every episode, so that storage is reused)."""
        return Course.uniform(self.terrains[0], self.course_length).n_cells

    @property
    def max_segments(self) -> int:
        """The most segments a course can have."""
        if self.fixed_course is not None:
            return len(self.fixed_course)
        return math.ceil(self.course_length / self.segment_length[0]) + 1 if self.mixed else 1

    @property
    def terrain_names(self) -> tuple[str, ...]:
        """The names that ``info["terrain_id"]`` and ``info["segment_terrain_ids"]`` index: the
        :attr:`terrains` in order, or with a randomisation the drawn soils' names ``random_0`` ..
        ``random_15`` (:data:`~softsoil_env.params.MAX_SOILS`)."""
        if self.randomisation is not None:
            return tuple(f"random_{i}" for i in range(MAX_SOILS))
        return tuple(t.name for t in self.terrains)

    def check_weight(self, gvw_klb: Any, lohi: tuple[float, float]) -> None:
        """Refuse a weight range [klb] outside the vehicle's valid range (:data:`GVW_SHARE_RANGE`)."""
        _check_weight(gvw_klb, lohi, self.reference_weight_klb, self.vehicle_name)

    def draw(self, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> EpisodeDraw:
        """One episode from ``rng``: weight, initial speed, soil scatter, course (in that order of draws).

        ``options``: this episode's ``gvw_klb``, ``initial_speed`` or ``soil_scatter``
        instead of the spec's (:data:`RESET_OPTIONS`).

        With a :attr:`randomisation`: weight, initial speed, then the soils
        (:meth:`Randomisation.draw_soils <softsoil_env.params.Randomisation.draw_soils>`: their
        number, then each soil's parameters), the layout (:meth:`Course.random_mixed
        <softsoil_env.physics.terrain.Course.random_mixed>`) and the grade of a slope over the whole
        course; no soil scatter (``soil_scatter`` is refused as a reset option).
        """
        opts = dict(options or {})
        unknown = sorted(set(opts) - set(RESET_OPTIONS))
        if unknown:
            raise ParameterError(f"reset options {unknown}: expected any of {list(RESET_OPTIONS)}")
        gvw_range = value_range("gvw_klb", opts.get("gvw_klb", self.gvw_klb), True)
        speed_range = value_range("initial_speed", opts.get("initial_speed", self.initial_speed), False)
        if "gvw_klb" in opts:
            self.check_weight(opts["gvw_klb"], gvw_range)
        if "initial_speed" in opts:
            _check_speed_range(speed_range, opts["initial_speed"])
        gvw = _uniform(rng, gvw_range)
        v0 = _uniform(rng, speed_range)
        if self.randomisation is not None:
            return self._draw_randomised(rng, gvw, v0, opts)
        sigma = opts.get("soil_scatter", self.soil_scatter)
        _check_scatter(sigma)
        terrains = [_scatter(rng, t, float(sigma)) for t in self.terrains]
        if self.mixed:
            layout_rng = rng if self.layout_seed is None else np.random.default_rng(self.layout_seed)
            course = Course.random_mixed(layout_rng, terrains, self.course_length, self.segment_length)
        elif self.fixed_course is not None:
            starts = (0.0, *(end for _, end in self.fixed_course[:-1]))
            course = Course([Segment(x, end, terrains[k]) for x, (k, end) in zip(starts, self.fixed_course)])
        else:
            course = Course([Segment(0.0, self.course_length, terrains[0])])
        vehicle = replace(self.vehicle, gross_mass=config.klb_to_kg(gvw))
        grade = None
        if self.slope is not None:
            grade = _uniform(rng, self.slope)
            course = Course(course.segments, design_terrain=course.design_terrain,
                            slope=Slope(self.run_up, self.run_up + self.slope_length, grade))
        return EpisodeDraw(vehicle, course, v0, self.inflation_pressure, grade)

    def _draw_randomised(self, rng: np.random.Generator, gvw: float, v0: float, opts: Mapping[str, Any]
                         ) -> EpisodeDraw:
        """The rest of :meth:`draw` with a randomisation: soils, layout, grade (in that order of draws)."""
        rz = self.randomisation
        assert rz is not None
        if "soil_scatter" in opts:
            raise ParameterError(f"reset option soil_scatter = {opts['soil_scatter']!r}: expected none with a "
                                 f"randomisation ({rz.name!r} draws the soils whole)")
        soils = rz.draw_soils(rng)
        course = Course.random_mixed(rng, soils, self.course_length, rz.segment_length)
        grade = _uniform(rng, rz.grade)
        # The slope spans the soil memory and RANDOMISED_SLOPE_MARGIN beyond it at each end.
        slope = Slope(course.origin - RANDOMISED_SLOPE_MARGIN,
                      course.origin + course.n_cells * course.cell_size + RANDOMISED_SLOPE_MARGIN, grade)
        course = Course(course.segments, design_terrain=course.design_terrain, slope=slope)
        vehicle = replace(self.vehicle, gross_mass=config.klb_to_kg(gvw))
        return EpisodeDraw(vehicle, course, v0, self.inflation_pressure, grade)

    def start(self, draw: EpisodeDraw, storage: SimStorage, slot: int, settle: bool = True) -> Simulation:
        """Build and settle ``draw``'s simulation in slot ``slot`` of ``storage``, at its initial speed.

        ``settle=False`` only places it: the caller runs its ``settle_substeps`` on the slot and
        then calls ``finish_reset(draw.initial_speed)`` (:class:`~softsoil_env.physics.simulation.Simulation`).
        """
        sim = Simulation(draw.vehicle, draw.course, self.sim, inflation_pressure=draw.inflation_pressure,
                         storage=storage, slot=slot, tow=self.tow, settle=settle)
        if settle and draw.initial_speed != 0.0:
            sim.set_speed(draw.initial_speed)
        return sim


#: A generator's state, taken cheaply (``snapshot``) and made a generator again (``restore``).
GeneratorSnapshot = tuple[type[np.random.BitGenerator], Mapping[str, Any]]


def snapshot(rng: np.random.Generator) -> GeneratorSnapshot:
    """The state of ``rng``, from which :func:`restore` makes a generator that draws the same numbers
    (30x cheaper than a deep copy: an episode's start is recorded at every reset, for copies of the env)."""
    return type(rng.bit_generator), rng.bit_generator.state


def restore(snap: GeneratorSnapshot) -> np.random.Generator:
    """A new generator in the state :func:`snapshot` took."""
    bit_generator = snap[0]()
    bit_generator.state = snap[1]
    return np.random.Generator(bit_generator)


def _uniform(rng: np.random.Generator, lohi: tuple[float, float]) -> float:
    lo, hi = lohi
    return lo if lo == hi else float(rng.uniform(lo, hi))


def _scatter(rng: np.random.Generator, t: TerrainParams, sigma: float) -> TerrainParams:
    if sigma <= 0.0:
        return t
    f = np.clip(1.0 + sigma * rng.standard_normal(3), 0.5, 1.5)
    return replace(t, k_phi=t.k_phi * f[0], cohesion=t.cohesion * f[1],
                   friction_angle=min(t.friction_angle * f[2], math.radians(59.0)))


def _slope_range(slope_deg: Any, run_up: Any, slope_length: Any) -> tuple[float, float] | None:
    """The slope's grade range [rad] from ``slope_deg`` (a grade or a (low, high) range [deg]), checked."""
    if slope_deg is None:
        return None
    lo, hi = value_range("slope_deg", slope_deg, positive=False)
    s_lo, s_hi = SLOPE_DEG_RANGE
    if not (s_lo <= lo and hi <= s_hi):
        raise ParameterError(f"slope_deg = {slope_deg!r}: expected grades {s_lo:g}..{s_hi:g} deg")
    for name, val, low in (("run_up", run_up, -50.0), ("slope_length", slope_length, 1.0)):
        if not (isinstance(val, (int, float)) and not isinstance(val, bool) and math.isfinite(val)
                and low <= val <= 1e4):
            raise ParameterError(f"{name} = {val!r}: expected {low:g}..1e4 m")
    if run_up + slope_length <= 1.0:
        raise ParameterError(f"run_up = {run_up!r} m and slope_length = {slope_length!r} m: expected the crest "
                             "(run_up + slope_length) more than 1 m ahead of the start")
    return config.deg_to_rad(lo), config.deg_to_rad(hi)


def _tow(force_kn: Any, rate: Any, hitch_m: Any = (0.0, 0.0)) -> TowParams:
    """The towed load from the env's ``tow_force_kn`` [kN], ``tow_rate_kn_s_per_m`` [kN s/m] and
    ``tow_hitch_m`` (behind and below the hull's CG [m]), checked."""
    for name, val, (lo, hi), unit in (("tow_force_kn", force_kn, TOW_FORCE_KN_RANGE, "kN"),
                                      ("tow_rate_kn_s_per_m", rate, TOW_RATE_KN_RANGE, "kN s/m")):
        if not (isinstance(val, (int, float)) and not isinstance(val, bool) and lo <= val <= hi):
            raise ParameterError(f"{name} = {val!r}: expected {lo:g}..{hi:g} {unit} (a towed load resists the "
                                 "motion: it cannot be negative)")
    (b_lo, b_hi), (d_lo, d_hi) = TOW_HITCH_RANGE_M
    try:
        behind, below = hitch_m
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (behind, below)) \
            and b_lo <= behind <= b_hi and d_lo <= below <= d_hi
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ParameterError(f"tow_hitch_m = {hitch_m!r}: expected a (behind, below) pair of distances from the "
                             f"hull's CG with {b_lo:g} <= behind <= {b_hi:g} m and {d_lo:g} <= below <= {d_hi:g} m")
    return TowParams(force=config.kn_to_n(force_kn), rate=config.kn_to_n(rate), hitch_behind=float(behind),
                     hitch_below=float(below))


def check_torque_range(torque_range: Any) -> tuple[float, float]:
    """``torque_range`` as a pair of floats, checked: the torques [fraction of ``max_torque``] that
    actions -1 and 1 ask for, with -1 <= low < high <= 1.

    Raises:
        ParameterError: not such a pair (naming the value).
    """
    try:
        lo, hi = (float(v) for v in torque_range)
        ok = not any(isinstance(v, bool) for v in torque_range)
    except (TypeError, ValueError):
        lo = hi = math.nan
        ok = False
    if not (ok and math.isfinite(lo) and math.isfinite(hi) and -1.0 <= lo < hi <= 1.0):
        raise ParameterError(f"torque_range = {torque_range!r}: expected a (low, high) pair of torque fractions "
                             "with -1 <= low < high <= 1 (of max_torque; (0, 1) drives only)")
    return lo, hi


def torque_action_map(torque_range: tuple[float, float]) -> tuple[float, float]:
    """``(centre, half_width)`` of ``torque_range``: an action ``a`` in [-1, 1] asks for the torque
    ``(centre + half_width * a) * max_torque``; ``(0, 1)`` for the default ``(-1, 1)``, exactly."""
    lo, hi = torque_range
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def inflation_settings(control: Any, mode: Any, range_kpa: Any, rate: Any, fixed_kpa: Any) -> dict[str, Any]:
    """The inflation-control fields of a spec (``inflation_mode``, ``inflation_range`` [Pa],
    ``inflation_rate`` [Pa/s]) from an env's arguments, checked; ``fixed_kpa``: the starting pressure."""
    if not isinstance(control, bool):
        raise ParameterError(f"inflation_control = {control!r}: expected True or False")
    if mode not in INFLATION_MODES:
        raise ParameterError(f"inflation_mode = {mode!r}: expected one of {sorted(INFLATION_MODES)}")
    try:
        lo, hi = (float(v) for v in range_kpa)
    except (TypeError, ValueError):
        lo = hi = math.nan
    a_lo, a_hi = INFLATION_KPA_RANGE
    if not (math.isfinite(lo) and math.isfinite(hi) and a_lo <= lo < hi <= a_hi):
        raise ParameterError(f"inflation_range_kpa = {range_kpa!r}: expected a (min, max) pair of pressures with "
                             f"{a_lo:g} <= min < max <= {a_hi:g} kPa")
    r_lo, r_hi = CTIS_RATE_RANGE_KPA_S
    if not (isinstance(rate, (int, float)) and not isinstance(rate, bool) and r_lo <= rate <= r_hi):
        raise ParameterError(f"inflation_rate_kpa_s = {rate!r}: expected {r_lo:g}..{r_hi:g} kPa/s")
    if control and fixed_kpa is not None and not (lo <= fixed_kpa <= hi):
        raise ParameterError(f"inflation_kpa = {fixed_kpa!r}: expected the starting pressure inside "
                             f"inflation_range_kpa = {range_kpa!r}")
    return {"inflation_mode": mode if control else None,
            "inflation_range": (config.kpa_to_pa(lo), config.kpa_to_pa(hi)),
            "inflation_rate": config.kpa_to_pa(rate)}


#: :data:`CTIS_SPEED_LIMITS` in SI: a row of pressures [Pa] and a row of speeds [m/s].
CTIS_SPEED_TABLE = np.array([[config.kpa_to_pa(p) for p, _ in CTIS_SPEED_LIMITS],
                             [config.kmh_to_mps(v) for _, v in CTIS_SPEED_LIMITS]])


def allowed_speed(pressure: float) -> float:
    """The tire's allowed speed [m/s] at ``pressure`` [Pa] (:data:`CTIS_SPEED_TABLE`, linear between points)."""
    return float(np.interp(pressure, CTIS_SPEED_TABLE[0], CTIS_SPEED_TABLE[1]))


def inflation_target(action: Any, pressure_range: tuple[float, float]) -> Any:
    """The target pressure [Pa] of inflation action(s) in [-1, 1] (clipped): -1 the range's low end, 1 its high."""
    lo, hi = pressure_range
    return lo + 0.5 * (np.clip(action, -1.0, 1.0) + 1.0) * (hi - lo)


def make_spec(terrain: TerrainArg = "dry_sand", mixed_terrains: Sequence[TerrainArg] | None = None,
              segment_length: tuple[float, float] = (15.0, 40.0), course_length: float | None = None,
              gvw_klb: float | tuple[float, float] = 28.0, vehicle: str = "lav25",
              inflation_kpa: float | None = None, max_torque: float = 3000.0, action_mode: str = "per_wheel",
              control_hz: float = 20.0, physics_dt: float = 0.005, settle_time: float = 0.25,
              grade_deg: float = 0.0, time_limit: float = 40.0, soil_scatter: float = 0.05,
              initial_speed: float | tuple[float, float] = 0.0, slip_threshold: float = 0.2,
              slip_weight: float = 1.0, slip_penalty: str = "mean", energy_weight: float = 0.5,
              progress_weight: float = 1.0,
              stuck_time: float = 3.0, stuck_distance: float = 0.1, stuck_min_time: float = 20.0,
              stuck_depth: float = 0.9, pitch_limit_deg: float = 45.0, stuck_penalty: float = 0.0,
              model: str | Mapping[str, Any] | ModelParams | None = None,
              slope_deg: float | tuple[float, float] | None = None, run_up: float = 20.0,
              slope_length: float = 60.0, tow_force_kn: float = 0.0, tow_rate_kn_s_per_m: float = 0.0,
              tow_hitch_m: tuple[float, float] = (0.0, 0.0),
              layout_seed: int | None = None, inflation_control: bool = False,
              inflation_mode: str = "per_axle", inflation_range_kpa: tuple[float, float] = CTIS_RANGE_KPA,
              inflation_rate_kpa_s: float = CTIS_RATE_KPA_S,
              randomisation: str | Path | Randomisation | None = None,
              course: Sequence[tuple[TerrainArg, float]] | None = None,
              torque_range: tuple[float, float] = (-1.0, 1.0)) -> EpisodeSpec:
    """The checked :class:`EpisodeSpec` of the 8x8 env's keyword arguments (documented in
    :class:`~softsoil_env.envs.env.SoftSoilEnv`).

    ``randomisation`` (a preset name under ``configs/randomisation/``, e.g. ``"default"``, a YAML
    path or a :class:`~softsoil_env.params.Randomisation`): each episode draws its soils, segment
    layout, weight and grade from it (:meth:`EpisodeSpec.draw`); ``gvw_klb``, ``segment_length``
    and ``soil_scatter`` are then not used, and ``mixed_terrains``, ``layout_seed``, ``slope_deg``
    and a nonzero ``grade_deg`` are refused. The tires run at their default pressure (the drawn
    soils are not in their per-terrain table) unless ``inflation_kpa`` is given.

    ``terrain`` and each of ``mixed_terrains`` is a preset name, a ``.yaml`` path, a mapping with a
    preset file's keys or a :class:`~softsoil_env.params.TerrainParams`
    (:func:`~softsoil_env.config.terrain_params`). ``course`` (a sequence of ``(terrain,
    length_m)`` pairs, each terrain in any of those forms) lays out a fixed, ordered course from
    x = 0, the same every episode (the soils still scattered per episode by ``soil_scatter``, one
    draw per distinct terrain); it replaces ``terrain``, ``mixed_terrains``, ``layout_seed`` and
    ``segment_length`` (so that it works on every id) and is refused with a ``randomisation``.
    ``course_length`` defaults to the segments' total; a longer one extends the last segment to
    it, a shorter one is refused. The episode's goal is the course's end; past it the last
    segment's soil goes on for the soil memory's lead-out. Terrains of one name must have one
    set of parameters (``info["terrain_id"]`` indexes the names).

    Raises:
        ParameterError: a value outside its documented range, naming the value and the range.
    """
    if action_mode not in ACTION_MODES:
        raise ParameterError(f"action_mode = {action_mode!r}: expected one of {sorted(ACTION_MODES)}")
    fixed = None if course is None else _fixed_course(course)
    if fixed is not None and randomisation is not None:
        raise ParameterError(f"course with randomisation = {str(randomisation)!r}: expected one of the two (the "
                             "randomisation draws the soils and their layout; a course fixes them)")
    slope = _slope_range(slope_deg, run_up, slope_length)
    if course_length is None and fixed is not None:  # a fixed course ends after its last segment
        course_length = sum(fixed[1])
    elif course_length is None:  # a slope course ends at its crest
        course_length = 1000.0 if slope is None else float(run_up) + float(slope_length)
    tow = _tow(tow_force_kn, tow_rate_kn_s_per_m, tow_hitch_m)
    if layout_seed is not None and not (isinstance(layout_seed, (int, np.integer)) and not isinstance(layout_seed, bool)
                                        and 0 <= layout_seed < 2**63):
        raise ParameterError(f"layout_seed = {layout_seed!r}: expected None or an integer >= 0")
    check_inflation_kpa(inflation_kpa)
    t_range = check_torque_range(torque_range)
    infl = inflation_settings(inflation_control, inflation_mode, inflation_range_kpa, inflation_rate_kpa_s,
                              inflation_kpa)
    if layout_seed is not None and mixed_terrains is None:
        raise ParameterError(f"layout_seed = {layout_seed!r}: expected only with mixed_terrains (a uniform course "
                             "has one layout)")
    for name, val, lo in (("max_torque", max_torque, 0.0), ("control_hz", control_hz, 0.0),
                          ("time_limit", time_limit, 0.0), ("course_length", course_length, 0.0)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > lo):
            raise ParameterError(f"{name} = {val!r}: expected a finite value > {lo:g}")
    _check_scatter(soil_scatter, " (relative)")
    gvw_range = value_range("gvw_klb", gvw_klb, positive=True)
    speed_range = value_range("initial_speed", initial_speed, positive=False)
    _check_door(physics_dt, max_torque, speed_range, initial_speed, segment_length, mixed_terrains)
    fixed_course = None
    if fixed is not None:
        terrains, lengths, ids = fixed
        total = sum(lengths)
        if course_length < total - 1e-9:
            raise ParameterError(f"course_length = {course_length!r} m: expected at least the course's total, "
                                 f"{total:g} m (the sum of its segments' lengths; a longer course_length extends "
                                 "the last segment)")
        ends = [float(e) for e in np.cumsum(lengths)]
        ends[-1] = float(course_length)
        fixed_course = tuple(zip(ids, ends))
    elif mixed_terrains is not None:
        if len(mixed_terrains) < 1:
            raise ParameterError("mixed_terrains: expected at least one terrain name")
        terrains = tuple(config.terrain_params(t, f"mixed_terrains[{i}]") for i, t in enumerate(mixed_terrains))
    else:
        terrains = (config.terrain_params(terrain),)
    preset = config.load_vehicle(vehicle)  # its own weight: the mass range to check against
    _check_weight(gvw_klb, gvw_range, preset.gross_weight_klb, vehicle)
    g_lo, g_hi = GRADE_DEG_RANGE
    if not (isinstance(grade_deg, (int, float)) and g_lo <= grade_deg <= g_hi):
        raise ParameterError(f"grade_deg = {grade_deg!r}: expected {g_lo:g}..{g_hi:g} deg")
    if slope is not None and grade_deg != 0.0:
        raise ParameterError(f"grade_deg = {grade_deg!r} with slope_deg = {slope_deg!r}: expected one of the two (a "
                             "slope on a graded course is not modelled: its gravity assumes a level base)")
    c_lo, c_hi = CONTROL_HZ_RANGE
    if not (isinstance(control_hz, (int, float)) and c_lo <= control_hz <= c_hi):
        raise ParameterError(f"control_hz = {control_hz!r}: expected {c_lo:g}..{c_hi:g} Hz")
    try:
        sim = SimulationParams(physics_dt=physics_dt, control_dt=config.hz_to_period(control_hz),
                               settle_time=settle_time, grade=config.deg_to_rad(grade_deg),
                               model=model_params(model))
    except ParameterError as err:
        if err.field == "control_dt":
            raise ParameterError(f"control_hz = {control_hz!r} with physics_dt = {physics_dt!r} s: expected a "
                                 f"control period of a whole number of physics steps, 1e-5..10 s ({err})",
                                 field="control_hz") from None
        raise
    reward = RewardParams(progress_weight=progress_weight, slip_threshold=slip_threshold,
                          slip_weight=slip_weight, slip_penalty=slip_penalty, energy_weight=energy_weight,
                          stuck_time=stuck_time, stuck_distance=stuck_distance,
                          stuck_min_time=stuck_min_time, stuck_depth=stuck_depth,
                          pitch_limit=config.deg_to_rad(pitch_limit_deg), stuck_penalty=stuck_penalty)
    spec = EpisodeSpec(
        terrains=terrains, mixed=mixed_terrains is not None and fixed is None, segment_length=segment_length,
        course_length=float(course_length), vehicle=preset, vehicle_name=vehicle,
        reference_weight_klb=preset.gross_weight_klb, gvw_klb=gvw_range, initial_speed=speed_range,
        soil_scatter=float(soil_scatter),
        inflation_pressure=None if inflation_kpa is None else config.kpa_to_pa(inflation_kpa),
        sim=sim, reward=reward, action_mode=action_mode, max_torque=float(max_torque),
        time_limit=float(time_limit), slope=slope, run_up=float(run_up) if slope else 0.0,
        slope_length=float(slope_length) if slope else 0.0, tow=tow,
        layout_seed=None if layout_seed is None or fixed is not None else int(layout_seed),
        fixed_course=fixed_course, torque_range=t_range, **infl)
    if slope is not None and spec.run_up + spec.slope_length > spec.course_length + 1e-9:
        raise ParameterError(f"course_length = {course_length!r} m: expected at least run_up + slope_length = "
                             f"{spec.run_up + spec.slope_length:g} m (the crest on the course)"
                             + (" (the course's segments set it; give a course_length)" if fixed else ""))
    if randomisation is not None:
        rz = _randomisation(randomisation, mixed_terrains, layout_seed, slope_deg, grade_deg)
        _check_weight(rz.gvw_klb, rz.gvw_klb, preset.gross_weight_klb, vehicle)
        gvw_range = rz.gvw_klb
        spec = replace(spec, randomisation=rz, gvw_klb=rz.gvw_klb, mixed=True, segment_length=rz.segment_length)
    if spec.inflation_mode is not None and spec.inflation_pressure is None:  # the starting pressure in range
        tire = preset.tire
        p0 = tire.inflation_pressure if spec.randomisation is not None else tire.inflation_for(terrains[0].name)
        lo, hi = spec.inflation_range
        if not lo <= p0 <= hi:
            raise ParameterError(f"inflation_range_kpa = {inflation_range_kpa!r}: expected it to hold the tire's "
                                 f"starting pressure, {config.pa_to_kpa(p0):g} kPa on {terrains[0].name!r} (or give "
                                 "inflation_kpa inside it)")
    # The template vehicle at the range's low weight (as gvw_klb), so that no episode uses the preset's mass.
    return replace(spec, vehicle=replace(preset, gross_mass=config.klb_to_kg(gvw_range[0])))


def _fixed_course(course: Any) -> tuple[tuple[TerrainParams, ...], list[float], list[int]]:
    """``make_spec(course=...)`` checked: its distinct terrains (in order of first appearance), each
    segment's length [m] and each segment's terrain (an index into the first)."""
    expected = "expected a sequence of (terrain, length in m) pairs, e.g. [('dry_sand', 200), ('lean_clay', 300)]"
    if isinstance(course, (str, bytes, Mapping)) or not isinstance(course, Sequence) or len(course) < 1:
        raise ParameterError(f"course = {course!r}: {expected}")
    terrains: list[TerrainParams] = []
    lengths: list[float] = []
    ids: list[int] = []
    for i, item in enumerate(course):
        if isinstance(item, (str, bytes)) or not isinstance(item, Sequence) or len(item) != 2:
            raise ParameterError(f"course[{i}] = {item!r}: {expected}")
        t, length = item
        if not (isinstance(length, (int, float, np.integer, np.floating)) and not isinstance(length, bool)
                and math.isfinite(length) and length > 0.0):
            raise ParameterError(f"course[{i}] length = {length!r}: expected a finite length > 0 m")
        ter = config.terrain_params(t, f"course[{i}] terrain")
        k = next((j for j, u in enumerate(terrains) if u.name == ter.name), len(terrains))
        if k == len(terrains):
            terrains.append(ter)
        elif terrains[k] != ter:
            raise ParameterError(f"course[{i}] terrain {ter.name!r}: its parameters differ from an earlier "
                                 f"segment's of the same name; expected one set of parameters per name (rename it)")
        lengths.append(float(length))
        ids.append(k)
    return tuple(terrains), lengths, ids


def _randomisation(randomisation: Any, mixed_terrains: Any, layout_seed: Any, slope_deg: Any,
                   grade_deg: Any) -> Randomisation:
    """The randomisation of ``make_spec(randomisation=...)``, loaded and checked against the other arguments."""
    if not isinstance(randomisation, (str, Path, Randomisation)):
        raise ParameterError(f"randomisation = {randomisation!r}: expected None, a preset name "
                             f"{config.list_presets('randomisation')}, a .yaml path or a Randomisation")
    for name, val, unset in (("mixed_terrains", mixed_terrains, None), ("layout_seed", layout_seed, None),
                             ("slope_deg", slope_deg, None), ("grade_deg", grade_deg, 0.0)):
        if val != unset:
            raise ParameterError(f"{name} = {val!r} with randomisation = {str(randomisation)!r}: expected "
                                 f"{unset!r} (the randomisation draws the soils, their layout and the grade)")
    rz = config.load_randomisation(randomisation)
    lo, hi = (config.rad_to_deg(g) for g in rz.grade)
    g_lo, g_hi = SLOPE_DEG_RANGE
    if not (g_lo - 1e-9 <= lo and hi <= g_hi + 1e-9):
        raise ParameterError(f"randomisation {rz.name!r}: grade_deg = [{lo:g}, {hi:g}]: expected grades "
                             f"{g_lo:g}..{g_hi:g} deg")
    return rz
