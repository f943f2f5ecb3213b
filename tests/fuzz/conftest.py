"""Fuzz suite settings: hypothesis profiles and the session's case counts.

`CI=true` selects the fixed-seed profile (the same cases every run, at any checkout path); otherwise
the examples are random. `PROPFAIL_FUZZ_TIMEOUT` sets the watchdog (s per case, default 10). `PROPFAIL_FUZZ_SCALE` multiplies every test's example count."""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from hypothesis import HealthCheck, settings  # noqa: E402

import _fuzz_harness  # noqa: E402

# Registered, not loaded: test_fuzz.py applies the profile to its own tests only, so other
# hypothesis tests of the session keep their settings.
_COMMON = dict(deadline=None, suppress_health_check=list(HealthCheck), print_blob=True, database=None)
# CI: a fixed seed (test_fuzz.py applies hypothesis.seed), not derandomize, whose cases depend on
# where the checkout is: the cases a local `CI=true` run passes are the ones CI runs.
settings.register_profile("propfail-fuzz-ci", **_COMMON)
settings.register_profile("propfail-fuzz-dev", **_COMMON)
PROFILE = "propfail-fuzz-ci" if os.environ.get("CI", "").lower() in ("1", "true", "yes") else "propfail-fuzz-dev"


def pytest_terminal_summary(terminalreporter):
    s = _fuzz_harness.STATS
    if s["cases"]:
        terminalreporter.write_line(
            f"fuzz: {s['cases']} cases ({s['calls']} calls) in the worker, {s['seconds']:.1f} s there; "
            f"{s['hangs']} hangs, {s['crashes']} crashes")


def pytest_sessionfinish(session, exitstatus):
    _fuzz_harness.shutdown()
