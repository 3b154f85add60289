# Measured single-wheel data set (softsoil_env.measurements; units in the key names).
name: ding2011_smooth_80n
description: "Ding et al. 2011: smooth rigid wheel (r 157.35 mm, b 165 mm) at 80 N on their planetary soil simulant"
source: >-
  Ding, L., Gao, H., Deng, Z., Nagatani, K., Yoshida, K. (2011). Experimental study and analysis on
  driving wheels' performance for planetary exploration rovers moving in deformable soil.
  Journal of Terramechanics 48(1), 27-45: Fig. 9 (drawbar pull and sinkage against slip, the
  smooth wheel at 80 N) and Table 2 (the soil's Bekker-Wong parameters).
reading: >-
  Drawbar pull and sinkage digitised from Fig. 9 by a third party (the reading quoted in this
  project's issue on measured data, rounded to 0.5 N and 0.5 mm); not re-read from the paper here.
  Torque was not read. Table 2's values are taken as quoted there.
slip_definition: unloaded
wheel: {kind: rigid, radius_m: 0.15735, width_m: 0.165}
load_kn: 0.080
soil_class: sand
terrain:
  n: 1.10
  k_c_kn: 15.6
  k_phi_kn: 2407.4
  cohesion_kpa: 0.25
  friction_angle_deg: 31.9
  shear_modulus_m: 0.0114
terrain_sources:
  n: "Table 2"
  k_c_kn: "Table 2"
  k_phi_kn: "Table 2"
  cohesion_kpa: "Table 2"
  friction_angle_deg: "Table 2"
  shear_modulus_m: "Table 2 gives K = 9.7-13.1 mm: the middle of the range"
notes: >-
  The measured sinkage at zero slip (5 mm) is about half of Bekker's rigid-wheel sinkage with
  Table 2's parameters (9 mm): the soil in the tests carried the wheel better than the plate
  tests say, so the model's zero-slip sinkage and motion resistance come out high. The sinkage
  rise is compared as the ratio z(0.6) / z(0).
dp_window: [0.1, 0.6]
points:
  - {slip: 0.0, drawbar_pull_n: -6.5, sinkage_m: 0.0050, torque_nm: null}
  - {slip: 0.1, drawbar_pull_n: 11.0, sinkage_m: 0.0055, torque_nm: null}
  - {slip: 0.2, drawbar_pull_n: 14.5, sinkage_m: 0.0075, torque_nm: null}
  - {slip: 0.3, drawbar_pull_n: 15.0, sinkage_m: 0.0100, torque_nm: null}
  - {slip: 0.4, drawbar_pull_n: 15.0, sinkage_m: 0.0125, torque_nm: null}
  - {slip: 0.6, drawbar_pull_n: 15.0, sinkage_m: 0.0175, torque_nm: null}
