"""Maneuvers of equal length simulated together: one vectorised pass equals one pass each."""

from __future__ import annotations

import numpy as np

from aerosid.estimation.output_error import output_error
from aerosid.estimation.problem import build_problem
from aerosid.models.simulate import simulate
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
    before = sim._mom_small._plain.jit._cache_size()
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
    assert sim._mom_small._plain.jit._cache_size() - before <= 1


def _jacobian_in_theta(problem, theta):
    """Reference sensitivities: each maneuver's own forward-mode pass (``Simulator.jacobian``),
    placed in the free-parameter order."""
    out = []
    for m in problem.maneuvers:
        y, J = problem.simulator.jacobian(theta[m.theta_index], problem.full_vector(m, theta),
                                          m.time, m.inputs, m.measured, m.positions)
        S = np.zeros((m.time.size, np.shape(J)[1], theta.size))
        np.add.at(S, (slice(None), slice(None), m.theta_index), np.asarray(J))
        out.append((np.asarray(y), S))
    return out


def _hfb320_problem():
    """HFB-320 on a synthetic record: 11 free parameters, more than FREE_BUCKET (the
    moments pass with static free entries)."""
    from aerosid.data import FlightData
    from aerosid.models.library import hfb320_longitudinal

    model = hfb320_longitudinal()
    t = np.arange(200) * 0.1
    u = np.column_stack([-0.02 + 0.01 * np.sin(t), 11500.0 + 500.0 * np.sin(0.5 * t)])
    x0 = np.array([106.0, 0.11, 0.10, 0.0])
    _, y = simulate(model, t, u, x0=x0)
    y = y * (1.0 + 0.01 * np.random.default_rng(3).standard_normal(y.shape))
    data = FlightData(t, np.column_stack([u, y]), [*model.inputs, *model.outputs])
    return build_problem(model, data, x0=x0)


def test_sensitivities_come_from_the_moments_pass_and_equal_the_jacobian():
    """Problem.sensitivities (three equal maneuvers through the small free sets' padded pass;
    HFB-320's 11 free parameters through the static one) equals each maneuver's own
    forward-mode pass to rounding, and compiles nothing beyond the moments pass."""
    sp = short_period_problem(1, n_maneuvers=3, biases=[(0.0, 0.01), (0.001, 0.0), (0.0, -0.01)])
    small = build_problem(sp.model, list(sp.data), parameters=sp.start, x0=[[0.0, 0.0]] * 3,
                          per_maneuver=["M0"])
    for problem in (small, _hfb320_problem()):
        theta = problem.theta0 * 1.05
        problem.output_moments(theta)  # the estimate's pass, compiled
        sim = problem.simulator
        jac_before = sim._jac._plain.jit._cache_size()
        kernels = sim._mom_small._plain.jit._cache_size() + sim._mom_joint._plain.jit._cache_size()
        got = problem.sensitivities(theta)
        assert (sim._mom_small._plain.jit._cache_size() + sim._mom_joint._plain.jit._cache_size()
                == kernels)
        assert sim._jac._plain.jit._cache_size() == jac_before
        for (y, S), (y1, S1) in zip(got, _jacobian_in_theta(problem, theta), strict=True):
            assert S.shape == S1.shape == (y.shape[0], y.shape[1], theta.size)
            assert np.allclose(y, y1, rtol=1e-13, atol=1e-15)
            scale = np.max(np.abs(S1), axis=0, keepdims=True)  # per output and parameter
            assert np.all(np.abs(S - S1) <= 1e-11 * scale)


def _stretched(chunk: int):
    """HFB-320's record (199 steps) through a simulator of ``chunk``-step stretches, and the
    arguments of its joint moments pass."""
    from aerosid.models.simulate import Simulator

    problem = _hfb320_problem()
    m = problem.maneuvers[0]
    sim = Simulator(problem.model, problem.layout, chunk=chunk)
    args = (problem.theta0, m.theta_index[None], m.full[None], m.time[None], m.inputs[None],
            m.measured[None], m.positions)
    return sim, m, args


def test_sensitivities_of_a_record_in_several_stretches_come_from_the_moments_pass():
    """A record longer than a stretch whose J is small (KEPT_SENSITIVITIES): the moments pass
    keeps J across its 16 stretches and hands it out with the moments it sums; no pass of
    its own is compiled, and J equals the forward-mode pass of the whole record to rounding."""
    sim, m, args = _stretched(13)
    y, J, A, b = sim.sensitivities_batch(*args)
    assert sim._jac._plain.jit._cache_size() == 0
    y0, A0, b0 = sim.output_moments_batch(*args)
    assert np.array_equal(y, y0) and np.array_equal(A, A0) and np.array_equal(b, b0)
    y1, J1 = sim.jacobian(args[0], m.full, m.time, m.inputs, m.measured, m.positions)
    J1 = np.asarray(J1)
    assert J.shape == (1, *J1.shape)
    assert np.all(np.abs(J[0] - J1) <= 1e-11 * np.max(np.abs(J1), axis=0, keepdims=True))
    assert np.allclose(y[0], np.asarray(y1), rtol=1e-13, atol=1e-15)


def test_sensitivities_of_a_record_past_the_kept_size_come_from_a_pass_of_their_own(
        monkeypatch):
    """A record whose J takes more than KEPT_SENSITIVITIES entries: the moments pass does not
    keep it across stretches (its memory stays that of a stretch), so the sensitivities come
    from the forward-mode pass (the same numbers)."""
    import aerosid.models.simulate as simulate_module

    sim, m, args = _stretched(13)
    entries = m.time.size * len(sim.model.outputs) * len(m.positions)
    monkeypatch.setattr(simulate_module, "KEPT_SENSITIVITIES", entries - 1)  # one short
    assert sim._moments_batch(*args)[1] is None
    y, J, _, _ = sim.sensitivities_batch(*args)
    y1, J1 = sim.jacobian(args[0], m.full, m.time, m.inputs, m.measured, m.positions)
    assert np.array_equal(J[0], np.asarray(J1))
    assert np.allclose(y[0], np.asarray(y1), rtol=1e-13, atol=1e-15)
