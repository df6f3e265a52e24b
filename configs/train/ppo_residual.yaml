# PPO on the residual action: a correction (+-30 N thrust, +-0.7 rad pitch) added to the
# FSVC reference controller's commands, case C2 of the paper with random wave phases, trained
# on 15 s episodes (the first seconds, where the FSVC lets the slack-capable cable go slack,
# come four times as often as in 60 s episodes) with twice the default effort weight (so
# that it tracks better than the FSVC at no more energy). Observation: 32 entries. The shipped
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
    scenario: icra2021_c2
    action_mode: residual
    residual_thrust_range: 30.0
    residual_pitch_range: 0.7
    reward: {velocity_scale: 0.1, effort: 0.1}
    episode_duration: 15.0       # s; max_episode_steps must match (15 s at 50 Hz)
    max_episode_steps: 750
