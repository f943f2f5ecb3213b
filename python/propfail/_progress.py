"""Progress bars for the long commands (`propfail evaluate`, `propfail bench`): tqdm on stderr
when it is a terminal, a do-nothing stand-in otherwise. A bar only reports: it changes nothing
that is computed."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["progress_bar"]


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
