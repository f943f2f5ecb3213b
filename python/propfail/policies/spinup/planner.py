"""A model-predictive three-lost spin-up: `PlannedSpinUp` identifies the vehicle in the first
`ADAPT_S` of a hover start's full-thrust burst and plans the rest of that episode on a model of it.

Identification: Gauss-Newton on the body rates and propeller 1's thrust, over batches of model
flights (`BatchEnv` slots carrying the observed start and a vehicle each). Planning: CMA-ES (the
`cma` package) over a time-varying linear `SpinUpLaw`, started from the law the schedule flies;
each generation's candidates are flown to the episode's end on the model in one core call
(`SpinUpController.fly`) and costed by `outcome_cost`, and the best flown is the plan (on the
model never worse than the schedule). Yawing starts fly the schedule unchanged. Deterministic (each episode's CMA-ES is seeded from its first observation) and costly
(generations x popsize model episodes per hover start): a reference for what knowing the vehicle
is worth, not a flight controller. Design notes: docs/three-lost-spin-up.md.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _core
from ..._core import BatchEnv, EnvConfig
from ..._core.control import SpinUpController
from ..._layout import OBS, STATE, STATE_DIM
from ...envs.success import ARREST, ARREST_MAX_VXY, ARREST_MAX_VZ
from ..observation import env_config
from ..paths import kind_dir
from .law import ADAPT_S, LOST, SpinUpLaw, SpinUpPolicy, SpinUpSchedule, core_law, nominal_thrust_reading, weights_at
from .space import SearchSpace, outcome_cost

#: Knots of the planned law's weights (s after its open-loop phases): the trajectory search's.
PLAN_KNOTS_S = (0.0, 0.4, 0.9, 1.6)
#: Signs of the propellers' speeds in the core's state (1 and 3 spin one way, 2 and 4 the other).
SPEED_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0])


#: The most envs one model batch holds (the core's largest batch). A generation flies
#: `popsize` model episodes per planning env in one batch; the planner splits the envs planned at
#: once (and those identified at once, 5 model flights each) so that a batch stays within it.
MAX_MODEL_ENVS: int = _core.MAX_NUM_ENVS
#: The largest `popsize`: one env's generation in one model batch of at most 65,536 envs (about
#: 100 MB; CMA-ES's own default, 4 + 3 ln(dimension), is 16 to 22 for the planned laws).
MAX_POPSIZE = 1 << 16
#: The ranges of `PlanConfig`'s integer fields.
_INT_FIELDS = {"generations": (0, 1_000_000), "popsize": (2, MAX_POPSIZE), "identify_iterations": (0, 1000),
               "seed": (0, 2**64 - 1)}
#: The largest step size of the search and the longest model flight (s).
_MAX_SIGMA = 1e6
_MAX_HORIZON_S = 1e6


@dataclass(frozen=True)
class PlanConfig:
    """How hard `PlannedSpinUp` plans (per hover start: generations x popsize model episodes).

    Every field is checked here (TypeError for the wrong type, bools included; ValueError out of
    range, naming the field): `generations` an int in [0, 10^6], `popsize` in [2, MAX_POPSIZE],
    `identify_iterations` in [0, 1000], `seed` in [0, 2^64); the `sigma_*` real numbers in
    (0, 10^6]; `horizon_s` None or in [3, 10^6] s."""

    generations: int = 60
    popsize: int = 16
    #: Step sizes of the search, per unit: the burst and coast (s), the hand-over's rate error
    #: (rad/s) and its `up` bound, and each weight.
    sigma_phase_s: float = 0.015
    sigma_rate_error: float = 0.45
    sigma_up: float = 0.0015
    sigma_weight: float = 0.6
    #: Model flights last this long from the failure (s; None: to the episode's end); the last
    #: 2 s of it must show the descent arrested (the evaluation's rule, on the model).
    horizon_s: float | None = None
    #: Gauss-Newton iterations of the identification (inertias, thrust limit, motor).
    identify_iterations: int = 3
    seed: int = 0

    def __post_init__(self) -> None:
        for name, (lo, hi) in _INT_FIELDS.items():
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                raise TypeError(f"{name}: expected an int in [{lo}, {hi}], got {type(v).__name__} {v!r:.60}")
            if not lo <= v <= hi:
                raise ValueError(f"{name}: expected an int in [{lo}, {hi}], got {v!r:.60}")
        for name in ("sigma_phase_s", "sigma_rate_error", "sigma_up", "sigma_weight", "horizon_s"):
            v = getattr(self, name)
            if v is None and name == "horizon_s":
                continue
            lo, hi = (3.0, _MAX_HORIZON_S) if name == "horizon_s" else (0.0, _MAX_SIGMA)
            what = (f"None or a finite number of seconds in [{lo:g}, {hi:g}] (the rule's 2 s tail after the spin-up)"
                    if name == "horizon_s" else f"a finite number in ({lo:g}, {hi:g}]")
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (numbers.Real, np.integer, np.floating)):
                raise TypeError(f"{name}: expected {what}, got {type(v).__name__} {v!r:.60}")
            try:
                x = float(v)
            except OverflowError:  # an int beyond float range
                x = math.inf
            ok = lo <= x <= hi if name == "horizon_s" else lo < x <= hi
            if not (math.isfinite(x) and ok):
                raise ValueError(f"{name}: expected {what}, got {v!r:.60}")


def states_from_obs(obs: np.ndarray, setpoint: np.ndarray, kappa_f: float) -> np.ndarray:
    """(N, 26) ideal observations -> (N, 17) core states (position, velocity, quaternion (w, x,
    y, z), body rates, signed propeller speeds): the inverse of `propfail._core.true_obs`
    (the quaternion of the rotation matrix by Shepperd's method)."""
    x = np.asarray(obs, dtype=np.float64)
    n = len(x)
    R = x[:, OBS["rot"]].reshape(n, 3, 3)
    tr = np.trace(R, axis1=1, axis2=2)
    q = np.zeros((n, 4))
    # the largest of 4w^2, 4x^2, 4y^2, 4z^2 gives the best-conditioned branch
    diag = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    k = np.argmax(diag, axis=1)
    for i in range(n):
        r = R[i]
        if k[i] == 0:
            s = 2.0 * math.sqrt(max(1.0 + tr[i], 1e-12))
            q[i] = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
        elif k[i] == 1:
            s = 2.0 * math.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 1e-12))
            q[i] = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
        elif k[i] == 2:
            s = 2.0 * math.sqrt(max(1.0 - r[0, 0] + r[1, 1] - r[2, 2], 1e-12))
            q[i] = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
        else:
            s = 2.0 * math.sqrt(max(1.0 - r[0, 0] - r[1, 1] + r[2, 2], 1e-12))
            q[i] = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    speeds = SPEED_SIGNS * np.sqrt(np.maximum(x[:, OBS["thrust"]], 0.0) / kappa_f)
    out = np.zeros((n, STATE_DIM))
    out[:, STATE["pos"]] = x[:, OBS["pos"]] + setpoint
    out[:, STATE["vel"]] = x[:, OBS["vel"]]
    out[:, STATE["quat"]] = q
    out[:, STATE["rates"]] = x[:, OBS["rates"]]
    out[:, STATE["prop_speeds"]] = speeds
    return out


class _Model:
    """Model flights: a `BatchEnv` of the task (nothing randomised) whose slots get a start state
    and a vehicle each."""

    def __init__(self, config: Any, n: int):
        kw = config.kwargs()
        kw.update(mass_scale=1.0, inertia_scale=1.0, f_max=float(config.vehicle.f_max), motor_time_scale=1.0,
                  init_tilt_max=0.0, init_rate_max=0.0, init_vel_max=0.0, init_pos_max=0.0, random_yaw=False)
        self.config = EnvConfig(**kw)
        self.batch = BatchEnv(self.config, n, 0, 1)
        self.batch.reset(seed=0)
        self._fresh = self.batch.__getstate__()

    def start(self, states: np.ndarray, vehicles: list[Any]) -> np.ndarray:
        slots = [dict(s, x=[float(v) for v in x], vehicle=veh) for s, x, veh in zip(self._fresh, states, vehicles)]
        self.batch.__setstate__(slots)
        return self.batch.observe()


def _vehicle(nominal: Any, mass: float, f_max: float, s_xx: float, s_zz: float, sigma_mot: float) -> Any:
    ixx, iyy, izz = nominal.inertia_total
    return nominal.replace(mass=float(mass), f_max=float(f_max), inertia_total=[ixx * s_xx, iyy * s_xx, izz * s_zz],
                           sigma_mot=float(sigma_mot))


class PlannedSpinUp(SpinUpPolicy):
    """`SpinUpPolicy` over `schedule` whose hover starts fly a law planned for their vehicle
    (see the module doc). Build it with `PlannedSpinUp.for_env(env)`; `plan` sets the effort.
    `identified` holds per env (mass kg, f_max N, I_xx scale, I_zz scale, motor time constant s)
    once read, `plans` what was planned."""

    def __init__(self, schedule: SpinUpLaw | SpinUpSchedule, config: Any, plan: PlanConfig = PlanConfig(), hold: str = "position",
                 handover: str = "orbit", **lqr_options: Any):
        if not isinstance(plan, PlanConfig):
            raise TypeError(f"plan: expected a PlanConfig, got {type(plan).__name__}")
        # `hold`, `handover` and the LQR options are `SpinUpPolicy`'s; the model flights that
        # choose the plan fly them too
        super().__init__(schedule, config.vehicle, config.control_hz, hold=hold, handover=handover, **lqr_options)
        self.plan, self.env_config = plan, config
        self._n_id = int(round(ADAPT_S / self.dt))

    @classmethod
    def for_env(cls, env: Any, schedule: SpinUpLaw | SpinUpSchedule | None = None,  # type: ignore[override]
                plan: PlanConfig = PlanConfig(), **options: Any) -> "PlannedSpinUp":
        """For a LoseThree-v0-like env: propellers 2-4 lost at t = 0, exact observations, and no
        randomisation the model does not identify (mass, inertia, f_max and the motor time
        constant may vary).
        `schedule`: None, the shipped searched one; `options`: `hold`, `handover` and LQR options
        as `SpinUpPolicy` takes them."""
        cfg = env_config(env)
        kw = cfg.kwargs()
        needs = {"lost": (tuple(sorted(cfg.lost)), LOST), "failure_time": (cfg.failure_time, 0.0), "failures": (kw["failures"], None),
                 "sensors": (kw["sensors"], "ideal"), "obs_delay": (kw["obs_delay"], 0.0), "action_delay": (kw["action_delay"], 0.0),
                 "kappa_f_scale": (kw["kappa_f_scale"], 1.0),
                 "arm_length_scale": (kw["arm_length_scale"], 1.0), "com_offset_max": (kw["com_offset_max"], 0.0),
                 "wind": (kw["wind"], None), "thrust_loss": (kw["thrust_loss"], 0.0), "start": (cfg.start, "hover")}
        for name, (got, want) in needs.items():
            if got != want:
                raise ValueError(f"{name}: the planner models a hover start with propellers {LOST} lost at t = 0, seen exactly, "
                                 f"and nothing randomised but mass, inertia, f_max and the motor time constant: needs {want!r}, "
                                 f"the env has {got!r}")
        if schedule is None:
            schedule = SpinUpSchedule.load(kind_dir("propfail/LoseThree-v0", "searched") / "policy.json")
        return cls(schedule, cfg, plan, **options)

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        self._obs0 = np.zeros((n, 26), dtype=np.float32)
        self._hist = np.zeros((n, self._n_id + 1, 4))  # body rates and propeller 1's thrust, steps 0 .. ADAPT_S
        self.identified = np.full((n, 5), np.nan)
        #: per env index, its last plan: the schedule's and the plan's cost on the model, the
        #: altitude the plan loses there (m), and the planned law
        self.plans: dict[int, dict[str, Any]] = {}

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        # a call that raises leaves the planner's own memory as it was too (the core's is
        # changed only by a call that succeeds)
        saved = (self._obs0.copy(), self._hist.copy(), self.identified.copy(), dict(self.plans))
        try:
            return super()._act(obs, state, starts, deterministic)
        except BaseException:
            self._obs0, self._hist, self.identified, self.plans = saved
            raise

    def _planned_laws(self, obs: np.ndarray) -> dict[int, dict[str, Any]] | None:
        """At `ADAPT_S` into a hover start's burst: the vehicle identified from the steps so far
        and the rest of the episode planned on it (the law each planned env flies from now on)."""
        k = self._core.steps()
        first = k == 0
        self._obs0[first] = obs[first]
        early = k <= self._n_id
        self._hist[early, k[early], :3] = obs[early][:, OBS["rates"]]
        self._hist[early, k[early], 3] = obs[early][:, OBS["thrust"]][:, 0]
        n_regimes = len(self.schedule.regimes) if self.schedule is not None else 1
        # the law each env flies at this step, after the schedule's band and shifts
        now = {int(e): self._core.law_at_step(int(e), obs[e]) for e in np.flatnonzero(k == self._n_id)}
        hover = [e for e, (regime, _) in now.items() if regime == 0 or regime >= n_regimes]
        if not hover:
            return None
        envs = np.array(hover, dtype=np.int64)
        f1 = obs[:, OBS["thrust"]][:, 0].astype(np.float64)
        starts = states_from_obs(self._obs0[envs], np.asarray(self.env_config.setpoint), self.vehicle.kappa_f)
        ident = np.concatenate([self._identify(envs[c], starts[c], f1[envs][c]) for c in _chunks(len(envs), MAX_MODEL_ENVS // 5)])
        # a reading no vehicle of the model's family gives (not a hover at the first step, say)
        # leaves the schedule's law in place
        v = self.vehicle
        nominal = np.array([v.mass, v.f_max, 1.0, 1.0, v.sigma_mot])
        ok = np.isfinite(ident).all(axis=1) & (ident > 0.5 * nominal).all(axis=1) & (ident < 2.0 * nominal).all(axis=1)
        self.identified[envs] = ident
        envs, ident, starts = envs[ok], ident[ok], starts[ok]
        if not len(envs):
            return None
        vehicles = [_vehicle(v, *row) for row in ident]
        base = [_law_of(now[int(e)][1], self._hidden) for e in envs]
        laws = [law for c in _chunks(len(envs), MAX_MODEL_ENVS // self.plan.popsize)
                for law in self._plan(envs[c], starts[c], vehicles[c], base[c])]
        return {int(e): core_law(law) for e, law in zip(envs, laws)}

    def __repr__(self) -> str:
        return f"PlannedSpinUp({super().__repr__()}, {self.plan})"

    # -- identification ------------------------------------------------------------------------

    def _identify(self, envs: np.ndarray, x0: np.ndarray, f1_now: np.ndarray) -> np.ndarray:
        """Per env (mass kg, f_max N, I_xx scale, I_zz scale, sigma_mot s) from its first ADAPT_S:
        the mass from the hover thrust; the inertias, the thrust limit (from its reading with the
        nominal motor's lag) and the motor time constant by Gauss-Newton on the body rates and
        propeller 1's thrust over the burst (model flights from the start states `x0`)."""
        v = self.vehicle
        g, kf, sigma = v.gravity, v.kappa_f, v.sigma_mot
        n = len(envs)
        with np.errstate(invalid="ignore", divide="ignore"):
            f_hover = self._obs0[envs][:, OBS["thrust"]][:, 0].astype(np.float64)
            mass = 4.0 * f_hover / g
            lag = math.exp(-ADAPT_S / sigma) if sigma > 0 else 0.0
            w_h, w_now = np.sqrt(np.maximum(f_hover, 0.0) / kf), np.sqrt(np.maximum(f1_now, 0.0) / kf)
            f_read = kf * ((w_now - w_h * lag) / (1.0 - lag)) ** 2
        plausible = np.isfinite(mass) & (mass > 0) & np.isfinite(f_read) & (f_read > v.f_min)
        m_fit, f0 = np.where(plausible, mass, v.mass), np.where(plausible, f_read, v.f_max)
        # residuals: the rates (rad/s) and 10 x propeller 1's thrust (N) of steps 1 .. ADAPT_S;
        # theta: log of the roll/pitch and yaw inertia scales, of the thrust limit over its
        # reading and of the motor time constant over the nominal's (whatever the env says it
        # varies: a policy built for one env may fly another)
        target = (self._hist[envs, 1:] * [1.0, 1.0, 1.0, 10.0]).reshape(n, -1)
        theta = np.zeros((n, 4))
        eps, k = 1e-3, 5  # a flight at theta, and one per parameter moved by eps
        model = _Model(self.env_config, k * n)
        full = np.tile(np.array([1.0, -1.0, -1.0, -1.0], dtype=np.float32), (k * n, 1))
        probe = np.vstack([np.zeros(4), eps * np.eye(4)])
        for _ in range(self.plan.identify_iterations):
            th = np.repeat(theta, k, axis=0) + np.tile(probe, (n, 1))
            model.start(np.repeat(x0, k, axis=0), [_vehicle(v, m, f * math.exp(c), math.exp(a), math.exp(b), sigma * math.exp(d))
                                                    for (a, b, c, d), m, f in zip(th, np.repeat(m_fit, k), np.repeat(f0, k))])
            traj = np.zeros((k * n, self._n_id, 4))
            for s in range(self._n_id):
                o = model.batch.step(full, "disabled")[0]
                traj[:, s, :3] = o[:, OBS["rates"]]
                traj[:, s, 3] = 10.0 * o[:, OBS["thrust"]][:, 0]
            traj = traj.reshape(n, k, -1)
            J = np.stack([traj[:, j + 1] - traj[:, 0] for j in range(4)], axis=2) / eps
            step = np.array([np.linalg.lstsq(J[i], target[i] - traj[i, 0], rcond=None)[0] for i in range(n)])
            theta = np.clip(theta + np.clip(np.nan_to_num(step), -0.3, 0.3), math.log(0.5), math.log(2.0))
        return np.column_stack([np.where(plausible, mass, np.nan), f0 * np.exp(theta[:, 2]), np.exp(theta[:, 0]),
                                np.exp(theta[:, 1]), sigma * np.exp(theta[:, 3])])

    # -- planning ------------------------------------------------------------------------------

    def _plan(self, envs: np.ndarray, starts: np.ndarray, vehicles: list[Any], base: list[SpinUpLaw]) -> list[SpinUpLaw]:
        import cma

        pc = self.plan
        space = SearchSpace(hidden=self._hidden, open_loop=True, knots_s=PLAN_KNOTS_S)
        x0 = [space.theta(law) for law in base]
        stds = np.concatenate([[pc.sigma_phase_s / 0.1] * 2, [pc.sigma_rate_error / 2.0, pc.sigma_up / 0.02],
                               [pc.sigma_weight] * (space.dim - 4)])
        # `cma` draws from numpy's global generator (seeded by its "seed" option): each search
        # gets a state of its own, swapped in around its calls, so that an episode's plan does
        # not depend on the others planned beside it; the caller's global state is restored
        outer = np.random.get_state()
        es, rng = [], []
        for x, e in zip(x0, envs):
            es.append(cma.CMAEvolutionStrategy(x, 1.0, {"popsize": pc.popsize, "CMA_stds": stds, "verbose": -9,
                                                        "seed": 1 + (zlib.crc32(self._obs0[e].tobytes()) + pc.seed) % (2**31 - 2)}))
            rng.append(np.random.get_state())

        def call(i: int, fn: Any, *args: Any) -> Any:
            np.random.set_state(rng[i])
            out = fn(*args)
            rng[i] = np.random.get_state()
            return out

        n, P = len(envs), pc.popsize
        model = _Model(self.env_config, n * P)
        best = list(base)
        cost0, loss0 = self._fly(model, [[law] * P for law in base], starts, vehicles, ARREST)  # the schedule's law
        best_cost, best_loss = cost0[:, 0].copy(), loss0[:, 0].copy()
        try:
            for _ in range(pc.generations):
                asks = [call(i, e.ask) for i, e in enumerate(es)]
                laws = [[_planned(space.law(th)) for th in a] for a in asks]
                cost, loss = self._fly(model, laws, starts, vehicles, ARREST)
                for i, e in enumerate(es):
                    call(i, e.tell, asks[i], list(cost[i]))
                    j = int(np.argmin(cost[i]))
                    if cost[i, j] < best_cost[i]:
                        best_cost[i], best_loss[i], best[i] = cost[i, j], loss[i, j], laws[i][j]
        finally:
            np.random.set_state(outer)
        for i, e in enumerate(envs):
            self.plans[int(e)] = {"schedule_cost": float(cost0[i, 0]), "cost": float(best_cost[i]), "altitude_loss_m": float(best_loss[i]),
                                  "law": best[i]}
        return best

    def _fly(self, model: _Model, laws: list[list[SpinUpLaw]], starts: np.ndarray, vehicles: list[Any],
             rule: Any) -> tuple[np.ndarray, np.ndarray]:
        """Costs (n, P) of laws[i][j] flown from start i on vehicle i (the policy search's cost), and
        the altitude lost (m) over the horizon."""
        if not rule.arrest:
            raise ValueError("rule: the model flights judge an arrested descent (a three-lost rule)")
        n, P = len(laws), len(laws[0])
        model.start(np.repeat(starts, P, axis=0), [veh for veh in vehicles for _ in range(P)])
        cfg = model.config
        steps = cfg.max_episode_steps
        if self.plan.horizon_s is not None:
            steps = min(steps, int(round(self.plan.horizon_s / cfg.control_dt)))
        # every model episode, step by step, in one core call
        z_min, flown, term, settled, vz_tail = self._flights(n * P, [law for row in laws for law in row]).fly(
            model.batch, steps, rule.tail_steps(cfg.control_dt), ARREST_MAX_VZ, ARREST_MAX_VXY)
        loss = -z_min
        success = ~term & settled & (loss <= rule.max_altitude_loss)  # (a crash inside the horizon is the only termination)
        cost = outcome_cost(term, flown / steps, loss, success, vz_tail)
        return cost.reshape(n, P), loss.reshape(n, P)

    def _flights(self, n: int, laws: list[SpinUpLaw]) -> SpinUpController:
        """The core population (one env per law) that flies the model episodes, its LQR designed
        once per planner and batch size."""
        cache = self.__dict__.setdefault("_flight_controllers", {})
        rows = [core_law(law) for law in laws]
        if n not in cache:
            cache[n] = SpinUpController(self.vehicle, self.dt, rows, nominal_thrust_reading(self.vehicle), each=1, hold=self.hold,
                                        handover=self.handover, **self._lqr_options)
        else:
            cache[n].set_population(rows)
        return cache[n]


def _chunks(n: int, size: int) -> list[slice]:
    """Slices of at most `size` (>= 1) covering 0..n: one when everything fits."""
    size = max(1, size)
    return [slice(a, min(a + size, n)) for a in range(0, n, size)]


def _planned(law: SpinUpLaw) -> SpinUpLaw:
    """A candidate still at full thrust when the plan is made (its first ADAPT_S already flown)."""
    return law if law.full_thrust_s >= ADAPT_S else dataclasses.replace(law, full_thrust_s=ADAPT_S)


def _law_of(row: dict[str, Any], hidden: int) -> SpinUpLaw:
    """The law an env flies now (its row after the schedule's shifts, `SpinUpController.law_at_step`),
    its weights taken at the plan's knots (the same law where they are constant in time)."""
    t = np.asarray(PLAN_KNOTS_S)
    knots = np.asarray(row["knots"], dtype=np.float64)
    w = np.asarray(row["weights"], dtype=np.float64).reshape(len(knots), -1)
    rows = weights_at(t, np.repeat(knots[None], len(t), axis=0), np.repeat(w[None], len(t), axis=0))
    return SpinUpLaw(full_thrust_s=float(row["t_full"]), coast_s=float(row["t_coast"] - row["t_full"]),
                     weights=tuple(float(w) for w in rows.ravel()), knots_s=PLAN_KNOTS_S,
                     handover_rate_error=float(row["rate_error"]), handover_up=float(row["up"]),
                     handover_hold_s=float(row["hold_s"]), hidden=hidden)
