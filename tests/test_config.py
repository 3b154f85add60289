"""YAML presets -> SI parameter sets: shipped presets, unit conversion and loud validation."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml

from softsoil_env import config
from softsoil_env.params import ParameterError, TerrainParams, TireParams

SHIPPED = config.list_presets("terrains")


def test_enough_terrains_are_shipped():
    """At least six terrains ship with the package, including the paper's two."""
    assert len(SHIPPED) >= 6
    assert {"dry_sand", "lean_clay"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_terrain_loads(name):
    """Every shipped terrain loads into a validated, SI TerrainParams named after its file."""
    ter = config.load_terrain(name)
    assert isinstance(ter, TerrainParams)
    assert ter.name == name
    assert 0.0 < ter.n <= 3.0
    assert ter.k_phi > 0.0 and ter.k_c >= 0.0
    assert 0.0 <= ter.friction_angle < math.radians(60.0)  # radians, not degrees
    assert 0.0 < ter.shear_modulus < 1.0  # metres, not centimetres
    assert ter.k_0 + ter.A_u > 0.0


# The paper's Table 2 (after Wong), converted to SI: k_c [N/m^(n+1)], k_phi [N/m^(n+2)], c [Pa].
TABLE_2 = {
    "dry_sand": dict(n=1.1, k_c=0.99e3, k_phi=1528.43e3, cohesion=1.04e3, friction_angle=math.radians(28.0)),
    "lean_clay": dict(n=0.2, k_c=16.43e3, k_phi=1724.69e3, cohesion=68.95e3, friction_angle=math.radians(20.0)),
}


@pytest.mark.parametrize("name", sorted(TABLE_2))
def test_paper_terrains_match_table_2_in_si(name):
    """dry_sand and lean_clay carry the paper's Table 2 values after kN/kPa/deg -> SI conversion."""
    ter = config.load_terrain(name)
    for field, expected in TABLE_2[name].items():
        assert getattr(ter, field) == pytest.approx(expected, rel=1e-12), field


def test_unknown_key_is_rejected_by_name():
    """A misspelt YAML key raises ParameterError naming the key (no silent default)."""
    with pytest.raises(ParameterError, match="phi_degrees"):
        config.load_terrain("dry_sand", phi_degrees=30)
    with pytest.raises(ParameterError, match="width_inch"):
        config.load_tire(width_inch=11)


@pytest.mark.parametrize(("key", "value", "field", "si_value"), [
    ("k_phi_kn", -5.0, "k_phi", -5000.0),
    ("n", 0.0, "n", 0.0),
    ("friction_angle_deg", 90.0, "friction_angle", math.radians(90.0)),
    ("shear_modulus_m", 0.0, "shear_modulus", 0.0),
    ("cohesion_kpa", -1.0, "cohesion", -1000.0),
    ("n", float("nan"), "n", float("nan")),
])
def test_non_physical_terrain_value_is_rejected(key, value, field, si_value):
    """Negative k_phi, n = 0, phi = 90 deg, K = 0, negative c, NaN: ParameterError naming field and value."""
    with pytest.raises(ParameterError) as info:
        config.load_terrain("dry_sand", **{key: value})
    msg = str(info.value)
    assert field in msg
    assert repr(si_value) in msg, msg


def test_non_numeric_value_is_rejected():
    """A string where a number belongs raises ParameterError naming the key and the value."""
    with pytest.raises(ParameterError) as info:
        config.load_terrain("dry_sand", k_phi_kn="soft")
    msg = str(info.value)
    assert "k_phi" in msg and "'soft'" in msg
    with pytest.raises(ParameterError) as info:
        config.load_tire(radius_m="big")
    msg = str(info.value)
    assert "radius" in msg and "'big'" in msg


def test_non_physical_tire_value_is_rejected():
    """A tire with zero inflation or a negative width raises ParameterError naming the field."""
    with pytest.raises(ParameterError, match="inflation_pressure"):
        config.load_tire(inflation_kpa=0.0)
    with pytest.raises(ParameterError, match="width"):
        config.load_tire(width_m=-0.28)
    with pytest.raises(ParameterError, match=r"inflation_by_terrain\[dry_sand\]"):
        config.load_tire(inflation_by_terrain_kpa={"dry_sand": -100.0})


def test_missing_key_is_rejected():
    """A terrain file lacking a required key raises ParameterError naming it."""
    data = config.load_yaml("terrains", "dry_sand")
    del data["k_phi_kn"]
    with pytest.raises(ParameterError, match="k_phi_kn"):
        config.terrain_from_dict(data)


def test_unknown_preset_lists_the_shipped_ones():
    """An unknown preset name raises ParameterError that lists every shipped name."""
    with pytest.raises(ParameterError) as info:
        config.load_terrain("quicksand")
    msg = str(info.value)
    assert "quicksand" in msg
    for name in SHIPPED:
        assert name in msg
    with pytest.raises(ParameterError, match=re.escape("lav_11.00-16")):
        config.load_tire("no_such_tire")


def test_preset_by_path(tmp_path):
    """A preset can also be given as a path to a YAML file."""
    src = config.preset_dir("terrains") / "dry_sand.yaml"
    dst = tmp_path / "my_sand.yaml"
    dst.write_text(src.read_text(encoding="utf-8").replace("k_phi_kn: 1528.43", "k_phi_kn: 2000"),
                   encoding="utf-8")
    ter = config.load_terrain(dst)
    assert ter.k_phi == pytest.approx(2000e3, rel=1e-12)
    assert ter.n == pytest.approx(1.1)


def test_tire_loads_with_terrain_inflations():
    """The LAV 11.00-16 tire loads in SI; the inflation is low on dry sand and high on lean clay."""
    tire = config.load_tire()
    assert isinstance(tire, TireParams)
    assert tire.radius == pytest.approx(0.483)
    assert tire.width == pytest.approx(0.279)
    assert tire.inflation_for("dry_sand") == pytest.approx(100e3, rel=1e-12)
    assert tire.inflation_for("lean_clay") == pytest.approx(350e3, rel=1e-12)
    assert tire.inflation_for("not_listed") == pytest.approx(tire.inflation_pressure)
    assert tire.carcass_pressure == pytest.approx(20e3)
    assert tire.carcass_stiffness == pytest.approx(300e3)


# --------------------------------------------------------------------------- KEY=VALUE arguments


def test_key_values_are_read_as_yaml_scalars_and_collections():
    """Values are YAML: numbers, booleans, lists, mappings, strings; ``1e3`` is a number; an empty value is ''."""
    got = config.parse_key_values(["course_length=800", "gvw_klb=[24, 32]", "terrain=lean_clay", "x=1e3",
                                   " flag = true", "m={a: 1}", "empty=", "eq=a=b", "bad=[1, 2"], "kw")
    assert got == {"course_length": 800, "gvw_klb": [24, 32], "terrain": "lean_clay", "x": 1000.0, "flag": True,
                   "m": {"a": 1}, "empty": "", "eq": "a=b", "bad": "[1, 2"}
    assert isinstance(got["course_length"], int) and isinstance(got["x"], float)
    assert config.parse_key_values([], "--env-kwargs") == {}


@pytest.mark.parametrize(("items", "message"), [
    (["course_length"], "--env-kwargs 'course_length': expected KEY=VALUE"),
    (["=800"], "--env-kwargs '=800': expected KEY=VALUE"),
    ([" =1"], "--env-kwargs ' =1': expected KEY=VALUE"),
    (["x=1", "x=2"], "--env-kwargs 'x' given twice"),
    (["x=1", " x =2"], "--env-kwargs 'x' given twice"),
    (["gvw_klb={a: 1, a: 2}"], "--env-kwargs 'gvw_klb={a: 1, a: 2}': not valid YAML at line 1"),
])
def test_bad_key_values_are_one_error_naming_the_item(items, message):
    """An item without ``=``, with an empty key, repeated, or repeating a key inside its value is refused, named."""
    with pytest.raises(ParameterError) as err:
        config.parse_key_values(items, "--env-kwargs")
    assert str(err.value).startswith(message), str(err.value)
    assert "\n" not in str(err.value)


def test_unit_helpers_convert_as_the_preset_keys_do():
    """The named conversions give what a preset key in that unit gives, bit for bit, and refuse a non-number."""
    assert config.klb_to_kg(28) == config.load_vehicle(gvw_klb=28.0).gross_mass
    assert config.kg_to_klb(config.klb_to_kg(28.0)) == pytest.approx(28.0, rel=1e-15)
    assert config.kpa_to_pa(100) == 100e3 and config.kn_to_n(2.5) == 2500.0 and config.ms_to_s(5.0) == 0.005
    assert config.deg_to_rad(8.0) == math.radians(8.0) and config.rad_to_deg(math.pi) == 180.0
    assert config.kmh_to_mps(100.0) == 100.0 / 3.6 and config.mps_to_kmh(10.0) == 36.0
    with pytest.raises(ParameterError, match="expected a number"):
        config.kpa_to_pa("high")
def test_loading_a_config_does_not_import_pymunk() -> None:
    """Every parameter dataclass lives in params.py: loading a config (and its vehicle) needs
    neither pymunk nor the simulation."""
    import subprocess
    import sys

    code = ("import sys, softsoil_env.config as c, softsoil_env.params; c.load_vehicle(); "
            "assert 'pymunk' not in sys.modules, 'pymunk imported'; "
            "assert 'softsoil_env.physics.simulation' not in sys.modules, 'simulation imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_terrain_params_takes_a_name_a_path_a_mapping_or_terrain_params(tmp_path: Path) -> None:
    by_name = config.terrain_params("lean_clay")
    assert by_name == config.load_terrain("lean_clay")
    assert config.terrain_params(by_name) is by_name
    data = config.load_yaml("terrains", "lean_clay")
    assert config.terrain_params(data) == by_name
    path = tmp_path / "clay.yaml"
    path.write_text(yaml.safe_dump(data))
    assert config.terrain_params(path) == by_name and config.terrain_params(str(path)) == by_name


def test_terrain_mapping_with_an_unknown_key_names_it_and_the_allowed_ones() -> None:
    data = {**config.load_yaml("terrains", "dry_sand"), "phi_deg": 30}
    with pytest.raises(ParameterError, match=r"unknown key 'phi_deg'.*expected one of \[.*'friction_angle_deg'"):
        config.terrain_params(data, "terrain")
    with pytest.raises(ParameterError, match=r"missing key\(s\) \['n'\]"):
        config.terrain_params({k: v for k, v in config.load_yaml("terrains", "dry_sand").items() if k != "n"})
    with pytest.raises(ParameterError, match=r"terrain = 3: expected a preset name \[.*'dry_sand'"):
        config.terrain_params(3)  # type: ignore[arg-type]


def test_load_terrain_docstring_example_works() -> None:
    ter = config.load_terrain("dry_sand", friction_angle_deg=30, name="dry_sand_30")
    assert ter.name == "dry_sand_30" and ter.friction_angle == pytest.approx(math.radians(30.0))


def test_terrain_keys_are_the_loaders_keys_with_units() -> None:
    data = config.load_yaml("terrains", "dry_sand")
    assert set(data) == set(config.TERRAIN_KEYS)
    assert config.TERRAIN_KEYS["k_phi_kn"][0] == "kN/m^(n+2)" and config.TERRAIN_KEYS["cohesion_kpa"][0] == "kPa"
    # every key the loader accepts is described (a key added to the loader must be added here)
    config.terrain_from_dict(data)
    with pytest.raises(ParameterError, match="expected one of"):
        config.terrain_from_dict({**data, "not_a_key": 1})


def test_describe_presets_gives_every_shipped_file_as_written() -> None:
    terrains = config.describe_presets("terrains")
    assert sorted(terrains) == SHIPPED and terrains["dry_sand"]["cohesion_kpa"] == 1.04
    assert "lav25" in config.describe_presets("vehicles")
    with pytest.raises(ParameterError, match=r"preset kind 'soils': expected one of \['terrains'"):
        config.describe_presets("soils")


def test_presets_command_lists_terrains_with_units(capsys: pytest.CaptureFixture[str]) -> None:
    from softsoil_env import presets

    assert presets.main([]) == 0
    out = capsys.readouterr().out
    assert "friction_angle_deg" in out and "kN/m^(n+2)" in out and "dry_sand" in out and "lav25" in out
    assert presets.main(["terrains", "lean_clay"]) == 0
    out = capsys.readouterr().out
    assert "lean_clay" in out and "dry_sand" not in out.split("keys:")[0]
    assert presets.main(["tires"]) == 0 and "radius_m: 0.483" in capsys.readouterr().out
    assert presets.main(["terrains", "quicksand"]) == 2
    assert "quicksand" in capsys.readouterr().err


def test_a_shipped_config_is_found_as_kind_and_name(capsys: pytest.CaptureFixture[str]) -> None:
    """``zoo/ppo`` is the installed ``configs/zoo/ppo.yaml``; a bad kind or name is refused with what
    there is; ``python -m softsoil_env.presets --path`` prints it; ``softsoil-train --config`` takes it."""
    from agents.training.train_config import config_path
    from softsoil_env import presets

    path = config.shipped_file("zoo/ppo")
    assert path.is_file() and path.parent.name == "zoo" and path == config.preset_dir("zoo") / "ppo.yaml"
    assert config_path("zoo/ppo") == path
    with pytest.raises(ParameterError, match=r"'zoo/nope'.*zoo/ holds \['ppo'\]"):
        config.shipped_file("zoo/nope")
    with pytest.raises(ParameterError, match=r"KIND one of \[.*'terrains'.*'zoo'\]"):
        config.shipped_file("ppo")
    assert presets.main(["--path", "agents/ppo_dry_sand"]) == 0
    assert capsys.readouterr().out.strip() == str(config.preset_dir("agents") / "ppo_dry_sand.yaml")
    assert presets.main(["--path", "tires/none"]) == 2
