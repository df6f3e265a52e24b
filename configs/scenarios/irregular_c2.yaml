# An irregular following sea with C2's height and period. The authors' parameter file describes
# C2's main component (amplitude 0.75 m, period 5.7 s) as the fully developed sea "H = 1.5 m,
# T = 5.7 s": Hs = 1.5 m, Tp = 5.7 s. (irregular_c2_energy.yaml has the variance of both C2
# components instead, Hs = 4 sqrt(m0) = 2.155 m.) JONSWAP, 32 equal-energy components; every
# episode (seed) draws its own phases.
name: irregular_c2
description: "JONSWAP following sea, Hs = 1.5 m, Tp = 5.7 s: 5 m/s, then 3 m/s from 30 s"
profile: default
duration: 60.0
sea:
  spectrum: jonswap
  hs: 1.5
  tp: 5.7
  gamma: 3.3
  n_components: 32
  direction: 1
setpoint:
  times: [0.0, 30.0]
  speeds: [5.0, 3.0]
  filter_time_constant: 3.0
