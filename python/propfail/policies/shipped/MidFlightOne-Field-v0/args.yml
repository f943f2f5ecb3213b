env_id: propfail/MidFlightOne-v0
algo: dagger
total_steps: null
num_envs: null
seed: 0
out: runs/MidFlightOne-v0__dagger__0__robust__cont2
hyperparams: null
env_kwargs: '{}'
params: '{"expert": "indi", "epochs": 2, "rounds": 10, "first_round": 30, "learning_rate":
  0.0002, "conditions": [{}, {"wind": {"mean": [2.0, 0.0, 0.0], "gust_std": 1.5, "gust_time":
  1.0}, "linear_drag": 0.1}, {"thrust_loss": "paper"}, {"thrust_loss": "paper"}, {"action_delay":
  0.02}, {"obs_delay": 0.02}, {"obs_delay": 0.01, "action_delay": 0.01}, {"failures":
  {"case": "any-one", "time": [1.0, 4.0], "effectiveness": [0.0, 0.9]}}, {"sensors":
  "onboard"}, "propfail/MidFlightOne-Field-v0", "propfail/MidFlightOne-Field-v0",
  "propfail/MidFlightOne-Field-v0"]}'
trained_agent: runs/MidFlightOne-v0__dagger__0__robust__cont
device: cpu
torch_threads: 1
env_threads: 1
checkpoint_steps: 500000
progress_bar: true
log_interval: 1
verbose: 1
ship: false
