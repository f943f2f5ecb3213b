"""The three-lost spin-up as an optimal-control problem: direct multiple shooting (CasADi, IPOPT)
on the core's model, the least altitude lost until the vehicle holds.

The model is the simulator's, reduced to what the spin-up's altitude depends on: with propellers
2-4 lost and no drag (the default aerodynamics), the horizontal position and the heading drop out
and nine numbers remain, x = (z, v_z, n, p, q, r, s): height and vertical velocity, the world's up
direction in body axes n (dn/dt = -omega x n), the body rates, and propeller 1's speed magnitude s
(its signed speed is -s). Each control interval holds the env's action a in [-1, 1] (thrust
command f_min + (a + 1) / 2 (f_max - f_min), speed command sqrt(f / kappa_f)) over `substeps`
classical RK4 steps of the env's `physics_dt`, exactly the simulator's integrator
(`rust/propfail-core/src/integrator.rs`), so a solution's commands fly unchanged in the env
(`fly_commands`) and its loss is checked there.

The problem (`SpinUpProblem`): minimise the altitude lost, max_k -z_k over the control steps (a
slack variable), subject to the dynamics, a in [-1, 1], and a terminal condition at the horizon:
the body rates within `rate_tol` and n within `up_tol` of the periodic solution's (the relative
equilibrium the paper's LQR holds), |v_z| <= `vz_tol` and the vertical force balanced within
`thrust_tol`. The env then hands over to the paper's LQR at the horizon (latched, holding the
position there), as the spin-up law does.

A local optimum of this problem is an *upper* bound on the vehicle's least altitude loss; the
share of vehicles whose optimum is within a task's bound is a lower bound on what is reachable.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time

import casadi as ca
import gymnasium as gym
import numpy as np

from .._core import Vehicle
from .._layout import OBS, STATE
from ..envs.success import ARREST
from ..policies.lqr import LqrPolicy

ENV_ID = "propfail/LoseThree-v0"
#: The nominal, unperturbed hover start of `LoseThree-v0` (the start of
#: data/spinup-best-nominal.npz); the vehicle is given explicitly.
LEVEL_HOVER = dict(mass_scale=1.0, inertia_scale=1.0, motor_time_scale=1.0, init_tilt_max=0.0, init_rate_max=0.0,
                   init_vel_max=0.0, random_yaw=False)
#: Names of the reduced state's entries, in order.
STATE_NAMES = ("z", "vz", "n_x", "n_y", "n_z", "p", "q", "r", "s")
N_STATE = len(STATE_NAMES)
#: Column of each reduced state in a solution's `states`.
REDUCED = {name: i for i, name in enumerate(STATE_NAMES)}


@dataclasses.dataclass(frozen=True)
class SpinUpProblem:
    """One vehicle's spin-up from a level hover, propellers 2-4 lost at t = 0."""

    vehicle: Vehicle
    horizon_s: float = 8.0
    control_dt: float = 0.01
    physics_dt: float = 0.001
    # The terminal set, where the LQR takes over: the spin-up law's hand-over rule (body rates
    # near the periodic solution's, attitude near its own) and the fall arrested. Whether the LQR
    # then holds without more loss is checked in the env (`fly_commands`), not assumed.
    rate_tol: float = 15.0  # rad/s: |omega - omega*| (2-norm)
    up_tol: float = 0.978  # n . n* >= this (cos 12 deg)
    vz_min: float = 0.0  # m/s: climbing or level at the horizon

    def __post_init__(self) -> None:
        for name in ("horizon_s", "control_dt", "physics_dt", "rate_tol", "up_tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not (isinstance(self.vz_min, (int, float)) and math.isfinite(self.vz_min)):
            raise ValueError(f"vz_min must be a finite number, got {self.vz_min!r}")
        if self.up_tol >= 1.0:
            raise ValueError(f"up_tol must be in (0, 1), got {self.up_tol!r}")
        if abs(self.control_dt / self.physics_dt - round(self.control_dt / self.physics_dt)) > 1e-9:
            raise ValueError(f"control_dt must be a multiple of physics_dt ({self.physics_dt}), got {self.control_dt}")

    @property
    def steps(self) -> int:
        return int(round(self.horizon_s / self.control_dt))

    @property
    def substeps(self) -> int:
        return int(round(self.control_dt / self.physics_dt))

    def x0(self) -> np.ndarray:
        """The level hover: propeller 1 at the hover speed (a quarter of the weight)."""
        v = self.vehicle
        s0 = math.sqrt(min(max(v.mass * v.gravity / 4.0, v.f_min), v.f_max) / v.kappa_f)
        return np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, s0])

    def equilibrium(self) -> tuple[float, np.ndarray, np.ndarray]:
        """The periodic solution the LQR holds: propeller 1's thrust (N), body rates, n."""
        f, omega, n = LqrPolicy(self.vehicle, (2, 3, 4), 1.0 / self.control_dt).equilibrium
        return float(f[0]), np.asarray(omega, dtype=float), np.asarray(n, dtype=float)


#: The vehicle's numbers the solver takes as parameters (one solver serves every vehicle of a
#: continuation); the NLP's parameter vector appends the periodic solution's rates and attitude,
#: and the start enters as the bounds of the first node.
_PARAMS = ("mass", "ixx", "iyy", "izz", "lx", "ly", "lz", "sigma_mot", "f_min", "f_max")


def _vehicle_params(v: Vehicle) -> list[float]:
    return [v.mass, *v.inertia_total, *v.inertia_body, v.sigma_mot, v.f_min, v.f_max]


def _rhs(v: Vehicle, prm, x, s_cmd):
    """The reduced right-hand side: kernel::derivative with propeller 1 alone. `prm` holds the
    numbers of `_PARAMS` (symbols or floats); the rest are `v`'s."""
    mass, ixx, iyy, izz, lx, ly, lz, sigma_mot = (prm[i] for i in range(8))
    z, vz, nx, ny, nz, p, q, r, s = (x[i] for i in range(N_STATE))
    f = v.kappa_f * s * s
    hx, hy, hz = ixx * p, iyy * q, izz * r - v.prop_inertia[1] * s  # propeller 1 spins at -s
    tx, ty, tz = 0.0, -f * v.arm_length, v.kappa_tau * f - v.gamma * r
    dp = (tx - (q * hz - r * hy)) / lx  # the paper's rigid body: I^B on the left
    dq = (ty - (r * hx - p * hz)) / ly
    dr = (tz - (p * hy - q * hx)) / lz
    dn = (-(q * nz - r * ny), -(r * nx - p * nz), -(p * ny - q * nx))
    ds = (s_cmd - s) / sigma_mot
    return [vz, f / mass * nz - v.gravity, dn[0], dn[1], dn[2], dp, dq, dr, ds]


def _step_symbolic(problem: SpinUpProblem) -> ca.Function:
    """F(x, a, params): one control interval of the env (`substeps` RK4 steps, action held)."""
    v = problem.vehicle
    x = ca.SX.sym("x", N_STATE)
    a = ca.SX.sym("a")
    prm = ca.SX.sym("p", len(_PARAMS))
    f_min, f_max = prm[8], prm[9]
    s_cmd = ca.sqrt((f_min + 0.5 * (a + 1.0) * (f_max - f_min)) / v.kappa_f)
    h = problem.physics_dt

    def rhs(xx):
        return ca.vertcat(*_rhs(v, prm, xx, s_cmd))

    xk = x
    for _ in range(problem.substeps):
        k1 = rhs(xk)
        k2 = rhs(xk + 0.5 * h * k1)
        k3 = rhs(xk + 0.5 * h * k2)
        k4 = rhs(xk + h * k3)
        xk = xk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("F", [x, a, prm], [xk])


def step_function(problem: SpinUpProblem) -> ca.Function:
    """x_{k+1} = F(x_k, a_k) on the problem's vehicle."""
    F = _step_symbolic(problem)
    x, a = ca.SX.sym("x", N_STATE), ca.SX.sym("a")
    return ca.Function("F", [x, a], [F(x, a, ca.DM(_vehicle_params(problem.vehicle)))])


def simulate(problem: SpinUpProblem, actions: np.ndarray) -> np.ndarray:
    """The reduced model flown open loop: states (steps + 1, 9) from the level hover."""
    F = step_function(problem)
    xs = [problem.x0()]
    for a in np.asarray(actions, dtype=float):
        xs.append(np.asarray(F(xs[-1], a)).ravel())
    return np.array(xs)


@dataclasses.dataclass
class Solution:
    actions: np.ndarray  # (steps,), the env's action for propeller 1
    states: np.ndarray  # (steps + 1, 9), the reduced model's
    loss_m: float  # the problem's optimum: max_k -z_k
    status: str  # IPOPT's return status
    success: bool
    iterations: int
    wall_s: float


#: Decision variables in units of order one (IPOPT's steps and tolerances are absolute); the
#: speed's scale is the vehicle's full-thrust speed.
_SCALE = np.array([100.0, 20.0, 1.0, 1.0, 1.0, 30.0, 30.0, 30.0, 1.0])


#: Compiled with the system's C compiler (in a temporary directory: CasADi writes its source
#: and objects to the working directory).
_JIT = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}}


class Solver:
    """Multiple shooting for one problem's horizon, steps and terminal set; the vehicle (its
    `_PARAMS`, periodic solution and start) is a parameter, so one solver serves many vehicles.

    `jit` compiles the problem's derivatives with the system's C compiler (a few minutes once,
    then a solve is ~3x faster); `expand` flattens it into one expression graph instead."""

    def __init__(self, problem: SpinUpProblem, max_iter: int = 3000, print_level: int = 0, mu_init: float = 1e-4,
                 expand: bool = False, jit: bool = False):
        self.problem = problem
        n = self.n = problem.steps
        F = _step_symbolic(problem).map(n)
        self.s_ref = math.sqrt(problem.vehicle.f_max / problem.vehicle.kappa_f)
        scale = _SCALE.copy()
        scale[8] = self.s_ref
        self.scale = scale
        Y = ca.MX.sym("Y", N_STATE, n + 1)
        X = ca.diag(ca.DM(scale)) @ Y
        U = ca.MX.sym("U", 1, n)
        S = ca.MX.sym("S")
        P = ca.MX.sym("P", len(_PARAMS) + 6)
        omega_star, n_star = P[len(_PARAMS):len(_PARAMS) + 3], P[len(_PARAMS) + 3:]
        xT = X[:, n]
        g = [ca.vec((X[:, 1:] - F(X[:, :-1], U, ca.repmat(P[:len(_PARAMS)], 1, n))) / ca.repmat(ca.DM(scale), 1, n)),
             ca.vec(-Y[0, 1:]) - S,  # altitude lost at every step (per 100 m) <= S
             ca.sumsqr(xT[5:8] - omega_star) / problem.rate_tol ** 2,  # terminal rates
             ca.dot(xT[2:5], n_star) - problem.up_tol,  # terminal attitude
             xT[1] - problem.vz_min]  # the fall arrested
        self.lbg = np.concatenate([np.zeros(N_STATE * n), np.full(n, -np.inf), [0.0, 0.0, 0.0]])
        self.ubg = np.concatenate([np.zeros(N_STATE * n), np.zeros(n), [1.0, np.inf, np.inf]])
        nlp = {"x": ca.vertcat(ca.vec(Y), ca.vec(U), S), "f": S, "g": ca.vertcat(*g), "p": P}
        opts = {"expand": expand, "print_time": False, **(_JIT if jit else {}),
                "ipopt": {"max_iter": max_iter, "print_level": print_level, "tol": 1e-8, "acceptable_tol": 1e-6,
                          "mu_strategy": "adaptive", "sb": "yes",
                          # Start on the guess (bang-bang commands sit on their bounds): a pushed-in
                          # start is another trajectory, and the dynamics are chaotic.
                          "bound_push": 1e-9, "bound_frac": 1e-9, "mu_init": mu_init}}
        if jit:
            here = os.getcwd()
            os.chdir(tempfile.mkdtemp(prefix="propfail_oc_"))
            try:
                self.nlp = ca.nlpsol("spinup", "ipopt", nlp, opts)
            finally:
                os.chdir(here)
        else:
            self.nlp = ca.nlpsol("spinup", "ipopt", nlp, opts)

    def solve(self, vehicle: Vehicle, guess_actions: np.ndarray, guess_states: np.ndarray | None = None) -> Solution:
        """From an initial guess of the actions (and optionally the states; else the model flown
        open loop with those actions) on `vehicle`."""
        pb = dataclasses.replace(self.problem, vehicle=vehicle)
        n, scale = self.n, self.scale
        a_guess = np.clip(_fit_length(np.asarray(guess_actions, dtype=float), n), -1.0, 1.0)
        if guess_states is None:
            x_guess = simulate(pb, a_guess)
        else:
            x_guess = _fit_length(np.asarray(guess_states, float), n + 1)
        x_guess = np.where(np.isfinite(x_guess), x_guess, 0.0)
        _, omega_star, n_star = pb.equilibrium()
        # Loose bounds on the states keep the iterates where the model means something.
        lo = np.array([-3.0, -4.0, -1.1, -1.1, -1.1, -10.0, -10.0, -1.0,
                       math.sqrt(vehicle.f_min / vehicle.kappa_f) / self.s_ref * 0.99])
        hi = np.array([1.0, 3.0, 1.1, 1.1, 1.1, 10.0, 10.0, 5.0, 1.01 * math.sqrt(vehicle.f_max / vehicle.kappa_f) / self.s_ref])
        lby = np.repeat(lo[:, None], n + 1, axis=1)
        uby = np.repeat(hi[:, None], n + 1, axis=1)
        lby[:, 0] = uby[:, 0] = pb.x0() / scale
        lbw = np.concatenate([lby.ravel(order="F"), -np.ones(n), [0.0]])
        ubw = np.concatenate([uby.ravel(order="F"), np.ones(n), [np.inf]])
        y_guess = np.clip(x_guess / scale, lo, hi)
        y_guess[0] = pb.x0() / scale
        w0 = np.concatenate([y_guess.ravel(), a_guess, [max(0.0, float(np.max(-y_guess[1:, 0])))]])
        prm = np.concatenate([_vehicle_params(vehicle), omega_star, n_star])
        t0 = time.perf_counter()
        r = self.nlp(x0=w0, lbx=lbw, ubx=ubw, lbg=self.lbg, ubg=self.ubg, p=prm)
        wall = time.perf_counter() - t0
        stats = self.nlp.stats()
        wopt = np.asarray(r["x"]).ravel()
        states = wopt[: N_STATE * (n + 1)].reshape((n + 1, N_STATE)) * scale
        actions = wopt[N_STATE * (n + 1): N_STATE * (n + 1) + n]
        return Solution(actions=np.clip(actions, -1.0, 1.0), states=states, loss_m=100.0 * float(wopt[-1]),
                        status=str(stats["return_status"]), success=bool(stats["success"]),
                        iterations=int(stats["iter_count"]), wall_s=wall)


def solve(problem: SpinUpProblem, guess_actions: np.ndarray, guess_states: np.ndarray | None = None,
          max_iter: int = 3000, print_level: int = 0, mu_init: float = 1e-4) -> Solution:
    """One solve of `problem` from an initial guess ([`Solver.solve`])."""
    return Solver(problem, max_iter, print_level, mu_init).solve(problem.vehicle, guess_actions, guess_states)


def _fit_length(a: np.ndarray, n: int) -> np.ndarray:
    """The first n rows of `a`, its last row repeated where it is shorter."""
    if len(a) >= n:
        return a[:n].copy()
    return np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])


def make_env(vehicle: Vehicle, episode_seconds: float = 20.0, num_envs: int = 1):
    """`LoseThree-v0` from the level hover of `vehicle` (its own f_max and motor)."""
    return gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=1,
                        autoreset_mode=gym.vector.AutoresetMode.DISABLED, vehicle=vehicle,
                        f_max=vehicle.f_max, episode_seconds=episode_seconds, **LEVEL_HOVER)


def fly_commands(vehicle: Vehicle, actions: np.ndarray, episode_seconds: float = 20.0,
                 judge_s: tuple[float, ...] = ()) -> dict:
    """Flies propeller 1's commands open loop in the env, then the paper's LQR, latched at the end
    of the commands and holding the position there. Returns the altitude lost (m, the lowest height
    below the start over the control steps), whether the evaluation's arrest rule holds at the
    episode's end (`held`: flown to the end, not terminated, settled over its last 2 s), the same
    at each of `judge_s` (s; episodes that long, `held_at`), and the heights."""
    seconds = max((episode_seconds, *judge_s))
    venv = make_env(vehicle, seconds)
    cfg = venv.config
    obs, _ = venv.reset(seed=0)
    z0 = float(venv.batch.states()[0, STATE["pos"]][2])
    lqr = LqrPolicy(cfg.vehicle, (2, 3, 4), cfg.control_hz)
    steps, n_cmd = cfg.max_episode_steps, len(actions)
    tail = ARREST.tail_steps(cfg.control_dt)
    z, settled, hold = [], [], None
    terminated_at = None
    for k in range(steps):
        if k < n_cmd:
            act = np.full((1, 4), -1.0, dtype=np.float32)
            act[0, 0] = actions[k]
        else:
            if hold is None:
                hold = obs[:, OBS["pos"]].copy()
            o = obs.copy()
            o[:, OBS["pos"]] = obs[:, OBS["pos"]] - hold
            act, _ = lqr.predict(o, episode_start=np.array([k == n_cmd]), deterministic=True)
        obs, _, te, tr, _ = venv.step(np.asarray(act, dtype=np.float32))
        z.append(float(venv.batch.states()[0, STATE["pos"]][2]) - z0)
        settled.append(bool(ARREST.settled(obs)[0]))
        if te[0] or (tr[0] and k < steps - 1):
            terminated_at = k
            break
    venv.close()
    z, settled = np.array(z), np.array(settled)

    def held_by(t: float) -> bool:
        # Flown to t without a termination, settled over the arrest rule's last 2 s before t.
        end = int(round(t / cfg.control_dt))
        return (terminated_at is None or terminated_at >= end) and len(z) >= end and bool(settled[end - tail:end].all())

    return {"loss_m": float(-min(0.0, z.min())), "held": held_by(episode_seconds),
            "held_at": {float(t): held_by(t) for t in judge_s}, "terminated": terminated_at is not None, "z": z}


def _blend(a: Vehicle, b: Vehicle, t: float) -> Vehicle:
    """The vehicle a fraction t of the way from a to b (the fields the spread moves)."""
    mix = lambda x, y: (1.0 - t) * x + t * y  # noqa: E731
    return a.replace(mass=mix(a.mass, b.mass), f_max=mix(a.f_max, b.f_max), sigma_mot=mix(a.sigma_mot, b.sigma_mot),
                     inertia_total=[mix(x, y) for x, y in zip(a.inertia_total, b.inertia_total)])


def continuation(problem: SpinUpProblem, start: Solution, vehicle: Vehicle, first_step: float = 0.25,
                 min_step: float = 1.0 / 64, max_iter: int = 400, log=None) -> tuple[Solution, list[dict]]:
    """Carries a solution on `problem`'s vehicle over to `vehicle`: the vehicle moved in steps
    (halved after a failed solve, doubled after a good one), each solve warm-started from the last
    solution's commands and states. Returns the last solution on `vehicle` (or the furthest one
    reached, `success` False) and the path's record."""
    solver = Solver(problem, max_iter=max_iter)
    base, sol, t, step, path = problem.vehicle, start, 0.0, first_step, []
    while t < 1.0:
        t_next = min(1.0, t + step)
        trial = solver.solve(_blend(base, vehicle, t_next), sol.actions, guess_states=sol.states)
        path.append({"t": round(t_next, 6), "status": trial.status, "loss_m": round(trial.loss_m, 4),
                     "iterations": trial.iterations, "wall_s": round(trial.wall_s, 2)})
        if log is not None:
            log(path[-1])
        if trial.success:
            sol, t, step = trial, t_next, min(2.0 * step, 1.0)
        else:
            step *= 0.5
            if step < min_step:
                sol = dataclasses.replace(sol, success=False)
                break
    return sol, path


def record_policy(vehicle: Vehicle, policy, episode_seconds: float = 20.0) -> dict:
    """Flies a `LoseThree-v0` policy (its `predict`) from the level hover of `vehicle`; returns
    propeller 1's actions and the altitude lost: an initial guess for `Solver.solve`."""
    venv = make_env(vehicle, episode_seconds)
    obs, _ = venv.reset(seed=0)
    z0 = float(venv.batch.states()[0, STATE["pos"]][2])
    actions, zmin, start = [], 0.0, True
    for _ in range(venv.config.max_episode_steps):
        act, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        act = np.asarray(act, dtype=np.float32).reshape(1, 4)
        actions.append(float(act[0, 0]))
        obs, _, te, tr, _ = venv.step(act)
        zmin = min(zmin, float(venv.batch.states()[0, STATE["pos"]][2]) - z0)
        if te[0] or tr[0]:
            break
    venv.close()
    return {"actions": np.array(actions), "loss_m": -zmin}
