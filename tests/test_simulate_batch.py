"""Maneuvers of equal length simulated together: one vectorised pass equals one pass each."""

from __future__ import annotations

import numpy as np

from aerosid.estimation.output_error import output_error
from aerosid.estimation.problem import build_problem
from aerosid.testing import short_period_problem


def test_batched_moments_equal_the_per_maneuver_ones():
    sp = short_period_problem(1, n_maneuvers=3, biases=[(0.0, 0.01), (0.001, 0.0), (0.0, -0.01)])
    problem = build_problem(sp.model, list(sp.data), parameters=sp.start,
                            x0=[[0.0, 0.0]] * 3, per_maneuver=["Z0", "M0"])
    assert [len(g) for g in problem._equal_length_groups()] == [3]
    theta = problem.theta0 * 1.1
    ys, JtJ, Jte = problem.output_moments(theta)
    sim = problem.simulator
    JtJ1, Jte1 = np.zeros_like(JtJ), np.zeros_like(Jte)
    for m, y in zip(problem.maneuvers, ys, strict=True):
        y1, A, b = sim.output_moments(theta[m.theta_index], m.full, m.time, m.inputs,
                                      m.measured, m.positions)
        ix = m.theta_index
        np.add.at(JtJ1, (slice(None), ix[:, None], ix[None, :]), np.asarray(A))
        np.add.at(Jte1, (slice(None), ix), np.asarray(b))
        assert np.allclose(y, y1, rtol=1e-13, atol=1e-15)
    assert np.allclose(JtJ, JtJ1, rtol=1e-12, atol=0)
    assert np.allclose(Jte, Jte1, rtol=1e-12, atol=1e-18)


def test_estimate_over_equal_and_unequal_maneuvers_recovers_truth():
    sp = short_period_problem(2, n_maneuvers=3)
    data = [sp.data[0], sp.data[1], sp.data[2].slice(0.0, 10.0)]  # two equal, one shorter
    res = output_error(sp.model, data, parameters=sp.start, x0=[[0.0, 0.0]] * 3,
                       progress=False)
    assert res.converged
    for name in ("Z_alpha", "M_alpha", "M_q", "M_de"):
        assert abs(res.values[name] - sp.truth[name]) < 3 * res.std[name], name
