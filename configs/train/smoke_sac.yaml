# Smoke test of the SAC path (tests/test_training.py): seconds of training, learns nothing.
# Observations normalised, rewards not; 2 s episodes (100 steps).
algo: sac
seed: 0
checkpoint_freq: 256
eval:
  eval_freq: 256
  n_eval_episodes: 1
  seed: 12345

uavbuoy/UAVBuoy-v0:
  n_envs: 2
  n_timesteps: 512
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 2000
  learning_starts: 128
  batch_size: 64
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[16, 16])"
  env_kwargs:
    episode_duration: 2.0
