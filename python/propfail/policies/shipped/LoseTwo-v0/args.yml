env_id: propfail/LoseTwo-v0
algo: ppo
total_steps: 4000000
num_envs: null
seed: 0
out: runs/LoseTwo-v0__ppo__0__residual
hyperparams: training/hyperparams.yml
env_kwargs: '{}'
params: '{"residual": {"base": "lqr", "scale": 1.0, "penalty": 0.2}, "curriculum":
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
