# The README's results table: every shipped agent, the FSVC and the PID, on the paper's C1 and C2
# (their own wave phases), on 20 seeds of C2 with random wave phases, and on 20 seeds of an
# irregular JONSWAP sea with C2's height and period (Hs = 1.5 m, Tp = 5.7 s) and of a harsher
# one with C2's variance (Hs = 2.155 m).
#   uavbuoy evaluate --config configs/eval/results.yaml --out out/results
policies: [fsvc, pid, ppo_direct, ppo_residual]
scenarios:
  - icra2021_c1:fixed
  - icra2021_c2:fixed
  - icra2021_c2
  - irregular_c2
  - irregular_c2_energy
seeds: 20
profile: default
terminate: false   # violations are counted, every episode runs its 60 s
