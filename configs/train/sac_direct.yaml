# SAC on the direct thrust/pitch action, case C2 of the paper.
# STARTING POINT, NOT TUNED: SB3's defaults for continuous control with a 64x64 net, a longer
# random warm-up (learning_starts) and a 3e5 replay buffer. The lead tunes these later.
#
# rl-baselines3-zoo hyperparameter format (see configs/train/ppo_direct.yaml):
#   python -m rl_zoo3.train --algo sac --env uavbuoy/UAVBuoy-v0 --gym-packages uavbuoy_gym \
#       -conf configs/train/sac_direct.yaml
algo: sac
seed: 0
vec_env: dummy
torch_threads: 1
checkpoint_freq: 50000           # env steps; the latest checkpoint also keeps the replay buffer
eval:
  env_kwargs: {scenario: icra2021_c2}
  eval_freq: 20000
  n_eval_episodes: 5
  seed: 12345

uavbuoy/UAVBuoy-v0:
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_kwargs:
    scenario: icra2021_c2
    action_mode: thrust_pitch
    reward: {velocity_scale: 0.2}
