# Case C1 of Kourani & Daher (ICRA 2021): wave-free sea.
# The authors' model sums two components whatever the case; C1 sets both amplitudes to zero
# (spec 7), which is the same as no components at all.
name: icra2021_c1
description: "C1, wave-free sea: 5 m/s, then 3 m/s from 30 s"
profile: icra2021
duration: 60.0
sea:
  components: []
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
