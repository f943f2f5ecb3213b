env_id: propfail/LoseThree-v0
algo: ppo
total_steps: 15000000
num_envs: null
seed: 3
out: runs/LoseThree-v0__ppo__3__cont_widenarrow
hyperparams: training/hyperparams.yml
env_kwargs: '{}'
params: '{"curriculum": [{"fraction": 0.5, "env_kwargs": {"start_yaw_rate": [0.0,
  8.0]}}, {"fraction": 0.5, "env_kwargs": {"start_yaw_rate": [0.0, 2.0]}}]}'
trained_agent: policies/LoseThree-v0
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 3000000
progress_bar: false
log_interval: 5
verbose: 1
ship: false
