env_id: propfail/LoseThree-v0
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
residual:
  base: spin-up
  scale: 1.0
dagger:
  env_id: propfail/LoseThree-v0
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
  rounds: 10
  num_envs: 80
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
  expert: planner
  spin_up_hold: arrest
  spin_up_handover: orbit
  spin_up_options:
    orbit_filter: false
    outer_hz: 100.0
  spin_up_adapt_inertia: false
  spin_up_inertia_bands: false
  spin_up_after_pair: true
  success: arrest
  init_from: null
  first_round: 0
  action_noise: 0.05
  quiet_off_motors: true
  one_sided_at_bounds: false
  residual_scale: 1.0
  torch_threads: 1
  clip_obs: 10.0
  conditions:
  - {}
  - {}
  - mass_scale:
    - 0.9
    - 1.1
    inertia_scale:
    - 0.9
    - 1.1
    f_max:
    - 7.0
    - 8.0
  - mass_scale:
    - 0.9
    - 1.1
    inertia_scale:
    - 0.9
    - 1.1
    f_max:
    - 7.0
    - 8.0
  - start_yaw_rate:
    - 10.0
    - 35.0
expert:
  name: PlannedSpinUp told the vehicle (PrivilegedPlanner)
  options: {}
