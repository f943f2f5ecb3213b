env_id: propfail/LoseThree-v0
algo: cmaes
total_steps: null
num_envs: null
seed: 1
out: runs/LoseThree-v0__cmaes__1__hover_only
hyperparams: training/hyperparams.yml
env_kwargs: '{}'
params: '{"regimes": [{"name": "hover", "generations": 400}]}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 1
verbose: 1
ship: false
