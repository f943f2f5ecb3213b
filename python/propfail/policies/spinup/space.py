"""The three-lost spin-up's search space and cost: `SearchSpace` maps what CMA-ES moves (theta,
O(1) scaled) to a `SpinUpLaw` and back; `outcome_cost` is the cost of an episode that the policy
search (`propfail.training.search`) and the planner (`propfail.policies.spinup.planner`) share:

    crash or leaving the box:  350 + 100 * (fraction of the episode not flown)
    otherwise:                 altitude lost (m) + 30 * (not a success) + 5 * min(max |v_z| of the last 2 s, 10)

with success the evaluation's (`propfail.envs.success`: descent arrested and holding, <= 100 m
lost)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..._layout import OBS
from ...envs.success import episode_metrics
from .law import ADAPT_S, N_ADAPT, N_FEATURES, SHIFT_FIELDS, SpinUpLaw, n_weights

if TYPE_CHECKING:
    from ...envs.scenario import Scenario

__all__ = ["SearchSpace", "episode_costs", "outcome_cost"]


@dataclass(frozen=True)
class SearchSpace:
    """theta (what CMA-ES moves, O(1) scaled) <-> SpinUpLaw."""

    hidden: int = 0
    #: Search the open-loop phases (full thrust, coast); without, both are 0 s (yawing starts).
    open_loop: bool = True
    #: Search `SpinUpLaw.adapt` too (the shifts per unit of `vehicle_delta`; linear open-loop
    #: laws): theta's last N_ADAPT entries, 0.1 s per unit for the phases, 1 for the weights.
    adaptive: bool = False
    #: With `adaptive`: search only the shifts, around this law (which flies unchanged on the
    #: nominal vehicle); theta is then the N_ADAPT entries alone.
    base: SpinUpLaw | None = None
    #: With `adaptive`: search `SpinUpLaw.adapt_inertia` as well (the shifts per unit of
    #: `inertia_delta`), N_ADAPT more entries after `adapt`'s, in the same units.
    inertia: bool = False
    #: With `adaptive`: search `SpinUpLaw.adapt_inertia_low` as well (the shifts per unit of the
    #: negative part of `inertia_delta`), N_ADAPT more entries after the others, in the same units.
    inertia_low: bool = False
    #: With `base`: the shift fields theta moves (of "adapt", "adapt_inertia", "adapt_inertia_low"),
    #: the others staying the base law's; () every one the flags above name.
    only: tuple[str, ...] = ()
    #: () weights constant in time; else the law's `knots_s` (s after its open-loop phases), one
    #: row of weights searched per knot (a law with fewer knots starts every row from its last)
    knots_s: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.knots_s and self.base is not None:
            raise ValueError("knots_s: the base law of an adapt-only search brings its own knots")
        if self.adaptive and (self.hidden != 0 or not self.open_loop):
            raise ValueError("adaptive: needs a linear law (hidden 0) with its open-loop phases (open_loop)")
        if self.base is not None and not (self.adaptive and self.base.hidden == self.hidden):
            raise ValueError("base: only for an adaptive search, with a law of the same hidden size")
        for name in ("inertia", "inertia_low"):
            if getattr(self, name) and not self.adaptive:
                raise ValueError(f"{name}: the inertia shifts are searched with the adaptive ones (adaptive)")
        if self.only:
            if self.base is None or any(n not in SHIFT_FIELDS for n in self.only) or len(set(self.only)) != len(self.only):
                raise ValueError(f"only: distinct names of {SHIFT_FIELDS}, with a base law (adapt-only search); got {list(self.only)}")

    @property
    def shift_fields(self) -> tuple[str, ...]:
        """The `SpinUpLaw` shift fields theta carries, in its order."""
        if self.only:
            return tuple(self.only)
        if not self.adaptive:
            return ()
        return ("adapt",) + ("adapt_inertia",) * self.inertia + ("adapt_inertia_low",) * self.inertia_low

    @property
    def n_shifts(self) -> int:
        """theta's trailing shift entries: N_ADAPT per field of `shift_fields`."""
        return N_ADAPT * len(self.shift_fields)

    @property
    def dim(self) -> int:
        if self.base is not None:
            return self.n_shifts
        return (4 if self.open_loop else 2) + self.n_knots * n_weights(self.hidden) + self.n_shifts

    @property
    def n_knots(self) -> int:
        return max(1, len(self.knots_s))

    def x0(self, **law_fields: float) -> np.ndarray:
        """The 0.3 s / 0.3 s open-loop start of the issue's study and the tumble-damping law
        'more thrust when q > 0' (docs/three-lost-spin-up.md) as the initial mean; `law_fields`
        override SpinUpLaw fields (e.g. handover_rate_error)."""
        skip = 0 if self.hidden == 0 else n_weights(self.hidden) - N_FEATURES
        w = np.zeros(n_weights(self.hidden))
        w[skip + 1] = 4.0  # weight of q / 50
        fields = {"full_thrust_s": 0.3, "coast_s": 0.3, "handover_rate_error": 6.0, "handover_up": 0.97, **law_fields}
        return self.theta(SpinUpLaw(weights=tuple(w), hidden=self.hidden, **fields))  # (rows tiled over the knots)

    def law(self, theta: np.ndarray) -> SpinUpLaw:
        th = np.asarray(theta, dtype=np.float64)
        if self.base is not None:
            if th.shape != (self.n_shifts,):
                raise ValueError(f"theta: expected {self.n_shifts} shifts around the base law, got shape {th.shape}")
            return dataclasses.replace(self.base, **self._shift_fields(th))
        if th.shape != (self.dim,):
            raise ValueError(f"theta: expected {self.dim} numbers, got shape {th.shape}")
        if not self.open_loop:
            th = np.concatenate([[-3.0, -3.0], th])  # 0 s each
        shifts: dict[str, tuple[float, ...]] = {}
        if self.adaptive:
            th, shifts = th[:-self.n_shifts], self._shift_fields(th[-self.n_shifts:])
        # an adaptive law's burst lasts until it has read the thrust limit (ADAPT_S)
        full = max(ADAPT_S if self.adaptive else 0.0, 0.3 + 0.1 * th[0])
        return SpinUpLaw(
            full_thrust_s=full,
            coast_s=max(0.0, 0.3 + 0.1 * th[1]),
            handover_rate_error=max(0.5, 6.0 + 2.0 * th[2]),
            handover_up=float(np.clip(0.97 + 0.02 * th[3], -1.0, 0.999)),
            hidden=self.hidden,
            weights=tuple(float(w) for w in th[4:]),
            knots_s=tuple(self.knots_s),
            **shifts,
        )

    def _shift_fields(self, th: np.ndarray) -> dict[str, tuple[float, ...]]:
        return {name: _shifts(th[i * N_ADAPT:(i + 1) * N_ADAPT]) for i, name in enumerate(self.shift_fields)}

    def theta(self, law: SpinUpLaw) -> np.ndarray:
        """The inverse of `law` (where not clipped), to start or continue a search from a law."""
        if law.hidden != self.hidden:
            raise ValueError(f"law: hidden {law.hidden} != search space hidden {self.hidden}")
        rows = law.weight_rows()
        if self.base is None and tuple(law.knots_s) != tuple(self.knots_s):
            if law.n_knots != 1:
                raise ValueError(f"law: its knots {list(law.knots_s)} are not the search space's {list(self.knots_s)}")
            rows = np.repeat(rows, self.n_knots, axis=0)  # a law constant in time: the same row at every knot
        head = [(law.handover_rate_error - 6.0) / 2.0, (law.handover_up - 0.97) / 0.02]
        if self.open_loop:
            head = [(law.full_thrust_s - 0.3) / 0.1, (law.coast_s - 0.3) / 0.1, *head]
        weights = rows.ravel()
        if not self.adaptive:
            return np.array([*head, *weights])
        # a fixed law starts an adaptive search with no shift
        shifts = np.concatenate([np.array(getattr(law, name) or (0.0,) * N_ADAPT) / _SHIFT_SCALE
                                 for name in self.shift_fields])
        return shifts if self.base is not None else np.array([*head, *weights, *shifts])


#: theta units of `SpinUpLaw.adapt`: 0.1 s per unit for the two phase shifts, 1 for the weights'.
_SHIFT_SCALE = np.array([0.1, 0.1] + [1.0] * N_FEATURES)


def _shifts(theta: np.ndarray) -> tuple[float, ...]:
    """`SpinUpLaw.adapt` from its N_ADAPT theta entries."""
    return tuple(float(v) for v in np.asarray(theta) * _SHIFT_SCALE)


def episode_costs(sc: Scenario, log: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-episode cost (see the module doc) and `episode_metrics` of one batch."""
    m = episode_metrics(sc.rule, log)
    alive = log["alive"]
    last = sc.rule.tail_steps(float(log["dt"]))
    vz_tail = np.abs(log["obs"][-last:, :, OBS["vel"]][..., 2]).max(axis=0)
    flown = alive.sum(axis=0) / alive.shape[0]  # (of the logged steps)
    return outcome_cost(m["terminated"], flown, m["altitude_loss"], m["success"], vz_tail), m


def outcome_cost(terminated: np.ndarray, flown: np.ndarray, altitude_loss: np.ndarray, success: np.ndarray,
                 vz_tail: np.ndarray) -> np.ndarray:
    """The module doc's cost of episodes: whether each crashed or left the box, the share of
    it flown, the altitude lost (m), whether it is a success, and its max |v_z| over the tail (m/s)."""
    return np.where(terminated, 350.0 + 100.0 * (1.0 - flown), altitude_loss + 30.0 * ~success + 5.0 * np.minimum(vz_tail, 10.0))
