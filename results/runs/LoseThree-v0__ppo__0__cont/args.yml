env_id: propfail/LoseThree-v0
algo: ppo
total_steps: 20000000
num_envs: null
seed: 1
out: runs/LoseThree-v0__ppo__0__cont
hyperparams: training/hyperparams.yml
env_kwargs: '{}'
params: '{"curriculum": [{"fraction": 0.7, "env_kwargs": {"start_yaw_rate": [0.0,
  4.0]}}, {"fraction": 0.3, "env_kwargs": {"start_yaw_rate": [0.0, 35.0]}}]}'
trained_agent: policies/LoseThree-v0
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 2000000
progress_bar: false
log_interval: 5
verbose: 1
ship: false
