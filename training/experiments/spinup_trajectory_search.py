"""What the physics allows: a trajectory search for the three-lost spin-up from the
nominal, unperturbed hover start of `propfail/LoseThree-v0`, over solution families other than
the shipped law's (RESULTS.md, section 6, "Three lost from hover: what the physics allows").

    # stage 1: five families from their initial means (815 s wall, single-threaded, under
    # nice -n 19 on the shared 2-core machine; writes results/experiments/spinup_trajectory/)
    nice -n 19 env OMP_NUM_THREADS=1 RAYON_NUM_THREADS=1 \
        python training/experiments/spinup_trajectory_search.py --seed 0 --generations 450 --popsize 40
    # stage 2: local restarts of the three families that held, from stage 1's bests (276 s)
    nice -n 19 env OMP_NUM_THREADS=1 RAYON_NUM_THREADS=1 \
        python training/experiments/spinup_trajectory_search.py --seed 1 --generations 200 --popsize 40 \
        --families bangbang tvlinear lsteer --restart-from results/experiments/spinup_trajectory/summary.json \
        --sigma0 0.15 --out results/experiments/spinup_trajectory/stage2
    # the idealised floor quoted in RESULTS.md (instant)
    python training/experiments/spinup_trajectory_search.py --bound
    # another vehicle's start (--vehicle: overrides of the paper's at 7.6 N), e.g. I_zz x 0.85
    python training/experiments/spinup_trajectory_search.py --vehicle '{"inertia_total": [0.0032, 0.0032, 0.004675]}' \
        --families bangbang lsteer --restart-from results/experiments/spinup_trajectory/stage2/summary.json --out OUT

The start: `mass_scale=1, inertia_scale=1, init_tilt_max=0, init_rate_max=0, init_vel_max=0,
random_yaw=False` (f_max 7.6 N, RK4 at 1 ms, 100 Hz control, 20 s): every episode is the same
one, so each candidate is flown once and the search is deterministic (CMA-ES seeded, the batch
is bit-identical for any batch size).

Every candidate flies propeller 1 (the only one left) by its family's law until the paper's LQR
takes over, latched, exactly as `propfail.policies.spinup.law.SpinUpPolicy` hands over: once the body rates
are within `rate_err` of the periodic solution's and the angular momentum's direction has a
vertical component above `up`, for 0.3 s; the LQR then holds the position where that happened.
Families (theta -> the law; each family also searches `rate_err` and `up`):

- `bangbang`: open loop, bang-bang: alternating full/minimum thrust arcs whose K = 18 durations
  are searched (a control step that a switch cuts gets the mean command), then the shipped
  hover law's feedback (tanh(w . phi / 2), its 13 weights) until the hand-over. Started from the switching pattern of the 64.9 m trajectory
  (data/spinup-best-nominal.npz: 0.45 s full, 0.41 s coast, pulses, full from 1.87 s).
- `bangbang_long`: the same, first burst at least 0.6 s (started from 0.8 s full, 0.2 s coast,
  six 50/30 ms pulses).
- `tvlinear`: time-varying linear feedback: a full-thrust burst of searched length, then
  a = tanh(w(t) . phi / 2) on the shipped law's 13 body-frame features
  (`propfail.policies.spinup.law.spin_up_features`), w(t) piecewise linear between 4 knots at burst end
  + (0, 0.4, 0.9, 1.6) s, constant after (55 numbers); started from the shipped hover law
  (which loses 76.2 m here).
- `lsteer`: world-frame angular-momentum steering (pulses as a function of the attitude/rates
  phase): after a burst, a = tanh(c0 + c1 s_L + c2 q/50 + c3 n_z) with
  s_L = (L* - L_w) . tau_w / |L*| the rate at which full thrust turns the world-frame angular
  momentum L_w towards L* = (0, 0, L_T) (tau_w the thrust's torque direction in the world),
  q/50 the tumble-damping term of docs/three-lost-spin-up.md, n_z the body z axis' vertical
  component; c(t) piecewise linear between 4 knots at burst end + (0, 0.5, 1.0, 2.0) s
  (20 numbers).
- `lsteer_long`: the same with the burst at least 0.7 s.

Cost per candidate (as `propfail.training.search`): altitude lost (m) if the evaluation's ARREST
rule holds (|v_z| < 0.5 m/s and |v_xy| < 1 m/s over the last 2 s, no termination, <= 100 m
lost), else + 30 + 5 min(max |v_z| of the last 2 s, 10); a termination 350 + 100 x (share of
the episode not flown). The best successful candidate of each family is kept (the episode is
deterministic, so its flown loss is its value). The overall best is written as
`best_trajectory.npz` (the keys of data/spinup-best-nominal.npz), re-flown at physics_dt = 0.5 ms (closed
loop) and replayed open loop from its recorded commands; `best_vs_known.png` compares it with
the 64.9 m trajectory; `summary.json` holds per family the parameters, best loss, evaluations,
wall time and seed.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import propfail  # noqa: F401  (registers the ids)
from propfail import OBS, STATE
from propfail.policies.lqr import LqrPolicy
from propfail.policies.spinup.law import L_UP, N_FEATURES, SpinUpSchedule, spin_up_features
from propfail.envs.success import ARREST

ENV_ID = "propfail/LoseThree-v0"
#: The nominal, unperturbed hover start (the start of data/spinup-best-nominal.npz).
NOMINAL = dict(mass_scale=1.0, inertia_scale=1.0, init_tilt_max=0.0, init_rate_max=0.0, init_vel_max=0.0,
               random_yaw=False)
#: `--vehicle`: overrides of the task's vehicle (the paper's at 7.6 N) for the start, e.g. another
#: inertia ratio; empty: the task's own.
START_VEHICLE: dict = {}
REPO = Path(__file__).resolve().parents[2]
KNOWN = REPO / "data" / "spinup-best-nominal.npz"  # the 64.9 m trajectory (data/README.md)
SHIPPED = REPO / "python" / "propfail" / "policies" / "shipped" / "LoseThree-v0" / "policy.json"
HOLD_S = 0.3  # the hand-over's hold time, as the shipped law
TB_KNOTS = np.array([0.0, 0.4, 0.9, 1.6])  # tvlinear knots after the burst (s)
LS_KNOTS = np.array([0.0, 0.5, 1.0, 2.0])  # lsteer knots after the burst (s)
N_ARCS = 18
ARC_SCALE = 0.05  # s per unit of theta for the arc durations


def _handover_theta(rate_err: float, up: float) -> list[float]:
    return [(rate_err - 18.0) / 3.0, (up - 0.99) / 0.01]


def _handover(th0: float, th1: float) -> tuple[float, float]:
    """theta -> (rate_err rad/s, up), O(1) scaled around the shipped hover law's 18.7 rad/s / 0.99."""
    return max(0.5, 18.0 + 3.0 * th0), float(np.clip(0.99 + 0.01 * th1, -1.0, 0.9995))


# ---------------------------------------------------------------------------------------------
# families: theta (what CMA-ES moves) <-> parameters, and the initial means


class Family:
    name = ""
    describe = ""

    def __init__(self, x0: np.ndarray, sigma0: float):
        self.x0, self.sigma0 = np.asarray(x0, dtype=float), sigma0

    @property
    def dim(self) -> int:
        return self.x0.size

    def params(self, theta: np.ndarray) -> dict:
        raise NotImplementedError


class BangBang(Family):
    """Arc durations d_i = max(0, ARC_SCALE * theta_i) (+ min_first for the first arc)."""

    def __init__(self, name: str, arcs: list[float], min_first: float, sigma0: float = 0.3):
        self.name, self.min_first = name, min_first
        self.describe = (f"open-loop bang-bang: {N_ARCS} alternating full/min arcs (first >= {min_first} s), "
                         "then the shipped hover law's feedback until the LQR hand-over")
        arcs = list(arcs) + [0.0] * (N_ARCS - len(arcs))
        x0 = np.array([(arcs[0] - min_first) / ARC_SCALE] + [a / ARC_SCALE for a in arcs[1:N_ARCS]] + [0.0, 0.0])
        super().__init__(x0, sigma0)

    def params(self, theta):
        d = np.maximum(0.0, ARC_SCALE * np.asarray(theta[:N_ARCS]))
        d[0] += self.min_first
        rate_err, up = _handover(theta[N_ARCS], theta[N_ARCS + 1])
        return {"family": self.name, "arcs_s": d.tolist(), "rate_err": rate_err, "up": up}

    def theta(self, p):
        d = np.array(p["arcs_s"], dtype=float)
        d[0] -= self.min_first
        return np.concatenate([d / ARC_SCALE, _handover_theta(p["rate_err"], p["up"])])


class TvLinear(Family):
    def __init__(self, name: str, shipped: dict, sigma0: float = 0.4):
        self.name = name
        self.describe = ("burst, then time-varying linear feedback tanh(w(t).phi/2) on the shipped law's 13 features, "
                         f"w piecewise linear between knots at burst end + {TB_KNOTS.tolist()} s")
        self.w0 = np.asarray(shipped["weights"], dtype=float)
        t_b = shipped["full_thrust_s"]
        h0 = [(shipped["handover_rate_error"] - 18.0) / 3.0, (shipped["handover_up"] - 0.99) / 0.01]
        super().__init__(np.concatenate([[(t_b - 0.4) / 0.1], h0, np.zeros(4 * N_FEATURES)]), sigma0)

    def params(self, theta):
        t_b = max(0.0, 0.4 + 0.1 * theta[0])
        rate_err, up = _handover(theta[1], theta[2])
        w = self.w0[None, :] + 4.0 * np.asarray(theta[3:]).reshape(4, N_FEATURES)
        return {"family": self.name, "burst_s": t_b, "knots_s": (t_b + TB_KNOTS).tolist(), "weights": w.tolist(),
                "rate_err": rate_err, "up": up}

    def theta(self, p):
        w = (np.asarray(p["weights"], dtype=float) - self.w0[None, :]) / 4.0
        return np.concatenate([[(p["burst_s"] - 0.4) / 0.1], _handover_theta(p["rate_err"], p["up"]), w.ravel()])


class LSteer(Family):
    def __init__(self, name: str, min_burst: float, burst0: float, sigma0: float = 0.5):
        self.name, self.min_burst = name, min_burst
        self.describe = ("burst (>= %g s), then tanh(c0 + c1 s_L + c2 q/50 + c3 n_z), world-frame angular-momentum "
                         "steering towards (0, 0, L_T); c piecewise linear between knots at burst end + %s s"
                         % (min_burst, LS_KNOTS.tolist()))
        c0 = np.tile([0.0, 4.0, 2.0, 0.0], 4)
        c0[-4] = 3.0  # full thrust by the last knot (the spin axis comes up at full thrust)
        super().__init__(np.concatenate([[(burst0 - min_burst) / 0.1, 0.0, 0.0, 0.0], c0 / 2.0]), sigma0)

    def params(self, theta):
        t_b = self.min_burst + max(0.0, 0.1 * theta[0])
        l_t = 0.23 * math.exp(0.3 * float(np.clip(theta[1], -8, 8)))
        rate_err, up = _handover(theta[2], theta[3])
        c = 2.0 * np.asarray(theta[4:]).reshape(4, 4)
        return {"family": self.name, "burst_s": t_b, "L_target": l_t, "knots_s": (t_b + LS_KNOTS).tolist(),
                "coefficients": c.tolist(), "rate_err": rate_err, "up": up}

    def theta(self, p):
        return np.concatenate([[(p["burst_s"] - self.min_burst) / 0.1, math.log(p["L_target"] / 0.23) / 0.3],
                               _handover_theta(p["rate_err"], p["up"]), np.asarray(p["coefficients"], dtype=float).ravel() / 2.0])


def families(known: np.lib.npyio.NpzFile) -> list[Family]:
    a = np.asarray(known["action1"], dtype=float)
    # the known trajectory's switching pattern up to its last switch before 2 s
    s = np.where(a[:200] > 0.0, 1, -1)
    cuts = np.concatenate([[0], np.flatnonzero(np.diff(s)) + 1]) * 0.01
    arcs = list(np.diff(cuts))
    shipped = json.loads(SHIPPED.read_text())["regimes"][0]["law"]
    return [
        BangBang("bangbang", arcs[:N_ARCS], 0.0),
        BangBang("bangbang_long", [0.8 - 0.6, 0.2] + [0.05, 0.03] * 6, 0.6),
        TvLinear("tvlinear", shipped),
        LSteer("lsteer", 0.0, 0.45),
        LSteer("lsteer_long", 0.7, 0.8),
    ]


# ---------------------------------------------------------------------------------------------
# flying a batch of candidates (each env its own family and parameters)


def _interp_knots(t: np.ndarray, knots: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Per env piecewise-linear interpolation: t (n,), knots (n, K), values (n, K, F) -> (n, F)."""
    K = knots.shape[1]
    j = np.clip((t[:, None] >= knots).sum(axis=1) - 1, 0, K - 1)  # last knot <= t
    j1 = np.minimum(j + 1, K - 1)
    n = np.arange(len(t))
    k0, k1 = knots[n, j], knots[n, j1]
    w = np.where(k1 > k0, np.clip((t - k0) / np.maximum(k1 - k0, 1e-9), 0.0, 1.0), 0.0)
    return values[n, j] * (1 - w)[:, None] + values[n, j1] * w[:, None]


def _bangbang_table(arcs: np.ndarray, steps: int, dt: float) -> np.ndarray:
    """(n, K) arc durations -> (n, steps) commands: the mean of +1 (even arcs, and after the last) and
    -1 (odd arcs) over each control step."""
    n = arcs.shape[0]
    edges = np.concatenate([np.zeros((n, 1)), np.cumsum(arcs, axis=1)], axis=1)  # (n, K+1)
    t0 = np.arange(steps) * dt
    t1 = t0 + dt
    full = np.zeros((n, steps))
    for i in range(arcs.shape[1]):
        if i % 2 == 0:
            lo, hi = edges[:, i:i + 1], edges[:, i + 1:i + 2]
            full += np.clip(np.minimum(t1, hi) - np.maximum(t0, lo), 0.0, None)
    full += np.clip(t1 - np.maximum(t0, edges[:, -1:]), 0.0, dt)
    return 2.0 * full / dt - 1.0


class Batch:
    """Candidates (a list of params dicts) flown side by side from the nominal start."""

    def __init__(self, plist: list[dict], cfg, steps: int):
        self.n, self.dt, self.vehicle = len(plist), cfg.control_dt, cfg.vehicle
        fam = np.array([p["family"] for p in plist])
        self.rate_err = np.array([p["rate_err"] for p in plist])
        self.up = np.array([p["up"] for p in plist])
        self.a_open = np.ones((self.n, 300))  # bang-bang table (the first 3 s), else unused
        self.bb = np.flatnonzero(np.char.startswith(fam, "bangbang"))
        if self.bb.size:
            arcs = np.array([plist[i]["arcs_s"] for i in self.bb])
            self.a_open[self.bb] = _bangbang_table(arcs, 300, self.dt)
            self.bb_end = arcs.sum(axis=1)
            self.bb_w = np.asarray(json.loads(SHIPPED.read_text())["regimes"][0]["law"]["weights"], dtype=float)
        self.tv = np.flatnonzero(fam == "tvlinear")
        if self.tv.size:
            self.tv_burst = np.array([plist[i]["burst_s"] for i in self.tv])
            self.tv_knots = np.array([plist[i]["knots_s"] for i in self.tv])
            self.tv_w = np.array([plist[i]["weights"] for i in self.tv])
        self.ls = np.flatnonzero(np.char.startswith(fam, "lsteer"))
        if self.ls.size:
            self.ls_burst = np.array([plist[i]["burst_s"] for i in self.ls])
            self.ls_knots = np.array([plist[i]["knots_s"] for i in self.ls])
            self.ls_c = np.array([plist[i]["coefficients"] for i in self.ls])
            self.ls_lt = np.array([plist[i]["L_target"] for i in self.ls])
        self.lqr = LqrPolicy(cfg.vehicle, (2, 3, 4), cfg.control_hz)
        self.omega_star = np.asarray(self.lqr.equilibrium[1], dtype=np.float64)
        self.count = np.zeros(self.n, dtype=np.int64)
        self.latched = np.zeros(self.n, dtype=bool)
        self.hold = np.zeros((self.n, 3))
        self.hold_steps = max(1, round(HOLD_S / self.dt))
        v = cfg.vehicle
        tau = np.array([0.0, -v.arm_length, v.kappa_tau])
        self.tau_b = tau / np.linalg.norm(tau)

    def law(self, k: int, x: np.ndarray, phi: np.ndarray) -> np.ndarray:
        t = k * self.dt
        a = np.ones(self.n)
        if self.bb.size:
            fb = np.tanh(0.5 * np.clip(phi[self.bb] @ self.bb_w, -60.0, 60.0))
            ol = self.a_open[self.bb, k] if k < self.a_open.shape[1] else np.ones(self.bb.size)
            a[self.bb] = np.where(t < self.bb_end, ol, fb)
        if self.tv.size:
            tt = np.full(self.tv.size, t)
            w = _interp_knots(tt, self.tv_knots, self.tv_w)
            u = np.tanh(0.5 * np.clip(np.einsum("nf,nf->n", phi[self.tv], w), -60.0, 60.0))
            a[self.tv] = np.where(t < self.tv_burst, 1.0, u)
        if self.ls.size:
            xs, ph = x[self.ls], phi[self.ls]
            R = xs[:, OBS["rot"]].reshape(-1, 3, 3)
            v = self.vehicle
            ixx, iyy, izz = v.inertia_total
            rates = xs[:, OBS["rates"]]
            w1 = -np.sqrt(np.maximum(xs[:, OBS["thrust"]][:, 0], 0.0) / v.kappa_f)
            L_b = np.stack([ixx * rates[:, 0], iyy * rates[:, 1], izz * rates[:, 2] + v.prop_inertia[1] * w1], axis=1)
            L_w = np.einsum("nij,nj->ni", R, L_b)
            tau_w = np.einsum("nij,j->ni", R, self.tau_b)
            target = np.zeros_like(L_w)
            target[:, 2] = self.ls_lt
            s_l = ((target - L_w) * tau_w).sum(axis=1) / self.ls_lt
            feats = np.stack([np.ones(self.ls.size), s_l, rates[:, 1] / 50.0, R[:, 2, 2]], axis=1)
            c = _interp_knots(np.full(self.ls.size, t), self.ls_knots, self.ls_c)
            u = np.tanh(np.clip((c * feats).sum(axis=1), -30.0, 30.0))
            a[self.ls] = np.where(t < self.ls_burst, 1.0, u)
        return a

    def act(self, k: int, obs: np.ndarray) -> np.ndarray:
        x = obs.astype(np.float64)
        rates, pos = x[:, OBS["rates"]], x[:, OBS["pos"]]
        phi = spin_up_features(x, self.vehicle)
        a_law = self.law(k, x, phi)
        near = (np.linalg.norm(rates - self.omega_star, axis=1) < self.rate_err) & (phi[:, L_UP] > self.up)
        self.count = np.where(near & ~self.latched, self.count + 1, 0)
        self.latched |= self.count >= self.hold_steps
        self.hold = np.where(self.latched[:, None], self.hold, pos)
        o_lqr = obs.copy()
        o_lqr[:, OBS["pos"]] = (pos - self.hold).astype(np.float32)
        a_lqr, _ = self.lqr.predict(o_lqr, episode_start=np.full(self.n, k == 0), deterministic=True)
        act = np.full((self.n, 4), -1.0, dtype=np.float32)
        act[:, 0] = a_law
        return np.where(self.latched[:, None], np.asarray(a_lqr, dtype=np.float32), act)


def make_venv(n: int, **kw):
    if START_VEHICLE:
        kw = {"vehicle": propfail.Vehicle.paper(**{"f_max": 7.6, **START_VEHICLE}), **kw}
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", num_threads=1,
                        autoreset_mode=gym.vector.AutoresetMode.DISABLED, **NOMINAL, **kw)


def fly(plist: list[dict], record: bool = False, actions: np.ndarray | None = None, **kw) -> dict:
    """Flies the candidates (or, with `actions` (T,), replays propeller 1's commands open loop on one
    env); returns per env cost, loss, success, terminated, and with `record` the trajectories."""
    n = len(plist) if actions is None else 1
    venv = make_venv(n, **kw)
    cfg = venv.config
    steps = cfg.max_episode_steps
    obs, _ = venv.reset(seed=0)
    z0 = venv.batch.states()[:, STATE["pos"]][:, 2].copy()
    ctrl = Batch(plist, cfg, steps) if actions is None else None
    alive = np.ones(n, dtype=bool)
    term = np.zeros(n, dtype=bool)
    zmin = np.zeros(n)
    flown = np.zeros(n, dtype=np.int64)
    tail = ARREST.tail_steps(cfg.control_dt)
    settled = np.ones(n, dtype=bool)
    vz_tail = np.zeros(n)
    rec = {k: [] for k in ("action1", "thrust1", "z", "vz", "pos", "rates", "up_body", "latched")} if record else None
    for k in range(steps):
        if ctrl is not None:
            act = ctrl.act(k, obs)
        else:
            act = np.full((1, 4), -1.0, dtype=np.float32)
            act[0, 0] = actions[k]
        obs, _, te, tr, _ = venv.step(act)
        z = venv.batch.states()[:, STATE["pos"]][:, 2] - z0
        zmin = np.where(alive, np.minimum(zmin, z), zmin)
        flown += alive
        term |= te & alive
        if k >= steps - tail:
            vel = obs[:, OBS["vel"]]
            settled &= ARREST.settled(obs)
            vz_tail = np.maximum(vz_tail, np.abs(vel[:, 2]))
        if record:
            rec["action1"].append(act[:, 0].copy())
            rec["thrust1"].append(obs[:, OBS["thrust"]][:, 0].astype(np.float64))
            rec["z"].append(z.copy())
            rec["vz"].append(obs[:, OBS["vel"]][:, 2].astype(np.float64))
            rec["pos"].append(obs[:, OBS["pos"]].astype(np.float64))
            rec["rates"].append(obs[:, OBS["rates"]].astype(np.float64))
            rec["up_body"].append(obs[:, OBS["rot"]].reshape(-1, 3, 3)[:, 2, :].astype(np.float64))
            rec["latched"].append(ctrl.latched.copy() if ctrl is not None else np.zeros(1, dtype=bool))
        alive &= ~(te | tr)
        if not alive.any():
            break
    venv.close()
    loss = -zmin
    success = ~term & (flown == steps) & settled & (loss <= ARREST.max_altitude_loss)
    cost = np.where(term, 350.0 + 100.0 * (1.0 - flown / steps), loss + 30.0 * ~success + 5.0 * np.minimum(vz_tail, 10.0))
    out = {"cost": cost, "loss": loss, "success": success, "terminated": term}
    if record:
        out["trajectory"] = {k: np.stack(v) for k, v in rec.items()}
        out["t"] = (np.arange(len(rec["z"])) + 1) * cfg.control_dt
    return out


# ---------------------------------------------------------------------------------------------


def search(fams: list[Family], generations: int, popsize: int, seed: int) -> dict:
    """One CMA-ES per family, all families' populations flown in one batch per generation."""
    import cma

    es = [cma.CMAEvolutionStrategy(f.x0, f.sigma0, {"popsize": popsize, "seed": seed + 1 + i, "verbose": -9})
          for i, f in enumerate(fams)]
    best = {f.name: {"cost": math.inf, "loss": None, "params": None, "theta": None, "generation": None} for f in fams}
    evals = {f.name: 0 for f in fams}
    wall = {f.name: 0.0 for f in fams}
    curve = []
    # the initial means first (generation -1)
    thetas0 = [f.x0 for f in fams]
    r0 = fly([f.params(th) for f, th in zip(fams, thetas0)])
    init = {f.name: {"cost": float(r0["cost"][i]), "loss": float(r0["loss"][i]), "success": bool(r0["success"][i])}
            for i, f in enumerate(fams)}
    print("[init]", json.dumps(init), flush=True)
    for g in range(generations):
        t0 = time.time()
        asks = [e.ask() for e in es]
        plist = [f.params(th) for f, th_list in zip(fams, asks) for th in th_list]
        r = fly(plist)
        dt = time.time() - t0
        row = [g]
        for i, (f, e) in enumerate(zip(fams, es)):
            sl = slice(i * popsize, (i + 1) * popsize)
            c = r["cost"][sl]
            e.tell(asks[i], list(c))
            evals[f.name] += popsize
            wall[f.name] += dt / len(fams)
            j = int(np.argmin(c))
            if c[j] < best[f.name]["cost"]:
                best[f.name].update(cost=float(c[j]), loss=float(r["loss"][sl][j]), success=bool(r["success"][sl][j]),
                                    params=plist[i * popsize + j], theta=[float(v) for v in asks[i][j]], generation=g)
            row += [round(float(c.min()), 3), round(best[f.name]["cost"], 3), round(float(e.sigma), 4)]
        curve.append(row)
        if g % 10 == 0 or g == generations - 1:
            print(f"[gen {g}] {dt:.2f} s  " + "  ".join(f"{f.name} {best[f.name]['cost']:.2f}" for f in fams), flush=True)
    return {"best": best, "evals": evals, "wall": wall, "init": init, "curve": curve}


def idealised_bound(vehicle, dt: float = 1e-3) -> float:
    """A back-of-the-envelope floor, not reachable: full thrust from t = 0 (the fastest yaw build-up,
    r' = (kappa_tau f - gamma r) / I_zz) while the vehicle sits at every instant on the relative
    equilibrium of its current r (spin axis vertical, p* = b f / k, body z axis' vertical component
    r / |omega|; no vertical thrust while k <= 0). Returns the altitude lost (m)."""
    m, g, l = vehicle.mass, vehicle.gravity, vehicle.arm_length
    ixx, _, izz = vehicle.inertia_total
    f = vehicle.f_max
    r = v = z = zmin = t = 0.0
    while t < 20.0:
        k = ((izz - ixx) * r - vehicle.prop_inertia[1] * math.sqrt(f / vehicle.kappa_f)) / ixx
        n_z = r / math.hypot(l / ixx * f / k, r) if k > 0 else 0.0
        r += dt * (vehicle.kappa_tau * f - vehicle.gamma * r) / izz
        v += dt * (f * n_z / m - g)
        z += dt * v
        zmin, t = min(zmin, z), t + dt
        if v > 0.0 and t > 1.0:
            break
    return -zmin


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--generations", type=int, default=450)
    ap.add_argument("--popsize", type=int, default=40)
    ap.add_argument("--families", nargs="*", default=None, help="subset of the family names")
    ap.add_argument("--restart-from", default=None,
                    help="a summary.json: start each family from its best theta there (a second, local stage)")
    ap.add_argument("--sigma0", type=float, default=None, help="override every family's initial step size")
    ap.add_argument("--known", default=str(KNOWN), help="the 64.9 m trajectory (data/spinup-best-nominal.npz)")
    ap.add_argument("--out", default=str(REPO / "results" / "experiments" / "spinup_trajectory"))
    ap.add_argument("--bound", action="store_true", help="print the idealised floor (idealised_bound) and stop")
    ap.add_argument("--vehicle", default="{}", help="JSON overrides of the start's vehicle (the paper's at 7.6 N), e.g. "
                    "'{\"inertia_total\": [0.0032, 0.0032, 0.004675]}'; the laws see it too (a physical limit, not a policy)")
    args = ap.parse_args(argv)
    START_VEHICLE.update(json.loads(args.vehicle))
    if args.bound:
        v = make_venv(1).config.vehicle
        print(f"idealised floor: {idealised_bound(v):.1f} m")
        return
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    known = np.load(args.known)
    fams = [f for f in families(known) if args.families is None or f.name in args.families]
    if args.restart_from:
        prev = json.loads(Path(args.restart_from).read_text())["families"]
        for f in fams:
            if prev.get(f.name, {}).get("best_params") is not None:
                f.x0 = f.theta(prev[f.name]["best_params"])
    if args.sigma0 is not None:
        for f in fams:
            f.sigma0 = args.sigma0
    t_start = time.time()
    res = search(fams, args.generations, args.popsize, args.seed)
    search_wall = time.time() - t_start

    # the overall best: re-flown with logs, at 0.5 ms, and replayed open loop
    ok = [f.name for f in fams if res["best"][f.name].get("success")]
    pool = ok or [f.name for f in fams]
    name = min(pool, key=lambda n: res["best"][n]["cost"])
    p = res["best"][name]["params"]
    r = fly([p], record=True)
    traj = {k: v[:, 0] for k, v in r["trajectory"].items()}
    half = fly([p], physics_dt=0.0005)
    replay = fly([p], actions=traj["action1"])
    np.savez_compressed(out / "best_trajectory.npz", t=r["t"], action1=traj["action1"].astype(np.float32),
                        thrust1=traj["thrust1"], z=traj["z"], vz=traj["vz"], pos=traj["pos"], rates=traj["rates"],
                        up_body=traj["up_body"], latched=traj["latched"], loss_m=np.float64(r["loss"][0]))
    # the known trajectory replayed here, open loop (checks the start and the physics are the same)
    known_replay = fly([p], actions=np.asarray(known["action1"], dtype=np.float32))

    summary = {
        "command": "python training/experiments/spinup_trajectory_search.py " + " ".join(
            (argv if argv is not None else __import__("sys").argv[1:])),
        "env_id": ENV_ID, "start": NOMINAL, "start_vehicle": START_VEHICLE, "physics_dt_s": 0.001, "control_hz": 100, "seed": args.seed,
        "cost": "loss if ARREST success else loss + 30 + 5 min(max|v_z| last 2 s, 10); terminated 350+",
        "known_trajectory": {"file": "data/spinup-best-nominal.npz", "loss_m": float(known["loss_m"]),
                             "replayed_open_loop_here_loss_m": round(float(known_replay["loss"][0]), 3),
                             "replayed_open_loop_here_success": bool(known_replay["success"][0])},
        "search_wall_s": round(search_wall, 1),
        "families": {
            f.name: {"describe": f.describe, "dim": f.dim, "popsize": args.popsize, "generations": args.generations,
                     "evaluations": res["evals"][f.name], "wall_s_share": round(res["wall"][f.name], 1),
                     "cma_seed": args.seed + 1 + i, "sigma0": f.sigma0, "initial_mean": res["init"][f.name],
                     "best_cost": round(res["best"][f.name]["cost"], 3),
                     "best_loss_m": None if res["best"][f.name]["loss"] is None else round(res["best"][f.name]["loss"], 3),
                     "best_success": res["best"][f.name].get("success"), "best_generation": res["best"][f.name]["generation"],
                     "best_params": res["best"][f.name]["params"]}
            for i, f in enumerate(fams)},
        "overall_best": {"family": name, "loss_m": round(float(r["loss"][0]), 3), "success": bool(r["success"][0]),
                         "latched_at_s": float(r["t"][np.argmax(traj["latched"])]) if traj["latched"].any() else None,
                         "physics_dt_0.5ms": {"loss_m": round(float(half["loss"][0]), 3), "success": bool(half["success"][0])},
                         "open_loop_replay_1ms": {"loss_m": round(float(replay["loss"][0]), 3), "success": bool(replay["success"][0])}},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    with open(out / "curve.csv", "w") as fh:
        fh.write("generation," + ",".join(f"{f.name}_gen_min,{f.name}_best,{f.name}_sigma" for f in fams) + "\n")
        for row in res["curve"][::5] + ([res["curve"][-1]] if (len(res["curve"]) - 1) % 5 else []):
            fh.write(",".join(map(str, row)) + "\n")
    plot(out / "best_vs_known.png", r["t"], traj, known, name, float(r["loss"][0]))
    print(json.dumps(summary["overall_best"]), flush=True)
    print(f"[done] {time.time() - t_start:.0f} s: {out}", flush=True)


def plot(path: Path, t: np.ndarray, traj: dict, known, name: str, loss: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    kt = known["t"]
    ax[0].plot(kt, known["z"], "k--", lw=1, label=f"known ({float(known['loss_m']):.1f} m)")
    ax[0].plot(t, traj["z"], "C0", lw=1.2, label=f"best found: {name} ({loss:.1f} m)")
    ax[0].set_ylabel("z - z0 (m)")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(kt, known["thrust1"], "k--", lw=0.8)
    ax[1].plot(t, traj["thrust1"], "C0", lw=0.8)
    ax[1].set_ylabel("f1 (N)")
    for i, c in enumerate(("C3", "C2", "C1")):
        ax[2].plot(kt, known["rates"][:, i], "--", color=c, lw=0.7)
        ax[2].plot(t, traj["rates"][:, i], color=c, lw=0.9, label="pqr"[i])
    ax[2].set_ylabel("body rates (rad/s)")
    ax[2].set_xlabel("t (s)")
    ax[2].legend(loc="upper right", fontsize=8, ncol=3)
    ax[2].set_ylim(-200, 200)
    for a in ax:
        a.grid(alpha=0.3)
        a.set_xlim(0, 12)
    fig.suptitle("LoseThree-v0, nominal hover start: best searched trajectory (solid) vs the 64.9 m one (dashed)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)


if __name__ == "__main__":
    main()
