# The reference paper's stepped-torque experiment (its Fig. 12 and "Inputs for
# Simulation"; docs/model.md sec. 9). The step times and heights are not legible in
# the paper: the values below are our documented choice (five equal steps reaching
# T_max at 28 s), everything else is from the paper's text.
name: paper_stepped
duration_s: 40              # "32 s after the application of driving torques, 40 s in simulation"
settle_s: 4                 # settling under gravity, no torque
negligible_until_s: 8       # "a small (negligible) torque with sufficiently long time (4 s)"
negligible_fraction: 0.01   # of T_max (our choice of "negligible")
step_times_s: [8, 13, 18, 23, 28]      # T_max reached at 28 s and held
step_fractions: [0.2, 0.4, 0.6, 0.8, 1.0]
# T_max = GVW g (sin a + f_road cos a) r_e / 8: the torque that holds the vehicle on a
# highway slope a (10 deg for lean clay, 17 deg for dry sand, per the paper).
road_rolling_coefficient: 0.015   # f_road, a truck tire on a highway (Wong, ch. 1)
road_rolling_radius_m: 0.455      # r_e, static loaded radius of an 11.00-16 on a road (estimate)
slope_by_terrain_deg:
  dry_sand: 17
  lean_clay: 10
default_slope_deg: 10
steady_window_s: [28, 40]   # averages of DP, sinkage, deflection, slip (T_max held)
terrains: [dry_sand, lean_clay]
gvw_klb: [24, 28, 32]
