# PPO on the residual action: a correction (+-30 N thrust, +-0.7 rad pitch) added to the
# FSVC reference controller's commands, under the env's tension guard (tension_guard, 10 N:
# below that tension at the UAV the applied pitch may not lean back past a floor that rises to
# forward as the cable slackens, and the thrust holds the UAV and the cable up). Trained on the
# irregular JONSWAP sea with C2's height and period (irregular_c2, new phases every episode)
# under random piecewise setpoints (3-6 m/s, segments of 5-10 s, so that every 15 s episode
# has a start-up and one or two speed steps), with four times the default effort weight (so
# that it tracks better than the FSVC at less energy), the constraint-margin term (tension
# below 20 N is penalised) and episodes that end once the tension falls below 3 N (a margin
# above the slack limit the evaluation counts). The observation adds the cable's own force and
# stretch (observe_cable: 34 entries), which tell a slack cable that the tension at the UAV
# (the cable's weight) hides. The held-out evaluation is C2 with random phases. The shipped
# agents/pretrained/ppo_residual was trained with
#   uavbuoy train configs/train/ppo_residual.yaml
#
# rl-baselines3-zoo hyperparameter format: the block under the env id is what
#   python -m rl_zoo3.train --algo ppo --env uavbuoy/UAVBuoy-v0 --gym-packages uavbuoy_gym \
#       -conf configs/train/ppo_residual.yaml
# reads; the other top-level keys (algo, seed, eval, checkpoint_freq, vec_env, torch_threads)
# are read only by `uavbuoy train` (see agents/training.py). Numbers in exponent notation need
# a dot or !!float (YAML reads a bare 3e-4 as text).
algo: ppo
seed: 0
vec_env: native
torch_threads: 1
checkpoint_freq: 100000          # env steps between checkpoints (run/checkpoints/)
eval:                            # held-out evaluation: its own seed, so other sea phases
  env_kwargs: {scenario: icra2021_c2}   # overrides of the training env_kwargs below
  eval_freq: 250000              # env steps between evaluations
  n_eval_episodes: 5
  seed: 12345

uavbuoy/UAVBuoy-v0:
  n_envs: 8
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  n_epochs: 10
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
  env_kwargs:
    scenario: irregular_c2
    action_mode: residual
    residual_thrust_range: 30.0
    residual_pitch_range: 0.7
    reward: {velocity_scale: 0.1, effort: 0.2, margin: 2.0, tension_band: 20.0}
    termination: {tension_floor: 3.0}
    observe_cable: true
    tension_guard: {enabled: true, tension: 10.0}
    setpoint: random
    random_setpoint: {speed_range: [3.0, 6.0], segment_duration_range: [5.0, 10.0]}
    episode_duration: 15.0       # s; max_episode_steps must match (15 s at 50 Hz)
    max_episode_steps: 750
