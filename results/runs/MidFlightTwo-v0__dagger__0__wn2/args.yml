env_id: propfail/MidFlightTwo-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/MidFlightTwo-v0__dagger__0__wn2
hyperparams: null
env_kwargs: '{}'
params: '{"rounds": 12, "expert_options": {"omega_n": 2.0, "integral_gain": 0.5}}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: true
log_interval: 1
verbose: 1
ship: false
