# Randomisation preset: the soil, weight, grade and segment layout of SoftSoil/LAV8x8-Randomised-v1,
# drawn per episode (softsoil_env.params.Randomisation, docs/model.md sec. 1).
# Units are in the key names, as in the terrain presets (configs/terrains/*.yaml); the loader
# converts to SI. Every soil key is a distribution {dist: uniform | log_uniform, low, high}
# (log_uniform: uniform in the logarithm, for the stiffness-like parameters that span a
# decade or more); the other keys are [low, high] ranges drawn uniformly.
#
# Sources. Each soil range spans the six shipped presets that carry the LAV at 24-32 klb
# (dry_sand and lean_clay from the reference paper's Table 2; sandy_loam, clayey_soil,
# lete_sand, rubicon_sandy_loam from Wong's table, Theory of Ground Vehicles), with the
# preset at each end named. heavy_clay (n = 0.11, c = 20.7 kPa, phi = 6 deg) and snow
# (n = 1.6, gamma = 2.5 kN/m^3) are left out: they cannot carry the LAV at these weights (it
# settles about 0.48 m deep in heavy clay, onto its hull in snow, and every episode ends
# immobilised at once; heavy clay carries it at 16 klb and 60 kPa, a held-out task of
# agents.evaluation.policy_table). The parameters are drawn independently,
# so a course also meets combinations no preset has (a sand's n with a clay's cohesion);
# the softest corner (n 1.1, k_c 0.9, k_phi 600) still carries the 32-klb LAV at 200 kPa,
# its wheels settled 0.37 m deep (0.39 m after 1 s of full torque; tests/test_randomisation.py
# resets 200 draws).
name: default
description: "Bekker-Wong soils spanning the six presets that carry the LAV, 24-32 klb, -5..10 deg, 1-4 soils"
n: {dist: uniform, low: 0.2, high: 1.1}                       # [-] lean_clay 0.2 .. dry_sand 1.1
k_c_kn: {dist: log_uniform, low: 0.9, high: 110}              # [kN/m^(n+1)] dry_sand 0.99 .. lete_sand 102
k_phi_kn: {dist: log_uniform, low: 600, high: 6000}           # [kN/m^(n+2)] clayey_soil 692 .. lete_sand 5301
cohesion_kpa: {dist: log_uniform, low: 1.0, high: 70}         # [kPa] dry_sand 1.04 .. lean_clay 68.95
friction_angle_deg: {dist: uniform, low: 12, high: 32}        # [deg] clayey_soil 13 .. lete_sand 31.1
# Janosi-Hanamoto K: the presets' documented defaults, clays 0.6 cm .. loose dry sand 2.5 cm.
shear_modulus_m: {dist: log_uniform, low: 0.005, high: 0.03}  # [m]
# Wong's unloading line k_u = k_0 + A_u z_u (Theory of Ground Vehicles, ch. 2, repetitive
# loading): k_0 ~ 0 in every preset; up to 2000 kN/m^3 here, documented default: A_u z_u of
# the softest A_u at a 2-cm rut, so k_0 at most doubles the stiffness of the shallowest ruts.
k_0_kn: {dist: uniform, low: 0, high: 2000}                   # [kN/m^3]
# A_u: the presets' 1e5 (dry_sand, lean_clay, loams, clayey_soil) .. 5e5 (lete_sand), Wong's
# order of 1e5..5e5 kN/m^4 for mineral soils.
A_u_kn: {dist: log_uniform, low: 1.0e5, high: 5.0e5}          # [kN/m^4]
# Bulk unit weight (bulldozing): the presets' documented defaults, dry_sand 15.7 .. lean_clay
# 18.5, widened to the typical 15-19 kN/m^3 of mineral soils that their comments give.
unit_weight_kn_per_m3: {dist: uniform, low: 15, high: 19}     # [kN/m^3]
# Slip-sinkage kappa (docs/model.md sec. 4): the documented defaults, clays 0.0005 .. sands 0.05.
slip_sinkage: {dist: log_uniform, low: 0.0005, high: 0.05}    # [-]
# Reloading loss (docs/model.md sec. 5): the documented defaults, clays 0.10 .. sands and loams 0.25.
reload_loss: {dist: uniform, low: 0.10, high: 0.25}           # [-]
# Gross vehicle weight: the reference paper's 24, 28 and 32 klb.
gvw_klb: [24, 32]
# Grade of the whole course (a slope from behind the start to past the end), positive
# uphill: 5 deg downhill .. the 10 deg of SandSlope-v1's steepest draw (near dry sand's
# traction limit); inside the env's -15..15 deg.
grade_deg: [-5, 10]
# Segment lengths: the env's default segment_length (Mixed-v1's), 15..40 m.
segment_length_m: [15, 40]
# Distinct soils per course: a uniform course .. the four soils of Mixed-v1.
soils_per_course: [1, 4]
