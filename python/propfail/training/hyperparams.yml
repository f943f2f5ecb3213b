# Hyperparameters keyed by env id, then algorithm (rl-baselines3-zoo style). Keys besides the
# algorithm's own arguments: n_envs, n_timesteps, policy, policy_kwargs (activation_fn by name),
# normalize (VecNormalize kwargs), env_kwargs (on top of the registered defaults) and
# curriculum (stages {fraction, env_kwargs}); see propfail/training/hyperparams.py.

default:
  ppo:
    n_envs: 16
    n_timesteps: 2.0e6
    policy: MlpPolicy
    n_steps: 512
    batch_size: 2048
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -0.5}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  sac:
    n_envs: 16
    n_timesteps: 1.0e6
    policy: MlpPolicy
    learning_rate: 3.0e-4
    buffer_size: 1000000
    learning_starts: 10000
    batch_size: 256
    train_freq: 4
    gradient_steps: 4
    gamma: 0.99
    tau: 0.005
    policy_kwargs: {net_arch: [128, 128]}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  td3:
    n_envs: 16
    n_timesteps: 1.0e6
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 1000000
    learning_starts: 10000
    batch_size: 256
    train_freq: 4
    gradient_steps: 4
    gamma: 0.99
    tau: 0.005
    noise_type: normal
    noise_std: 0.1
    policy_kwargs: {net_arch: [128, 128]}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  recurrentppo:
    n_envs: 16
    n_timesteps: 2.0e6
    policy: MlpLstmPolicy
    n_steps: 256
    batch_size: 1024
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [64], lstm_hidden_size: 128, n_lstm_layers: 1, log_std_init: -0.5}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}

propfail/LoseThree-v0:
  # Chosen by the pilots in results/runs/pilot3* (numbers in RESULTS.md):
  # - Reward. With the registered weights (pos 0.004/m, vel 0.01 per m/s, crash 10) the shaping
  #   is weak next to the alive bonus, and a crash or leaving the box ~10 s ahead is discounted
  #   to nothing: PPO settled on "full thrust" (spins up to ~46 rad/s, climbs, drifts off at
  #   ~40 m/s, leaves the box after ~11 s). Here: crash 50, pos 0.005/m up to 100 m,
  #   vel 0.02 per m/s up to 20 m/s, tilt 0.05 (max 0.5 + 0.4 + 0.1 = the alive bonus), and
  #   gamma 0.998 (~5 s horizon, the length of the fall).
  # - Residual on the LQR. A plain policy learned the altitude part but never the horizontal
  #   hold: thrust on the one propeller also torques the vehicle, so holding position means
  #   steering the spin axis, and every run drifted out of the 100 m box at ~20 m/s (and twice
  #   collapsed after first surviving). The paper's LQR holds the spinning hover perfectly (from
  #   the periodic solution, or failures at r0 >= 20 rad/s) but falls from a level hover. So the
  #   agent outputs a correction, env action = clip(LQR + 2 a, -1, 1) (full authority), and
  #   learns the spin-up from hover while the LQR keeps the hold; small initial noise (std 0.14).
  #   Without a cost on the correction the pilot (results/runs/pilot3f) let the hold of fast-yawing
  #   failures degrade (altitude loss 3 -> 15 m at r0 >= 15, "success" 0.6 -> 0): a training
  #   cost of 0.2 per second at full correction keeps it near zero where the LQR works.
  # - Curriculum over the yaw rate at the failure r0 (the issue's suggestion): the whole range
  #   0-35 rad/s first (fast-yawing failures are already solved by the LQR, so the value
  #   function learns what a good spinning state is), then more and more of the hard level-hover
  #   failures, ending on 0-35 again so the yawing-failure evaluations stay covered.
  ppo:
    n_envs: 32
    n_timesteps: 4.0e7
    policy: MlpPolicy
    n_steps: 256
    batch_size: 2048
    n_epochs: 5
    gamma: 0.998
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    target_kl: 0.02
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -2.0}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
    # handover: once yawing >= 25 rad/s with the body z axis up (>= 0.85) and slower than 3 m/s
    # for 0.5 s, the plain LQR flies on (latched). Added after the main run (trained without
    # it): the correction had learned to lose less altitude than the LQR after yawing failures
    # but left a ~20 m horizontal offset and drift, failing the |v_xy| < 1 m/s end criterion.
    residual: {base: lqr, scale: 2.0, penalty: 0.2, handover: {min_yaw_rate: 25.0, min_up: 0.85, max_speed: 3.0, hold_s: 0.5}}
    env_kwargs:
      reward: {pos: 0.005, pos_clip: 100.0, vel: 0.02, vel_clip: 20.0, tilt: 0.05, crash: 50.0}
    curriculum:
      - {fraction: 0.10, env_kwargs: {start_yaw_rate: [0.0, 35.0]}}
      - {fraction: 0.25, env_kwargs: {start_yaw_rate: [0.0, 15.0]}}
      - {fraction: 0.35, env_kwargs: {start_yaw_rate: [0.0, 6.0]}}
      - {fraction: 0.30, env_kwargs: {start_yaw_rate: [0.0, 35.0]}}
  # Policy search (propfail.training.search) over propfail.policies.spinup's law: full thrust, coast, a linear
  # thrust law on 13 body-frame features, hand-over to the LQR near the periodic solution.
  # ~17 numbers; every candidate flies the same `episodes` fresh failures per generation. One
  # search per regime of the yaw rate r0 at the failure (the policy picks the law by r at its
  # first step): the task's level hover (tumbling spin-up), and failures while already yawing
  # (no open-loop phase; the hand-over starts wider, the LQR alone already recovers there).
  cmaes:
    hidden: 0
    popsize: 24
    episodes: 32
    sigma0: 0.5
    regimes:
      - {name: hover, below_yaw_rate: 8.0, generations: 400, open_loop: true}
      - {name: yawing_slow, below_yaw_rate: 20.0, generations: 200, open_loop: false, init: {handover_rate_error: 16.0},
         env_kwargs: {start_yaw_rate: [8.0, 20.0]}}
      - {name: yawing_fast, generations: 200, open_loop: false, init: {handover_rate_error: 16.0},
         env_kwargs: {start_yaw_rate: [20.0, 35.0]}}
  # A network by DAgger from the planner told each vehicle (PrivilegedPlanner: every hover start
  # planned once at 0.1 s, 16 x 60 model episodes; the labels are the planned law's feedback on
  # whatever state the flight reaches; yawing starts fly the schedule). The evaluation rows'
  # conditions side by side: the task's hover twice, the vehicle spread twice, yawing starts;
  # MidFlightThree's features (clocks from the failure, the arrest point, fine copies).
  dagger:
    expert: planner
    expert_options: {}
    success: arrest
    rounds: 14
    num_envs: 80
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 3.0e-4
    failure_weight: 10.0
    failure_window: 2.0
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0, clock_max: 3.0, clock_thrust: 0.3, arrest_point: true,
               fine_tau: 0.5}
    spin_up_hold: arrest
    spin_up_handover: orbit
    spin_up_options: {orbit_filter: false, outer_hz: 100.0}
    quiet_off_motors: true
    conditions:
      - {}
      - {}
      - {mass_scale: [0.9, 1.1], inertia_scale: [0.9, 1.1], f_max: [7.0, 8.0]}
      - {mass_scale: [0.9, 1.1], inertia_scale: [0.9, 1.1], f_max: [7.0, 8.0]}
      - {start_yaw_rate: [10.0, 35.0]}

# Position hold after losing one (propeller 4) or two opposing (2, 4) propellers at a hover
# 10 m up. The LoseThree lessons (shaping that can cancel the alive bonus, a larger crash
# penalty, small initial action noise, target_kl), with gamma 0.99: the ground is only ~1.4 s
# of free fall away, so a 1 s horizon sees it. Curriculum: the periodic solution (hold the
# spin), failures while already yawing, then the task's level hover (r0 = 0). A plain policy
# (no LQR residual): with three or two propellers left the attitude has real authority.
propfail/LoseOne-v0:
  ppo: &hold_ppo
    n_envs: 32
    n_timesteps: 8.0e6
    policy: MlpPolicy
    n_steps: 256
    batch_size: 2048
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    target_kl: 0.02
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -2.0}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
    env_kwargs:
      reward: {pos: 0.06, pos_clip: 10.0, vel: 0.02, vel_clip: 20.0, crash: 20.0}
    curriculum:
      - {fraction: 0.15, env_kwargs: {start: periodic}}
      - {fraction: 0.35, env_kwargs: {start_yaw_rate: [0.0, 20.0]}}
      - {fraction: 0.50, env_kwargs: {}}

propfail/LoseTwo-v0:
  ppo: *hold_ppo

# In flight: networks that fly the whole episode, by DAgger from the RecoveryController
# (propfail/training/imitation.py; DaggerConfig's fields).
propfail/MidFlightOne-v0:
  dagger:
    rounds: 20
    num_envs: 128
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}

propfail/MidFlightTwo-v0:
  dagger:
    rounds: 20
    num_envs: 128
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}

# Field conditions (wind and gusts, thrust loss, onboard sensors, 10 + 10 ms latency, partial
# failures): the IndiController told the truth teaches, the one baseline that holds in them;
# two epochs per round (RESULTS.md: one gives 98 %, two 99 % of four's nominal figure).
propfail/MidFlightOne-Field-v0:
  dagger:
    rounds: 20
    num_envs: 128
    beta: 0.5
    net_arch: [256, 256]
    epochs: 2
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    expert: indi
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}

propfail/MidFlightTwo-Field-v0:
  dagger:
    rounds: 20
    num_envs: 128
    beta: 0.5
    net_arch: [256, 256]
    epochs: 2
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    expert: indi
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}

# At 3.8 N: one network for one lost and an opposing pair, told neither.
# The teacher's healthy outer loop is MidFlightTwo's retuned omega_n (2 rad/s); its recovery
# integral gain the default 0.25, which one lost needs (0.5 left 12 % of one-lost episodes
# outside the 0.5 m rule on selection seeds; RESULTS.md section 7).
propfail/MidFlightOneOrTwo-v0:
  dagger:
    rounds: 20
    num_envs: 128
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}
    expert_options: {omega_n: 2.0, integral_gain: 0.25}

propfail/Successive-v0:
  dagger:
    success: arrest
    rounds: 12
    num_envs: 96
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}

propfail/MidFlightThree-v0:
  dagger:
    expert: spin-up
    success: arrest
    rounds: 12
    num_envs: 96
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 0.5
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0}

# At 7.6 N: one network for every case (MidFlightAny-v0), told none of them.
# MidFlightThree's recipe as its shipped network was trained (results/runs/
# MidFlightThree-v0__dagger__0__inertia): the spin-up teacher, which hands three lost at once
# to the searched schedule and flies the RecoveryController told the truth otherwise (the
# third of a successive loss included, as Successive-v0's teacher); clocks, the arrest point
# and fine features; the two-stage recipe's second stage via --trained-agent and --params.
propfail/MidFlightAny-v0:
  dagger:
    expert: spin-up
    success: arrest
    rounds: 12
    num_envs: 96
    beta: 0.5
    net_arch: [256, 256]
    epochs: 4
    batch_size: 4096
    learning_rate: 1.0e-3
    failure_weight: 10.0
    failure_window: 2.0
    features: {history: 2, integral_band: 3.0, integral_limit: 3.0, clock_max: 3.0, clock_thrust: 0.3, arrest_point: true,
               fine_tau: 0.5}
    spin_up_hold: arrest
    spin_up_handover: arrest
    spin_up_options: {orbit_filter: false, outer_hz: 100.0}
    quiet_off_motors: true
    spin_up_adapt_inertia: true
    # the third of a successive loss: the RecoveryController's LQR, as the Successive-v0 teacher
    spin_up_after_pair: false
