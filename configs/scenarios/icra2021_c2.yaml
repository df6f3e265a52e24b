# Case C2 of Kourani & Daher (ICRA 2021): moderate following sea, two components
# (A = 0.75 m, T = 5.7 s, phase 0) and (A = 0.135 m, T = 3 s, phase pi).
name: icra2021_c2
description: "C2, two-component following sea: 5 m/s, then 3 m/s from 30 s"
profile: icra2021
duration: 60.0
sea:
  components:
    - {amplitude: 0.75, period: 5.7, direction: 1, phase: 0.0}
    - {amplitude: 0.135, period: 3.0, direction: 1, phase: 3.141592653589793}
  current_tidal: 0.0
  current_wind: 0.0
setpoint:
  times: [0.0, 30.0]
  speeds: [5.0, 3.0]
  filter_time_constant: 3.0
initial:
  x_b: 0.0
  buoy_height_above_surface: 0.0625
  alpha: 0.7853981633974483
