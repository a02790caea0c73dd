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
