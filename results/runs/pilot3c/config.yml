env_id: propfail/LoseThree-v0
algo: ppo
seed: 0
n_envs: 32
total_steps: 30000000
hyperparams:
  n_envs: 32
  n_timesteps: 3.0e7
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.998
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -0.5
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  gamma: 0.998
env_kwargs:
  lost:
  - 2
  - 3
  - 4
  f_max: 7.6
  start_height: 250.0
  episode_seconds: 20.0
  bounds:
  - 100.0
  - 100.0
  - 300.0
  reward:
    pos: 0.01
    pos_clip: 50.0
    vel: 0.025
    vel_clip: 20.0
  init_tilt_max: 0.08726646259971647
  init_rate_max: 0.5
  init_vel_max: 0.5
  random_yaw: true
  mass_scale:
  - 0.95
  - 1.05
  inertia_scale:
  - 0.95
  - 1.05
stages:
- steps: 2400000
  env_kwargs:
    reward:
      pos: 0.01
      pos_clip: 50.0
      vel: 0.025
      vel_clip: 20.0
    start: periodic
- steps: 3600000
  env_kwargs:
    reward:
      pos: 0.01
      pos_clip: 50.0
      vel: 0.025
      vel_clip: 20.0
    start_yaw_rate:
    - 15.0
    - 35.0
- steps: 6000000
  env_kwargs:
    reward:
      pos: 0.01
      pos_clip: 50.0
      vel: 0.025
      vel_clip: 20.0
    start_yaw_rate:
    - 5.0
    - 35.0
- steps: 10500000
  env_kwargs:
    reward:
      pos: 0.01
      pos_clip: 50.0
      vel: 0.025
      vel_clip: 20.0
    start_yaw_rate:
    - 0.0
    - 12.0
- steps: 7500000
  env_kwargs:
    reward:
      pos: 0.01
      pos_clip: 50.0
      vel: 0.025
      vel_clip: 20.0
    start_yaw_rate:
    - 0.0
    - 35.0
trained_agent: null
