env_id: propfail/LoseThree-v0
algo: cmaes
seed: 0
policy: spin_up
hyperparams:
  hidden: 0
  popsize: 24
  episodes: 32
  sigma0: 0.5
  regimes:
  - name: hover
    below_yaw_rate: 8.0
    generations: 40
    open_loop: true
    adaptive: false
    adapt_only: false
    adapt_inertia: false
    adapt_inertia_low: false
    shifts: []
    knots_s: []
    init: {}
    env_kwargs: {}
  - name: yawing_slow
    below_yaw_rate: 20.0
    generations: 40
    open_loop: false
    adaptive: false
    adapt_only: false
    adapt_inertia: false
    adapt_inertia_low: false
    shifts: []
    knots_s: []
    init:
      handover_rate_error: 16.0
    env_kwargs:
      start_yaw_rate:
      - 8.0
      - 20.0
  - name: yawing_fast
    below_yaw_rate: .inf
    generations: 40
    open_loop: false
    adaptive: false
    adapt_only: false
    adapt_inertia: false
    adapt_inertia_low: false
    shifts: []
    knots_s: []
    init:
      handover_rate_error: 16.0
    env_kwargs:
      start_yaw_rate:
      - 20.0
      - 35.0
env_kwargs:
  lost:
  - 2
  - 3
  - 4
  f_max: 12.532499999999999
  start_height: 250.0
  episode_seconds: 20.0
  bounds:
  - 100.0
  - 100.0
  - 300.0
  reward:
    pos: 0.004
    pos_clip: 100.0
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
  vehicle: ../airframe.yml
trained_agent: the shipped propfail/LoseThree-v0 schedule
