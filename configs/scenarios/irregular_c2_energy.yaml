# An irregular following sea with the variance of C2's two components (0.75 m at 5.7 s, 0.135 m
# at 3 s): m0 = 0.2904 m^2, Hs = 4 sqrt(m0) = 2.155 m, Tp = 5.7 s -- harsher than
# irregular_c2.yaml (Hs = 1.5 m, the authors' own description of C2's sea). JONSWAP, 32
# equal-energy components; every episode (seed) draws its own phases.
name: irregular_c2_energy
description: "JONSWAP following sea, Hs = 2.155 m (C2's variance), Tp = 5.7 s: 5 m/s, then 3 m/s from 30 s"
profile: default
duration: 60.0
sea:
  spectrum: jonswap
  hs: 2.155
  tp: 5.7
  gamma: 3.3
  n_components: 32
  direction: 1
setpoint:
  times: [0.0, 30.0]
  speeds: [5.0, 3.0]
  filter_time_constant: 3.0
