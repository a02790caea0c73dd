"""Multi-start check for the global optimum (airship study sect. 6.5.3)."""

from __future__ import annotations

import pytest

import aerosid
from aerosid.errors import EstimationError
from aerosid.estimation.multistart import multistart
from aerosid.testing import short_period_problem


def test_scattered_starts_reach_the_same_optimum():
    prob = short_period_problem(seed=4)
    ms = multistart(aerosid.output_error, prob.model, list(prob.data), n=4, spread=0.5,
                    seed=1, parameters=prob.start, fixed=["Z0", "M0"])
    assert len(ms.results) == 5 and ms.same_optimum
    assert ms.max_deviation_std < 0.1
    starts = [s["M_alpha"] for s in ms.starts]
    assert len(set(starts)) == 5                     # the starts really differ
    assert "same optimum" in ms.summary()
    assert ms.to_dict()["same_optimum"] is True


def test_multistart_rejects_bad_options():
    prob = short_period_problem(seed=4)
    with pytest.raises(EstimationError, match="n must"):
        multistart(aerosid.output_error, prob.model, list(prob.data), n=0)
    with pytest.raises(EstimationError, match="unknown"):
        multistart(aerosid.output_error, prob.model, list(prob.data), parameters={"Xx": 1.0})



def test_scattered_starts_hand_creeping_runs_on_after_three_iterations():
    """The scattered starts' estimates get creep_iterations = 3 (or the one given); the
    nominal start and an estimator without that keyword keep theirs."""
    from aerosid.estimation.multistart import PERTURBED_CREEP_ITERATIONS
    from aerosid.estimation.output_error import CREEP_ITERATIONS

    prob = short_period_problem(seed=4)
    seen = []

    def estimator(model, data, *, creep_iterations=CREEP_ITERATIONS, **options):
        seen.append(creep_iterations)
        return aerosid.output_error(model, data, creep_iterations=creep_iterations, **options)

    common = dict(n=2, spread=0.5, seed=1, parameters=prob.start, fixed=["Z0", "M0"])
    ms = multistart(estimator, prob.model, list(prob.data), **common)
    assert (PERTURBED_CREEP_ITERATIONS, CREEP_ITERATIONS) == (3, 10)
    assert seen == [10, 3, 3]
    assert ms.creep_iterations == 3 and ms.to_dict()["creep_iterations"] == 3
    seen.clear()
    ms = multistart(estimator, prob.model, list(prob.data), creep_iterations=0, **common)
    assert seen == [10, 0, 0] and ms.creep_iterations == 0
    with pytest.raises(EstimationError, match="creep_iterations must"):
        multistart(estimator, prob.model, list(prob.data), creep_iterations=-1, **common)
    seen.clear()

    def plain(model, data, **options):  # takes no creep_iterations
        seen.append(sorted(options))
        return aerosid.output_error(model, data, **options)

    ms = multistart(plain, prob.model, list(prob.data), **common)
    assert ms.creep_iterations is None and len(seen) == 3
    assert all("creep_iterations" not in keys for keys in seen)
