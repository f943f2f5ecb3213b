"""Progress for the long commands (`propfail evaluate`, `propfail bench`): tqdm bars on stderr
when it is a terminal, and `ProgressLog`'s one line per finished part, which reads the same in a
log file (a bar's carriage returns garble one). Progress only reports: it changes nothing that
is computed."""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, Sequence

__all__ = ["ProgressLog", "duration", "progress_bar"]


class _NoBar:
    """What `progress_bar` returns when bars are off (or tqdm is not installed)."""

    total: int | None = None

    def update(self, n: int = 1) -> None:
        pass

    def refresh(self) -> None:
        pass

    def set_description(self, desc: str) -> None:
        pass

    def write(self, s: str) -> None:
        print(s, flush=True)

    def close(self) -> None:
        pass

    def __enter__(self) -> "_NoBar":
        return self

    def __exit__(self, *exc: Any) -> None:
        pass


def progress_bar(desc: str, enabled: bool | None = None, **kwargs: Any) -> Any:
    """A tqdm bar on stderr (`update(n)`, `total`, `set_description`, `write`, `close()`, a
    context manager), or a stand-in with the same methods that shows nothing when `enabled` is
    False, when `enabled` is None and stderr is not a terminal, or when tqdm is not installed."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return _NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(desc=desc, leave=False, dynamic_ncols=True, **kwargs)


def duration(seconds: float) -> str:
    """Seconds as a person reads them: "8 s", "1 min 05 s", "1 h 02 min"."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class ProgressLog:
    """One line per finished part of a job, through `say`: its name, the parts and episodes done
    of all, the time since the start and an estimate of the time left. `weights` are the parts'
    expected costs in any unit (e.g. simulated seconds x policies): the time left is the elapsed
    time per unit of weight done so far, times the weight still to do, so a cheap first part
    does not make a long job look short."""

    def __init__(self, weights: Sequence[float], episodes: Sequence[int], say: Callable[[str], None] = print,
                 clock: Callable[[], float] = time.perf_counter):
        if len(weights) != len(episodes):
            raise ValueError(f"weights and episodes: one per part, got {len(weights)} and {len(episodes)}")
        self.weights = [max(float(w), 0.0) for w in weights]
        self.episodes = [int(n) for n in episodes]
        self.say = say
        self.clock = clock
        self.start = clock()
        self.parts_done = 0

    def done(self, name: str) -> str:
        """Marks the next part done and says (and returns) its line."""
        k = self.parts_done = self.parts_done + 1
        elapsed = self.clock() - self.start
        weight_done, weight_all = sum(self.weights[:k]), sum(self.weights)
        left = elapsed * (weight_all - weight_done) / weight_done if weight_done > 0 else float("nan")
        width = len(str(len(self.weights)))
        line = (f"[{k:>{width}}/{len(self.weights)}] {name}: {sum(self.episodes[:k]):,}/{sum(self.episodes):,} episodes, "
                f"{duration(elapsed)} elapsed, ")
        line += "done" if k == len(self.weights) else f"about {duration(left)} left" if left == left else "time left unknown"
        self.say(line)
        return line
