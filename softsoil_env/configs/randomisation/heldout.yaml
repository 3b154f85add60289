# Held-out randomisation: soil, weight, grade and layout draws OUTSIDE the training ranges of
# configs/randomisation/default.yaml (what SoftSoil/LAV8x8-Randomised-v1 and a policy trained on
# it see), for the benchmark (python -m agents.evaluation.policy_table, task
# "Randomised held-out"). Same keys and units as default.yaml (see its header).
#
# Each range lies beyond default.yaml's at one end at least (tests/test_policy_table.py checks
# that no range is inside default's), pushed the way that makes traction control harder where
# the soil can still carry the LAV: the soils are looser-packed (n above any preset that
# carries it), less cohesive, need more slip to build shear (K), dig in faster under slip and
# lose more on reloading; they are stiffer in k_phi (at the top) and steeper in friction angle (dense
# frictional sands), without which such loose soils would not carry the 32-36 klb LAV (snow,
# n 1.6, does not carry it at any weight). Checked: the 20 benchmark resets (seeds 10000..10019) all settle
# 5-16 cm deep with the hull clear of the soil (tests/test_policy_table.py checks 5 of them).
name: heldout
description: "Bekker-Wong soils, weight, grade and layouts outside default.yaml's ranges (the benchmark)"
n: {dist: uniform, low: 1.1, high: 1.4}                       # [-] default 0.2..1.1: looser than dry_sand (1.1); snow's 1.6 cannot carry the LAV
k_c_kn: {dist: log_uniform, low: 0.3, high: 0.9}              # [kN/m^(n+1)] default 0.9..110: below dry_sand's 0.99
# k_phi extends beyond default's top (lete_sand 5301 .. 6000) to 8000: at n > 1.1 a soil needs it to carry
# the LAV; its lower part (2000..6000) overlaps default's, the only range that does (the draw as a
# whole stays outside: n, k_c, cohesion, friction angle, K, ... are disjoint from default's).
k_phi_kn: {dist: log_uniform, low: 2000, high: 8000}          # [kN/m^(n+2)] default 600..6000
cohesion_kpa: {dist: log_uniform, low: 0.3, high: 1.0}        # [kPa] default 1..70: below dry_sand's 1.04 (a clean, dry sand)
friction_angle_deg: {dist: uniform, low: 32, high: 38}        # [deg] default 12..32: dense sands, beyond lete_sand's 31.1
# Janosi-Hanamoto K beyond loose dry sand's 2.5 cm: more slip for the same shear (harder to find peak traction).
shear_modulus_m: {dist: log_uniform, low: 0.03, high: 0.05}   # [m] default 0.005..0.03
# Unloading line k_u = k_0 + A_u z_u: stiffer rebound than any preset (default k_0 0..2000, A_u 1e5..5e5).
k_0_kn: {dist: uniform, low: 2000, high: 4000}                # [kN/m^3]
A_u_kn: {dist: log_uniform, low: 5.0e5, high: 1.0e6}          # [kN/m^4]
# Bulk unit weight of dense or moist sands, beyond the 15-19 kN/m^3 of the training draws.
unit_weight_kn_per_m3: {dist: uniform, low: 19, high: 21}     # [kN/m^3]
# Slip-sinkage kappa beyond the sands' documented 0.05: the wheels dig in faster under slip.
slip_sinkage: {dist: log_uniform, low: 0.05, high: 0.1}       # [-] default 0.0005..0.05
# Reloading loss beyond the sands' and loams' 0.25: each pass over a rut costs more.
reload_loss: {dist: uniform, low: 0.25, high: 0.35}           # [-] default 0.10..0.25
# Heavier than the reference paper's 32 klb (default 24..32), within the env's 16..40 klb for the LAV.
gvw_klb: [32, 36]
# Grade: beyond both ends of default's -5..10 deg (steeper down and up), within the env's -15..15.
grade_deg: [-8, 12]
# Shorter segments than default's 15..40 m: the soil changes under the vehicle more often.
segment_length_m: [5, 15]
# More distinct soils per course than default's 1..4.
soils_per_course: [4, 8]
