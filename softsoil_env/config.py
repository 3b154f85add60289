"""YAML presets -> frozen parameter dataclasses.

Presets live in the repository's top-level ``configs/`` folder, which is installed as
the package ``softsoil_env.configs``, so an installed (non-editable) package finds
them too. Keys carry their unit (``_kpa``, ``_deg``, ``_kn``, ``_klb``, ``_m``...)
and are converted to SI here; an unknown key or a non-physical value raises
:class:`~softsoil_env.params.ParameterError` naming the key and the value.
"""

from __future__ import annotations

import copy
import functools
import math
import re
from collections.abc import Callable, Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .params import (
    LB,
    SOIL_FIELDS,
    Distribution,
    PaperScenario,
    ParameterError,
    Randomisation,
    TerrainParams,
    TireParams,
    VehicleParams,
    is_number,
)

KPA = 1e3
KN = 1e3
KLB = 1000.0 * LB
"""One kilopound mass [kg]."""
KMH = 1.0 / 3.6
"""One km/h [m/s]."""


def _identity(x: Any) -> Any:
    return x


def _scale(f: float) -> Callable[[Any], float]:
    def conv(x: Any) -> float:
        if not is_number(x):  # a string, a boolean, None or a container is not a number, whatever it spells
            raise ParameterError(f"value {x!r}: expected a number")
        return float(x) * f
    return conv


def _deg(x: Any) -> float:
    return math.radians(_scale(1.0)(x))


def preset_dir(kind: str) -> Path:
    """Folder of the shipped presets of one kind (``terrains``, ``tires``, ...)."""
    return Path(str(resources.files("softsoil_env.configs") / kind))


def list_presets(kind: str) -> list[str]:
    """Names of the shipped presets of one kind, sorted."""
    d = preset_dir(kind)
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def shipped_file(kind_and_name: str) -> Path:
    """The file of a shipped config given as ``KIND/NAME`` (``zoo/ppo``, ``agents/ppo_dry_sand``).

    Raises:
        ParameterError: not of that form, or no such shipped file; the message lists what there is.
    """
    kind, sep, name = str(kind_and_name).partition("/")
    families = sorted(p.name for p in preset_dir(".").iterdir() if p.is_dir() and not p.name.startswith("_"))
    if not sep or kind not in families or not name:
        raise ParameterError(f"shipped config {kind_and_name!r}: expected KIND/NAME with KIND one of {families}")
    path = preset_dir(kind) / f"{name}.yaml"
    if not path.is_file():
        raise ParameterError(f"shipped config {kind_and_name!r}: no such file; {kind}/ holds {list_presets(kind)}")
    return path


def preset_path(kind: str, name_or_path: str | Path) -> Path:
    """The file a preset name (under ``configs/<kind>/``) or a ``.yaml`` path stands for."""
    p = Path(name_or_path)
    return p if p.suffix in (".yaml", ".yml") else preset_dir(kind) / f"{name_or_path}.yaml"


def load_yaml(kind: str, name_or_path: str | Path) -> dict[str, Any]:
    """Read a preset by name (shipped under ``configs/<kind>/``) or by file path.

    The file is read with :class:`UniqueKeyLoader` (PyYAML's safe loader, refusing a key
    given twice in one mapping).

    Raises:
        ParameterError: the name is unknown (the shipped names are listed), the file is
            not valid YAML or repeats a key (the file and the line named), or it is not a
            YAML mapping.
    """
    p = preset_path(kind, name_or_path)
    if not p.is_file():
        what = kind[:-1] if kind.endswith("s") else kind  # "terrains" -> "terrain"; "randomisation" as it is
        raise ParameterError(f"unknown {what} {str(name_or_path)!r}: expected one of "
                             f"{list_presets(kind)} or a path to a .yaml file")
    st = p.stat()
    data = copy.deepcopy(_parse_yaml(str(p.resolve()), st.st_mtime_ns, st.st_size))
    if not isinstance(data, dict):
        raise ParameterError(f"{p}: expected a YAML mapping, got {type(data).__name__}")
    return data


@functools.lru_cache(maxsize=256)
def _parse_yaml(path: str, mtime_ns: int, size: int) -> Any:
    """Parsed YAML of a file, cached by path and modification stamp (environments load
    their presets at every reset; parsing is the slow part).

    Raises:
        ParameterError: not valid YAML, or a key repeated in a mapping: the file and the line named.
    """
    del mtime_ns, size  # part of the cache key only
    with open(path, encoding="utf-8") as fh:
        try:
            return yaml.load(fh, Loader=UniqueKeyLoader)
        except yaml.YAMLError as err:
            raise ParameterError(f"{path}: {UniqueKeyLoader.describe(err)}") from None


_SafeLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A key given twice in one YAML mapping (raised by :class:`UniqueKeyLoader`)."""


class UniqueKeyLoader(_SafeLoader):
    """PyYAML's safe loader (the C one when available) that refuses a key given twice in one mapping.

    PyYAML keeps the last of duplicate keys without a word; a preset or config whose
    value silently differs from the one read first is refused instead. Keys merged in
    with ``<<`` may still be overridden by the mapping's own keys (YAML's merge rule).
    Use it as ``yaml.load(stream, Loader=UniqueKeyLoader)``.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: the base class reports it
                    continue
                if first is not None:
                    raise DuplicateKeyError(
                        f"while constructing a mapping (key {key!r} first given on line {first.line + 1})",
                        node.start_mark, f"found key {key!r} given twice", key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)

    @staticmethod
    def describe(err: yaml.YAMLError) -> str:
        """One line for a PyYAML error: ``line L, column C: what`` (the line of the problem, 1-based)."""
        mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
        problem = getattr(err, "problem", None)
        context = getattr(err, "context", None)
        what = "; ".join(str(x) for x in (problem, context) if x) or " ".join(str(err).split())
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "unknown line"
        return f"not valid YAML at {where}: {what}"


# YAML 1.1 (PyYAML) reads a float written without a dot or without the exponent's sign (1e5, 1.0e3) as a
# string; YAML 1.2 and every other reader take it as the number it is, and so does every file read here.
UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def convert(data: Mapping[str, Any], spec: Mapping[str, tuple[str, Callable[[Any], Any]]],
            owner: str, required: tuple[str, ...] = ()) -> dict[str, Any]:
    """Map YAML keys to dataclass fields through unit converters; reject unknown keys."""
    unknown = sorted(set(data) - set(spec))
    if unknown:
        k = unknown[0]
        raise ParameterError(f"{owner}: unknown key {k!r} (value {data[k]!r}); expected one of {sorted(spec)}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ParameterError(f"{owner}: missing key(s) {missing}")
    out: dict[str, Any] = {}
    for key, value in data.items():
        fld, conv = spec[key]
        try:
            out[fld] = conv(value)
        except ParameterError as err:
            raise ParameterError(f"{owner}.{key}: {err}") from None
    return out


_TERRAIN_SPEC: dict[str, tuple[str, Callable[[Any], Any]]] = {
    "name": ("name", str),
    "description": ("description", str),
    "n": ("n", _scale(1.0)),
    "k_c_kn": ("k_c", _scale(KN)),
    "k_phi_kn": ("k_phi", _scale(KN)),
    "cohesion_kpa": ("cohesion", _scale(KPA)),
    "friction_angle_deg": ("friction_angle", _deg),
    "shear_modulus_m": ("shear_modulus", _scale(1.0)),
    "k_0_kn": ("k_0", _scale(KN)),
    "A_u_kn": ("A_u", _scale(KN)),
    "unit_weight_kn_per_m3": ("unit_weight", _scale(KN)),
    "slip_sinkage": ("slip_sinkage", _scale(1.0)),
    "reload_loss": ("reload_loss", _scale(1.0)),
}


def build(cls: Callable[..., Any], kw: Mapping[str, Any], data: Mapping[str, Any],
          spec: Mapping[str, tuple[str, Callable[[Any], Any]]], owner: str) -> Any:
    """``cls(**kw)``, a range error restated with the key and the value as written in ``data``.

    The dataclass checks its fields in SI units; a user who wrote ``k_phi_kn: -3`` in a
    file is told ``k_phi_kn = -3`` and the file (``owner``), with the SI check after it.
    """
    try:
        return cls(**kw)
    except ParameterError as err:
        keys = [k for k, (fld, _) in spec.items() if fld == err.field and k in data]
        if not keys:
            raise
        raise ParameterError(f"{owner}: {keys[0]} = {data[keys[0]]!r} is out of range ({err}; "
                             "the check is in SI units)", field=err.field) from None


def terrain_from_dict(data: Mapping[str, Any], owner: str = "terrain") -> TerrainParams:
    """Build :class:`TerrainParams` from a YAML-style mapping (units in key names)."""
    kw = convert(data, _TERRAIN_SPEC, owner, required=tuple(k for k in _TERRAIN_SPEC if k != "description"))
    return build(TerrainParams, kw, data, _TERRAIN_SPEC, owner)


def load_terrain(name_or_path: str | Path, **overrides: Any) -> TerrainParams:
    """Load a terrain preset (``dry_sand``, ``lean_clay``, ... or a YAML path).

    Args:
        name_or_path: Preset name or path.
        **overrides: YAML-style keys (:data:`TERRAIN_KEYS`) that replace the file's, e.g.
            ``load_terrain("dry_sand", friction_angle_deg=30, name="dry_sand_30")``.

    Raises:
        ParameterError: an unknown name or file, an unknown or missing key, a non-physical value.
    """
    data = {**load_yaml("terrains", name_or_path), **overrides}
    return terrain_from_dict(data, owner=f"terrain {str(name_or_path)!r} ({preset_path('terrains', name_or_path)})")


def terrain_params(terrain: str | Path | Mapping[str, Any] | TerrainParams, owner: str = "terrain"
                   ) -> TerrainParams:
    """The terrain an env argument stands for: a preset name (:func:`list_presets` ``("terrains")``), a
    ``.yaml`` path, a mapping with a preset file's keys (:data:`TERRAIN_KEYS`, units in the key
    names; every key but ``description`` required) or a :class:`~softsoil_env.params.TerrainParams`
    as it is.

    Raises:
        ParameterError: another type, an unknown preset or file, an unknown key (named with the
            allowed ones), a missing key or a non-physical value; ``owner`` names the argument.
    """
    if isinstance(terrain, TerrainParams):
        return terrain
    if isinstance(terrain, Mapping):
        bad = sorted(str(k) for k in terrain if not isinstance(k, str))
        if bad:
            raise ParameterError(f"{owner}: key(s) {bad}: expected string keys, one of {sorted(_TERRAIN_SPEC)}")
        return terrain_from_dict(terrain, owner=f"{owner} (a mapping)")
    if isinstance(terrain, (str, Path)):
        return load_terrain(terrain)
    raise ParameterError(f"{owner} = {terrain!r}: expected a preset name {list_presets('terrains')}, a path to a "
                         ".yaml file, a mapping of a preset's keys or a TerrainParams")


#: Every key of a terrain preset (and of a terrain given as a mapping): its unit (as written
#: in the file; converted to SI on loading) and its meaning. All are required but ``description``.
TERRAIN_KEYS: dict[str, tuple[str, str]] = {
    "name": ("", "the terrain's name (env.unwrapped.terrain_names; the tire's per-terrain pressure)"),
    "description": ("", "free text (optional)"),
    "n": ("-", "sinkage exponent (Bekker)"),
    "k_c_kn": ("kN/m^(n+1)", "cohesive modulus of deformation (Bekker)"),
    "k_phi_kn": ("kN/m^(n+2)", "frictional modulus of deformation (Bekker)"),
    "cohesion_kpa": ("kPa", "cohesion c (Mohr-Coulomb)"),
    "friction_angle_deg": ("deg", "angle of internal shearing resistance phi"),
    "shear_modulus_m": ("m", "shear deformation modulus K (Janosi-Hanamoto)"),
    "k_0_kn": ("kN/m^3", "unloading stiffness at zero sinkage (Wong: k_u = k_0 + A_u z_u)"),
    "A_u_kn": ("kN/m^4", "growth of the unloading stiffness with sinkage (Wong)"),
    "unit_weight_kn_per_m3": ("kN/m^3", "bulk unit weight gamma (bulldozing)"),
    "slip_sinkage": ("-", "slip-sinkage coefficient kappa: depth dug out per metre slipped"),
    "reload_loss": ("-", "share of the elastic rebound lost per reloading pass"),
}

#: The kinds of shipped presets, each a folder of ``configs/``.
PRESET_KINDS = ("terrains", "tires", "vehicles", "scenarios", "randomisation")


def describe_presets(kind: str = "terrains") -> dict[str, dict[str, Any]]:
    """The shipped presets of one kind (:data:`PRESET_KINDS`), each as its file gives it: name ->
    {key: value} in the file's units (the key names carry them; :data:`TERRAIN_KEYS` lists the
    terrains'). ``python -m softsoil_env.presets`` prints them.

    Raises:
        ParameterError: an unknown kind.
    """
    if kind not in PRESET_KINDS:
        raise ParameterError(f"preset kind {kind!r}: expected one of {list(PRESET_KINDS)}")
    return {name: load_yaml(kind, name) for name in list_presets(kind)}


def _pressure_map(x: Any) -> tuple[tuple[str, float], ...]:
    if not isinstance(x, Mapping):
        raise ParameterError(f"value {x!r}: expected a mapping terrain -> kPa")
    return tuple(sorted((str(k), _scale(KPA)(v)) for k, v in x.items()))


_TIRE_SPEC: dict[str, tuple[str, Callable[[Any], Any]]] = {
    "name": ("name", str),
    "radius_m": ("radius", _scale(1.0)),
    "width_m": ("width", _scale(1.0)),
    "inflation_kpa": ("inflation_pressure", _scale(KPA)),
    "inflation_by_terrain_kpa": ("inflation_by_terrain", _pressure_map),
    "carcass_pressure_kpa": ("carcass_pressure", _scale(KPA)),
    "carcass_stiffness_kpa_per_m": ("carcass_stiffness", _scale(KPA)),
    "rolling_resistance_coefficient": ("rolling_resistance_coefficient", _scale(1.0)),
    "radial_damping_kns_per_m": ("radial_damping", _scale(KN)),
    "radial_damping_load_kn": ("radial_damping_load", _scale(KN)),
    "section_height_m": ("section_height", _scale(1.0)),
    "rim_stop_deflection_m": ("rim_stop_deflection", _scale(1.0)),
    "rim_stop_stiffness_kpa_per_m": ("rim_stop_stiffness", _scale(KPA)),
    "hysteresis_deflection_share": ("hysteresis_deflection_share", _scale(1.0)),
    "hysteresis_reference_load_kn": ("hysteresis_reference_load", _scale(KN)),
    "hysteresis_reference_inflation_kpa": ("hysteresis_reference_inflation", _scale(KPA)),
}


def tire_from_dict(data: Mapping[str, Any], owner: str = "tire") -> TireParams:
    """Build :class:`TireParams` from a YAML-style mapping."""
    kw = convert(data, _TIRE_SPEC, owner, required=("radius_m", "width_m", "inflation_kpa"))
    return build(TireParams, kw, data, _TIRE_SPEC, owner)


def load_tire(name_or_path: str | Path = "lav_11.00-16", **overrides: Any) -> TireParams:
    """Load a tire preset (default the LAV's 11.00-16)."""
    data = {**load_yaml("tires", name_or_path), **overrides}
    return tire_from_dict(data, owner=f"tire {str(name_or_path)!r} ({preset_path('tires', name_or_path)})")


_VEHICLE_SPEC: dict[str, tuple[str, Callable[[Any], Any]]] = {
    "name": ("name", str),
    "gvw_klb": ("gross_mass", _scale(KLB)),
    "mass_kg": ("gross_mass", _scale(1.0)),
    "axle_stations_m": ("axle_stations", lambda x: tuple(_scale(1.0)(v) for v in x)),
    "cg_station_m": ("cg_station", _scale(1.0)),
    "cg_height_m": ("cg_height", _scale(1.0)),
    "pitch_radius_of_gyration_m": ("pitch_radius_of_gyration", _scale(1.0)),
    "wheel_mass_kg": ("wheel_mass", _scale(1.0)),
    "wheel_spin_inertia_kgm2": ("wheel_spin_inertia", _scale(1.0)),
    "suspension_stiffness_kn_per_m": ("suspension_stiffness", _scale(KN)),
    "suspension_damping_kns_per_m": ("suspension_damping", _scale(KN)),
    "suspension_travel_m": ("suspension_travel", _scale(1.0)),
    "spring_length_m": ("spring_length", _scale(1.0)),
    "engine_power_kw": ("engine_power", _scale(1e3)),
    "hull_length_m": ("hull_length", _scale(1.0)),
    "hull_height_m": ("hull_height", _scale(1.0)),
    "ground_clearance_m": ("ground_clearance", _scale(1.0)),
    "belly_width_m": ("belly_width", _scale(1.0)),
    "belly_front_overhang_m": ("belly_front_overhang", _scale(1.0)),
    "belly_rear_overhang_m": ("belly_rear_overhang", _scale(1.0)),
    "belly_damping_kns_per_m3": ("belly_damping", _scale(KN)),
    "top_speed_kmh": ("top_speed", _scale(KMH)),
    "drag_area_m2": ("drag_area", _scale(1.0)),
    "tire": ("tire", _identity),
}


def load_vehicle(name_or_path: str | Path = "lav25", gvw_klb: float | None = None, mass_kg: float | None = None,
                 tire: TireParams | None = None, **overrides: Any) -> VehicleParams:
    """Load a vehicle preset, optionally at another gross weight.

    Args:
        name_or_path: Preset name or YAML path.
        gvw_klb: Gross vehicle weight [klb] (the paper's 24, 28, 32), replacing the file's.
        mass_kg: Gross vehicle mass [kg]; exclusive with ``gvw_klb``.
        tire: Tire to fit instead of the file's ``tire`` preset.
        **overrides: YAML-style keys replacing the file's.

    Raises:
        ParameterError: unknown keys, both or non-positive weights, non-physical values.
    """
    data = {**load_yaml("vehicles", name_or_path), **overrides}
    owner = f"vehicle {str(name_or_path)!r}"
    if gvw_klb is not None and mass_kg is not None:
        raise ParameterError(f"{owner}: give gvw_klb ({gvw_klb!r}) or mass_kg ({mass_kg!r}), not both")
    for key, val in (("gvw_klb", gvw_klb), ("mass_kg", mass_kg)):
        if val is not None:
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ParameterError(f"{owner}: {key} = {val!r}: expected a finite weight > 0")
            data.pop("gvw_klb", None)
            data.pop("mass_kg", None)
            data[key] = val
    if "gvw_klb" in data and "mass_kg" in data:
        raise ParameterError(f"{owner}: both gvw_klb and mass_kg given; expected one")
    kw = convert(data, _VEHICLE_SPEC, owner, required=("tire",))
    if "gross_mass" not in kw:
        raise ParameterError(f"{owner}: missing gvw_klb or mass_kg")
    kw["tire"] = tire if tire is not None else load_tire(kw["tire"])
    return build(VehicleParams, kw, data, _VEHICLE_SPEC, owner)


def load_scenario(name_or_path: str | Path = "paper_stepped") -> PaperScenario:
    """Load the stepped-torque scenario (the paper's experiment) from YAML."""
    data = load_yaml("scenarios", name_or_path)
    owner = f"scenario {str(name_or_path)!r}"

    def floats(x: Any) -> tuple[float, ...]:
        if not isinstance(x, (list, tuple)):
            raise ParameterError(f"value {x!r}: expected a list of numbers")
        return tuple(_scale(1.0)(v) for v in x)

    def slopes(x: Any) -> dict[str, float]:
        if not isinstance(x, Mapping):
            raise ParameterError(f"value {x!r}: expected a mapping terrain -> degrees")
        return {str(k): _deg(v) for k, v in x.items()}

    spec: dict[str, tuple[str, Callable[[Any], Any]]] = {
        "name": ("name", str),
        "duration_s": ("duration", _scale(1.0)),
        "settle_s": ("settle_time", _scale(1.0)),
        "negligible_until_s": ("negligible_until", _scale(1.0)),
        "negligible_fraction": ("negligible_fraction", _scale(1.0)),
        "step_times_s": ("step_times", floats),
        "step_fractions": ("step_fractions", floats),
        "road_rolling_coefficient": ("road_rolling_coefficient", _scale(1.0)),
        "road_rolling_radius_m": ("road_rolling_radius", _scale(1.0)),
        "slope_by_terrain_deg": ("slope_by_terrain", slopes),
        "default_slope_deg": ("default_slope", _deg),
        "steady_window_s": ("steady_window", floats),
        "terrains": ("terrains", lambda x: tuple(str(v) for v in x)),
        "gvw_klb": ("gvw_klb", floats),
    }
    kw = convert(data, spec, owner)
    kw.pop("name", None)
    return PaperScenario(**kw)


#: A randomisation file's soil keys: the terrain presets' keys (units in the names), one per :data:`SOIL_FIELDS`.
_RANDOM_SOIL_KEYS = {key: conv for key, (fld, conv) in _TERRAIN_SPEC.items() if fld in SOIL_FIELDS}
#: Its other keys, ``[low, high]`` ranges in the unit of the key's name.
_RANDOM_RANGE_KEYS = ("gvw_klb", "grade_deg", "segment_length_m", "soils_per_course")
_DIST_KEYS = ("dist", "low", "high")


def _pair(key: str, value: Any, owner: str) -> tuple[Any, Any]:
    if not (isinstance(value, (list, tuple)) and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise ParameterError(f"{owner}: {key} = {value!r}: expected a [low, high] pair of numbers")
    return value[0], value[1]


def randomisation_from_dict(data: Mapping[str, Any], owner: str = "randomisation") -> Randomisation:
    """Build a :class:`~softsoil_env.params.Randomisation` from a YAML-style mapping.

    Each soil key of the terrain presets (``n``, ``k_c_kn``, ``k_phi_kn``, ``cohesion_kpa``,
    ``friction_angle_deg``, ``shear_modulus_m``, ``k_0_kn``, ``A_u_kn``,
    ``unit_weight_kn_per_m3``, ``slip_sinkage``, ``reload_loss``) maps to ``{dist: uniform |
    log_uniform, low: L, high: H}`` in the key's unit; ``gvw_klb``, ``grade_deg``,
    ``segment_length_m`` and ``soils_per_course`` are ``[low, high]`` ranges. Every key is required.

    Raises:
        ParameterError: an unknown or missing key, a bad distribution name, ``low >= high``,
            or a range outside the terrain's, the key and the value named.
    """
    allowed = ("name", "description", *_RANDOM_SOIL_KEYS, *_RANDOM_RANGE_KEYS)
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        k = unknown[0]
        raise ParameterError(f"{owner}: unknown key {k!r} (value {data[k]!r}); expected one of {sorted(allowed)}")
    missing = [k for k in (*_RANDOM_SOIL_KEYS, *_RANDOM_RANGE_KEYS) if k not in data]
    if missing:
        raise ParameterError(f"{owner}: missing key(s) {missing}")
    soil: list[tuple[str, Distribution]] = []
    for key, conv in _RANDOM_SOIL_KEYS.items():
        spec = data[key]
        if not isinstance(spec, Mapping):
            raise ParameterError(f"{owner}: {key} = {spec!r}: expected a mapping {{dist: uniform | log_uniform, "
                                 "low: L, high: H}")
        bad = sorted(set(spec) - set(_DIST_KEYS))
        if bad:
            raise ParameterError(f"{owner}: {key}: unknown key {bad[0]!r} (value {spec[bad[0]]!r}); expected "
                                 f"{list(_DIST_KEYS)}")
        lost = [k for k in _DIST_KEYS if k not in spec]
        if lost:
            raise ParameterError(f"{owner}: {key} = {dict(spec)!r}: missing key(s) {lost}")
        ends = {}
        for end in ("low", "high"):
            ends[end] = float(spec[end]) if is_number(spec[end]) else math.nan
            if not math.isfinite(ends[end]):
                raise ParameterError(f"{owner}: {key}.{end} = {spec[end]!r}: expected a finite number")
        if not ends["low"] < ends["high"]:  # in the file's unit, before conversion rounds
            raise ParameterError(f"{owner}: {key} = {dict(spec)!r}: low = {spec['low']!r} >= high = "
                                 f"{spec['high']!r}: expected low < high")
        try:
            d = Distribution(spec["dist"], conv(ends["low"]), conv(ends["high"]))
        except ParameterError as err:
            raise ParameterError(f"{owner}: {key} = {dict(spec)!r}: {err}") from None
        soil.append((_TERRAIN_SPEC[key][0], d))
    gvw = tuple(float(v) for v in _pair("gvw_klb", data["gvw_klb"], owner))
    grade = tuple(_deg(v) for v in _pair("grade_deg", data["grade_deg"], owner))
    seg = tuple(float(v) for v in _pair("segment_length_m", data["segment_length_m"], owner))
    soils = _pair("soils_per_course", data["soils_per_course"], owner)
    if not all(isinstance(v, int) for v in soils):
        raise ParameterError(f"{owner}: soils_per_course = {data['soils_per_course']!r}: expected two integers")
    try:
        return Randomisation(soil=tuple(soil), gvw_klb=(gvw[0], gvw[1]), grade=(grade[0], grade[1]),
                             segment_length=(seg[0], seg[1]), soils=(int(soils[0]), int(soils[1])),
                             name=str(data.get("name", "randomisation")))
    except ParameterError as err:
        keys = {"gvw_klb": "gvw_klb", "grade": "grade_deg", "segment_length": "segment_length_m",
                "soils": "soils_per_course"}
        key = keys.get(err.field or "") or next((k for k, (f, _) in _TERRAIN_SPEC.items() if f == err.field), "")
        if key not in data:
            raise ParameterError(f"{owner}: {err}") from None
        raise ParameterError(f"{owner}: {key} = {data[key]!r} is out of range ({err}; the check is in SI units)",
                             field=err.field) from None


def load_randomisation(name_or_path: str | Path | Randomisation = "default") -> Randomisation:
    """Load a randomisation (``configs/randomisation/<name>.yaml``, e.g. ``default``, or a YAML path);
    a :class:`~softsoil_env.params.Randomisation` is returned as it is."""
    if isinstance(name_or_path, Randomisation):
        return name_or_path
    data = load_yaml("randomisation", name_or_path)
    owner = f"randomisation {str(name_or_path)!r} ({preset_path('randomisation', name_or_path)})"
    return randomisation_from_dict(data, owner=owner)


def parse_key_values(items: Iterable[str], what: str) -> dict[str, Any]:
    """``["course_length=800", "gvw_klb=[24, 32]"]`` -> ``{"course_length": 800, "gvw_klb": [24, 32]}``.

    The one parser of ``KEY=VALUE`` arguments (``--env-kwargs``, a baseline's
    ``name:key=value,...``). Each value is read as YAML with :class:`UniqueKeyLoader`
    (numbers, booleans, lists, mappings, strings; ``1e6`` and ``1.0e3`` are numbers); one that is
    not YAML stays the string as written, and an empty value is the empty string. Keys are
    stripped of surrounding blanks.

    Args:
        items: The arguments, one ``KEY=VALUE`` each.
        what: How they were given, for messages (``--env-kwargs``); each message reads
            ``{what} {item!r}: ...``.

    Raises:
        ParameterError: an item without ``=`` or with an empty key, a key given twice, or a
            key given twice inside a value (``x={a: 1, a: 2}``): the item named.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParameterError(f"{what} {item!r}: expected KEY=VALUE")
        if key in out:
            raise ParameterError(f"{what} {key!r} given twice")
        try:
            value = yaml.load(raw, Loader=UniqueKeyLoader) if raw.strip() else ""
        except DuplicateKeyError as err:
            raise ParameterError(f"{what} {item!r}: {UniqueKeyLoader.describe(err)}") from None
        except yaml.YAMLError:
            value = raw
        out[key] = value
    return out


# --------------------------------------------------------------------------- unit conversions
# The named conversions between the units people write (file keys and command-line
# flags ending in _klb, _kpa, _kn, _deg, _kmh, _ms) and the SI units the parameter
# sets hold, so that each is written once; a value that is not a number raises
# ParameterError, as a preset key's would.



def klb_to_kg(klb: Any) -> float:
    """A gross weight [klb] as a mass [kg] (``gvw_klb`` keys and flags)."""
    return _scale(KLB)(klb)


def kg_to_klb(kg: Any) -> float:
    """A mass [kg] as a gross weight [klb] (what ``gvw_klb`` reports)."""
    return _scale(1.0)(kg) / LB / 1000.0


def kpa_to_pa(kpa: Any) -> float:
    """A pressure [kPa] in Pa (``_kpa`` keys and flags)."""
    return _scale(KPA)(kpa)


def pa_to_kpa(pa: Any) -> float:
    """A pressure [Pa] in kPa, for display and the kPa-keyed tables."""
    return _scale(1e-3)(pa)


def kn_to_n(kn: Any) -> float:
    """A force [kN] in N (``_kn`` keys and flags)."""
    return _scale(KN)(kn)


def deg_to_rad(deg: Any) -> float:
    """An angle [deg] in rad (``_deg`` keys and flags)."""
    return _deg(deg)


def rad_to_deg(rad: Any) -> float:
    """An angle [rad] in degrees, for display."""
    return math.degrees(_scale(1.0)(rad))


def kmh_to_mps(kmh: Any) -> float:
    """A speed [km/h] in m/s (``_kmh`` keys)."""
    return _scale(KMH)(kmh)


def mps_to_kmh(mps: Any) -> float:
    """A speed [m/s] in km/h, for display."""
    return _scale(3.6)(mps)


def ms_to_s(ms: Any) -> float:
    """A time [ms] in s (``_ms`` flags)."""
    return _scale(1e-3)(ms)


def hz_to_period(hz: Any) -> float:
    """A rate [Hz] as a period [s] (``control_hz``)."""
    return 1.0 / _scale(1.0)(hz)
