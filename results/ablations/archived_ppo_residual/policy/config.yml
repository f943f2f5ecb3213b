env_id: propfail/LoseThree-v0
algo: ppo
seed: 0
n_envs: 32
total_steps: 40000000
hyperparams:
  n_envs: 32
  n_timesteps: 4.0e7
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.998
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  target_kl: 0.02
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -2.0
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
    pos: 0.005
    pos_clip: 100.0
    vel: 0.02
    vel_clip: 20.0
    tilt: 0.05
    crash: 50.0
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
- steps: 4000000
  env_kwargs:
    reward:
      pos: 0.005
      pos_clip: 100.0
      vel: 0.02
      vel_clip: 20.0
      tilt: 0.05
      crash: 50.0
    start_yaw_rate:
    - 0.0
    - 35.0
- steps: 10000000
  env_kwargs:
    reward:
      pos: 0.005
      pos_clip: 100.0
      vel: 0.02
      vel_clip: 20.0
      tilt: 0.05
      crash: 50.0
    start_yaw_rate:
    - 0.0
    - 15.0
- steps: 14000000
  env_kwargs:
    reward:
      pos: 0.005
      pos_clip: 100.0
      vel: 0.02
      vel_clip: 20.0
      tilt: 0.05
      crash: 50.0
    start_yaw_rate:
    - 0.0
    - 6.0
- steps: 12000000
  env_kwargs:
    reward:
      pos: 0.005
      pos_clip: 100.0
      vel: 0.02
      vel_clip: 20.0
      tilt: 0.05
      crash: 50.0
    start_yaw_rate:
    - 0.0
    - 35.0
residual:
  base: lqr
  scale: 2.0
  penalty: 0.2
  handover:
    min_yaw_rate: 25.0
    min_up: 0.85
    max_speed: 3.0
    hold_s: 0.5
  handover_note: 'added after training (the net was trained without it); chosen on
    evaluation seed 777, 64 episodes per yawing-failure scenario: success 0.73 ->
    0.97 (r0 10-20), 1.00 -> 1.00 (20-35)'
trained_agent: null
