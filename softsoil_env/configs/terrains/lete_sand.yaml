# Terrain preset: LETE sand
# Bekker-Wong parameters. Units are in the key names; the loader converts to SI.
# Sources:
#   n, k_c, k_phi, c, phi: Wong, Theory of Ground Vehicles (table of terrain values after Bekker)
#   shear_modulus_m (Janosi-Hanamoto K): typical literature value for firm sand (1.2 cm); documented default
#   k_0_kn, A_u_kn (Wong's unloading/reloading line k_u = k_0 + A_u z_u): documented
#     default, not a measurement. Wong (Theory of Ground Vehicles, ch. 2, repetitive
#     normal loading) reports k_0 ~ 0 and A_u of order 1e5..5e5 kN/m^4 for mineral soils;
#     the value here sits in that range. Override it when rebound tests are available.
#   unit_weight_kn_per_m3 (for the bulldozing resistance): dry sand, 1.63 t/m^3 (typical 14-17 kN/m^3); documented default
#   slip_sinkage (kappa, depth dug out per metre slipped, docs/model.md sec. 4): documented
#     default for the soil class 'sand', see docs/model.md sec. 4 for its calibration
#   reload_loss (share of the elastic rebound a reloading pass does not recover,
#     docs/model.md sec. 5): documented default for the soil class 'sand'
name: lete_sand
description: "LETE sand"
n: 0.79                    # sinkage exponent [-]
k_c_kn: 102               # cohesive modulus [kN/m^(n+1)]
k_phi_kn: 5301             # frictional modulus [kN/m^(n+2)]
cohesion_kpa: 1.3         # cohesion c [kPa]
friction_angle_deg: 31.1   # angle of internal shearing resistance [deg]
shear_modulus_m: 0.012   # Janosi-Hanamoto shear deformation modulus K [m]
k_0_kn: 0            # unloading stiffness at zero sinkage [kN/m^3]
A_u_kn: 5.0e5            # growth of unloading stiffness with sinkage [kN/m^4]
unit_weight_kn_per_m3: 16.0   # bulk unit weight gamma [kN/m^3]
slip_sinkage: 0.05   # slip-sinkage coefficient kappa [-]
reload_loss: 0.25   # share of the rebound lost per reloading pass [-]
