# The benchmark's TD3 from scratch (docs/benchmark.md): rl-baselines3-zoo's conventions (its
# continuous-control TD3: learning rate 1e-3, Gaussian exploration noise 0.1, learning starts
# 10,000), SB3's defaults otherwise; the same envs, network width and normalisation as the SAC
# file. No residual, no curriculum.
default:
  td3:
    n_envs: 4
    n_timesteps: 1.0e6
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 1000000
    learning_starts: 10000
    batch_size: 256
    train_freq: 1
    gradient_steps: 1
    gamma: 0.99
    tau: 0.005
    noise_type: normal
    noise_std: 0.1
    policy_kwargs: {net_arch: [256, 256]}
    normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
