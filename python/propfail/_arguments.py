"""Strict argument checks shared by every Python layer (analysis, envs, policies, training): a
wrong type is a TypeError naming the argument, a wrong value a ValueError naming it, before
anything is built. One place, so every layer takes numbers by the same rule. Limits that belong
to the core (the largest controller rate, the vehicle's ranges, the lost sets the LQR supports)
stay there: these checks only make sure its errors are the right kind.

The command line's share: `OneLineParser` (a usage error is one line, exit status 2), the checks
of its flags (each a ValueError that starts with the flag's name) and `staged_folder` /
`staged_file`, which write an output beside its place and move it there at the end."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import numbers
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, NoReturn, Sequence

import numpy as np

from . import _core
from ._core import EnvConfig, Vehicle

__all__ = ["real_number", "flag", "rate_hz", "vehicle", "lost_set",
           "SEED_LIMIT", "MAX_NUM_ENVS", "DEVICES", "one_line", "OneLineParser", "integer", "number", "seed", "device",
           "choice", "json_object", "env_kwargs", "existing_file", "existing_folder", "output_path", "staged_folder",
           "staged_file", "describe", "guarded"]


def real_number(name: str, x: Any) -> float:
    """A real number (int, float or numpy scalar; not bool, str, complex, None) as float."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number, got {type(x).__name__} {x!r}")
    try:
        return float(x)
    except OverflowError:  # an int beyond float range
        raise ValueError(f"{name}: must be finite, got an int of {int(x).bit_length()} bits") from None


def flag(name: str, x: Any) -> bool:
    """A bool (Python or numpy); numbers and strings are not taken for truth values."""
    if not isinstance(x, (bool, np.bool_)):
        raise TypeError(f"{name}: expected a bool, got {type(x).__name__}")
    return bool(x)


def rate_hz(name: str, x: Any) -> float:
    """A rate in Hz: a real number, finite and > 0 (the core checks its largest rate)."""
    hz = real_number(name, x)
    if not (math.isfinite(hz) and hz > 0.0):
        raise ValueError(f"{name}: must be finite and > 0 Hz, got {x!r}")
    if not math.isfinite(1.0 / hz):  # a subnormal rate: its period overflows
        raise ValueError(f"{name}: must be finite and > 0 Hz with a finite period, got {x!r}")
    return hz


def vehicle(x: Any) -> Vehicle:
    if not isinstance(x, Vehicle):
        raise TypeError(f"vehicle: expected a propfail.Vehicle (e.g. propfail.Vehicle.paper()), got {type(x).__name__}")
    return x


def lost_set(x: Any) -> tuple[int, ...]:
    """Lost propellers: an int or a sequence of ints (tuple, list, array); the core checks which
    sets it supports."""
    if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
        x = (x,)
    elif isinstance(x, np.ndarray):
        if x.dtype.kind not in "iu":
            raise TypeError(f"lost: expected propeller numbers (ints), got an array of {x.dtype}")
        x = tuple(x.reshape(-1).tolist())
    elif not isinstance(x, (tuple, list)):
        raise TypeError(f"lost: expected propeller numbers (an int or a sequence of ints), got {type(x).__name__} {x!r}")
    out = []
    for p in x:
        if isinstance(p, (bool, np.bool_)) or not isinstance(p, (int, np.integer)):
            raise TypeError(f"lost: expected propeller numbers (ints), got {type(p).__name__} {p!r} in {x!r}")
        out.append(int(p))
    if not out:
        raise ValueError("lost: the LQR baseline needs a lost set; (4,), (2, 4), (2, 3, 4) or their symmetric images")
    return tuple(out)


# --- the command line ----------------------------------------------------------------------------
# Every command's parser is a `OneLineParser`; its checks below raise ValueError("--flag: ...")
# (the caller turns it into `parser.error`), and its outputs go through `staged_folder` /
# `staged_file`, so a failed run leaves nothing half-written.

#: The commands' seed range, [0, 2**63): env i of a batch gets seed + i, so a command's largest
#: seed stays inside it without wrapping (the envs themselves take [0, 2**64), wrapping).
SEED_LIMIT = 2**63
#: The core's largest batch (`num_envs`); `BatchEnv` refuses a larger one before allocating.
MAX_NUM_ENVS: int = _core.MAX_NUM_ENVS
#: The torch devices a command takes (`cuda:N` a CUDA device by number).
DEVICES = ("cpu", "cuda", "cuda:N", "mps", "auto")


def one_line(text: Any) -> str:
    """A message on one line: its lines joined by "; ", runs of spaces collapsed."""
    lines = [" ".join(part.split()) for part in str(text).splitlines()]
    return "; ".join(line for line in lines if line)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors (its own: an unknown flag, a bad type; and those of
    `error`) are one line on stderr, `prog: error: message`, with exit status 2 (`--help` still
    prints the usage). With `exit_on_error=False` every one is a ValueError instead."""

    def error(self, message: str) -> NoReturn:  # type: ignore[override]
        if not self.exit_on_error:  # (a caller that checks arguments without exiting: a sweep's trials)
            raise ValueError(one_line(message))
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def integer(flag_name: str, x: Any, low: int | None = None, high: int | None = None) -> int:
    """An int within [low, high] (either bound optional)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise ValueError(f"{flag_name}: expected an integer, got {x!r}")
    n = int(x)
    if (low is not None and n < low) or (high is not None and n > high):
        if high is None:
            raise ValueError(f"{flag_name}: must be >= {low}, got {n}")
        if low is None:
            raise ValueError(f"{flag_name}: must be <= {high}, got {n}")
        raise ValueError(f"{flag_name}: must be in [{low}, {high}], got {n}")
    return n


def number(flag_name: str, x: Any, low: float | None = None, high: float | None = None, *, low_open: bool = False) -> float:
    """A finite float within [low, high] (`low_open`: > low)."""
    v = float(x)
    below = low is not None and (v <= low if low_open else v < low)
    if not math.isfinite(v) or below or (high is not None and v > high):
        rules = ["finite"]
        if low is not None:
            rules.append(f"> {low:g}" if low_open else f">= {low:g}")
        if high is not None:
            rules.append(f"<= {high:g}")
        rule = rules[0] if len(rules) == 1 else ", ".join(rules[:-1]) + " and " + rules[-1]
        raise ValueError(f"{flag_name}: must be {rule}, got {x!r}")
    return v


def seed(flag_name: str, x: Any, count: int = 1, limit: int = SEED_LIMIT) -> int:
    """A seed s with 0 <= s and s + count - 1 < limit (env i of `count` gets s + i)."""
    s = integer(flag_name, x)
    if not 0 <= s <= limit - count:
        span = f" (with {count:,} envs seeded s, s + 1, ..., the largest is {limit - count})" if count > 1 else ""
        raise ValueError(f"{flag_name}: must be in [0, {_power_of_two(limit)}){span}, got {s}")
    return s


def _power_of_two(n: int) -> str:
    return f"2**{n.bit_length() - 1}" if n > 0 and n & (n - 1) == 0 else str(n)


def device(flag_name: str, x: str) -> str:
    """A torch device name: cpu, cuda, cuda:N, mps or auto."""
    if not isinstance(x, str) or not re.fullmatch(r"cpu|cuda|cuda:\d+|mps|auto", x):
        raise ValueError(f"{flag_name}: expected one of {', '.join(DEVICES)}, got {x!r}")
    return x


def choice(flag_name: str, x: Any, allowed: Sequence[Any], what: str = "") -> Any:
    """`x` if it is one of `allowed`, else a ValueError listing them."""
    if x not in allowed:
        raise ValueError(f"{flag_name}: unknown {what + ' ' if what else ''}{x!r}; expected one of: {', '.join(map(str, allowed))}")
    return x


def json_object(flag_name: str, text: str) -> dict[str, Any]:
    """A JSON object (a dict with string keys)."""
    try:
        value = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as e:
        raise ValueError(f"{flag_name}: not JSON ({e}); expected an object such as '{{\"key\": 1}}'") from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag_name}: expected a JSON object ({{...}}), got {type(value).__name__} {text!r}")
    return value


def env_kwargs(flag_name: str, *layers: Mapping[str, Any] | None, where: str = "") -> None:
    """Builds the env config of the keyword arguments `layers` merged (later ones on top) once:
    the env's own error (it names the field) as `flag: [where: ]message`."""
    merged: dict[str, Any] = {}
    for layer in layers:
        merged.update(layer or {})
    try:
        EnvConfig(**merged)
    except (TypeError, ValueError, OverflowError) as e:
        raise ValueError(f"{flag_name}: {where + ': ' if where else ''}{one_line(e)}") from None
    except MemoryError as e:
        raise ValueError(f"{flag_name}: {where + ': ' if where else ''}too large ({one_line(e) or 'out of memory'})") from None


def existing_file(flag_name: str, path: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{flag_name}: no such file: {path}")
    if not p.is_file():
        raise ValueError(f"{flag_name}: not a file: {path}")
    if not os.access(p, os.R_OK):
        raise ValueError(f"{flag_name}: cannot read {path}")
    return p


def existing_folder(flag_name: str, path: str, needs: Sequence[str] = ()) -> Path:
    """A folder that exists and holds the files `needs` (any one of each `a|b` alternative)."""
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{flag_name}: no such folder: {path}")
    if not p.is_dir():
        raise ValueError(f"{flag_name}: not a folder: {path}")
    for name in needs:
        options = name.split("|")
        if not any((p / o).is_file() for o in options):
            raise ValueError(f"{flag_name}: {path} has no {' or '.join(options)}")
    return p


def output_path(flag_name: str, path: str, *, folder: bool, suffixes: Sequence[str] = ()) -> Path:
    """Checks that `path` can be written: a folder (`folder`) or a file (with one of `suffixes`),
    not where a file (or, for a file, a folder) already is, under a folder that exists and is
    writable or can be created. Creates nothing."""
    if not isinstance(path, str) or not path or "\0" in path:
        raise ValueError(f"{flag_name}: expected a path, got {path!r}")
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise ValueError(f"{flag_name}: expected a path ending in {', '.join(suffixes)}, got {path!r}")
    try:
        if p.exists():
            if folder and not p.is_dir():
                raise ValueError(f"{flag_name}: {path} exists and is not a folder")
            if not folder and p.is_dir():
                raise ValueError(f"{flag_name}: {path} is a folder; expected a file path")
        parent = p.absolute().parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise ValueError(f"{flag_name}: cannot write {path}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"{flag_name}: cannot write {path}: {parent} is not writable")
    except OSError as e:  # a name too long, a loop of links
        raise ValueError(f"{flag_name}: cannot write {path}: {e.strerror or e}") from None
    return p


def _make_parents(folder: Path) -> list[Path]:
    """Creates `folder` and its missing parents; returns those it created, deepest last."""
    missing = []
    p = folder
    while not p.exists():
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        d.mkdir()
    return list(reversed(missing))


def _remove_created(created: list[Path]) -> None:
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            break


def _merge_into(src: Path, dest: Path) -> None:
    """Moves what `src` holds into the folder `dest` (replacing files of the same name)."""
    for item in src.iterdir():
        target = dest / item.name
        if item.is_dir() and not item.is_symlink() and target.is_dir() and not target.is_symlink():
            _merge_into(item, target)
            item.rmdir()
            continue
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(item, target)


@contextlib.contextmanager
def staged_folder(target: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary folder beside `target` to write into; on success its content moves into place
    (the whole folder when `target` does not exist, else file by file, replacing those of the
    same name), on failure (any exception, Ctrl-C included) it is removed, with any parent
    folder it created: nothing half-written is left."""
    target = Path(target).absolute()
    created = _make_parents(target.parent)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    except BaseException:
        _remove_created(created)
        raise
    try:
        yield tmp
        if target.exists() or target.is_symlink():
            _merge_into(tmp, target)
            tmp.rmdir()
        else:
            os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise


@contextlib.contextmanager
def staged_file(target: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside `target` (the same suffix) to write one file to; on success it
    replaces `target` (atomically), on failure it is removed with any parent folder created."""
    target = Path(target).absolute()
    created = _make_parents(target.parent)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".partial{target.suffix}", dir=target.parent)
        os.close(fd)
    except BaseException:
        _remove_created(created)
        raise
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        _remove_created(created)
        raise


def describe(exc: BaseException) -> str:
    """An exception as one line: its message (a KeyError's without the quotes), after its type's
    name where the type says more than the message (an AttributeError, an AssertionError, ...)."""
    msg = one_line(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc)
    if not msg:
        return type(exc).__name__
    if isinstance(exc, (ValueError, OSError, ImportError, LookupError, RuntimeError, MemoryError)):
        return msg
    return f"{type(exc).__name__}: {msg}"


def guarded(run: Callable[[], int | None], prog: str) -> int:
    """Runs a command: its exit status, or 1 with one line `prog: error: ...` on stderr for an
    exception (the traceback with PROPFAIL_TRACEBACK=1), 130 for Ctrl-C. argparse's exits
    (`--help`, usage errors: one line, status 2) pass through as SystemExit."""
    try:
        return int(run() or 0)
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted", file=sys.stderr, flush=True)
        return 130
    except Exception as e:  # a failed run: one line, not a traceback
        if os.environ.get("PROPFAIL_TRACEBACK", "") not in ("", "0"):
            raise
        sys.stdout.flush()
        print(f"{prog}: error: {describe(e)}", file=sys.stderr, flush=True)
        return 1
