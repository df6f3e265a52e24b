# The controllers across the WMO sea states 0-5 (uavbuoy_gym.sea_states: JONSWAP at each
# code's nominal Hs and Tp, 32 equal-energy components, following sea) and constant tow speeds
# of 2-6 m/s: 6 x 5 = 30 cells, 4 policies, 5 seeds = 600 episodes of 30 s.
#
#   uavbuoy sweep configs/sweeps/sea_states.yaml --out out/sweep_sea_states
#
# Constraints are counted, not enforced (terminate: false), so every episode lasts 30 s and the
# violation rate is the share of episodes with any slack-cable, hanging, fly-over or
# UAV-in-water step. Interrupted, the same command resumes.
description: FSVC, PID and the shipped PPO agents over WMO sea states 0-5 and tow speeds 2-6 m/s
base_scenario: icra2021_c2   # plant, initial conditions and setpoint filter of the paper's C2
duration: 30.0
policies: [fsvc, pid, ppo_direct, ppo_residual]
seeds: 5
env:
  terminate: false
  profile: default
grid:
  sea_state: [0, 1, 2, 3, 4, 5]
  target_speed: [2.0, 3.0, 4.0, 5.0, 6.0]
heatmap:
  x: target_speed
  y: sea_state
  metrics: [mean_abs_eV_cm_s, mean_abs_ez_cm, violation_rate]
