env_id: propfail/MidFlightAny-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/MidFlightAny-v0__dagger__0__cont5
hyperparams: null
env_kwargs: '{"failures": {"case": "any", "time": [1.0, 4.0], "gap": [2.0, 4.0], "weights":
  {"any-three": 2.0}}}'
params: '{"first_round": 59, "rounds": 5, "learning_rate": 3e-4}'
trained_agent: runs/MidFlightAny-v0__dagger__0__cont4
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 1
verbose: 1
ship: false
