env_id: propfail/LoseOne-v0
algo: ppo
total_steps: 4000000
num_envs: null
seed: 0
out: runs/LoseOne-v0__ppo__0__residual_pos02s03
hyperparams: training/hyperparams.yml
env_kwargs: '{"reward": {"pos": 0.2, "pos_clip": 5.0, "vel": 0.05, "vel_clip": 20.0,
  "crash": 20.0}}'
params: '{"residual": {"base": "lqr", "scale": 0.3, "penalty": 0.2}, "curriculum":
  null}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 2000000
progress_bar: false
log_interval: 5
verbose: 1
ship: false
