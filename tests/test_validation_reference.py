"""Validation on the reference flight data: SIDPAC Twin Otter coloured-residual bounds, ATTAS
cross-validation (Elv1 -> Elv2), split record, prediction on synthetic maneuvers."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.errors import EstimationError
from aerosid.estimation import output_error
from aerosid.models import LinearModel
from aerosid.models.library import short_period
from aerosid.preprocess.smoothing import smooth_endpoints
from aerosid.testing import short_period_problem
from aerosid.validation import (
    corrected_bounds,
    format_metrics_table,
    metrics_table,
    predict,
    result_metrics,
    split_record,
)
from conftest import shared_file

# SIDPAC 2.0 oe_lon_demo (../shared/data/README.md): estimates, CR std, coloured-residual std
NAMES = ["Z_alpha", "Z_q", "Z_de", "Z_bias", "M_alpha", "M_q", "M_de", "M_bias", "az_bias"]
SIDPAC_EST = [-1.96926, 0.992688, -0.0936041, 4.19898e-3, -9.43611, -3.07551, -12.1453,
              -0.0343896, -0.967999]
SIDPAC_CRB = [8.857e-3, 3.387e-3, 6.633e-3, 9.683e-5, 3.789e-2, 1.978e-2, 4.215e-2, 4.285e-4,
              6.509e-4]
SIDPAC_COL = [4.896e-2, 1.476e-2, 2.957e-2, 3.565e-4, 0.1715, 6.835e-2, 0.1595, 1.242e-3,
              2.456e-3]


def twin_otter():
    """Model, data and x0 of SIDPAC's oe_lon_demo (rad, rad/s, g; V0 = mean fdata col 2)."""
    from scipy.io import loadmat

    m = loadmat(shared_file("sidpac/oe_lon_demo_data.mat"), squeeze_me=True)
    fd, t, dt, g = m["fdata"], m["t"], float(m["dt"]), float(m["g"])
    z = np.column_stack([np.deg2rad(fd[:, 3]), np.deg2rad(fd[:, 5]), fd[:, 12]])
    de = np.deg2rad(fd[:, 13])
    vtg = float(np.mean(fd[:, 1])) / g
    data = FlightData.from_arrays(t, {"de": de, "one": np.ones_like(t), "alpha": z[:, 0],
                                      "q": z[:, 1], "az": z[:, 2]})
    # equation-error start values as in oe_lon_demo.m, az bias -1 g
    zd = np.gradient(z[:, :2], dt, axis=0)
    p0 = np.linalg.lstsq(np.column_stack([z[:, :2], de, np.ones_like(t)]), zd, rcond=None)[0]
    start = dict(zip(NAMES, [*p0[:, 0], *p0[:, 1], -1.0], strict=True))
    model = LinearModel(
        states=["alpha", "q"], inputs=["de", "one"], outputs=["alpha", "q", "az"],
        A=[["Z_alpha", "Z_q"], ["M_alpha", "M_q"]], B=[["Z_de", "Z_bias"], ["M_de", "M_bias"]],
        C=[[1, 0], [0, 1], [f"{vtg!r} * Z_alpha", f"{vtg!r} * (Z_q - 1)"]],
        D=[[0, 0], [0, 0], [f"{vtg!r} * Z_de", "az_bias"]], parameters=start,
        name="twin_otter_longitudinal")
    x0 = smooth_endpoints(z[:, :2], dt, 2.0)[0].tolist()  # SIDPAC xsmep(z, 2 Hz, dt)
    return model, data, x0


@pytest.fixture(scope="module")
def otter():
    model, data, x0 = twin_otter()
    # SIDPAC integrates with 2nd-order Runge-Kutta (lsims.m): so does aerosid here
    result = output_error(model, data, x0=x0, max_iter=100, tol_cost=1e-10, progress=False,
                          integrator="rk2")
    bounds = {s: corrected_bounds(result, model, data, x0=x0, lag_symmetry=s, integrator="rk2")
              for s in ("sidpac", "transpose")}
    return result, bounds


def test_twin_otter_estimates_and_cr_bounds(otter):
    result, bounds = otter
    assert result.converged
    est = np.array([result.values[n] for n in NAMES])
    # with SIDPAC's RK2 the estimates agree within 0.18 σ (Z_alpha), relative 0.57 % (Z_bias);
    # with aerosid's RK4 they differ by up to 0.76 σ (M_q), relative 2.1 % (Z_de)
    assert np.all(np.abs(est - SIDPAC_EST) < 0.2 * np.array(SIDPAC_CRB))
    np.testing.assert_allclose(est, SIDPAC_EST, rtol=0.006)
    b = bounds["sidpac"]
    assert b.names == tuple(NAMES)
    np.testing.assert_allclose(b.std, SIDPAC_CRB, rtol=0.01)


def test_twin_otter_colored_residual_bounds(otter):
    _, bounds = otter
    # with SIDPAC's lag convention (m_colores.m) the corrected std agree within 1 %
    np.testing.assert_allclose(bounds["sidpac"].std_corrected, SIDPAC_COL, rtol=0.01)
    # the exact expression (R_vv(-k) = R_vv(k)ᵀ for the cross-correlations of α, q, az)
    # differs from SIDPAC by up to 23 % (M_bias); the correction factor is 2.2–5.2 either way
    exact = bounds["transpose"].std_corrected / np.array(SIDPAC_COL)
    assert np.all(np.abs(exact - 1) < 0.25)
    assert np.max(np.abs(exact - 1)) > 0.1
    assert np.all(bounds["transpose"].factor > 2.0)


def test_corrected_bounds_needs_the_estimation_settings(otter):
    result, _ = otter
    model, data, x0 = twin_otter()
    with pytest.raises(EstimationError, match="same settings"):
        corrected_bounds(result, model, data, x0=x0, fixed=["Z_q"])
    with pytest.raises(EstimationError, match="unknown settings"):
        corrected_bounds(result, model, data, optimizer="x")


@pytest.fixture(scope="module")
def attas():
    from aerosid.io import read

    e1 = read(shared_file("fvsysid/fAttasElv1.mat"), preset="fvsysid-attas")
    e2 = read(shared_file("fvsysid/fAttasElv2.mat"), preset="fvsysid-attas")
    model = short_period()
    ident = output_error(model, e1, progress=False)
    return model, e1, e2, ident, predict(ident, e2, model=model)


def test_attas_cross_validation_elv1_to_elv2(attas):
    model, _, _, ident, pred = attas
    assert ident.converged and pred.converged
    assert pred.method == "prediction"
    assert set(pred.options["reestimated"]) == {"Z0", "M0", "x0_alpha", "x0_q"}
    for n in ("Z_alpha", "Z_q", "Z_de", "M_alpha", "M_q", "M_de"):
        assert pred.values[n] == ident.values[n]  # derivatives frozen
    table = metrics_table({"identification": ident, "validation": pred})
    # measured: fit % alpha 93.5 / 93.8, q 94.7 / 93.6 (identification / validation)
    for o in ("alpha", "q"):
        assert table[o]["identification"]["fit_percent"] > 92.0
        assert table[o]["validation"]["fit_percent"] > 92.0
        assert table[o]["validation"]["tic"] < 0.05
    text = format_metrics_table(table)
    assert text.splitlines()[0].startswith("| output | fit % identification")
    frozen = predict(ident, attas[2], model=model, reestimate=())
    assert frozen.free_names == ()
    assert result_metrics(frozen)["alpha"]["fit_percent"] < table["alpha"]["validation"][
        "fit_percent"]


def test_predict_recovers_biases_on_synthetic_maneuvers():
    prob = short_period_problem(3, n_maneuvers=2, biases=[(0.0, 0.0), (0.01, -0.05)])
    model = prob.model
    ident = output_error(model, prob.data[0], parameters=prob.start, progress=False)
    pred = predict(ident, prob.data[1], model=model)
    std = dict(zip(pred.free_names, np.sqrt(np.diag(pred.covariance)), strict=True))
    for n, truth in (("Z0", 0.01), ("M0", -0.05)):
        assert abs(pred.values[n] - truth) < 4 * std[n] + 0.1 * abs(truth)
    metrics = result_metrics(pred)
    # what is left is the measurement noise (std 0.002 rad, 0.004 rad/s), unbiased
    assert metrics["alpha"]["rms"] == pytest.approx(0.002, rel=0.15)
    assert metrics["q"]["rms"] == pytest.approx(0.004, rel=0.15)
    assert abs(metrics["q"]["bias"]) < 1e-12
    with pytest.raises(EstimationError, match="reestimate"):
        predict(ident, prob.data[1], model=model, reestimate=("derivatives",))
    with pytest.raises(EstimationError, match="biases"):
        predict(ident, prob.data[1], model=model, biases=["nope"])


def test_split_record_predicts_the_second_half():
    prob = short_period_problem(4, duration=8.0)  # 3-2-1-1 from 1.0 to 3.8 s
    model = prob.model
    s = split_record(model, prob.data[0], split_time=2.6, parameters=prob.start,
                     fixed=["Z0", "M0"], progress=False)
    assert s.identification.converged
    fit = s.prediction.maneuvers[0]
    assert fit.time[0] >= 2.6 and fit.time[-1] == pytest.approx(8.0)
    assert s.identification.maneuvers[0].time[-1] <= 2.6
    table = s.metrics()  # measured: fit % q 91.6 (identification) / 87.3 (prediction)
    assert table["q"]["identification"]["fit_percent"] > 85
    assert table["q"]["prediction"]["fit_percent"] > 80
    assert table["alpha"]["prediction"]["r_squared"] > 0.85
    with pytest.raises(EstimationError, match="split_time"):
        split_record(model, prob.data[0], split_time=99.0)


def test_fixed_prediction_takes_the_estimates_compiled_moments_pass():
    """A prediction with nothing re-estimated on a maneuver of the identification record's
    length simulates through the moments pass the estimate compiled (no plain simulation
    kernel compiled for it), the outputs of the plain simulation to rounding; a maneuver of
    another length through the plain simulation."""
    from aerosid.models.simulate import Layout, get_simulator, simulate_outputs

    prob = short_period_problem(4, n_maneuvers=2)
    model = short_period()                       # its own simulator: nothing compiled yet
    ident = output_error(model, prob.data[0], parameters=prob.start, progress=False,
                         x0=[0.0, 0.0])
    sim = get_simulator(model, Layout(model.parameter_names, model.states, model.outputs))
    plain = sim.outputs._plain.jit._cache_size()
    frozen = predict(ident, prob.data[1], model=model, reestimate=(), x0=[0.0, 0.0])
    assert sim.outputs._plain.jit._cache_size() == plain
    d = prob.data[1]
    system = {n: ident.values[n] for n in model.parameter_names}
    want = simulate_outputs(model, d.time, d["de"][:, None], parameters=system,
                            x0=[0.0, 0.0])
    got = frozen.maneuvers[0].simulated
    assert np.all(np.abs(got - want) <= 1e-13 * np.max(np.abs(want), axis=0))
    plain = sim.outputs._plain.jit._cache_size()
    shorter = predict(ident, d.slice(0.0, 8.0), model=model, reestimate=(), x0=[0.0, 0.0])
    assert sim.outputs._plain.jit._cache_size() == plain + 1
    n = shorter.maneuvers[0].time.size
    assert np.all(np.abs(shorter.maneuvers[0].simulated - want[:n])
                  <= 1e-13 * np.max(np.abs(want), axis=0))
