"""Old import paths kept as aliases of the modules that moved: the old name is the new module
itself (every name, private ones and monkeypatching included), with a DeprecationWarning."""

from __future__ import annotations

import importlib
import runpy
import sys
import warnings


def alias(old: str, new: str) -> None:
    """Makes module `old` (being imported now) the module `new`; run as a script
    (`python -m old`), runs `new` as one."""
    if old == "__main__":
        runpy.run_module(new, run_name="__main__", alter_sys=True)
        return
    warnings.warn(f"{old} is deprecated; import {new}", DeprecationWarning, stacklevel=3)
    sys.modules[old] = importlib.import_module(new)
