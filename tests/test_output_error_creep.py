"""Output error hands a run that creeps (its step halved three or more times in each of
``creep_iterations`` iterations in a row) to the stabilised restart at once, not after
``max_iter`` iterations, and returns the same result as after the full creep."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from aerosid import output_error
from aerosid.errors import OptionError
from aerosid.estimation.results import Status
from aerosid.testing import short_period_problem

OE = importlib.import_module("aerosid.estimation.output_error")
_RUN = OE._gauss_newton_family


@pytest.fixture(scope="module")
def creeping():
    """The short-period problem from the start values times -2: plain Gauss–Newton creeps
    through all 60 iterations (halved steps from iteration 8 on), the stabilised restart
    converges."""
    pr = short_period_problem(21)
    start = {k: -2.0 * v for k, v in pr.start.items()}
    return pr.model, list(pr.data), start


def _estimate(problem, monkeypatch, **options):
    """The estimate and every Gauss–Newton run it made, in order."""
    runs = []

    def recorded(*args, **kwargs):
        runs.append(_RUN(*args, **kwargs))
        return runs[-1]

    monkeypatch.setattr(OE, "_gauss_newton_family", recorded)
    model, data, start = problem
    result = output_error(model, data, parameters=start, fixed=("Z0", "M0"), x0=[0.0, 0.0],
                          max_iter=60, progress=False, **options)
    return result, runs


def _assert_same(a, b):
    assert a.cost == b.cost and a.iterations == b.iterations and a.status is b.status
    np.testing.assert_array_equal(a.parameter_history, b.parameter_history)
    np.testing.assert_array_equal(a.covariance, b.covariance)


def test_a_creeping_run_is_restarted_after_ten_iterations_not_max_iter(creeping, monkeypatch):
    full, full_runs = _estimate(creeping, monkeypatch, creep_iterations=0)
    cut, cut_runs = _estimate(creeping, monkeypatch)
    assert full_runs[0].iterations == 60 and full_runs[0].status is Status.MAX_ITERATIONS
    first = cut_runs[0]
    assert first.iterations == 17 and first.status is Status.STALLED
    assert first.extras["creeping"] == 17
    assert "in each of the last 10 iterations; stopped at iteration 17" in first.message
    # the same steps as the full creep up to the cut, the same restart after it
    np.testing.assert_array_equal(first.parameter_history, full_runs[0].parameter_history[:18])
    assert [r.iterations for r in cut_runs[1:]] == [r.iterations for r in full_runs[1:]]
    assert cut.converged and cut.iterations == 2
    _assert_same(cut, full)
    assert cut.options["creep_iterations"] == 10 and full.options["creep_iterations"] == 0
    assert cut.options["start_phase"]["reason"] == f"not converged from the given start " \
                                                   f"values: {first.message}"
    assert full.options["start_phase"]["reason"].endswith("stopped after max_iter = 60")


def test_without_a_restart_the_creeping_run_is_run_on_to_max_iter(creeping, monkeypatch):
    monkeypatch.setattr(OE, "_stabilized_start", lambda *args: None)
    full, _ = _estimate(creeping, monkeypatch, creep_iterations=0)
    result, runs = _estimate(creeping, monkeypatch)
    assert [r.iterations for r in runs] == [17, 60]
    assert result.status is Status.MAX_ITERATIONS and "creeping" not in result.extras
    _assert_same(result, full)


def test_a_restart_that_does_not_converge_is_compared_with_the_full_run(creeping, monkeypatch):
    """A stabilised phase that hands back the start values: the restart creeps through
    max_iter too and does not beat the first run, which is then run on to max_iter."""
    model, data, start = creeping
    phase = {"gains": [], "stages": [], "parameters": dict(start)}
    monkeypatch.setattr(OE, "_stabilized_start", lambda *args: phase)
    full, _ = _estimate(creeping, monkeypatch, creep_iterations=0)
    result, runs = _estimate(creeping, monkeypatch)
    assert [r.iterations for r in runs] == [17, 60, 60]
    assert runs[1].options["start_phase"]["reason"].endswith("stopped at iteration 17 for "
                                                             "the stabilised restart")
    assert "start_phase" not in result.options and "creeping" not in result.extras
    _assert_same(result, full)


def test_no_creep_test_without_the_restart(creeping, monkeypatch):
    result, runs = _estimate(creeping, monkeypatch, start_phase="none")
    assert [r.iterations for r in runs] == [60]
    assert result.status is Status.MAX_ITERATIONS and result.message.endswith("= 60")


@pytest.mark.parametrize("bad", [-1, 2.0, True, None])
def test_creep_iterations_must_be_a_non_negative_integer(creeping, bad):
    model, data, start = creeping
    with pytest.raises(OptionError, match="creep_iterations must be a non-negative integer"):
        output_error(model, data, parameters=start, x0=[0.0, 0.0], creep_iterations=bad)
