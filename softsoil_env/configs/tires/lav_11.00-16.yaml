# Tire preset: 11.00-16 bias-ply off-road tire of the LAV-25 class.
# Geometry from the size code: 11.00 in section width (0.279 m) on a 16 in rim with a
# section height close to the width, so the unloaded diameter is about
# 16 + 2 * 11 = 38 in (0.965 m, radius 0.483 m).
# Inflation: the reference paper runs a low pressure on dry sand (for a long flat
# portion) and a considerably higher one on lean clay; docs/model.md sec. 6 uses
# ~100 kPa for sand and ~350 kPa for clay. Other terrains use the default. These are
# central-tire-inflation settings, documented defaults, not measurements.
# Carcass pressure p_c = p_c0 + k_carcass * deflection: documented default of the
# order that makes ground pressure exceed inflation by 10-30 % at working
# deflection (Wong, ch. 2: carcass stiffness contribution).
# Hysteresis rolling resistance f_r: 0.015, the usual figure for a truck tire on a
# hard road (Wong, ch. 1); it also sets f_road in the stepped-torque scenario.
# Section height: (38 - 16) / 2 in = 11 in (0.279 m); the deflection can never exceed it.
# Rim stop: the carcass bottoms on the rim when the deflection has taken up the section
# height less twice the carcass-and-tread thickness (about 3 cm each side for an
# 11.00-16 off-road tire): 0.22 m, documented default. Past it the ground pressure
# rises 20 MPa per metre (a stiff stop that the 5 ms physics step still resolves:
# about 2.8e6 N/m of vertical stiffness over a 0.5 m contact, documented default).
# Deflection-dependent hysteresis, f_r(delta) = f_r0 (1 - s + s delta / delta_ref):
# delta_ref is this model tire's deflection on a hard road at the reference load and
# inflation (15.6 kN, an eighth of the 28 klb LAV; 350 kPa, near the road setting).
# The share s = 0.2 makes f_r grow as about p^-0.4 on a hard road (this tire's road
# deflection grows as about p^-2), the pressure exponent of SAE J2452's
# rolling-resistance model; documented default.
name: lav_11.00-16
radius_m: 0.483
width_m: 0.279
inflation_kpa: 200            # default, for terrains not listed below
inflation_by_terrain_kpa:
  dry_sand: 100
  lete_sand: 100
  snow: 100
  lean_clay: 350
  heavy_clay: 300
carcass_pressure_kpa: 20      # p_c0 at zero deflection
carcass_stiffness_kpa_per_m: 300   # dp_c / d(deflection)
rolling_resistance_coefficient: 0.015
# Radial carcass damping: documented default giving a damping ratio near 0.1 for the
# wheel-hop mode on firm soil (tire stiffness ~1.2e6 N/m, 180 kg unsprung); without
# it the stiff elastic tire on lean clay rings undamped. Fades in with load up to
# radial_damping_load_kn so that touch-down meets no step.
radial_damping_kns_per_m: 3.0
radial_damping_load_kn: 10.0
section_height_m: 0.279
rim_stop_deflection_m: 0.22
rim_stop_stiffness_kpa_per_m: 20000
hysteresis_deflection_share: 0.2
hysteresis_reference_load_kn: 15.6
hysteresis_reference_inflation_kpa: 350
