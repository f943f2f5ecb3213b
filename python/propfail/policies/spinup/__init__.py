"""The three-lost spin-up: from a level hover to the paper's periodic solution, then its LQR
(docs/three-lost-spin-up.md).

- `law`: the searched law and schedule (`SpinUpLaw`, `SpinUpSchedule`) and the policy that flies
  them (`SpinUpPolicy`);
- `space`: the search space over a law and the episode cost the search and the planner share;
- `planner`: `PlannedSpinUp`, each hover start's law planned on a model of the vehicle it
  identifies (an upper reference, not real time);
- `detected`: `DetectedSpinUp`, the schedule started at the `RecoveryController`'s three-lost
  detection in flight;
- `folder`: a policy-search folder as one of these.
"""

from __future__ import annotations

from .detected import DetectedSpinUp, from_canonical, symmetry_map, to_canonical
from .law import (ADAPT_S, LOST, N_ADAPT, N_FEATURES, SHIFT_FIELDS, SpinUpLaw, SpinUpPolicy, SpinUpSchedule, inertia_delta,
                  inertia_reading, n_weights, nominal_inertia_reading, spin_up_features, vehicle_delta)
from .planner import PlanConfig, PlannedSpinUp
from .space import SearchSpace, episode_costs, outcome_cost

__all__ = ["SpinUpLaw", "SpinUpSchedule", "SpinUpPolicy", "PlannedSpinUp", "PlanConfig", "DetectedSpinUp", "SearchSpace",
           "episode_costs", "outcome_cost", "spin_up_features", "vehicle_delta", "inertia_reading", "inertia_delta",
           "nominal_inertia_reading", "n_weights", "symmetry_map", "to_canonical", "from_canonical", "ADAPT_S", "LOST", "N_ADAPT",
           "N_FEATURES", "SHIFT_FIELDS"]
