"""The parent side of the fuzz harness: one long-lived worker process under a watchdog.

A Python timeout cannot interrupt a Rust loop that holds the GIL, so cases do not run in the
test process: `Worker` starts `_fuzz_worker.py` as a subprocess (pipes, pickled plain-data
cases), sends one case at a time and waits for the answer at most `timeout` seconds
(`PROPFAIL_FUZZ_TIMEOUT`, default 10 s). On a timeout it kills the worker, reports the case as
a hang, and starts a new worker for the next case; a worker that dies (abort, segfault, Rust
allocation failure under the worker's address-space limit) is reported as a crash with the
tail of its stderr. Both surface as an `AssertionError` in the hypothesis test, so they shrink
and fail like any other property.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

WORKER = Path(__file__).with_name("_fuzz_worker.py")

#: Counts over the session, reported at the end of the run (conftest).
STATS = {"cases": 0, "calls": 0, "hangs": 0, "crashes": 0, "seconds": 0.0}


class CaseFailure(AssertionError):
    pass


class Worker:
    def __init__(self, timeout: float | None = None) -> None:
        self.timeout = float(os.environ.get("PROPFAIL_FUZZ_TIMEOUT", "10")) if timeout is None else timeout
        self.proc: subprocess.Popen | None = None
        self._err = None

    def _start(self) -> None:
        self._err = tempfile.TemporaryFile()
        env = dict(os.environ, PYTHONFAULTHANDLER="1", RAYON_NUM_THREADS=os.environ.get("RAYON_NUM_THREADS", "2"))
        self.proc = subprocess.Popen([sys.executable, str(WORKER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self._err, env=env, bufsize=0)
        ready = self._read(4, 120.0)
        if ready != b"RDY!":
            raise RuntimeError(f"fuzz worker did not start: {self._stderr_tail()}")

    def _stderr_tail(self, n: int = 1500) -> str:
        if self._err is None:
            return ""
        self._err.seek(0)
        data = self._err.read().decode(errors="replace")
        return data[-n:]

    def _read(self, n: int, timeout: float) -> bytes | None:
        """n bytes from the worker, None on timeout; EOFError if it died."""
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        buf = b""
        while len(buf) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            r, _, _ = select.select([fd], [], [], left)
            if not r:
                return None
            chunk = os.read(fd, n - len(buf))
            if not chunk:
                raise EOFError
            buf += chunk
        return buf

    def kill(self) -> None:
        if self.proc is not None:
            try:
                self.proc.kill()
            except ProcessLookupError:
                pass
            self.proc.wait()
            self.proc = None

    def close(self) -> None:
        if self.proc is not None:
            try:
                assert self.proc.stdin is not None
                self.proc.stdin.close()
                self.proc.wait(timeout=10)
            except Exception:  # noqa: BLE001
                self.kill()
            self.proc = None

    def run(self, case: dict[str, Any]) -> dict[str, Any]:
        """Runs one case: its result dict, or ``{"hang": s}`` / ``{"crash": text}``."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        assert self.proc is not None and self.proc.stdin is not None
        data = pickle.dumps(case)
        t0 = time.monotonic()
        try:
            self.proc.stdin.write(struct.pack("<I", len(data)) + data)
            self.proc.stdin.flush()
            head = self._read(4, self.timeout)
            body = None
            if head is not None:
                body = self._read(struct.unpack("<I", head)[0], self.timeout)
        except (EOFError, BrokenPipeError):
            rc = self.proc.wait()
            sig = f" (signal {signal.Signals(-rc).name})" if rc < 0 else ""
            tail = self._stderr_tail()
            self.proc = None
            return {"crash": f"worker exited with {rc}{sig}; stderr tail:\n{tail}"}
        finally:
            STATS["seconds"] += time.monotonic() - t0
        if head is None or body is None:
            self.kill()
            return {"hang": self.timeout}
        return pickle.loads(body)


_WORKER: Worker | None = None


def worker() -> Worker:
    global _WORKER
    if _WORKER is None:
        _WORKER = Worker()
    return _WORKER


def shutdown() -> None:
    global _WORKER
    if _WORKER is not None:
        _WORKER.close()
        _WORKER = None


def check(case: dict[str, Any], other: Worker | None = None) -> None:
    """Runs `case` in the worker; fails (AssertionError) on any violation, hang or crash.

    With `PROPFAIL_FUZZ_SURVEY=<file>` failures are appended to that file instead (one line of
    repr per failure) and the test goes on: a survey of everything the product does not meet yet."""
    res = worker().run(case)
    if other is not None and "digest" in res:  # determinism across processes
        res2 = other.run(case)
        if "digest" in res2 and res2["digest"] != res["digest"]:
            res["violations"] = res["violations"] + ["determinism: the same case in a second worker process gave other outputs"]
    STATS["cases"] += 1
    msg = None
    STATS["hangs"] += "hang" in res
    STATS["crashes"] += "crash" in res
    if "hang" in res:
        msg = f"HANG: no answer within {res['hang']:.0f} s (worker killed)"
    elif "crash" in res:
        msg = f"CRASH: {res['crash']}"
    else:
        STATS["calls"] += res["calls"]
        if res["violations"]:
            msg = "\n".join(res["violations"])
    if msg is None:
        return
    survey = os.environ.get("PROPFAIL_FUZZ_SURVEY")
    if survey:
        with open(survey, "a") as f:
            f.write(repr((msg, case)).replace("\n", " ") + "\n")  # one line per failing case
        return
    raise CaseFailure(msg + f"\ncase {case!r}")
