"""The throughput benchmark's timing: contenders take turns, ratios are taken round by round."""

from __future__ import annotations

import pytest

from propfail._benchmarks import load_bench

bench = load_bench()  # benchmarks/bench.py of the checkout
Case, round_ratio, take_turns, timed = bench.Case, bench.round_ratio, bench.take_turns, bench.timed


def test_contenders_take_turns_block_by_block():
    log: list[str] = []

    def runner(name: str):
        def run(k: int) -> None:
            log.extend([name] * k)

        return run

    a, b = Case(runner("a"), per_call=10), Case(runner("b"))
    take_turns([a, b], min_time=1e-6, repeats=3)
    # Warm-up (two calls each), then one block each per round, in turn.
    blocks = [name for i, name in enumerate(log) if i == 0 or log[i - 1] != name]
    assert blocks == ["a", "b"] * 4
    assert len(a.rates) == len(b.rates) == 3
    assert all(r > 0 for r in a.rates + b.rates)


def test_rates_count_items_per_call():
    fast = Case(lambda k: None, per_call=1000)
    take_turns([fast], min_time=0.01, repeats=1)
    calls = timed(lambda k: None, 0.01, 1)
    assert fast.rates[0] > 100 * calls[0] / 1000  # items/s, not calls/s


def test_ratio_is_the_median_of_the_round_by_round_ratios():
    a, b = Case(lambda k: None), Case(lambda k: None)
    # The machine slows down by half in the middle round: a's medians would give 200/100,
    # its ratio round by round stays 2.
    a.rates, b.rates = [200.0, 100.0, 200.0], [100.0, 50.0, 100.0]
    assert round_ratio(a, b) == pytest.approx(2.0)
    a.rates, b.rates = [300.0, 100.0, 250.0], [100.0, 100.0, 100.0]
    assert round_ratio(a, b) == pytest.approx(2.5)


def test_the_empty_baseline_makes_the_env_checker_warn_about_nothing():
    import warnings

    empty_case = bench.empty_case

    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        case = empty_case("propfail/LoseOne-v0", {}, pool=4, seed=0)
        take_turns([case], min_time=1e-3, repeats=1)
        case.close()
    assert case.rates[0] > 0


@pytest.mark.parametrize(
    "kwargs, field",
    [({"min_time": 0.0}, "min_time"), ({"min_time": float("nan")}, "min_time"), ({"min_time": float("inf")}, "min_time"),
     ({"min_time": -1.0}, "min_time"), ({"repeats": 0}, "repeats"), ({"repeats": 1.5}, "repeats"),
     ({"warmup_calls": -1}, "warmup_calls")],
)
def test_bad_timing_settings_name_the_field_and_time_nothing(kwargs, field):
    calls: list[int] = []
    case = Case(calls.append)
    with pytest.raises(ValueError, match=field):
        take_turns([case], **{"min_time": 1e-3, "repeats": 1, **kwargs})
    assert calls == [] and case.rates == []


def test_bad_cases_and_ratios_name_the_field():
    with pytest.raises(ValueError, match="per_call"):
        Case(lambda k: None, per_call=0)
    with pytest.raises(TypeError, match="run"):
        Case("not callable")  # type: ignore[arg-type]
    a, b = Case(lambda k: None), Case(lambda k: None)
    with pytest.raises(ValueError, match="rates"):
        round_ratio(a, b)
    a.rates, b.rates = [1.0, 2.0], [1.0]
    with pytest.raises(ValueError, match="rates"):
        round_ratio(a, b)
