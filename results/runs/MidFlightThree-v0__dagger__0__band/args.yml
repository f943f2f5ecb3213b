env_id: propfail/MidFlightThree-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/MidFlightThree-v0__dagger__0__band
hyperparams: null
env_kwargs: '{}'
params: '{"features": {"history": 2, "integral_band": 3.0, "integral_limit": 3.0,
  "clock_max": 3.0, "clock_thrust": 0.3, "arrest_point": true, "fine_tau": 0.5}, "failure_window":
  2.0, "spin_up_hold": "arrest", "spin_up_handover": "arrest", "spin_up_options":
  {"orbit_filter": false, "outer_hz": 100.0}, "quiet_off_motors": true, "spin_up_adapt_inertia":
  true, "spin_up_inertia_bands": true, "first_round": 24, "rounds": 12, "learning_rate":
  3e-4}'
trained_agent: runs/MidFlightThree-v0__dagger__0__inertia_cont
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: false
log_interval: 1
verbose: 1
ship: false
