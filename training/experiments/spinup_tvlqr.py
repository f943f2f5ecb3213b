"""Does feedback along the best known three-lost trajectory make it robust?

The 64.9 m trajectory (`data/spinup-best-nominal.npz`) is open loop on the nominal hover
start; flown on `LoseThree-v0`'s randomised starts it falls apart (RESULTS.md, "Negative
results": a law tuned to it arrests 15 %). This wraps it in a time-varying LQR (TVLQR): the commands u*(t) plus K(t) times the
deviation from the trajectory's state, clipped to [-1, 1], until the trajectory's own hand-over
time, then the paper's LQR holding where the vehicle is (as `SpinUpPolicy` hands over).

The deviation lives in the coordinates the spin-up's dynamics close on, all invariant to yaw and
to position: body rates p, q, r (rad/s), the world's up direction in body axes (3, a unit vector:
its two tangent directions are perturbed), v_z (m/s) and the remaining propeller's thrust f_1
(N, the motor's state). A(t), B(t) are finite differences of one control step of the env itself
(`BatchEnv.set_state`: the same model, substeps and motor), the gains a backward discrete
Riccati recursion with Q = diag(1 / scale^2) and R = 1 / action_scale^2.

    python training/experiments/spinup_tvlqr.py --episodes 100 --seed 777 --out results/experiments/spinup_tvlqr/summary.json

Prints the nominal replay's loss (the trajectory's 64.9 m), the hover row (arrest and hold,
<= 100 m; success, median loss) for each weighting of a grid, and for the best of them, the open
loop and the shipped law, the row with each source of its randomisation alone; --out writes it
all as JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

import propfail
from propfail.policies.observation import OBS, up_in_body
from propfail.policies.spinup.law import _NOMINAL_START, LOST, SpinUpPolicy, SpinUpSchedule
from propfail.training.evaluation import Scenario, run_scenario
from propfail.envs.success import SuccessRule, episode_metrics

ENV = "propfail/LoseThree-v0"
DATA = Path(__file__).resolve().parents[2] / "data" / "spinup-best-nominal.npz"
SHIPPED = Path(__file__).resolve().parents[2] / "python" / "propfail" / "policies" / "shipped" / "LoseThree-v0"
# The state vector's parts by name (propfail.STATE): quaternion, body rates, propeller 1's speed, v_z.
QUAT, OMEGA, PROP = propfail.STATE["quat"].start, propfail.STATE["rates"].start, propfail.STATE["prop_speeds"].start
VZ = propfail.STATE["vel"].start + 2


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def up_of(x: np.ndarray) -> np.ndarray:
    """R^T e_z (the third row of R) of a state's unit quaternion (w, x, y, z)."""
    w, a, b, c = x[QUAT:QUAT + 4]
    return np.array([2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)])


def reduced(x: np.ndarray, kappa_f: float) -> np.ndarray:
    """The 8 coordinates of a full state (17,): p, q, r, up (3), v_z, f_1."""
    return np.concatenate([x[OMEGA:OMEGA + 3], up_of(x), [x[VZ], kappa_f * x[PROP] ** 2]])


def reduced_obs(obs: np.ndarray) -> np.ndarray:
    """The same 8 coordinates from observations (N, 26)."""
    return np.column_stack([obs[:, OBS["rates"]], up_in_body(obs), obs[:, OBS["vel"]][:, 2], obs[:, OBS["thrust"]][:, 0]])


def nominal_replay(commands: np.ndarray, steps: int) -> tuple[np.ndarray, float]:
    """Full states (steps + 1, 17) of the commands flown open loop on the nominal start."""
    env = gym.make_vec(ENV, num_envs=1, vectorization_mode="vector_entry_point",
                       autoreset_mode=gym.vector.AutoresetMode.DISABLED, **_NOMINAL_START)
    env.reset(seed=0)
    b = env.unwrapped.batch
    xs = [b.states()[0].copy()]
    for k in range(steps):
        a = np.full((1, 4), -1.0, dtype=np.float32)
        a[0, 0] = commands[k]
        env.step(a)
        xs.append(b.states()[0].copy())
    env.close()
    xs = np.array(xs)
    return xs, float(xs[0, 2] - xs[:, 2].min())


def linearise(xs: np.ndarray, commands: np.ndarray, kappa_f: float, eps: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """A (T, 8, 8), B (T, 8) of one control step along the trajectory, by central differences
    in the reduced coordinates (the up direction's radial column left 0)."""
    T = len(commands)
    n_dirs = 7  # p, q, r, two tangents of up, v_z, f_1
    env = gym.make_vec(ENV, num_envs=2 * (n_dirs + 1), vectorization_mode="vector_entry_point",
                       autoreset_mode=gym.vector.AutoresetMode.DISABLED, **_NOMINAL_START)
    env.reset(seed=0)
    b = env.unwrapped.batch
    A = np.zeros((T, 8, 8))
    B = np.zeros((T, 8))
    for k in range(T):
        x = xs[k].copy()
        x[0:3] = (0.0, 0.0, 200.0)  # inside the bounds; position does not enter the dynamics
        up = up_of(x)
        t1 = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(up, t1)
        states, acts, cols = [], [], []
        for d in range(n_dirs + 1):
            for sgn in (1.0, -1.0):
                y = x.copy()
                a = commands[k]
                if d < 3:
                    y[OMEGA + d] += sgn * eps
                elif d < 5:
                    t = t1 if d == 3 else t2
                    dth = sgn * eps * np.cross(t, up)  # a body rotation moving up by +-eps t
                    q = quat_mul(y[QUAT:QUAT + 4], np.concatenate([[1.0], 0.5 * dth]))
                    y[QUAT:QUAT + 4] = q / np.linalg.norm(q)
                elif d == 5:
                    y[VZ] += sgn * eps
                elif d == 6:
                    f = kappa_f * y[PROP] ** 2 + sgn * eps
                    y[PROP] = -np.sqrt(f / kappa_f)
                else:  # the action, one-sided at a bound (the clip's inside slope)
                    a = np.clip(commands[k] + sgn * 1e-4, -1.0, 1.0)
                states.append(y)
                acts.append(a)
        for i, y in enumerate(states):
            b.set_state(i, y)
        act = np.full((len(states), 4), -1.0, dtype=np.float32)
        act[:, 0] = acts
        b.step(act)
        out = np.array([reduced(s, kappa_f) for s in b.states()])
        for d in range(n_dirs + 1):
            dz = out[2 * d] - out[2 * d + 1]
            if d < 3:
                A[k][:, d] = dz / (2 * eps)
            elif d < 5:
                t = t1 if d == 3 else t2
                A[k][:, 3:6] += np.outer(dz / (2 * eps), t)  # the up block: J t t^T, radial column 0
            elif d == 5:
                A[k][:, 6] = dz / (2 * eps)
            elif d == 6:
                A[k][:, 7] = dz / (2 * eps)
            else:
                da = acts[2 * d] - acts[2 * d + 1]
                B[k] = dz / da if da != 0 else 0.0
    env.close()
    return A, B


def tvlqr_gains(A: np.ndarray, B: np.ndarray, q: np.ndarray, r: float) -> np.ndarray:
    """K (T, 8): u = u* - K dz minimises sum dz^T Q dz + r du^2 (backward Riccati, P_T = Q)."""
    T = len(A)
    Q = np.diag(q)
    P = Q
    K = np.zeros((T, 8))
    for k in range(T - 1, -1, -1):
        a, bk = A[k], B[k][:, None]
        s = r + (bk.T @ P @ bk).item()
        K[k] = ((bk.T @ P @ a) / s).ravel()
        P = Q + a.T @ P @ (a - bk @ K[k][None, :])
        P = 0.5 * (P + P.T)
    return K


class TvlqrSpinUp:
    """u*(t) - K(t)(z - z*(t)) until the hand-over step, then the paper's LQR holding the position
    there (the shipped `SpinUpPolicy`'s, so its hold and gains are the baseline's). With
    `switch_step`, the shipped `SpinUpPolicy` itself from that step on instead (its feedback law,
    then its own hand-over near the periodic solution); it is flown alongside from the start, so
    its memory (step count, vehicle readings) is what it would have been."""

    def __init__(self, commands: np.ndarray, z_nom: np.ndarray, K: np.ndarray, handover_step: int, env,
                 switch_step: int | None = None):
        self.u, self.z, self.K, self.handover = commands, z_nom, K, handover_step
        self.switch = switch_step
        self.spin = SpinUpPolicy.for_env(SpinUpSchedule.load(SHIPPED / "policy.json"), env)
        self.lqr = self.spin.lqr
        self._step = None

    def reset(self, mask=None):
        self._step = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        n = len(obs)
        if self._step is None or len(self._step) != n:
            self._step = np.zeros(n, dtype=int)
            self._hold = np.zeros((n, 3))
            self.lqr.start(n)
        k = self._step
        pos = obs[:, OBS["pos"]]
        before = k < self.handover
        kk = np.minimum(k, self.handover - 1)
        dz = reduced_obs(obs) - self.z[kk]
        a_tv = np.clip(self.u[kk] - np.einsum("ij,ij->i", self.K[kk], dz), -1.0, 1.0)
        self._hold = np.where(before[:, None], pos, self._hold)
        o = obs.copy()
        o[:, OBS["pos"]] = pos - self._hold
        a_lqr, _ = self.lqr.predict(o.astype(np.float32))
        act = np.full((n, 4), -1.0, dtype=np.float32)
        act[:, 0] = a_tv
        act = np.where(before[:, None], act, np.asarray(a_lqr, dtype=np.float32))
        if self.switch is not None:
            a_spin, _ = self.spin.predict(obs.astype(np.float32), episode_start=k == 0)
            act = np.where((k >= self.switch)[:, None], np.asarray(a_spin, dtype=np.float32),
                           np.where(before[:, None], act, np.asarray(a_lqr, dtype=np.float32)))
        self._step = k + 1
        return act, state


#: The hover row's randomisation taken apart: each source alone (the others at the nominal).
QUIET = {"init_tilt_max": 0.0, "init_rate_max": 0.0, "init_vel_max": 0.0, "mass_scale": 1.0, "inertia_scale": 1.0}
SOURCES = {
    "hover row (all)": {},
    "start only (nominal vehicle)": {"mass_scale": 1.0, "inertia_scale": 1.0},
    "vehicle only (mass, inertia x 0.95-1.05)": {k: QUIET[k] for k in ("init_tilt_max", "init_rate_max", "init_vel_max")},
    "mass only": {**QUIET, "mass_scale": (0.95, 1.05)},
    "inertia only": {**QUIET, "inertia_scale": (0.95, 1.05)},
    "tilt only (5 deg)": {**QUIET, "init_tilt_max": float(np.radians(5.0))},
    "body rates only (0.5 rad/s)": {**QUIET, "init_rate_max": 0.5},
    "velocity only (0.5 m/s)": {**QUIET, "init_vel_max": 0.5},
}


def hover_row(policy, episodes: int, seed: int, env_kwargs: dict | None = None) -> dict:
    sc = Scenario("hover", ENV, env_kwargs or {}, rule=SuccessRule(arrest=True, max_altitude_loss=100.0))
    m = episode_metrics(sc.rule, run_scenario(sc, policy, episodes, seed))
    a = m["altitude_loss"]
    return {"success": float(m["success"].mean()), "terminated": float(m["terminated"].mean()),
            "alt_median_m": float(np.median(a)), "alt_min_m": float(a.min())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=777, help="selection seeds (env i: seed + i)")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()

    d = np.load(DATA)
    handover = int(np.argmax(d["latched"]))
    commands = d["action1"][:handover].astype(np.float64)
    probe = gym.make(ENV)
    v = probe.unwrapped.config.vehicle
    xs, loss = nominal_replay(commands, handover)
    z_nom = np.array([reduced(x, v.kappa_f) for x in xs[:handover]])
    print(f"nominal replay to the hand-over ({handover} steps): {loss:.2f} m fallen so far", flush=True)
    A, B = linearise(xs, commands, v.kappa_f)
    nominal = gym.make(ENV, **_NOMINAL_START)
    # The weightings: scales (deviation units per unit of cost) of the rates (rad/s), up, v_z (m/s),
    # f_1 (N) and of the action.
    grid = [(rs, us, vs, 2.0, acs) for rs in (0.3, 1.0, 3.0) for us in (0.02, 0.1, 0.5) for vs in (0.5, 5.0)
            for acs in (0.05, 0.2)]
    rows = []
    for rs, us, vs, fs, acs in grid:
        q = 1.0 / np.array([rs, rs, rs, us, us, us, vs, fs]) ** 2
        K = tvlqr_gains(A, B, q, 1.0 / acs ** 2)
        r = {"rate_scale": rs, "up_scale": us, "vz_scale": vs, "f_scale": fs, "action_scale": acs,
             **hover_row(TvlqrSpinUp(commands, z_nom, K, handover, probe), args.episodes, args.seed)}
        print({k: round(x, 3) for k, x in r.items()}, flush=True)
        rows.append((r, K))
    best, K = max(rows, key=lambda rk: (rk[0]["success"], -rk[0]["alt_median_m"]))
    print("best weighting:", best, flush=True)
    laws = {"open loop": np.zeros_like(K), "TVLQR (best weighting)": K}
    sources = {}
    for src, kw in SOURCES.items():
        sources[src] = {name: hover_row(TvlqrSpinUp(commands, z_nom, k, handover, probe), args.episodes, args.seed, kw)
                        for name, k in laws.items()}
        shipped = SpinUpPolicy.for_env(SpinUpSchedule.load(SHIPPED / "policy.json"), probe)
        sources[src]["shipped law"] = hover_row(shipped, args.episodes, args.seed, kw)
        print(src, {n: (round(100 * r["success"]), round(r["alt_median_m"], 1)) for n, r in sources[src].items()}, flush=True)
    # The TVLQR for the first second or two, then the shipped law (its feedback and hand-over).
    hybrid = {}
    for sw in (0.5, 1.0, 2.0):
        pol = TvlqrSpinUp(commands, z_nom, K, handover, probe, switch_step=int(round(sw * probe.unwrapped.config.control_hz)))
        hybrid[f"TVLQR to {sw} s, then the shipped law"] = hover_row(pol, args.episodes, args.seed)
    print("hybrids:", {n: (round(100 * r["success"]), round(r["alt_median_m"], 1)) for n, r in hybrid.items()}, flush=True)
    summary = {"episodes": args.episodes, "seed": args.seed, "handover_step": handover, "hybrid": hybrid,
               "nominal_replay_loss_m": loss,
               "nominal_start_loss_m": {n: hover_row_nominal(TvlqrSpinUp(commands, z_nom, k, handover, probe), nominal)
                                        for n, k in laws.items()},
               "grid": [r for r, _ in rows], "best": best, "sources": sources}
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
        print(f"wrote {args.out}")


def hover_row_nominal(policy, env) -> float:
    """Altitude lost (m) over the episode on the nominal start, flown by `policy`."""
    policy.reset()
    obs, _ = env.reset(seed=0)
    z0, zmin = obs[OBS["pos"]][2], obs[OBS["pos"]][2]
    done = False
    while not done:
        a, _ = policy.predict(obs[None])
        obs, _, term, trunc, _ = env.step(a[0])
        zmin = min(zmin, obs[OBS["pos"]][2])
        done = term or trunc
    return round(float(z0 - zmin), 2)


if __name__ == "__main__":
    main()
