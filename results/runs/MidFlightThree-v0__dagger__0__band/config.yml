env_id: propfail/MidFlightThree-v0
algo: ppo
seed: 0
imitation: dagger
env_kwargs: {}
features:
  kind: history
  history: 2
  integral_band: 3.0
  integral_limit: 3.0
  clock_max: 3.0
  clock_thrust: 0.3
  arrest_point: true
  fine_tau: 0.5
dagger:
  env_id: propfail/MidFlightThree-v0
  env_kwargs: {}
  expert_options: {}
  features:
    history: 2
    integral_band: 3.0
    integral_limit: 3.0
    clock_max: 3.0
    clock_thrust: 0.3
    arrest_point: true
    fine_tau: 0.5
  seed: 0
  rounds: 12
  num_envs: 96
  beta: 0.5
  net_arch:
  - 256
  - 256
  epochs: 4
  batch_size: 4096
  learning_rate: 0.0003
  failure_weight: 10.0
  failure_window: 2.0
  label_delay: 0.01
  expert: spin-up
  spin_up_hold: arrest
  spin_up_handover: arrest
  spin_up_options:
    orbit_filter: false
    outer_hz: 100.0
  spin_up_adapt_inertia: true
  spin_up_inertia_bands: true
  spin_up_after_pair: true
  success: arrest
  init_from: runs/MidFlightThree-v0__dagger__0__inertia_cont
  first_round: 24
  action_noise: 0.1
  quiet_off_motors: true
  one_sided_at_bounds: false
  torch_threads: 1
  clip_obs: 10.0
expert:
  name: DetectedSpinUp over PrivilegedRecovery
  options:
    thrust_model: obs
