# Smoke test of the PPO path (tests/test_training.py): seconds of training, learns nothing.
# 2 envs x 64 steps per rollout, 4 rollouts; 2 s episodes (100 steps; the registered
# TimeLimit of 3000 steps never fires, the env truncates itself at episode_duration).
algo: ppo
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
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 64
  batch_size: 64
  n_epochs: 2
  learning_rate: lin_3e-4
  policy_kwargs: "dict(net_arch=[16, 16], log_std_init=-1.0)"
  env_kwargs:
    episode_duration: 2.0
