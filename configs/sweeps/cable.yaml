# The rigid cable of the paper against the slack-capable one, across sea states 2-5 at the
# paper's 5 m/s: what a model that cannot go slack hides. FSVC and PID, 10 seeds of 60 s,
# constraints counted (terminate: false): 4 sea states x 2 cables x 2 policies x 10 seeds =
# 160 episodes.
#
#   uavbuoy sweep configs/sweeps/cable.yaml --out out/sweep_cable
description: rigid vs slack-capable cable, FSVC and PID, sea states 2-5 at 5 m/s
base_scenario: icra2021_c2
duration: 60.0
policies: [fsvc, pid]
seeds: 10
env:
  terminate: false
  profile: default
grid:
  sea_state: [2, 3, 4, 5]
  target_speed: [5.0]
  env: {cable: [rigid, elastic]}
heatmap:
  x: env.cable
  y: sea_state
  metrics: [mean_abs_eV_cm_s, violation_rate]
