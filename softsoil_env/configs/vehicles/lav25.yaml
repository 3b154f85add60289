# Vehicle preset: LAV-25-class 8x8 light armoured vehicle, planar (side view) model.
# Sources and status of each number:
#   gvw_klb: the reference paper studies 24, 28 and 32 klb; LAV-25 combat weight is
#     about 28.4 klb (public data sheets). Select another with gvw_klb or mass_kg.
#   axle_stations_m: documented estimate of the LAV-25's axle spacing (0, 1.10, 2.44, 3.475 m
#     from the first axle: 1.10, 1.34 and 1.035 m between axles).
#   cg_station_m, cg_height_m: documented estimates (CG a little ahead of the axle
#     centroid at 1.75 m; CG 0.55 m above the wheel centres).
#   pitch_radius_of_gyration_m: estimate from a uniform 6.4 m x 1.6 m box, sqrt((L^2+H^2)/12) = 1.9 m,
#     taken a little lower (1.8 m) for mass concentrated near the CG.
#   wheel_mass_kg: documented estimate (150-200 kg unsprung per wheel station).
#   wheel_spin_inertia_kgm2: estimate, 11.00-16 tire and rim (~110 kg at radius of gyration
#     0.38 m, 16 kg m^2) plus a share of hub, brake and driveline.
#   suspension: a ride frequency near 1.3 Hz for the sprung mass per wheel at 28 klb
#     (1.2-1.5 Hz is usual for 8x8 wheeled vehicles): k = m_s (2 pi f)^2 with m_s ~ 1400 kg; damping ratio ~0.25.
#   suspension_travel_m: estimate, +/-0.20 m to the bump and rebound stops.
#   hull_length_m, hull_height_m: drawing only (LAV-25 length 6.4 m).
#   ground_clearance_m: LAV-25 ground clearance, 0.50 m (public data sheets): the belly's
#     height above a hard road. When the wheels sink past it the belly meets the soil.
#   belly_width_m: the flat underside between the wheel tracks (LAV-25 width 2.5 m, track
#     about 2.2 m, less the tires): 1.5 m, documented estimate.
#   belly_front_overhang_m, belly_rear_overhang_m: the flat belly runs 0.3 m past the first
#     and last axles before the hull's bow and stern rise; documented estimate.
#   belly_damping_kns_per_m3: damping of the belly's soil contact per unit area, about a
#     third of critical for the sprung mass on dry sand; documented default.
#   top_speed_kmh: LAV-25 road top speed, 100 km/h (public data sheets): the gearing and
#     governor cap the wheels' rim speed there (the drive torque fades out over the last 5 %).
#   drag_area_m2: aerodynamic C_d A: a box-shaped hull of about 2.5 m x 2.7 m frontal area
#     (6.8 m^2) with C_d about 0.8, documented estimate (Wong, Theory of Ground Vehicles,
#     ch. 3: C_d 0.6-1.0 for trucks and buses).
name: lav25
gvw_klb: 28
axle_stations_m: [0.0, 1.10, 2.44, 3.475]
cg_station_m: 1.70
cg_height_m: 0.55
pitch_radius_of_gyration_m: 1.8
wheel_mass_kg: 180
wheel_spin_inertia_kgm2: 20
suspension_stiffness_kn_per_m: 90
suspension_damping_kns_per_m: 7
suspension_travel_m: 0.20
spring_length_m: 0.5
hull_length_m: 6.4
hull_height_m: 1.6
ground_clearance_m: 0.50
belly_width_m: 1.5
belly_front_overhang_m: 0.3
belly_rear_overhang_m: 0.3
belly_damping_kns_per_m3: 30
top_speed_kmh: 100
drag_area_m2: 5.4
tire: lav_11.00-16
# engine_power_kw: LAV-25's Detroit Diesel 6V53T, 275 hp (205 kW), public data sheets.
#   It caps the wheel torques at speed (power shared equally by the eight wheels);
#   without it the paper's climbing torque on level soil would accelerate the
#   vehicle without bound.
engine_power_kw: 205
