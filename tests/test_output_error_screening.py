"""Output error's screening of trial steps: rejected without a moments pass when a plain
simulation shows them clearly above the cost, which changes no decision and no number."""

from __future__ import annotations

import importlib

import numpy as np

from aerosid import output_error
from aerosid.testing import short_period_problem

OE = importlib.import_module("aerosid.estimation.output_error")
_POINT = OE._point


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
