env_id: propfail/MidFlightOne-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/MidFlightOne-v0__dagger__0__epochs2
hyperparams: null
env_kwargs: '{}'
params: '{"epochs": 2}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: true
log_interval: 1
verbose: 1
ship: false
