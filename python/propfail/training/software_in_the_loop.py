"""Software in the loop: an export folder (`propfail.export`) flown in the simulator against the
Python policy it came from, on the evaluation's scenarios.

`compare(folder, reference, scenario, episodes, seed)` flies the episodes three times: with the
Python policy alone (its outcomes), and with the export's C code and its ONNX model, each with
the Python policy fed the same observations alongside (`Shadow`), so that the action difference
is measured on the same inputs at every step of every episode. A step of an episode that has
ended does not count."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.scenario import Scenario
from ..envs.success import episode_metrics
from ..export.runtime import CPolicy, OnnxPolicy
from .evaluation import run_scenario

__all__ = ["Shadow", "Agreement", "compare"]


class Shadow:
    """Flies `exported` and feeds the same observations to `reference`: the largest action
    difference of each step, per env (`diffs`)."""

    def __init__(self, exported: Any, reference: Any):
        self.exported, self.reference = exported, reference
        self.diffs: list[np.ndarray] = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a, _ = self.exported.predict(obs, episode_start=episode_start)
        b, _ = self.reference.predict(obs, episode_start=episode_start, deterministic=True)
        self.diffs.append(np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)).max(axis=1))
        return a, state


@dataclass(frozen=True)
class Agreement:
    """One runtime's agreement with the Python policy over a scenario's episodes."""

    runtime: str
    #: The largest |action difference| over every live step of every episode.
    max_abs_diff: float
    #: Live control steps compared.
    steps: int
    #: Per episode: success flown by the export, and by the Python policy alone.
    success: np.ndarray
    reference_success: np.ndarray

    @property
    def same_outcomes(self) -> int:
        return int(np.sum(self.success == self.reference_success))


def compare(folder: str | Path, make_reference: Any, sc: Scenario, episodes: int, seed: int) -> list[Agreement]:
    """The C and ONNX runtimes of `folder` against the Python policy `make_reference()` gives
    (a fresh one per flight) on `episodes` episodes of `sc` from `seed`."""
    alone = run_scenario(sc, make_reference(), episodes, seed)
    expected = episode_metrics(sc.rule, alone)["success"]
    out = []
    for runtime in (CPolicy(folder), OnnxPolicy(folder)):
        shadow = Shadow(runtime, make_reference())
        log = run_scenario(sc, shadow, episodes, seed)
        diffs = np.array(shadow.diffs)[: len(log["alive"])]
        live = log["alive"]
        out.append(Agreement(type(runtime).__name__, float(diffs[live].max()), int(live.sum()),
                             episode_metrics(sc.rule, log)["success"], expected))
    return out
