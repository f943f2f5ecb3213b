"""Imitation of a full-flight expert by a feed-forward network (imports SB3 and torch).

DAgger (Ross et al. 2011): a privileged expert, the `RecoveryController` told the true failure
(`PrivilegedRecovery`), labels every observation of rollouts that the network increasingly flies;
the network (SB3's `ActorCriticPolicy` on `HistoryFeatures`) is fitted to the aggregate of all
labels by weighted least squares on its action mean, the steps right after a failure weighted up.
The result is an SB3 PPO model (`model.zip`), its fixed observation normalisation
(`vecnormalize.npz`, and SB3's `vecnormalize.pkl`) and a `config.yml` whose `features` entry
makes `LearnedPolicy` apply the same feature map. Why the teacher, the features and the weights:
docs/learned-recovery.md.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from .._arguments import flag, real_number
from ..policies import IndiController, RecoveryController
from ..policies.features import HistoryFeatures
from ..policies.observation import env_config
from .export_network import export_network
from .runs import write_json, write_yaml
from ..policies.learned import (BASE_SCHEDULE_FILE, NORM_FILE, NORM_PICKLE, ResidualSpinUp, norm_stats, read_normalizer,
                                save_norm_stats)
from ..policies.spinup import DetectedSpinUp, PlanConfig, PlannedSpinUp, folder as spin_up_folder

__all__ = ["DaggerConfig", "dagger", "train"]


@dataclass
class DaggerConfig:
    """Everything a DAgger run depends on (written to the run's `config.yml`)."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    expert_options: dict[str, Any] = field(default_factory=dict)
    features: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    rounds: int = 12
    num_envs: int = 64
    #: Round k is flown by the expert in a fraction `beta ** k` of the envs (round 0: all of
    #: them), by the network in the rest.
    beta: float = 0.5
    net_arch: list[int] = field(default_factory=lambda: [256, 256])
    epochs: int = 4
    batch_size: int = 4096
    learning_rate: float = 1e-3
    #: The steps within `failure_window` s after the first failure (`info["failure_time"]`) weigh
    #: `failure_weight` times the others: they decide the recovery but are a sliver of the flight.
    failure_weight: float = 10.0
    failure_window: float = 0.5
    #: The expert switches to the recovery of the true lost set this long (s) after the loss (one
    #: control period at 100 Hz), when the loss shows in the network's features.
    label_delay: float = 0.01
    #: "recovery": the RecoveryController told the truth; "indi": the IndiController told the
    #: truth (the teacher for field conditions: wind, latency, thrust loss); "spin-up": the
    #: RecoveryController until three are down,
    #: then the shipped searched spin-up schedule (`DetectedSpinUp`), for MidFlightThree-v0;
    #: "planner": `PlannedSpinUp` told each env's vehicle (`PrivilegedPlanner`), for LoseThree-v0,
    #: `expert_options` its `PlanConfig`: every hover start planned once, at 0.1 s, and its
    #: labels the planned law's feedback on whatever state the flight reaches.
    expert: str = "recovery"
    #: The spin-up expert's hold after its hand-over to the LQR (`SpinUpPolicy.hold`): "position"
    #: (where the hand-over happened, as the shipped schedule), "velocity" (zero position error) or
    #: "arrest" (where the fall was arrested): with the last two its labels depend on observed
    #: quantities alone, not on a point the student cannot see.
    spin_up_hold: str = "position"
    #: When the spin-up expert hands over to the LQR (`SpinUpPolicy.handover`): "orbit" (near the
    #: periodic solution, as the shipped schedule) or "arrest" (at the latest where the fall is
    #: arrested): with "arrest" which of its two laws labels a step is observable too.
    spin_up_handover: str = "orbit"
    #: LQR options for the spin-up teacher's LQR on top of the shipped schedule's (e.g.
    #: {"orbit_filter": false, "outer_hz": 100}: labels without the controller's hidden memory).
    spin_up_options: dict[str, Any] = field(default_factory=dict)
    #: True: the spin-up expert flies the schedule's inertia shift (`SpinUpLaw.adapt_inertia`,
    #: as `DetectedSpinUp` does); False: its fixed part alone, the teacher of the runs before
    #: the shift existed.
    spin_up_adapt_inertia: bool = False
    #: True: the spin-up expert flies the schedule's inertia bands too (`SpinUpSchedule.inertia_bands`,
    #: with `spin_up_adapt_inertia`); False: the schedule without them, the teacher of the runs
    #: before the bands existed.
    spin_up_inertia_bands: bool = False
    #: False: the spin-up expert leaves a third loss after an opposing pair (successive failures,
    #: the vehicle already spinning) to the RecoveryController (`DetectedSpinUp.after_pair`);
    #: True: the schedule takes every three lost, as in the runs before the option existed.
    spin_up_after_pair: bool = True
    #: The rule of the logged success rate: "hold" (within 0.5 m over the last 2 s) or "arrest"
    #: (descent arrested over the last 2 s; three lost), as the evaluation's (observed state).
    success: str = "hold"
    #: A DAgger policy folder to continue from (its network and normalisation; every round is
    #: then flown by the network, rounds numbered on from `first_round`), or None.
    init_from: str | None = None
    first_round: int = 0
    action_noise: float = 0.1
    #: True: a motor commanded below the clock features' thrust threshold
    #: (`HistoryFeatures.clock_thrust`, N) flies without the action noise, as in deterministic
    #: flight; with the noise its reported thrust crosses the threshold at random (a motor
    #: commanded off, MidFlightThree-v0, noise 0.1: in about half the steps) and restarts the
    #: clock the network times its spin-up by.
    quiet_off_motors: bool = False
    #: A label at an action bound (|y| = 1: the expert saturated) counts only a prediction on the
    #: inside of that bound as an error: the flown action is clipped, so anything beyond flies
    #: the label. False: plain squared error, which pulls such predictions back inside.
    one_sided_at_bounds: bool = False
    #: > 0: the network learns a correction to the shipped spin-up schedule (`ResidualSpinUp`):
    #: flown = clip(schedule + `residual_scale` * network, -1, 1), the schedule alone once it has
    #: handed over to its LQR; the labels are (expert - schedule) / `residual_scale` in [-1, 1],
    #: and the steps after the schedule's hand-over weigh nothing. Three lost (LoseThree-v0).
    residual_scale: float = 0.0
    torch_threads: int = 1
    clip_obs: float = 10.0
    #: Conditions flown side by side: each entry is a dict of env keywords over `env_id`'s and
    #: `env_kwargs`, or an env id (its registered keywords, the same task in other conditions),
    #: and flies an equal share of `num_envs` every round (e.g. the nominal task and its
    #: `-Field-v0` id: one student for both). Empty: `env_id` alone.
    conditions: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        for name in ("one_sided_at_bounds", "quiet_off_motors", "spin_up_adapt_inertia", "spin_up_inertia_bands",
                     "spin_up_after_pair"):
            flag(name, getattr(self, name))
        scale = real_number("residual_scale", self.residual_scale)
        if not (math.isfinite(scale) and scale >= 0.0):
            raise ValueError(f"residual_scale: must be finite and >= 0 (0: no correction, the network flies alone), got {self.residual_scale!r}")
        self.residual_scale = scale


class PrivilegedRecovery(RecoveryController):
    """`RecoveryController` told the truth: `switch_to(lost_bits)` before each `predict` switches
    every env whose known lost set differs to the recovery of the true one; its own detector
    never fires."""

    def __init__(self, *args: Any, **kwargs: Any):
        super().__init__(*args, **{**kwargs, "threshold": 1e6, "threshold_recovering": 1e6})

    def switch_to(self, lost_bits: np.ndarray) -> None:
        if self.num_envs is None or len(lost_bits) != self.num_envs:
            return  # the first call (allocation) restarts every env anyway: healthy
        self._core.switch_to(np.asarray(lost_bits, dtype=np.int64).tolist())


class PrivilegedIndi(IndiController):
    """`IndiController` told the truth, as `PrivilegedRecovery`: its detector never fires."""

    def __init__(self, *args: Any, **kwargs: Any):
        super().__init__(*args, **{**kwargs, "threshold": 1e6, "threshold_recovering": 1e6})

    switch_to = PrivilegedRecovery.switch_to


class PrivilegedPlanner(PlannedSpinUp):
    """`PlannedSpinUp` told each env's vehicle: at the plan it reads the env's true mass, thrust
    limit, inertias and motor instead of identifying them from the burst, which a student may
    have flown (the identification assumes full thrust). `switch_to` is there for DAgger's
    rollout: the lost set is known (LoseThree-v0), nothing to switch."""

    def __init__(self, *args: Any, venv: Any, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self._venv = venv

    @classmethod
    def for_vec(cls, venv: Any, plan: PlanConfig, **options: Any) -> "PrivilegedPlanner":
        """The teacher for the vector env `venv` (`PlannedSpinUp.for_env`'s checks and schedule)."""
        base = PlannedSpinUp.for_env(venv, plan=plan)
        return cls(base.schedule, base.env_config, plan, venv=venv, **options)

    def switch_to(self, lost_bits: np.ndarray) -> None:
        pass

    def _identify(self, envs: np.ndarray, x0: np.ndarray, f1_now: np.ndarray) -> np.ndarray:
        slots = self._venv.unwrapped.batch.__getstate__()
        nominal = np.asarray(self.vehicle.inertia_total, dtype=np.float64)
        rows = []
        for e in envs:
            v = slots[int(e)]["vehicle"]
            inertia = np.asarray(v.inertia_total, dtype=np.float64) / nominal
            rows.append([v.mass, v.f_max, inertia[0], inertia[2], v.sigma_mot])
        return np.asarray(rows, dtype=np.float64).reshape(len(envs), 5)


def _expert(cfg: "DaggerConfig", venv: Any) -> Any:
    """The labelling expert of `cfg.expert` for `venv`."""
    if cfg.expert == "planner":
        return PrivilegedPlanner.for_vec(venv, PlanConfig(**cfg.expert_options), hold=cfg.spin_up_hold,
                                         handover=cfg.spin_up_handover, **cfg.spin_up_options)
    if cfg.expert == "indi":
        return PrivilegedIndi.for_env(venv, **cfg.expert_options)
    recovery = PrivilegedRecovery.for_env(venv, **{"thrust_model": "obs", **cfg.expert_options})
    if cfg.expert == "recovery":
        return recovery
    if cfg.expert == "spin-up":
        spin_up = spin_up_folder.shipped()
        spin_up = spin_up if cfg.spin_up_adapt_inertia else spin_up.without_adaptation()
        spin_up = spin_up if cfg.spin_up_inertia_bands else spin_up.without_bands()
        return DetectedSpinUp(recovery, spin_up.with_hold(cfg.spin_up_hold, cfg.spin_up_handover, **cfg.spin_up_options),
                              after_pair=cfg.spin_up_after_pair)
    raise ValueError(f"expert: expected 'recovery', 'indi', 'spin-up' or 'planner', got {cfg.expert!r}")


def _lost_bits(failure_time: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per env the bits (propeller i: bit i - 1) of the propellers lost by episode time t."""
    lost = failure_time <= t[:, None]
    return (lost * (1 << np.arange(4))).sum(axis=1)


def _spaces_env(size: int) -> gym.Env:
    """A stand-in env with the network's spaces (SB3 builds a model from spaces only)."""

    class Spaces(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(size, np.float32), {}

        def step(self, action):
            return np.zeros(size, np.float32), 0.0, False, True, {}

    return Spaces()


class _Normalizer:
    """Fixed observation statistics, saved as a `VecNormalize` (what `LearnedPolicy` reads): the
    data's mean and variance, the variance at least `floor`**2 per feature (the expert's hover
    spreads some features over millimetres: the student's first drift would clip there)."""

    def __init__(self, x: np.ndarray, clip: float, floor: np.ndarray):
        self.mean = x.mean(axis=0).astype(np.float64)
        self.var = np.maximum(x.var(axis=0).astype(np.float64), np.square(floor))
        self.clip = clip
        self.eps = 1e-8

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.mean) / np.sqrt(self.var + self.eps), -self.clip, self.clip).astype(np.float32)

    @classmethod
    def load(cls, folder: Path) -> "_Normalizer":
        """The statistics a `save` wrote into `folder` (its vecnormalize.npz; a folder written
        before the .npz: its vecnormalize.pkl, unpickled, as `--trained-agent` names it)."""
        saved = read_normalizer(folder, allow_pickle=True)
        norm = cls.__new__(cls)
        norm.mean, norm.var, norm.clip, norm.eps = saved.mean, saved.var, saved.clip_obs, saved.epsilon
        return norm

    def save(self, folder: Path, size: int) -> None:
        """`folder`'s vecnormalize.npz (what `load_policy` reads) and SB3's vecnormalize.pkl."""
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        vn = VecNormalize(DummyVecEnv([lambda: _spaces_env(size)]), norm_obs=True, norm_reward=False,
                          clip_obs=self.clip, epsilon=self.eps)
        vn.obs_rms.mean = self.mean.copy()
        vn.obs_rms.var = self.var.copy()
        vn.save(str(folder / NORM_PICKLE))
        save_norm_stats(folder / NORM_FILE, norm_stats(vn))


def _rollout(venv, expert: Any, feats: HistoryFeatures, act: Callable[[np.ndarray], np.ndarray] | None,
             expert_flies: np.ndarray, seed: int, cfg: DaggerConfig, residual: ResidualSpinUp | None = None) -> dict[str, np.ndarray]:
    """One episode of every env (reset together, same-step autoreset: an env that crashes starts
    again and keeps flying until the first episode of the slowest ends). Returns the features,
    the expert's labels, the sample weights and per env the final position error, whether
    the first episode was cut by a crash and the height (m) that episode lost at its lowest."""
    n = venv.num_envs
    noise = np.random.default_rng(seed)
    obs, info = venv.reset(seed=seed)
    dt = env_config(venv).control_dt
    steps = int(round(float(env_config(venv).kwargs().get("episode_seconds", 10.0)) / dt))
    starts = np.ones(n, dtype=bool)
    t = np.zeros(n)
    first = np.ones(n, dtype=bool)  # still in the first episode
    crashed = np.zeros(n, dtype=bool)
    # over the last 2 s of the first episode: the hold rule's |pos error| or the arrest rule's
    # max(|v_z| / 0.5, |v_xy| / 1) (m/s), both "settled" below 0.5 (evaluation's rules)
    err = np.zeros((n, 2 * int(round(1.0 / dt))))
    xs, ys, ws = [], [], []
    ft = np.asarray(info.get("failure_time", np.full((n, 4), np.inf)), dtype=np.float64)
    quiet_below = -np.inf
    if cfg.quiet_off_motors:  # the action whose commanded thrust is the clock threshold
        v = env_config(venv).vehicle
        quiet_below = 2.0 * (feats.clock_thrust - v.f_min) / (v.f_max - v.f_min) - 1.0
    start_z = obs[:, 2].astype(np.float64)
    lowest_z = start_z.copy()
    for k in range(steps):
        # the observations that start each step (the one a crash ends on is left out: it fails anyway)
        lowest_z = np.where(first, np.minimum(lowest_z, obs[:, 2]), lowest_z)
        x = feats(obs, episode_start=starts)
        if not starts.all():
            getattr(expert, "recovery", expert).switch_to(np.where(starts, 0, _lost_bits(ft, t - cfg.label_delay)))
        label, _ = expert.predict(obs, episode_start=starts)
        t_fail = np.min(ft, axis=1)
        w = np.where((t >= t_fail) & (t < t_fail + cfg.failure_window), cfg.failure_weight, 1.0)
        if residual is None:
            a = label if act is None else np.where(expert_flies[:, None], label, act(x))
        else:  # the network's part of a correction to the schedule; nothing after its hand-over
            base, handed_over = residual.base_action(obs, episode_start=starts)
            a = label if act is None else np.where(expert_flies[:, None], label, residual.combine(base, handed_over, act(x)))
            label = residual.label(label, base)
            w = np.where(handed_over, 0.0, w)
        # DART (Laskey et al. 2017): noise on what is flown, not on the labels, widens the states
        # the expert is asked about to those near its path that a student's errors lead to.
        noisy = np.clip(a + cfg.action_noise * noise.standard_normal(a.shape), -1.0, 1.0)
        a = np.where(a < quiet_below, a, noisy)
        xs.append(x)
        ys.append(label)
        ws.append(w)
        obs, _, term, trunc, info = venv.step(a.astype(np.float32))
        if "failure_time" in info:
            ft = np.asarray(info["failure_time"], dtype=np.float64)
        t += dt
        j = k - (steps - err.shape[1])
        if j >= 0:
            if cfg.success == "arrest":
                e = 0.5 * np.maximum(np.abs(obs[:, 5]) / 0.5, np.linalg.norm(obs[:, 3:5], axis=1) / 1.0)
            else:
                e = np.linalg.norm(obs[:, 0:3], axis=1)
            err[:, j] = np.where(first, e, 0.0)  # a crashed env fails anyway
        done = term | trunc
        crashed |= first & term
        first &= ~done
        t[done] = 0.0
        starts = done
    return {"x": np.concatenate(xs), "y": np.concatenate(ys).astype(np.float32), "w": np.concatenate(ws).astype(np.float32),
            "final_err": err, "crashed": crashed, "altitude_loss": start_z - lowest_z}


def _action_error(pred: Any, label: Any, one_sided: bool) -> Any:
    """Prediction minus label (torch tensors); `one_sided`: see `DaggerConfig.one_sided_at_bounds`."""
    if not one_sided:
        return pred - label
    import torch

    err = pred - label
    err = torch.where(label >= 1.0, torch.clamp(err, max=0.0), err)
    return torch.where(label <= -1.0, torch.clamp(err, min=0.0), err)


def dagger(cfg: DaggerConfig, out: str | Path, say: Callable[[str], None] = print) -> Path:
    """Runs DAgger per `cfg`; writes the policy folder `out` (model.zip, vecnormalize.npz and
    .pkl, config.yml, train_log.csv, summary.json) and returns it."""
    import torch
    from stable_baselines3 import PPO

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)
    groups = _condition_groups(cfg)
    venvs = [gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="same_step", **kw)
             for env_id, kw, n in groups]
    venv = venvs[0]
    experts = [_expert(cfg, v) for v in venvs]
    residuals = [_residual(cfg, v) for v in venvs]
    feats = HistoryFeatures(env_config(venv).control_hz, **cfg.features)
    group_feats = [feats] + [HistoryFeatures(env_config(v).control_hz, **cfg.features) for v in venvs[1:]]
    model = PPO("MlpPolicy", _spaces_env(feats.size), seed=cfg.seed, device="cpu",
                policy_kwargs={"net_arch": {"pi": list(cfg.net_arch), "vf": list(cfg.net_arch)},
                               "activation_fn": torch.nn.Tanh, "log_std_init": -2.0})
    norm: _Normalizer | None = None
    if cfg.init_from is not None:
        model.policy.load_state_dict(PPO.load(str(Path(cfg.init_from) / "model.zip"), device="cpu").policy.state_dict())
        norm = _Normalizer.load(Path(cfg.init_from))
    policy = model.policy
    optim = torch.optim.Adam(policy.parameters(), lr=cfg.learning_rate)

    def mean_action(x: torch.Tensor) -> torch.Tensor:
        latent = policy.mlp_extractor.forward_actor(policy.extract_features(x))
        return policy.action_net(latent)

    def act(x: np.ndarray) -> np.ndarray:
        assert norm is not None
        with torch.no_grad():
            return np.clip(mean_action(torch.as_tensor(norm(x))).numpy(), -1.0, 1.0)

    data_x, data_y, data_w = [], [], []
    log = []
    t0 = time.perf_counter()
    for r in range(cfg.first_round, cfg.first_round + cfg.rounds):
        flies = np.zeros(cfg.num_envs, dtype=bool)
        if cfg.init_from is None:
            flies[: int(round(cfg.beta ** r * cfg.num_envs))] = True
        parts, start = [], 0
        for g, (v, ex, fe, res) in enumerate(zip(venvs, experts, group_feats, residuals)):
            fl = flies[start:start + v.num_envs]
            start += v.num_envs
            parts.append(_rollout(v, ex, fe, None if not (~fl).any() else act, fl, cfg.seed * 1000 + r + 100_000 * g, cfg, res))
        roll = parts[0] if len(parts) == 1 else {k: np.concatenate([q[k] for q in parts]) for k in parts[0]}
        if norm is None:
            norm = _Normalizer(roll["x"], cfg.clip_obs, feats.typical_scale())
        student = ~flies
        ok = (roll["final_err"].max(axis=1) < 0.5) & ~roll["crashed"]
        data_x.append(norm(roll["x"]))
        data_y.append(roll["y"])
        data_w.append(roll["w"])
        x = torch.as_tensor(np.concatenate(data_x))
        y = torch.as_tensor(np.concatenate(data_y))
        w = torch.as_tensor(np.concatenate(data_w))
        gen = torch.Generator().manual_seed(cfg.seed * 1000 + r)
        losses = []
        for _ in range(cfg.epochs):
            perm = torch.randperm(len(x), generator=gen)
            for i in range(0, len(x), cfg.batch_size):
                idx = perm[i:i + cfg.batch_size]
                loss = (w[idx, None] * _action_error(mean_action(x[idx]), y[idx], cfg.one_sided_at_bounds) ** 2).sum() / (4.0 * w[idx].sum())
                optim.zero_grad()
                loss.backward()
                optim.step()
                losses.append(float(loss.detach()))
        row = {"round": r, "samples": int(len(x)), "expert_envs": int(flies.sum()),
               "student_success": float(ok[student].mean()) if student.any() else float("nan"),
               "student_crashes": float(roll["crashed"][student].mean()) if student.any() else float("nan"),
               "student_loss_median_m": float(np.median(roll["altitude_loss"][student])) if student.any() else float("nan"),
               "expert_success": float(ok[flies].mean()) if flies.any() else float("nan"),
               "loss": float(np.mean(losses[-max(1, len(losses) // cfg.epochs):])), "wall_s": round(time.perf_counter() - t0, 1)}
        log.append(row)
        say(json.dumps(row))
        # the folder holds a usable policy after every round: a run stopped early keeps its last
        _write(out, model, norm, feats, cfg, log, time.perf_counter() - t0)
    for v in venvs:
        v.close()
    return out


def _residual(cfg: DaggerConfig, venv: Any) -> ResidualSpinUp | None:
    """The schedule the network corrects (`residual_scale` > 0): the shipped one, as it flies."""
    if cfg.residual_scale <= 0.0:
        return None
    shipped = spin_up_folder.shipped()
    return ResidualSpinUp(shipped.schedule, shipped.vehicle, 1.0 / shipped.dt, scale=cfg.residual_scale)


def _condition_groups(cfg: DaggerConfig) -> list[tuple[str, dict[str, Any], int]]:
    """(env id, keywords, envs) per condition of `cfg.conditions` (`env_id` alone without any),
    `num_envs` split as evenly as it goes, the first groups taking the remainder."""
    conds = list(cfg.conditions) or [{}]
    if len(conds) > cfg.num_envs:
        raise ValueError(f"conditions: at most num_envs = {cfg.num_envs} of them, got {len(conds)}")
    out = []
    for k, c in enumerate(conds):
        n = cfg.num_envs // len(conds) + (1 if k < cfg.num_envs % len(conds) else 0)
        if isinstance(c, str):
            out.append((c, dict(cfg.env_kwargs), n))
        elif isinstance(c, dict):
            out.append((cfg.env_id, {**cfg.env_kwargs, **c}, n))
        else:
            raise TypeError(f"conditions[{k}]: expected an env id or a dict of env keywords, got {type(c).__name__}")
    return out


def _write(out: Path, model: Any, norm: _Normalizer, feats: HistoryFeatures, cfg: DaggerConfig, log: list[dict[str, Any]],
           wall_s: float) -> None:
    """The policy folder as of the latest round."""
    model.save(str(out / "model.zip"))
    export_network(out, model)
    norm.save(out, feats.size)
    with open(out / "train_log.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(log[0]))
        wr.writeheader()
        wr.writerows(log)
    residual = {}
    if cfg.residual_scale > 0.0:
        spin_up_folder.shipped().schedule.save(out / BASE_SCHEDULE_FILE)
        residual = {"residual": {"base": "spin-up", "scale": float(cfg.residual_scale)}}
    write_yaml(out / "config.yml", {
        "env_id": cfg.env_id, "algo": "ppo", "seed": cfg.seed, "imitation": "dagger",
        "env_kwargs": dict(cfg.env_kwargs), "features": {"kind": "history", **feats.settings()}, **residual,
        "dagger": asdict(cfg), "expert": {"name": {"recovery": "RecoveryController told the truth (PrivilegedRecovery)",
                                                   "spin-up": "DetectedSpinUp over PrivilegedRecovery",
                                                   "indi": "IndiController told the truth (PrivilegedIndi)",
                                                   "planner": "PlannedSpinUp told the vehicle (PrivilegedPlanner)"}.get(cfg.expert, cfg.expert),
                                          "options": dict(cfg.expert_options) if cfg.expert == "planner"
                                          else {"thrust_model": "obs", **cfg.expert_options}},
    })
    write_json(out / "summary.json", {"rounds": log, "wall_s": round(wall_s, 1)})


def train(args: Any, hp: dict[str, Any], run: Path) -> Path:
    """`training/train.py --algo dagger`: the file's `dagger` entry (DaggerConfig's fields, plus
    `env_kwargs`), with `--num-envs`, `--seed`, `--env-kwargs` and `--torch-threads` on top."""
    hp = dict(hp)
    known = {f for f in DaggerConfig.__dataclass_fields__} - {"env_id", "seed"}
    unknown = sorted(set(hp) - known)
    if unknown:
        raise ValueError(f"dagger hyperparameters: unknown {unknown}; known: {sorted(known)}")
    env_kwargs = {**(hp.pop("env_kwargs", None) or {}), **json.loads(args.env_kwargs)}
    cfg = DaggerConfig(args.env_id, env_kwargs=env_kwargs, seed=args.seed, **hp)
    if args.num_envs is not None:
        cfg.num_envs = args.num_envs
    if args.trained_agent is not None:
        cfg.init_from = args.trained_agent
    cfg.torch_threads = args.torch_threads
    return dagger(cfg, run)
