env_id: propfail/LoseThree-v0
algo: ppo
total_steps: 2000000
num_envs: null
seed: 0
out: runs/pilot3b
hyperparams: training/hyperparams.yml
env_kwargs: '{"start": "periodic", "reward": {"pos": 0.004, "pos_clip": 100.0, "vel":
  0.02, "vel_clip": 30.0}}'
params: '{"gamma": 0.995}'
trained_agent: null
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 5
verbose: 1
ship: false
