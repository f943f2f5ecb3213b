env_id: propfail/LoseTwo-v0
algo: ppo
seed: 0
n_envs: 32
total_steps: 4000000
hyperparams:
  n_envs: 32
  n_timesteps: 8.0e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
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
  gamma: 0.99
env_kwargs:
  lost:
  - 2
  - 4
  start_height: 10.0
  episode_seconds: 10.0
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
  reward:
    pos: 0.06
    pos_clip: 10.0
    vel: 0.02
    vel_clip: 20.0
    crash: 20.0
stages:
- steps: 4000000
  env_kwargs:
    reward:
      pos: 0.06
      pos_clip: 10.0
      vel: 0.02
      vel_clip: 20.0
      crash: 20.0
residual:
  base: lqr
  scale: 1.0
  penalty: 0.2
  lqr_options_at_training:
    control_dt: 0.01
    outer_hz: 50.0
    zeta: 0.7
    omega_n: 1.0
    q_rates: 0.0
    q_axis:
    - 1000.0
    - 2.0
    r_input: 0.75
    discrete: true
    exact_model: false
    rho: 0.5
    spin_up_rate: 20.0
    spin_up_bandwidth: 20.0
    spin_up_thrust_max: .inf
    max_tilt: 0.5
    orbit_filter: true
trained_agent: null
