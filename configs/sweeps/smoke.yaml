# A tiny sweep for the tests: 2 sea states x 2 speeds, FSVC and PID, 2 seeds of 3 s.
# 4 cells x 2 policies = 8 units (16 episodes); a few seconds on one core.
description: smoke test of uavbuoy sweep
base_scenario: icra2021_c2
duration: 3.0
policies: [fsvc, pid]
seeds: 2
sea: {n_components: 8}
env: {terminate: false}
grid:
  sea_state: [1, 3]
  target_speed: [3.0, 5.0]
