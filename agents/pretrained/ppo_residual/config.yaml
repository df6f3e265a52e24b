# resolved by uavbuoy train from configs/train/ppo_residual.yaml; runs as it is with
# uavbuoy train agents/pretrained/ppo_residual/config.yaml
algo: ppo
seed: 0
checkpoint_freq: 100000
vec_env: native
torch_threads: 1
eval:
  env_kwargs:
    scenario: icra2021_c2
  eval_freq: 250000
  n_eval_episodes: 5
  seed: 12345
  deterministic: true
uavbuoy/UAVBuoy-v0:
  n_envs: 8
  n_timesteps: 3000000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  n_epochs: 10
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-2.0)
  env_kwargs:
    scenario: irregular_c2
    action_mode: residual
    residual_thrust_range: 30.0
    residual_pitch_range: 0.7
    reward:
      velocity_scale: 0.1
      effort: 0.2
      margin: 2.0
      tension_band: 20.0
    termination:
      tension_floor: 3.0
    observe_cable: true
    tension_guard:
      enabled: true
      tension: 10.0
    setpoint: random
    random_setpoint:
      speed_range:
      - 3.0
      - 6.0
      segment_duration_range:
      - 5.0
      - 10.0
    episode_duration: 15.0
    max_episode_steps: 750
