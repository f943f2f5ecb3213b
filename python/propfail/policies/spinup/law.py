"""The searched three-lost spin-up: from a level hover or a yawing start to the periodic solution,
then the paper's LQR, which only works near that solution and falls from a hover.

`SpinUpPolicy` flies, per episode, full thrust for `full_thrust_s`, minimum thrust for `coast_s`,
then a thrust law a = tanh(u(phi) / 2) on body-frame features (`spin_up_features`), and hands over
to the LQR once near the periodic solution, holding where that happened; the batch flies in the
Rust core (`propfail._core.control.SpinUpController`). A `SpinUpLaw` holds one
law's numbers, shifted by readings of the vehicle's thrust-to-weight and inertia ratios
(`vehicle_delta`, `inertia_delta`) where it adapts; a `SpinUpSchedule` picks one law per start
regime. The numbers come from policy search (`training/train.py --algo cmaes`); this module only
flies them. Why the law looks like this: docs/three-lost-spin-up.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

import gymnasium
import numpy as np

from ... import _arguments as arguments
from ..._core import Vehicle
from ..._core.control import SpinUpController
from ..._layout import OBS
from ..base import Policy
from ..lqr import LqrPolicy
from ..observation import env_config, up_in_body
from ..paths import PolicyFolderError, read_json

#: Length of `spin_up_features`.
N_FEATURES = 13
#: Index of L_up (the vertical component of the angular momentum's direction) in the features.
L_UP = 10
#: The one lost set the law is defined for (propeller 1 at +x remains).
LOST = (2, 3, 4)
#: What the LQR holds after the hand-over (`SpinUpPolicy.hold`).
HOLDS = ("position", "velocity", "arrest")
#: When the LQR takes over: near the periodic solution ("orbit", the searched schedule's rule),
#: or at the latest where the fall is arrested (`ArrestPoint`, "arrest"): a hand-over an observer
#: of the flight can tell, e.g. a student network's features.
HANDOVERS = ("orbit", "arrest")
#: Length of `SpinUpLaw.adapt` when set: the shifts of full_thrust_s and coast_s (s) and of the
#: 13 weights, per unit of `vehicle_delta`.
N_ADAPT = 2 + N_FEATURES
#: `SpinUpLaw`'s shift fields, each () or `N_ADAPT` numbers: per unit of `vehicle_delta`, of
#: `inertia_delta`, and of its negative part.
SHIFT_FIELDS = ("adapt", "adapt_inertia", "adapt_inertia_low")
#: When an adaptive law reads the thrust limit (s into the burst: the motor is at f_max by then).
ADAPT_S = 0.1
#: The start of the nominal flight (LoseThree-v0: propellers 2-4 gone) the inertia reading is
#: calibrated on: a level hover, no perturbation.
_NOMINAL_START = {"mass_scale": 1.0, "inertia_scale": 1.0, "init_tilt_max": 0.0, "init_rate_max": 0.0,
                  "init_vel_max": 0.0, "random_yaw": False}


def spin_up_features(obs: np.ndarray, vehicle: Any) -> np.ndarray:
    """(N, 26) observations -> (N, 13) features, O(1) in flight: body rates p/50, q/50, r/30
    (rad/s); the world's up direction in body axes (3); v_z/10 (m/s); the direction of the
    angular momentum (body axes, nominal inertia and propeller 1's momentum) (3) and its vertical
    component L_up; propeller 1's thrust / f_max; 1."""
    rates = obs[:, OBS["rates"]]
    p, q, r = rates[:, 0], rates[:, 1], rates[:, 2]
    up_body = up_in_body(obs)
    f1 = obs[:, OBS["thrust"]][:, 0]
    ixx, iyy, izz = vehicle.inertia_total
    # propeller 1 spins with omega_1 < 0 (the paper's sense for the three-lost solution)
    w1 = -np.sqrt(np.maximum(f1, 0.0) / vehicle.kappa_f)
    L = np.stack([ixx * p, iyy * q, izz * r + vehicle.prop_inertia[1] * w1], axis=1)
    L_dir = L / (np.linalg.norm(L, axis=1, keepdims=True) + 1e-9)
    L_up = (L_dir * up_body).sum(axis=1)
    v_z = obs[:, OBS["vel"]][:, 2]
    return np.column_stack([p / 50.0, q / 50.0, r / 30.0, up_body, v_z / 10.0, L_dir, L_up, f1 / vehicle.f_max,
                            np.ones_like(p)])


def nominal_thrust_reading(vehicle: Any) -> float:
    """Propeller 1's thrust `ADAPT_S` into the full-thrust burst over its hover thrust (a quarter
    of the weight) on the nominal `vehicle`, through its first-order motor: the reading
    `vehicle_delta` calls 0."""
    kf, sigma = vehicle.kappa_f, vehicle.sigma_mot
    w_hover, w_max = math.sqrt(vehicle.weight / 4.0 / kf), math.sqrt(vehicle.f_max / kf)
    lag = math.exp(-ADAPT_S / sigma) if sigma > 0 else 0.0
    return kf * (w_max + (w_hover - w_max) * lag) ** 2 / (vehicle.weight / 4.0)


def vehicle_delta(hover_thrust: np.ndarray, burst_thrust: np.ndarray, vehicle: Any) -> np.ndarray:
    """The thrust-to-weight ratio of the flown vehicle against the nominal `vehicle`'s, as
    (ratio - 1) / 0.1, clipped to [-3, 3] (0 where unreadable), from propeller 1's thrust (N) at
    the first step, a hover (a quarter of the weight), and `ADAPT_S` into the full-thrust burst
    (its thrust limit, less what the first-order motor has not caught up: the nominal reading
    is taken through the nominal motor, `nominal_thrust_reading`, so the nominal vehicle reads 0)."""
    nominal = nominal_thrust_reading(vehicle)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(burst_thrust, dtype=np.float64) / np.asarray(hover_thrust, dtype=np.float64) / nominal
    return np.clip(np.nan_to_num((ratio - 1.0) / 0.1, nan=0.0, posinf=0.0, neginf=0.0), -3.0, 3.0)


def inertia_reading(rates_start: np.ndarray, rates_now: np.ndarray) -> np.ndarray:
    """|change of the tilt rates (p, q)| / change of the yaw rate r over the burst so far (both
    rad/s): with propeller 1 alone at full thrust it is l I_zz / (kappa_tau I_xx), nearly (the
    gyroscopic terms move it by under 1 %), whatever the thrust and the motor."""
    start, now = np.asarray(rates_start, dtype=np.float64), np.asarray(rates_now, dtype=np.float64)
    for name, r in (("rates_start", start), ("rates_now", now)):
        if r.ndim != 2 or r.shape[1] != 3 or r.shape != start.shape:
            raise ValueError(f"{name}: expected (N, 3) body rates (rad/s), both the same shape, got {r.shape}")
    d = now - start
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.linalg.norm(d[:, :2], axis=1) / d[:, 2]


@functools.lru_cache(maxsize=16)
def _nominal_reading(vehicle_json: str, control_hz: float) -> float:
    vehicle = Vehicle(**json.loads(vehicle_json))
    env = gymnasium.make("propfail/LoseThree-v0", vehicle=vehicle, f_max=vehicle.f_max, control_hz=control_hz,
                         **_NOMINAL_START)
    obs, _ = env.reset(seed=0)
    rates0 = obs[OBS["rates"]].astype(np.float64)
    full = np.array([1.0, -1.0, -1.0, -1.0], dtype=np.float32)
    for _ in range(int(round(ADAPT_S * control_hz))):
        obs, *_ = env.step(full)
    env.close()
    return float(inertia_reading(rates0[None], obs[OBS["rates"]].astype(np.float64)[None])[0])


def nominal_inertia_reading(vehicle: Any, control_hz: float) -> float:
    """`inertia_reading` of the nominal `vehicle` from a level hover with propellers 2-4 gone,
    at full thrust for `ADAPT_S` (one flight of the LoseThree-v0 model, cached): the reading
    that `inertia_delta` calls 0."""
    vehicle, control_hz = arguments.vehicle(vehicle), arguments.rate_hz("control_hz", control_hz)
    return _nominal_reading(json.dumps(vehicle.to_dict(), sort_keys=True), float(control_hz))


def inertia_delta(reading: np.ndarray, nominal_reading: float) -> np.ndarray:
    """The flown vehicle's inertia ratio I_zz / I_xx against the nominal's, (ratio - 1) / 0.1,
    from `reading` (`inertia_reading`) and the nominal vehicle's; clipped to [-3, 3] (0 where
    unreadable). Over the spread (mass and each inertia scale x 0.9-1.1, f_max 7-8 N) it is
    within 0.25 of the truth (RESULTS.md section 6)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(reading, dtype=np.float64) / nominal_reading
    return np.clip(np.nan_to_num((ratio - 1.0) / 0.1, nan=0.0, posinf=0.0, neginf=0.0), -3.0, 3.0)


def n_weights(hidden: int) -> int:
    """Length of `SpinUpLaw.weights`: 13 (linear), else W1 (13 x H), b1 (H), w2 (H), b2, skip (13)."""
    return N_FEATURES if hidden == 0 else N_FEATURES * hidden + 2 * hidden + 1 + N_FEATURES


@contextlib.contextmanager
def _file_errors(path: Path) -> Iterator[None]:
    """What building a law from a file's entries raises (a missing key, a wrong type or value) as
    one `PolicyFolderError` naming the file."""
    try:
        yield
    except KeyError as e:
        raise PolicyFolderError(path.parent, path.name, f"missing entry {e.args[0]!r}"[:300]) from None
    except (TypeError, ValueError, AttributeError, IndexError, OverflowError) as e:
        raise PolicyFolderError(path.parent, path.name, f"{type(e).__name__}: {e}"[:500]) from None


@dataclass(frozen=True)
class SpinUpLaw:
    """The numbers of one spin-up policy (s, rad/s, and the weights of u(phi))."""

    full_thrust_s: float
    coast_s: float
    weights: tuple[float, ...]
    hidden: int = 0
    handover_rate_error: float = 6.0
    handover_up: float = 0.97
    handover_hold_s: float = 0.3
    #: () a fixed law; else `N_ADAPT` shifts per unit of `vehicle_delta` (linear laws only; they
    #: shift every knot's weights alike)
    adapt: tuple[float, ...] = ()
    #: () no inertia adaptation; else `N_ADAPT` shifts (the same numbers as `adapt`'s) per unit
    #: of `inertia_delta` (the inertia ratio I_zz / I_xx), added to those of `adapt`
    adapt_inertia: tuple[float, ...] = ()
    #: () none; else `N_ADAPT` more shifts per unit of min(`inertia_delta`, 0), added to the
    #: others: a slope of its own below the nominal ratio, where the gyroscopic coupling is weaker
    #: and the spin-up needs other numbers than a line through the nominal and the heavy-yaw side
    adapt_inertia_low: tuple[float, ...] = ()
    #: () weights constant in time; else K >= 2 increasing times (s after full_thrust_s + coast_s,
    #: the first 0) and `weights` holds K rows of `n_weights(hidden)`, row after row
    knots_s: tuple[float, ...] = ()

    @property
    def reads_inertia(self) -> bool:
        """Whether the law shifts by the inertia reading (`adapt_inertia` or `adapt_inertia_low`)."""
        return bool(self.adapt_inertia or self.adapt_inertia_low)

    @property
    def n_knots(self) -> int:
        return max(1, len(self.knots_s))

    def weight_rows(self) -> np.ndarray:
        """(K, n_weights(hidden)): the weights at each knot (one row for a law constant in time)."""
        return np.asarray(self.weights, dtype=np.float64).reshape(self.n_knots, n_weights(self.hidden))

    def __post_init__(self) -> None:
        if not (isinstance(self.hidden, int) and self.hidden >= 0):
            raise ValueError(f"hidden: must be an int >= 0, got {self.hidden!r}")
        k = self.knots_s
        if k and (len(k) < 2 or k[0] != 0.0 or not all(math.isfinite(t) for t in k) or any(not a < b for a, b in zip(k, k[1:]))):
            raise ValueError(f"knots_s: expected () or >= 2 finite, increasing times (s) starting at 0, got {list(k)}")
        if len(self.weights) != self.n_knots * n_weights(self.hidden):
            raise ValueError(f"weights: expected {self.n_knots * n_weights(self.hidden)} numbers for hidden={self.hidden} and "
                             f"{self.n_knots} knot(s), got {len(self.weights)}")
        for name in ("full_thrust_s", "coast_s", "handover_rate_error", "handover_hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
        if not (-1.0 <= self.handover_up <= 1.0):
            raise ValueError(f"handover_up: must be in [-1, 1], got {self.handover_up!r}")
        if not all(math.isfinite(w) for w in self.weights):
            raise ValueError("weights: must all be finite")
        for name in SHIFT_FIELDS:
            shifts = getattr(self, name)
            if not shifts:
                continue
            if self.hidden != 0 or len(shifts) != N_ADAPT:
                raise ValueError(f"{name}: expected () or {N_ADAPT} numbers for a linear law (hidden=0), got {len(shifts)} "
                                 f"with hidden={self.hidden}")
            if not all(math.isfinite(a) for a in shifts):
                raise ValueError(f"{name}: must all be finite")
            if self.full_thrust_s < ADAPT_S:
                raise ValueError(f"{name}: an adaptive law reads the vehicle in its burst: full_thrust_s must be >= "
                                 f"{ADAPT_S} s, got {self.full_thrust_s!r}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["weights"] = [float(w) for w in self.weights]
        for name in SHIFT_FIELDS:
            if getattr(self, name):
                d[name] = [float(a) for a in getattr(self, name)]
            else:
                del d[name]  # a fixed law's file is as before
        if self.knots_s:
            d["knots_s"] = [float(t) for t in self.knots_s]
        else:
            del d["knots_s"]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "SpinUpLaw":
        known = {k: d[k] for k in ("full_thrust_s", "coast_s", "hidden", "handover_rate_error", "handover_up", "handover_hold_s") if k in d}
        shifts = {name: tuple(float(a) for a in d.get(name) or ()) for name in SHIFT_FIELDS}
        knots = tuple(float(t) for t in d.get("knots_s") or ())
        return cls(weights=tuple(float(w) for w in d["weights"]), knots_s=knots, **shifts, **known)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({"kind": "spin_up_law", **self.to_dict()}, indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "SpinUpLaw":
        """A saved law; a file that is not one is a `PolicyFolderError` naming it."""
        path = Path(path)
        d = read_json(path)
        if d.get("kind") != "spin_up_law":
            raise PolicyFolderError(path.parent, path.name, f"not a spin-up law (kind {d.get('kind')!r})"[:300])
        with _file_errors(path):
            return cls.from_dict(d)


@dataclass(frozen=True)
class SpinUpSchedule:
    """Laws by the yaw rate at the failure: `regimes[i] = (below_yaw_rate, law)` flies episodes
    whose body yaw rate r (rad/s) at their first step is below the bound (and not below an
    earlier one); the last bound must be inf. One law per start condition, each found by its own
    search: a tumbling spin-up from a hover and a transition from a fast yaw are different tasks.

    `inertia_bands[j] = (below_inertia_delta, law)`: an episode of the first regime whose
    `inertia_delta` read at `ADAPT_S` into the burst is below the bound (the first band whose
    bound holds, bounds increasing; the last may be inf) flies that law from then on, with its own
    shifts; a reading at or above every bound keeps the regime's law. Both laws are still in their
    full-thrust burst then, so the switch is seamless. Where the gyroscopic coupling is weak or
    strong (I_zz / I_xx well off the nominal's) the spin-up needs other numbers than a line
    through the nominal law gives (RESULTS.md section 6); a band in the middle may repeat the
    regime's law."""

    regimes: tuple[tuple[float, SpinUpLaw], ...]
    inertia_bands: tuple[tuple[float, SpinUpLaw], ...] = ()

    def __post_init__(self) -> None:
        if not self.regimes:
            raise ValueError("regimes: need at least one (below_yaw_rate, law)")
        bounds = [float(b) for b, _ in self.regimes]
        if any(not b1 < b2 for b1, b2 in zip(bounds, bounds[1:])) or bounds[-1] != math.inf:
            raise ValueError(f"regimes: bounds must increase and end with inf, got {bounds}")
        for name, pairs in (("regimes", self.regimes), ("inertia_bands", self.inertia_bands)):
            for _, law in pairs:
                if not isinstance(law, SpinUpLaw):
                    raise TypeError(f"{name}: expected SpinUpLaw, got {type(law).__name__}")
        if len({law.hidden for _, law in (*self.regimes, *self.inertia_bands)}) != 1:
            raise ValueError("regimes, inertia_bands: all laws must have the same hidden size")
        if self.inertia_bands:
            below = [float(b) for b, _ in self.inertia_bands]
            if (not all(math.isfinite(b) for b in below[:-1]) or math.isnan(below[-1]) or below[-1] == -math.inf
                    or any(not b1 < b2 for b1, b2 in zip(below, below[1:]))):
                raise ValueError(f"inertia_bands: bounds (inertia_delta) must increase, finite but the last (which may be "
                                 f"inf), got {below}")
            for law in (self.regimes[0][1], *(law for _, law in self.inertia_bands)):
                if law.full_thrust_s < ADAPT_S:
                    raise ValueError(f"inertia_bands: the first regime's law and every band's must still be in their burst "
                                     f"when the vehicle is read: full_thrust_s >= {ADAPT_S} s, got {law.full_thrust_s!r}")

    @property
    def laws(self) -> list[SpinUpLaw]:
        """Every law: the regimes' in order, then the bands'."""
        return [law for _, law in (*self.regimes, *self.inertia_bands)]

    def with_laws(self, laws: Sequence[SpinUpLaw]) -> "SpinUpSchedule":
        """The same bounds with `laws` (as `laws`) in place of its own."""
        n = len(self.regimes)
        return SpinUpSchedule(tuple((b, law) for (b, _), law in zip(self.regimes, laws[:n])),
                              tuple((b, law) for (b, _), law in zip(self.inertia_bands, laws[n:])))

    @classmethod
    def single(cls, law: SpinUpLaw) -> "SpinUpSchedule":
        return cls(((math.inf, law),))

    def save(self, path: str | Path) -> None:
        regimes = [{"below_yaw_rate": None if math.isinf(b) else b, "law": law.to_dict()} for b, law in self.regimes]
        d: dict[str, Any] = {"kind": "spin_up_schedule", "regimes": regimes}
        if self.inertia_bands:  # (a schedule without bands writes the file as before)
            d["inertia_bands"] = [{"below_inertia_delta": None if math.isinf(b) else b, "law": law.to_dict()}
                                  for b, law in self.inertia_bands]
        Path(path).write_text(json.dumps(d, indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "SpinUpSchedule":
        """A saved schedule, or a saved single law."""
        path = Path(path)
        d = read_json(path)
        if d.get("kind") not in ("spin_up_law", "spin_up_schedule"):
            raise PolicyFolderError(path.parent, path.name, f"not a spin-up schedule or law (kind {d.get('kind')!r})"[:300])
        with _file_errors(path):
            if d.get("kind") == "spin_up_law":
                return cls.single(SpinUpLaw.from_dict(d))
            return cls(tuple((math.inf if r["below_yaw_rate"] is None else float(r["below_yaw_rate"]), SpinUpLaw.from_dict(r["law"]))
                             for r in d["regimes"]),
                       tuple((math.inf if b["below_inertia_delta"] is None else float(b["below_inertia_delta"]),
                              SpinUpLaw.from_dict(b["law"])) for b in d.get("inertia_bands") or ()))


def weights_at(t: np.ndarray, knots: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Per env the weights at time t (s since the law's start): rows (N, K, W) at knots (N, K),
    piecewise linear, constant outside; (N, W). One knot: the row itself, bit for bit. (The
    core's `SpinUpController` computes the same per env as it flies.)"""
    if rows.shape[1] == 1:
        return rows[:, 0]
    K, n = knots.shape[1], np.arange(len(t))
    j = np.clip((t[:, None] >= knots).sum(axis=1) - 1, 0, K - 1)  # the last knot <= t
    j1 = np.minimum(j + 1, K - 1)
    k0, k1 = knots[n, j], knots[n, j1]
    frac = np.where(k1 > k0, np.clip((t - k0) / np.where(k1 > k0, k1 - k0, 1.0), 0.0, 1.0), 0.0)
    return rows[n, j] * (1.0 - frac)[:, None] + rows[n, j1] * frac[:, None]


def core_law(law: SpinUpLaw) -> dict[str, Any]:
    """`law`'s numbers as the core's `SpinUpController` takes them (`to_dict`'s keys, without
    its copies: the planner hands it ~1000 laws per episode)."""
    return {"full_thrust_s": law.full_thrust_s, "coast_s": law.coast_s, "weights": law.weights, "hidden": law.hidden,
            "handover_rate_error": law.handover_rate_error, "handover_up": law.handover_up,
            "handover_hold_s": law.handover_hold_s, "adapt": law.adapt, "adapt_inertia": law.adapt_inertia,
            "adapt_inertia_low": law.adapt_inertia_low, "knots_s": law.knots_s}


class SpinUpPolicy(Policy):
    """A `SpinUpLaw` (or a `SpinUpSchedule` of them) handing over to the paper's LQR, with
    `LqrPolicy`'s `predict` call shape.

    `SpinUpPolicy(law_or_schedule, vehicle, control_hz, **lqr_options)` flies on any batch size;
    `SpinUpPolicy.population(laws, each, ...)` flies laws[i] on envs [i * each, (i + 1) * each)
    of one batch (policy search). `vehicle` is the nominal vehicle (features use its inertia
    and thrust limit). Memory per env (time since the failure, the phase, the readings, the hold
    position): pass `episode_start` to `predict`, or call `reset()`.

    The batch flies in the Rust core (`propfail._core.control.SpinUpController`: the laws per
    env, the memory, the hand-over to its `LqrController`), one call per step; this class checks
    the arguments and holds the laws.
    """

    def __init__(self, law: SpinUpLaw | SpinUpSchedule, vehicle: Any, control_hz: float, hold: str = "position",
                 handover: str = "orbit", **lqr_options: Any):
        if not isinstance(law, (SpinUpLaw, SpinUpSchedule)):
            raise TypeError(f"law: expected a SpinUpLaw or SpinUpSchedule, got {type(law).__name__}")
        schedule = law if isinstance(law, SpinUpSchedule) else SpinUpSchedule.single(law)
        self._init(schedule, None, vehicle, control_hz, hold, handover, lqr_options)

    @classmethod
    def population(cls, laws: Sequence[SpinUpLaw], each: int, vehicle: Any, control_hz: float, hold: str = "position",
                   handover: str = "orbit", **lqr_options: Any) -> "SpinUpPolicy":
        if isinstance(each, (bool, np.bool_)) or not isinstance(each, (int, np.integer)):
            raise TypeError(f"each: expected an int >= 1 (envs per law), got {type(each).__name__} {each!r}")
        laws = list(laws)
        bad = [type(law).__name__ for law in laws if not isinstance(law, SpinUpLaw)]
        if bad:
            raise TypeError(f"laws: expected SpinUpLaw objects, got {bad[0]}")
        self = cls.__new__(cls)
        self._init(laws, int(each), vehicle, control_hz, hold, handover, lqr_options)
        return self

    @classmethod
    def for_env(cls, law: SpinUpLaw | SpinUpSchedule, env: Any, hold: str = "position", handover: str = "orbit",
                **lqr_options: Any) -> "SpinUpPolicy":
        cfg = env_config(env)
        if tuple(sorted(cfg.lost)) != LOST:
            raise ValueError(f"lost: the spin-up law is for lost propellers {LOST}, the env has {tuple(cfg.lost)}")
        return cls(law, cfg.vehicle, cfg.control_hz, hold=hold, handover=handover, **lqr_options)

    def _init(self, laws: SpinUpSchedule | list[SpinUpLaw], each: int | None, vehicle: Any, control_hz: float,
              hold: str, handover: str, lqr_options: dict[str, Any]) -> None:
        Policy.__init__(self)
        if hold not in HOLDS:
            raise ValueError(f"hold: expected one of {HOLDS}, got {hold!r}")
        if handover not in HANDOVERS:
            raise ValueError(f"handover: expected one of {HANDOVERS}, got {handover!r}")
        self.handover = handover
        #: after the hand-over the LQR holds the position where it happened ("position"); with zero
        #: position error throughout only damps the velocity ("velocity"); or damps the velocity
        #: until the fall is arrested and then holds that point (`ArrestPoint`'s rule, "arrest"):
        #: with "velocity" and "arrest" what it does depends on observed quantities alone, e.g. for
        #: a student network to imitate (whose features can read the same arrest point)
        self.hold = hold
        control_hz = arguments.rate_hz("control_hz", control_hz)
        vehicle = arguments.vehicle(vehicle)
        if each is None:
            self.schedule: SpinUpSchedule | None = laws  # type: ignore[assignment]
            self.laws = laws.laws  # type: ignore[union-attr]
            self._each = None
        else:
            if not laws or each < 1:
                raise ValueError("laws, each: need at least one law and each >= 1")
            if len({law.hidden for law in laws}) != 1:  # type: ignore[union-attr]
                raise ValueError(f"laws: all must have the same hidden size, got {sorted({law.hidden for law in laws})}")  # type: ignore[union-attr]
            self.schedule = None
            self.laws = list(laws)  # type: ignore[arg-type]
            self._each = each
            self.fixed_num_envs = len(self.laws) * each
        self.vehicle = vehicle
        self.dt = 1.0 / float(control_hz)
        self._lqr_options = dict(lqr_options)
        # the LQR's design and options as the policy reports them (its own controller flies in the core)
        self.lqr = LqrPolicy(vehicle, LOST, control_hz, **lqr_options)
        self.omega_star = np.asarray(self.lqr.equilibrium[1], dtype=np.float64)
        self._hidden = self.laws[0].hidden
        reads = any(l.reads_inertia for l in self.laws) or (self.schedule is not None and bool(self.schedule.inertia_bands))
        self._nominal_reading = nominal_inertia_reading(vehicle, control_hz) if reads else math.nan
        self._core = self._new_core()

    def _new_core(self) -> SpinUpController:
        """The core controller of these laws (its memory for one env, or the population's)."""
        if self.schedule is None:
            kind: dict[str, Any] = {"each": self._each}
        else:
            kind = {"yaw_rate_bounds": [b for b, _ in self.schedule.regimes],
                    "inertia_bounds": [b for b, _ in self.schedule.inertia_bands]}
        reading = None if math.isnan(self._nominal_reading) else self._nominal_reading
        return SpinUpController(self.vehicle, self.dt, [core_law(law) for law in self.laws], nominal_thrust_reading(self.vehicle),
                                reading, hold=self.hold, handover=self.handover, **kind, **self._lqr_options)

    # the memory per env (the law's parameters, steps since the failure, the readings, the
    # hand-over latch, the arrest point, the position the LQR holds, which law of a schedule
    # it flies, the LQR's own) is the core's
    def _allocate(self, n: int) -> None:
        self._core.start(n)

    def _restart(self, mask: np.ndarray) -> None:
        self._core.reset(np.asarray(mask, dtype=bool))

    def __getstate__(self) -> dict[str, Any]:
        # the core controller pickles as its laws (rebuilt) and its memory (as numbers)
        state = super().__getstate__()
        core = state.pop("_core")
        state.pop("_flight_controllers", None)  # (a planner's model flights: rebuilt when needed)
        state["_core_memory"] = core.memory() if self.num_envs is not None else None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        memory = state.pop("_core_memory", None)
        super().__setstate__(state)
        self._core = self._new_core()
        if memory is not None:
            self._core.start(len(memory))
            self._core.set_memory(memory)

    def without_bands(self) -> "SpinUpPolicy":
        """This policy without its schedule's inertia bands (itself if it has none); fresh memory."""
        if self.schedule is None or not self.schedule.inertia_bands:
            return self
        return SpinUpPolicy(SpinUpSchedule(self.schedule.regimes), self.vehicle, 1.0 / self.dt, hold=self.hold,
                            handover=self.handover, **self._lqr_options)

    def without_adaptation(self, inertia: bool = True) -> "SpinUpPolicy":
        """This policy with every law's `adapt` dropped, and the inertia shifts too unless
        `inertia` is False (itself if nothing changes); fresh memory."""
        drop = {"adapt": ()} if inertia is False else {name: () for name in SHIFT_FIELDS}
        policy = self if inertia is False else self.without_bands()  # a band is chosen by the inertia reading
        if not any(getattr(law, k) for law in policy.laws for k in drop):
            return policy
        return policy._rebuilt([dataclasses.replace(law, **drop) for law in policy.laws], policy.hold, policy.handover,
                               policy._lqr_options)

    def with_hold(self, hold: str, handover: str | None = None, **lqr_options: Any) -> "SpinUpPolicy":
        """This policy with `hold` (one of `HOLDS`), `handover` (one of `HANDOVERS`; None: its
        own) and `lqr_options` on top of its own; fresh memory (itself if nothing changes)."""
        handover = self.handover if handover is None else handover
        if hold == self.hold and handover == self.handover and not lqr_options:
            return self
        return self._rebuilt(self.laws, hold, handover, {**self._lqr_options, **lqr_options})

    def _rebuilt(self, laws: list[SpinUpLaw], hold: str, handover: str, lqr_options: dict[str, Any]) -> "SpinUpPolicy":
        """A new policy of the same kind (schedule or population) with `laws` in place of its own."""
        control_hz = 1.0 / self.dt
        if self.schedule is None:
            return SpinUpPolicy.population(laws, len(self.laws) * self._each // len(laws), self.vehicle, control_hz,  # type: ignore[operator]
                                           hold=hold, handover=handover, **lqr_options)
        return SpinUpPolicy(self.schedule.with_laws(laws), self.vehicle, control_hz, hold=hold, handover=handover, **lqr_options)

    @property
    def lqr_options(self) -> dict[str, Any]:
        """The LQR options this policy was built with (beyond Section V's defaults)."""
        return dict(self._lqr_options)

    @property
    def handed_over(self) -> np.ndarray:
        """Which envs fly on the LQR now."""
        return self._core.latched() if self.num_envs is not None else np.zeros(0, dtype=bool)

    @property
    def hold_position(self) -> np.ndarray:
        """Per env, the position (relative to the setpoint, m) the LQR holds after the hand-over."""
        return self._core.hold_positions() if self.num_envs is not None else np.zeros((0, 3))

    @property
    def regime(self) -> np.ndarray:
        """Per env, the law it flies: a regime's index, or past the regimes' count an inertia
        band's (a population: 0)."""
        return self._core.regimes() if self.num_envs is not None else np.zeros(0, dtype=np.int64)

    def _check_obs(self, obs: np.ndarray) -> None:
        self.lqr._check_obs(obs)

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        # one core call for the batch; it checks everything before its memory changes
        obs = np.ascontiguousarray(obs, dtype=np.float32)
        return self._core.act(obs, self._planned_laws(obs)), state

    def _planned_laws(self, obs: np.ndarray) -> dict[int, dict[str, Any]] | None:
        """Laws (as `core_law` gives them) that envs fly from this step on in place of their
        own, by env index (a planner's; None here)."""
        return None

    def __repr__(self) -> str:
        kind = (f"population={len(self.laws)}" if self.schedule is None else f"regimes={len(self.schedule.regimes)}"
                + (f", inertia_bands={len(self.schedule.inertia_bands)}" if self.schedule.inertia_bands else ""))
        return f"SpinUpPolicy({kind}, hidden={self._hidden}, control_dt={self.dt})"
