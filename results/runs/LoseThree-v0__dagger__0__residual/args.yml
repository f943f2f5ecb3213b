env_id: propfail/LoseThree-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/LoseThree-v0__dagger__0__residual
hyperparams: null
env_kwargs: '{}'
params: '{"residual_scale": 2.0, "action_noise": 0.05, "rounds": 10}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 1
verbose: 1
ship: false
