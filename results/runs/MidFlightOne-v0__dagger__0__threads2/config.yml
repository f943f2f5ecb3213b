env_id: propfail/MidFlightOne-v0
algo: ppo
seed: 0
imitation: dagger
env_kwargs: {}
features:
  kind: history
  history: 2
  integral_band: 3.0
  integral_limit: 3.0
dagger:
  env_id: propfail/MidFlightOne-v0
  env_kwargs: {}
  expert_options: {}
  features:
    history: 2
    integral_band: 3.0
    integral_limit: 3.0
  seed: 0
  rounds: 20
  num_envs: 128
  beta: 0.5
  net_arch:
  - 256
  - 256
  epochs: 4
  batch_size: 4096
  learning_rate: 0.001
  failure_weight: 10.0
  failure_window: 0.5
  label_delay: 0.01
  expert: recovery
  spin_up_hold: position
  spin_up_handover: orbit
  spin_up_options: {}
  spin_up_adapt_inertia: false
  spin_up_inertia_bands: false
  spin_up_after_pair: true
  success: hold
  init_from: null
  first_round: 0
  action_noise: 0.1
  quiet_off_motors: false
  one_sided_at_bounds: false
  residual_scale: 0.0
  torch_threads: 2
  clip_obs: 10.0
  conditions: []
expert:
  name: RecoveryController told the truth (PrivilegedRecovery)
  options:
    thrust_model: obs
