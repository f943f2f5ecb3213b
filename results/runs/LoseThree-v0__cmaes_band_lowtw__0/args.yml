env_id: propfail/LoseThree-v0
algo: cmaes
total_steps: null
num_envs: null
seed: 0
out: runs/LoseThree-v0__cmaes_band_lowtw__0
hyperparams: null
env_kwargs: '{}'
params: "{\"sigma0\": 0.5, \"max_altitude_loss\": 120.0, \"regimes\": [\n    {\"name\"\
  : \"hover\", \"below_yaw_rate\": 8.0, \"generations\": 150, \"open_loop\": true,\
  \ \"adapt_inertia\": true,\n     \"env_kwargs\": {\"mass_scale\": [1.02, 1.1], \"\
  inertia_scale\": [0.95, 1.05], \"f_max\": [7.0, 7.4]}},\n    {\"name\": \"yawing_slow\"\
  , \"below_yaw_rate\": 20.0, \"generations\": 0, \"open_loop\": false, \"env_kwargs\"\
  : {\"start_yaw_rate\": [8.0, 20.0]}},\n    {\"name\": \"yawing_fast\", \"generations\"\
  : 0, \"open_loop\": false, \"env_kwargs\": {\"start_yaw_rate\": [20.0, 35.0]}}]}"
trained_agent: python/propfail/policies/shipped/LoseThree-v0
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 1
verbose: 1
ship: false
