"""Long records in stretches: the chunked moments equal those of the whole record at once."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.models.library import hfb320_longitudinal, lateral_directional, short_period
from aerosid.models.simulate import Layout, Simulator


def _record(model, n=120, dt=0.05):
    t = np.arange(n) * dt
    u = 0.02 * np.sin(np.outer(t, np.arange(1, model.n_inputs + 1)))
    if model.name.startswith("hfb320"):
        u[:, 1] = 11500.0 + 500 * np.sin(t)
        x0 = np.array([106.0, 0.11, 0.10, 0.0])
    else:
        x0 = 0.01 * np.ones(model.n_states)
    rng = np.random.default_rng(7)
    layout = Layout(model.parameter_names, model.states, model.outputs)
    full = np.concatenate([list(model.parameters.values()), x0, np.zeros(model.n_outputs)])
    positions = tuple(range(layout.size - model.n_outputs))  # parameters and x0
    y = Simulator(model, layout).outputs(full, t, u, np.zeros((n, model.n_outputs)))
    z = np.asarray(y) * (1 + 0.01 * rng.standard_normal(y.shape))
    return layout, full, positions, t, u, z


def _unchunked_moments(sim, full, positions, t, u, z, weight):
    """Reference: the whole sensitivity trajectory J, contracted on the host.

    Returns (y, JtJ_i, Jte_i, JᵀWJ, JᵀWe) and, for each, the scale of its
    rounding error: the sums of the absolute values of the terms (the residual
    moments cancel, so their own size is no measure).
    """
    sub = full[list(positions)]
    y, J = sim.jacobian(sub, full, t, u, z, positions)
    y, J = np.asarray(y), np.asarray(J)
    e = z - y
    WJ = np.einsum("ij,kja->kia", weight, J)
    values = (y, np.einsum("kia,kib->iab", J, J), np.einsum("kia,ki->ia", J, e),
              np.einsum("kia,kib->ab", J, WJ), np.einsum("kia,ki->a", WJ, e))
    scales = (np.abs(y), np.einsum("kia,kib->iab", np.abs(J), np.abs(J)),
              np.einsum("kia,ki->ia", np.abs(J), np.abs(e)),
              np.einsum("kia,kib->ab", np.abs(J), np.abs(WJ)),
              np.einsum("kia,ki->a", np.abs(WJ), np.abs(e)))
    return values, scales


CASES = {
    # nonlinear, RK4, artificial stabilisation with FVSysID's predicted-state convention
    "hfb320-rk4-stabilised-fvsysid": (hfb320_longitudinal, dict(
        stabilization=np.eye(4, 7) * 0.3, stabilization_convention="fvsysid"), True),
    # linear, exact discretisation (matrix exponential recomputed per stretch)
    "short-period-exact": (short_period, dict(integrator="exact"), False),
    # SIDPAC's RK2, stabilised with aerosid's convention
    "lateral-rk2-stabilised": (lambda: lateral_directional(beta_as="state"), dict(
        integrator="rk2", stabilization=np.eye(4, 5) * 0.2), False),
}


@pytest.mark.parametrize("case", CASES)
def test_chunked_moments_equal_the_whole_record_at_once(case):
    factory, options, weighted = CASES[case]
    model = factory()
    layout, full, positions, t, u, z = _record(model)
    weight = np.diag(1.0 + np.arange(model.n_outputs)) + 0.1  # a full weight matrix
    sub = full[list(positions)]
    want, scale = _unchunked_moments(Simulator(model, layout, chunk=None, **options), full,
                                     positions, t, u, z, weight)
    # 120 samples in stretches of at most 11 steps: 11 of 11, one padded sample masked out
    sim = Simulator(model, layout, chunk=11, **options)
    assert sim.chunked
    got = sim.output_moments(sub, full, t, u, z, positions)
    if weighted:  # the information matrix with a full weight, as for the Cramér–Rao bounds
        y, M, g = sim.information(sub, full, t, u, z, weight, positions)
        assert np.array_equal(y, got[0])
        got = (*got, M, g)
    for a, b, s in zip(got, want, scale, strict=False):
        assert a.shape == b.shape
        assert np.all(np.abs(a - b) <= 1e-12 * s)




@pytest.mark.parametrize("free", ["mixed", "biases"])
def test_chunked_moments_with_free_output_biases_equal_the_whole_record_at_once(free):
    # output biases among the free entries, out of order: their state sensitivities are not
    # carried through the stretches (Simulator._moving_columns), their output ones are 1;
    # a free set of biases alone is carried whole
    model = hfb320_longitudinal()
    layout, full, _, t, u, z = _record(model)
    bias = len(model.parameter_names) + model.n_states
    positions, moving = {"mixed": ((bias + 2, 0, 1, bias, bias - 3, 3, bias + 5), (1, 2, 4, 5)),
                         "biases": ((bias + 2, bias), (0, 1))}[free]
    sub = full[list(positions)]
    want, scale = _unchunked_moments(Simulator(model, layout, chunk=None), full, positions,
                                     t, u, z, np.eye(model.n_outputs))
    sim = Simulator(model, layout, chunk=13)  # 10 stretches of 12: no padded sample seen
    assert sim._moving_columns(positions, len(positions)) == moving
    got = sim.output_moments(sub, full, t, u, z, positions)
    for a, b, s in zip(got, want, scale, strict=False):
        assert a.shape == b.shape
        assert np.all(np.abs(a - b) <= 1e-12 * s)
    b2 = positions.index(bias + 2)
    assert got[1][2, b2, b2] == len(t)  # dy_2/dbias_2 = 1 at every sample
    assert got[1][0, b2, b2] == 0.0
