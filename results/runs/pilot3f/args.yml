env_id: propfail/LoseThree-v0
algo: ppo
total_steps: 3000000
num_envs: null
seed: 0
out: runs/pilot3f
hyperparams: training/hyperparams.yml
env_kwargs: '{"start_yaw_rate": [0, 35]}'
params: '{"residual": {"base": "lqr", "scale": 2.0}, "curriculum": null}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 5
verbose: 1
ship: false
