"""Equation-error start-up values: seeded short period, ATTAS vs FVSysID, entry handling."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.errors import EstimationError, ModelError, OptionError
from aerosid.estimation.output_error import output_error
from aerosid.estimation.startup import affine_coefficients, startup_values
from aerosid.expressions import parse_expression
from aerosid.io import read
from aerosid.models.library import short_period
from aerosid.models.linear import LinearModel
from aerosid.testing import short_period_problem
from conftest import shared_file

# ../shared/data/README.md, FVSysID test case 11 (ATTAS short period, both maneuvers)
ATTAS_NAMES = ["Z0", "Z_alpha", "Z_q", "Z_de", "M0", "M_alpha", "M_q", "M_de"]
ATTAS_EST = [-8.98779e-3, -0.483362, 0.104198, 0.676322, 0.475234, -4.92651, -2.00573, -7.20806]
ATTAS_STD = [6.520e-4, 6.587e-3, 5.502e-3, 1.189e-2, 1.414e-3, 1.609e-2, 1.152e-2, 2.531e-2]
# aerosid start values (savgol window 11 with smoothed regressors, measured qdot), recorded
# here as a regression check: within 8 % (Z0: 20 %) of the OE reference above.
ATTAS_START = [-7.18295e-3, -0.494808, 0.0957532, 0.638611, 0.472441, -4.91562, -1.98508,
               -7.14988]


@pytest.mark.parametrize("seed", [0, 1])
def test_short_period_start_values_near_truth_with_low_noise(seed):
    prob = short_period_problem(seed, noise_std=(5e-5, 1e-4))
    res = startup_values(prob.model, prob.data)
    assert set(res.values) == set(prob.truth) and not res.not_estimated
    for name, true in prob.truth.items():
        if true == 0.0:                                    # biases Z0, M0
            assert abs(res.values[name]) < 2e-4, name
        else:
            assert res.values[name] == pytest.approx(true, rel=0.03), name
    assert res.rows["d(q)/dt"].r2 > 0.99
    assert res.derivatives == {"alpha": "savgol", "q": "savgol"}


def test_smoothed_regressors_remove_the_step_input_bias():
    prob = short_period_problem(1, noise_std=(5e-5, 1e-4))
    plain = startup_values(prob.model, prob.data, smooth_regressors=False)
    twin = startup_values(prob.model, prob.data)
    err = lambda r: abs(r.values["M_de"] / prob.truth["M_de"] - 1)   # noqa: E731
    assert err(plain) > 0.05 > 0.005 > err(twin)


def test_output_error_from_start_values_reaches_the_optimum_from_truth():
    prob = short_period_problem(2)                         # default noise (2e-3, 4e-3)
    start = startup_values(prob.model, prob.data)
    a = output_error(prob.model, prob.data, parameters=start.parameters)
    b = output_error(prob.model, prob.data, parameters=prob.truth)
    assert a.converged and b.converged
    for name in prob.truth:
        assert abs(a.values[name] - b.values[name]) < 0.01 * a.std[name], name
    assert a.cost == pytest.approx(b.cost, rel=1e-6)


@pytest.fixture(scope="module")
def attas():
    return [read(shared_file(f"fvsysid/fAttasElv{k}.mat"), preset="fvsysid-attas")
            for k in (1, 2)]


def test_attas_start_values_and_output_error_converges_to_reference(attas):
    model = short_period()
    start = startup_values(model, attas, derivative_channels={"q": "qdot"})
    assert start.derivatives == {"alpha": "savgol", "q": "channel qdot"}
    np.testing.assert_allclose([start.values[n] for n in ATTAS_NAMES], ATTAS_START, rtol=1e-5)
    for n, e in zip(ATTAS_NAMES, ATTAS_EST, strict=True):
        assert start.values[n] == pytest.approx(e, rel=0.25 if n == "Z0" else 0.1), n
    x0 = [attas[0]["alpha"][0], attas[0]["q"][0]]
    res = output_error(model, attas, parameters=start.parameters, x0=[x0, x0])
    assert res.converged and res.iterations <= 4           # the peer needs 6 from its start
    for n, e, s in zip(ATTAS_NAMES, ATTAS_EST, ATTAS_STD, strict=True):
        assert abs(res.values[n] - e) < 0.1 * s, n
    assert res.cost == pytest.approx(2.1646e-11, rel=0.01)


def test_attas_constant_alphadot_channel_is_refused(attas):
    with pytest.raises(EstimationError, match="'alphadot' of state 'alpha' is constant"):
        startup_values(short_period(), attas, derivative_channels={"alpha": "alphadot"})


def test_affine_entries_are_split_and_others_rejected():
    vals = {"a": 2.0, "b": 3.0}
    assert affine_coefficients(parse_expression("1 + a"), "a", vals, "A") == (1.0, 1.0)
    assert affine_coefficients(parse_expression("(a - 1)/4 * b"), "a", vals, "A") == \
        pytest.approx((-0.75, 0.75))
    with pytest.raises(ModelError, match=r"entry A\[x, x\] = 'a\*\*2' is not affine in 'a'"):
        affine_coefficients(parse_expression("a**2"), "a", vals, "A[x, x]")
    with pytest.raises(ModelError, match="not affine"):
        affine_coefficients(parse_expression("1/a"), "a", vals, "A")


def _model(entry, **extra):
    return LinearModel(states=["x"], inputs=["u"], outputs=["x"], A=[[entry]], B=[["b"]],
                       C=[[1]], parameters={"a": -1.0, "b": 2.0, **extra})


def _data(a=-1.5, b=2.0, n=2001, dt=0.01):
    from aerosid.data import FlightData

    t = np.arange(n) * dt
    u = np.sin(1.3 * t) + 0.5 * np.sin(3.1 * t)
    x = np.zeros(n)
    for k in range(n - 1):      # fine Euler steps of xdot = a x + b u; exact enough for 1e-3
        x[k + 1] = x[k] + dt * (a * x[k] + b * u[k])
    xdot = a * x + b * u
    return FlightData.from_arrays(t, {"x": x, "u": u, "xdot": xdot})


def test_expression_entries_scaled_and_fixed_parts_subtracted():
    d = _data(a=-1.5)
    res = startup_values(_model("2*a + 1"), d, derivative_channels={"x": "xdot"},
                         derivatives=None, smooth_regressors=False)
    assert res.values["a"] == pytest.approx(-1.25, rel=1e-9)     # 2a + 1 = -1.5
    assert res.values["b"] == pytest.approx(2.0, rel=1e-9)
    fixed = startup_values(_model("a + c", c=0.5), d, derivative_channels={"x": "xdot"},
                           derivatives=None, fixed=["b", "c"], smooth_regressors=False)
    assert fixed.values == {"a": pytest.approx(-2.0, rel=1e-9)}
    assert fixed.parameters["b"] == 2.0 and fixed.parameters["c"] == 0.5


def test_entries_with_two_free_parameters_or_nonaffine_are_named():
    d = _data()
    kw = dict(derivative_channels={"x": "xdot"}, derivatives=None)
    with pytest.raises(ModelError, match=r"A\[x, x\] = 'a \* c' uses several free"):
        startup_values(_model("a * c", c=1.0), d, **kw)
    with pytest.raises(ModelError, match=r"A\[x, x\] = 'exp\(a\)' is not affine"):
        startup_values(_model("exp(a)"), d, **kw)
    callable_model = _model(lambda p: p["a"])
    with pytest.raises(ModelError, match="callable"):
        startup_values(callable_model, d, **kw)


def test_shared_parameter_estimated_once_and_output_rows():
    d = _data(a=-1.5, b=2.0)
    d = d.with_channels({"y": 3.0 * d["x"] + 2.0 * d["u"] + 0.2})
    model = LinearModel(states=["x"], inputs=["u"], outputs=["x", "y"], A=[["a"]], B=[["b"]],
                        C=[[1], ["k"]], D=[[0], ["b"]], output_bias=[0, "y0"],
                        parameters={"a": -1.0, "b": 1.0, "k": 1.0, "y0": 0.0})
    kw = dict(derivative_channels={"x": "xdot"}, derivatives=None, smooth_regressors=False)
    states_only = startup_values(model, d, **kw)
    assert states_only.not_estimated == ("k", "y0")
    res = startup_values(model, d, output_rows=True, **kw)
    assert list(res.rows) == ["d(x)/dt", "y(y)"]
    assert res.rows["y(y)"].names == ("k", "y0")        # b: known from the state row
    assert res.values == pytest.approx({"a": -1.5, "b": 2.0, "k": 3.0, "y0": 0.2}, rel=1e-9)
    assert "y(y)" in res.summary() and res.to_dict()["values"] == dict(res.values)
    assert set(res.std) == {"a", "b", "k", "y0"}


def test_option_errors():
    prob = short_period_problem(0)
    with pytest.raises(OptionError, match="derivatives=None"):
        startup_values(prob.model, prob.data, derivatives=None)
    with pytest.raises(OptionError, match="smooth_regressors=True needs"):
        startup_values(prob.model, prob.data, derivatives="fourier", smooth_regressors=True)
    with pytest.raises(OptionError, match="unknown"):
        startup_values(prob.model, prob.data, fixed=["nope"])
    with pytest.raises(EstimationError, match="no channel 'qq'"):
        startup_values(prob.model, prob.data, states={"q": "qq"})
    with pytest.raises(EstimationError, match="LinearModel"):
        from aerosid.models.library import hfb320_longitudinal

        startup_values(hfb320_longitudinal(), prob.data)
