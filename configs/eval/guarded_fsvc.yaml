# The FSVC under the env's tension guard, the safety layer the shipped residual agent trains
# and runs with (tension_guard, 10 N threshold): what the guard alone does, on the README
# results table's scenarios and seeds.
#   uavbuoy evaluate --config configs/eval/guarded_fsvc.yaml --out out/guarded_fsvc
policies: [fsvc]
scenarios:
  - icra2021_c1:fixed
  - icra2021_c2:fixed
  - icra2021_c2
  - irregular_c2
  - irregular_c2_energy
seeds: 20
profile: default
terminate: false
env_kwargs:
  tension_guard: {enabled: true, tension: 10.0}
