# The benchmark's RecurrentPPO from scratch (sb3-contrib; docs/benchmark.md): an LSTM policy, the
# memory a failure in flight asks for. rl-baselines3-zoo's conventions for its continuous-control
# RecurrentPPO (MlpLstmPolicy, one LSTM layer of 256 shared by actor and critic), the PPO file's
# rollout, batch, epochs and normalisation otherwise. No residual, no curriculum.
default:
  recurrentppo:
    n_envs: 16
    n_timesteps: 1.0e6
    policy: MlpLstmPolicy
    n_steps: 256
    batch_size: 256
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [64], lstm_hidden_size: 256, n_lstm_layers: 1, log_std_init: -0.5}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
