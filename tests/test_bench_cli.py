"""The benchmark's comparison of two result.json trees (``benchmarks/bench_cli.py``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_cli.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_cli", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _record(cost_spread, deviation, step, estimate):
    return {"parameters": {"Xu": estimate}, "extras": {
        "step_in_std": [0.5, step],
        "multistart": {"cost_spread": cost_spread, "max_deviation_std": deviation,
                       "deviation_std": {"Xu": deviation}, "costs": [2.0, 2.0 + 2e-12]}}}


def test_numbers_in_std_and_cost_fractions_are_judged_against_one(bench):
    """A cost spread of 1e-12 that moves by 6e-3 of itself and a deviation of 1e-5 std that
    moves by 1e-16 std are rounding (scaled difference below 1e-10), though their plain
    relative differences are large."""
    a = _record(1.0e-12, 1.0e-5, 1e-7, -0.25)
    b = _record(1.006e-12, 1.0e-5 + 1e-16, 1e-7 + 1e-17, -0.25)
    n, (rel, _), (scaled, where) = bench.compare_records(a, b)
    assert n == 8
    assert rel == pytest.approx(6e-3 / 1.006)
    assert scaled == pytest.approx(6e-15, rel=1e-6)
    assert where == "/extras/multistart/cost_spread"


def test_an_estimate_is_its_own_scale(bench):
    """A scalar estimate outside the unit-scaled keys is judged against itself."""
    a = _record(1e-12, 1e-5, 1e-7, -1e-6)
    b = _record(1e-12, 1e-5, 1e-7, -1e-6 * (1 + 1e-9))
    _, _, (scaled, where) = bench.compare_records(a, b)
    assert scaled == pytest.approx(1e-9, rel=1e-6)
    assert where == "/parameters/Xu"
