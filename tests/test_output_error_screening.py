"""Output error's screening of trial steps: rejected without a moments pass when a plain
simulation shows them clearly above the cost, which changes no decision and no number."""

from __future__ import annotations

import importlib

import numpy as np

from aerosid import output_error
from aerosid.testing import short_period_problem

OE = importlib.import_module("aerosid.estimation.output_error")
_POINT, _EVALUATE, _FAMILY = OE._point, OE._evaluate, OE._gauss_newton_family


def _creeping_run(monkeypatch, screen):
    """The short-period problem from the start values times -2 (60 iterations of halved
    steps, not converged), and the number of moments passes it evaluated."""
    passes = []

    def counted(*args, **kwargs):
        passes.append(1)
        return _POINT(*args, **kwargs)

    monkeypatch.setattr(OE, "_point", counted)
    if not screen:
        monkeypatch.setattr(OE, "_clearly_higher", lambda *args: False)
    pr = short_period_problem(21)
    start = {k: -2.0 * v for k, v in pr.start.items()}
    result = output_error(pr.model, list(pr.data), parameters=start, fixed=("Z0", "M0"),
                          x0=[0.0, 0.0], start_phase="none", max_iter=60)
    return result, len(passes)


def test_screened_creeping_run_equals_the_full_one_with_one_pass_per_iteration(monkeypatch):
    screened, n_screened = _creeping_run(monkeypatch, screen=True)
    full, n_full = _creeping_run(monkeypatch, screen=False)
    assert screened.iterations == full.iterations == 60 and not screened.converged
    assert screened.cost == full.cost
    np.testing.assert_array_equal(screened.parameter_history, full.parameter_history)
    np.testing.assert_array_equal(screened.cost_history, full.cost_history)
    # every retried trial step is screened, the first one too after a retried iteration:
    # the start, one pass per iteration and the first retried iteration's first try
    # (62 passes; none: 221, the steps halved from iteration 8 on)
    assert n_full > 3 * n_screened
    assert n_screened <= screened.iterations + 2




def _stabilised_run(monkeypatch, screen_phase):
    """The short-period problem from the start values times -4 with the stabilised start
    phase (its trial steps screened as the plain run's where ``screen_phase``), and the
    plain simulations its stabilised problems were screened with."""
    screens = []

    def counted(problem, theta, full_R, ys=None):
        if ys is None and problem.simulator.stabilization is not None:
            screens.append(1)
        return _EVALUATE(problem, theta, full_R, ys)

    def screened(*args, screen=True, **kwargs):
        return _FAMILY(*args, screen=True, **kwargs)

    monkeypatch.setattr(OE, "_evaluate", counted)
    if screen_phase:
        monkeypatch.setattr(OE, "_gauss_newton_family", screened)
    pr = short_period_problem(21)
    start = {k: -4.0 * v for k, v in pr.start.items()}
    result = output_error(pr.model, list(pr.data), parameters=start, fixed=("Z0", "M0"),
                          x0=[0.0, 0.0], start_phase="stabilized")
    return result, len(screens)


def test_stabilised_start_phase_screens_no_trial_step(monkeypatch):
    # its trial steps are evaluated in full (screens would compile the stabilised
    # simulation for them alone): the same estimate as with the phase screened (2 screens)
    result, n_screens = _stabilised_run(monkeypatch, screen_phase=False)
    screened, n_screened = _stabilised_run(monkeypatch, screen_phase=True)
    assert n_screens == 0 and n_screened == 2
    assert result.converged and result.options["start_phase"] == screened.options["start_phase"]
    assert result.cost == screened.cost
    np.testing.assert_array_equal(result.parameter_history, screened.parameter_history)
