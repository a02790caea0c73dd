"""Frequency-domain equation and output error on seeded simulations with known truth."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.frequency import fd_equation_error, fd_output_error
from aerosid.estimation.frequency._statespace import matrices_function
from aerosid.estimation.frequency.output_error import (
    response_and_sensitivities,
    transfer_response,
)
from aerosid.estimation.output_error import output_error
from aerosid.estimation.results import Status
from aerosid.models import LinearModel, Model
from aerosid.testing import short_period_problem

FREE = ["Z_alpha", "Z_q", "Z_de", "M_alpha", "M_q", "M_de"]
BAND = {"band": (0.05, 2.0), "spacing": 0.04}


@pytest.fixture(scope="module")
def problem():
    return short_period_problem(3)


@pytest.fixture(scope="module")
def fd_fit(problem):
    return fd_output_error(problem.model, problem.data, free=FREE, **BAND)


def test_fd_output_error_recovers_truth(problem, fd_fit):
    assert fd_fit.converged
    err = [(fd_fit[n] - problem.truth[n]) / fd_fit.std[fd_fit.names.index(n)] for n in FREE]
    assert np.all(np.abs(err) < 3), err
    # std from the frequency-domain information matrix: one GN step from the estimate is 0
    assert fd_fit.cost_history[-1] <= fd_fit.cost_history[0]


def test_time_and_frequency_domain_output_error_agree(problem, fd_fit):
    td = output_error(problem.model, problem.data, parameters=problem.start, fixed=["Z0", "M0"])
    for n in FREE:
        k = fd_fit.names.index(n)
        both = np.hypot(fd_fit.std[k], td.std[n])
        assert abs(fd_fit[n] - td.values[n]) < 3 * both, n


def _nonlinear_short_period(problem):
    """The same short period written as a Model (f, h), to be linearised about zero."""
    def f(t, x, u, p):
        a, q = x
        return jnp.stack([p["Z_alpha"] * a + (1 + p["Z_q"]) * q + p["Z_de"] * u[0],
                          p["M_alpha"] * jnp.sin(a) + p["M_q"] * q + p["M_de"] * u[0]])

    return Model(states=["alpha", "q"], inputs=["de"], outputs=["alpha", "q"],
                 parameters={n: problem.model.parameters[n] for n in FREE},
                 f=f, h=lambda t, x, u, p: x)


def test_fd_output_error_of_a_nonlinear_model_linearised(problem, fd_fit):
    model = _nonlinear_short_period(problem)
    res = fd_output_error(model, problem.data, **BAND, x0={"alpha": 0.0, "q": 0.0}, u0=[0.0])
    np.testing.assert_allclose(res.estimates, fd_fit.estimates, rtol=1e-6)
    np.testing.assert_allclose(res.std, fd_fit.std, rtol=1e-6)


@pytest.mark.parametrize("nonlinear", [False, True])
def test_analytic_sensitivities_are_jacfwd_of_the_transfer_response(problem, nonlinear):
    """C(sI-A)⁻¹∂A(sI-A)⁻¹B + ... equals forward-mode AD through the per-frequency solve."""
    model = _nonlinear_short_period(problem) if nonlinear else problem.model
    point = {"x0": [0.0, 0.0], "u0": [0.0]} if nonlinear else {}
    matrices = matrices_function(model, FREE, where="test", **point)
    rng = np.random.default_rng(4)
    theta = jnp.asarray([problem.truth[n] for n in FREE]) * (1 + 0.3 * rng.standard_normal(6))
    U = jnp.asarray(rng.standard_normal((40, 1)) + 1j * rng.standard_normal((40, 1)))
    jw = jnp.asarray(2j * np.pi * np.linspace(0.05, 3.0, 40))
    Y, S = response_and_sensitivities(matrices, theta, U, jw)
    assert S.shape == (40, 2, 6)
    np.testing.assert_allclose(Y, transfer_response(matrices, theta, U, jw), rtol=1e-12)
    exact = jax.jacfwd(lambda t: transfer_response(matrices, t, U, jw))
    np.testing.assert_allclose(S, exact(theta), rtol=1e-11, atol=1e-13 * np.abs(S).max())


def test_fd_output_error_start_not_finite_raises_and_a_stall_is_reported(problem):
    with pytest.raises(EstimationError, match="not finite"):
        fd_output_error(problem.model, problem.data, free=FREE, **BAND,
                        parameters={"M_q": np.nan})
    # from all-zero derivatives (no short-period mode) the steps stop decreasing the cost
    res = fd_output_error(problem.model, problem.data, free=FREE, **BAND,
                          parameters=dict.fromkeys(FREE, 0.0))
    assert res.status is Status.STALLED and "12 step halvings" in res.message
    assert 1 < res.iterations < 200 and res.cost_history.size == res.iterations
    assert np.all(np.isfinite(res.estimates)) and res.cost_history[-1] < res.cost_history[0]


def test_fd_equation_error_state_space_recovers_truth():
    quiet = short_period_problem(5, noise_std=(2e-4, 4e-4))
    res = fd_equation_error(quiet.model, quiet.data, free=FREE, **BAND)
    assert res.names == tuple(FREE)
    err = (res.estimates - [quiet.truth[n] for n in FREE]) / res.std
    assert np.all(np.abs(err) < 3), err


def test_front_door_errors(problem):
    m = problem.model
    with pytest.raises(OptionError, match="either"):
        fd_output_error(m, problem.data, frequency=[0.1, 0.2], band=(0.1, 1.0), spacing=0.1)
    with pytest.raises(OptionError, match="> 0 Hz"):
        fd_output_error(m, problem.data, frequency=[0.0, 0.2, 0.4])
    with pytest.raises(EstimationError, match="not parameters"):
        fd_output_error(m, problem.data, free=["X_u"], **BAND)
    square = LinearModel(states=["alpha", "q"], inputs=["de"], outputs=["alpha", "q"],
                         A=[[lambda p: p["Z_alpha"] ** 2, 1.0], ["M_alpha", "M_q"]],
                         B=[["Z_de"], ["M_de"]], C=[[1, 0], [0, 1]],
                         parameters={"Z_alpha": 1.0, "M_alpha": -5.0, "M_q": -2.0,
                                     "Z_de": 0.0, "M_de": -9.0})
    with pytest.raises(EstimationError, match="affine"):
        fd_equation_error(square, problem.data, **BAND)


def test_two_maneuvers_channel_map_status_and_json():
    import json

    two = short_period_problem(9, n_maneuvers=2)
    renamed = [d.rename({"alpha": "ALFA"}) for d in two.data]
    res = fd_output_error(two.model, renamed, free=FREE, **BAND, outputs={"alpha": "ALFA"})
    assert res.measured.shape == (2 * res.frequency.size, 2)
    err = [(res[n] - two.truth[n]) / res.std[res.names.index(n)] for n in FREE]
    assert np.all(np.abs(err) < 3), err
    json.dumps(res.to_dict())
    short = fd_output_error(two.model, renamed, free=FREE, **BAND, outputs={"alpha": "ALFA"},
                            max_iterations=1)
    assert not short.converged and "without convergence" in short.message
    assert short.iterations == 1 and short.cost_history.size == 2
    with pytest.raises(OptionError, match="unknown model names"):
        fd_output_error(two.model, renamed, free=FREE, **BAND, outputs={"AoA": "ALFA"})


def test_compile_options_fall_back_where_xla_lacks_them(monkeypatch):
    """The XLA CPU options of filter error and FD output error are dropped (plain jit) where
    the installed XLA does not know them: the kernel compiles without them."""
    from aerosid.estimation import _compile
    from aerosid.models._jax import Jit

    assert _compile.cpu_compiler_options() in (None, _compile._CPU_COMPILE)
    monkeypatch.setattr(_compile, "_CPU_COMPILE", {"xla_no_such_option_in_any_version": 1})
    _compile.cpu_compiler_options.cache_clear()
    try:
        options = _compile.cpu_compiler_options()
        kernel = Jit(lambda v: jnp.cumsum(2.0 * v), compiler_options=options)
        np.testing.assert_array_equal(kernel(jnp.arange(4.0)), [0.0, 2.0, 6.0, 12.0])
    finally:
        _compile.cpu_compiler_options.cache_clear()
