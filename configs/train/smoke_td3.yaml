# Smoke test of the TD3 path (tests/test_training.py): seconds of training, learns nothing.
# No normalisation (the path without vecnormalize.pkl); 2 s episodes (100 steps).
algo: td3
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
  normalize: false
  buffer_size: 2000
  learning_starts: 128
  batch_size: 64
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[16, 16])"
  env_kwargs:
    episode_duration: 2.0
