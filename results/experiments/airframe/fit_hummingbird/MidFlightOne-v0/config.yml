env_id: propfail/MidFlightOne-v0
algo: ppo
seed: 0
imitation: dagger
env_kwargs:
  vehicle: ../airframe.yml
features:
  kind: history
  history: 2
  integral_band: 3.0
  integral_limit: 3.0
dagger:
  env_id: propfail/MidFlightOne-v0
  env_kwargs:
    vehicle: ../airframe.yml
  expert_options:
    case_options:
      '1':
        spin_up_rate: 10.0
      '2':
        q_axis:
        - 20.0
        - 20.0
        omega_n: 1.0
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
  epochs: 2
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
  torch_threads: 1
  clip_obs: 10.0
  conditions: []
expert:
  name: RecoveryController told the truth (PrivilegedRecovery)
  options:
    thrust_model: obs
    case_options:
      '1':
        spin_up_rate: 10.0
      '2':
        q_axis:
        - 20.0
        - 20.0
        omega_n: 1.0
