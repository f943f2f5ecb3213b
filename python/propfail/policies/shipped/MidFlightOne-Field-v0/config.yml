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
  rounds: 10
  num_envs: 128
  beta: 0.5
  net_arch:
  - 256
  - 256
  epochs: 2
  batch_size: 4096
  learning_rate: 0.0002
  failure_weight: 10.0
  failure_window: 0.5
  label_delay: 0.01
  expert: indi
  spin_up_hold: position
  spin_up_handover: orbit
  spin_up_options: {}
  spin_up_adapt_inertia: false
  spin_up_inertia_bands: false
  spin_up_after_pair: true
  success: hold
  init_from: runs/MidFlightOne-v0__dagger__0__robust__cont
  first_round: 30
  action_noise: 0.1
  quiet_off_motors: false
  one_sided_at_bounds: false
  torch_threads: 1
  clip_obs: 10.0
  conditions:
  - {}
  - wind:
      mean:
      - 2.0
      - 0.0
      - 0.0
      gust_std: 1.5
      gust_time: 1.0
    linear_drag: 0.1
  - thrust_loss: paper
  - thrust_loss: paper
  - action_delay: 0.02
  - obs_delay: 0.02
  - obs_delay: 0.01
    action_delay: 0.01
  - failures:
      case: any-one
      time:
      - 1.0
      - 4.0
      effectiveness:
      - 0.0
      - 0.9
  - sensors: onboard
  - propfail/MidFlightOne-Field-v0
  - propfail/MidFlightOne-Field-v0
  - propfail/MidFlightOne-Field-v0
expert:
  name: IndiController told the truth (PrivilegedIndi)
  options:
    thrust_model: obs
