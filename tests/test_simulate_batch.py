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


def test_small_free_sets_share_one_kernel_and_equal_the_static_pass():
    """Free sets of at most FREE_BUCKET entries (here 4 and 2 of one layout) go through the
    joint pass taking them as data: one compilation, moments equal to the static pass's."""
    from aerosid.models.simulate import FREE_BUCKET

    sp = short_period_problem(1)
    problem = build_problem(sp.model, list(sp.data), parameters=sp.start)
    sim, m = problem.simulator, problem.maneuvers[0]
    assert len(m.positions) <= FREE_BUCKET
    before = sim._mom_small._plain._cache_size()
    for keep in (slice(None), slice(0, 2)):
        positions = np.asarray(m.positions)[keep]
        theta = np.asarray(problem.theta0)[keep] * 1.1
        index = np.arange(theta.shape[0])[None, :]
        y, A, b = sim.output_moments_batch(theta, index, m.full[None], m.time[None],
                                           m.inputs[None], m.measured[None], positions)
        y1, A1, b1 = sim.output_moments(theta, m.full, m.time, m.inputs, m.measured, positions)
        assert A.shape == A1.shape and b.shape == b1.shape
        assert np.allclose(y[0], y1, rtol=1e-13, atol=1e-15)
        assert np.allclose(A, A1, rtol=1e-12, atol=0)
        assert np.allclose(b, b1, rtol=1e-12, atol=1e-18)
    assert sim._mom_small._plain._cache_size() - before <= 1
