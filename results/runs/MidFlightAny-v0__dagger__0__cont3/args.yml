env_id: propfail/MidFlightAny-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/MidFlightAny-v0__dagger__0__cont3
hyperparams: null
env_kwargs: '{}'
params: '{"first_round": 36, "rounds": 12, "learning_rate": 3e-4}'
trained_agent: runs/MidFlightAny-v0__dagger__0__cont2
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 1
verbose: 1
ship: false
