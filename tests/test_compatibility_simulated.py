"""Seeded simulation: known instrument errors are recovered within 3 Cramér–Rao bounds.

A six-degree-of-freedom kinematic trajectory is simulated from smooth true specific
forces and rates; the measurements get known biases and scale factors (measured =
true + error) and white noise on the outputs only (output error's assumption).
"""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.data import FlightData
from aerosid.estimation.compatibility import compatibility_check, corrected_data
from aerosid.models.kinematics import flight_path_reconstruction
from aerosid.models.simulate import simulate

T = np.arange(0.0, 20.0 + 1e-9, 0.02)
SENSOR_BIAS = {"ax": 0.12, "ay": -0.06, "az": 0.15, "p": 0.002, "q": -0.003, "r": 0.0015}
OUTPUT_ERRORS = {"alpha_scale": 0.05, "beta_scale": -0.04, "V_bias": 0.6}
NOISE = {"V": 0.2, "alpha": 0.002, "beta": 0.002, "phi": 0.001, "theta": 0.001, "psi": 0.001}
X0 = np.array([80.0, 2.0, 6.0, 0.05, 0.07, 0.3])


def _true_inputs(t):
    return {
        "ax": 0.6 * np.sin(0.31 * t) + 0.3 * np.sin(1.7 * t),
        "ay": 0.4 * np.sin(0.9 * t + 0.3),
        "az": -9.7 + 1.2 * np.sin(1.3 * t) + 0.5 * np.sin(2.9 * t),
        "p": 0.12 * np.sin(0.7 * t) + 0.05 * np.sin(2.3 * t),
        "q": 0.06 * np.sin(1.1 * t + 0.5) + 0.03 * np.sin(3.1 * t),
        "r": 0.04 * np.sin(0.5 * t) + 0.02 * np.sin(1.9 * t),
    }


@pytest.fixture(scope="module")
def truth():
    model = flight_path_reconstruction(longitudinal=False)
    u = _true_inputs(T)
    x, y = simulate(model, T, np.column_stack([u[n] for n in model.inputs]), x0=X0)
    return model, u, x, y


def _flight(truth, seed, sensor_bias, output_errors):
    model, u, x, _ = truth
    p = dict(model.parameters)
    p.update(output_errors)
    _, y = simulate(model, T, np.column_stack([u[n] for n in model.inputs]), x0=X0,
                    parameters=p)
    rng = np.random.default_rng(seed)
    ch = {n: u[n] + sensor_bias.get(n, 0.0) for n in model.inputs}
    for j, o in enumerate(model.outputs):
        ch[o] = y[:, j] + NOISE[o] * rng.standard_normal(T.size)
    ch["v"] = x[:, 1]
    return FlightData.from_arrays(T, ch, metadata={"source": f"simulated seed {seed}"})


@pytest.fixture(scope="module")
def full_check(truth):
    data = _flight(truth, 11, SENSOR_BIAS, OUTPUT_ERRORS)
    est = ("ax_bias", "ay_bias", "az_bias", "p_bias", "q_bias", "r_bias", *OUTPUT_ERRORS)
    return data, compatibility_check(data, longitudinal=False, estimate=est, x0="measured",
                                     progress=False)


def test_full_model_recovers_errors_within_3_sigma(full_check):
    _, res = full_check
    assert res.estimation.converged
    truth = {f"{k}_bias": v for k, v in SENSOR_BIAS.items()} | OUTPUT_ERRORS
    for name, value in truth.items():
        assert abs(res.errors[name] - value) < 3 * res.std[name], name
    # the reported bounds are tight enough to mean something
    assert res.std["q_bias"] < 1e-4 and res.std["alpha_scale"] < 5e-3


def test_full_model_fit_and_plausibility(full_check):
    _, res = full_check
    assert res.accepted
    # residuals are the measurement noise: the fit is as good as the sensors allow
    rms = np.sqrt(np.diag(res.estimation.R))
    np.testing.assert_allclose(rms, [NOISE[o] for o in res.estimation.outputs], rtol=0.1)
    assert min(res.r_squared.values()) > 0.95
    assert res.measured[0].shape == res.reconstructed[0].shape == (T.size, 6)


def test_corrected_data_removes_the_errors(full_check, truth):
    data, res = full_check
    _, u, x, y = truth
    clean = corrected_data(data, res)
    for n in ("ax", "az", "q"):
        err = np.abs(clean[n] - u[n]).max()
        assert err < 3 * res.std[f"{n}_bias"] + 1e-12, n
    # alpha without its scale factor: residual is the noise (plus a fraction of the bound)
    assert np.std(clean["alpha"] - y[:, 1]) < 1.2 * NOISE["alpha"]
    assert "compatibility corrections" in clean.metadata["preprocessing"][-1]


def test_longitudinal_variant_recovers_errors(truth):
    bias = {"ax": 0.12, "az": 0.15, "q": -0.003}
    errors = {"alpha_scale": 0.05, "theta_scale": 0.02}
    data = _flight(truth, 5, bias, errors)
    res = compatibility_check(data, longitudinal=True, x0="smoothed", progress=False)
    assert res.estimation.model == "flight_path_reconstruction_longitudinal"
    truth_ = {f"{k}_bias": v for k, v in bias.items()} | errors
    assert set(res.errors) == set(truth_)
    for name, value in truth_.items():
        assert abs(res.errors[name] - value) < 3 * res.std[name], name


def test_inconsistent_data_fail_the_plausibility_criterion(truth):
    """A gust-like disturbance on alpha that the kinematics cannot explain."""
    data = _flight(truth, 3, {}, {})
    rng = np.random.default_rng(3)
    gust = np.convolve(rng.standard_normal(T.size), np.ones(100) / 10.0, mode="same") * 0.02
    data = data.with_channels({"alpha": data["alpha"] + gust})
    res = compatibility_check(data, longitudinal=True, x0="measured", progress=False,
                              min_r_squared=0.95)
    assert res.r_squared["alpha"] < 0.95
    assert not res.accepted
    assert "REJECTED" in res.summary()


def test_front_door_errors(truth):
    from aerosid.errors import ChannelError, EstimationError

    data = _flight(truth, 1, {}, {})
    with pytest.raises(EstimationError, match="unknown instrument error"):
        compatibility_check(data, estimate=["bogus_bias"])
    with pytest.raises(EstimationError, match="unknown standard name"):
        compatibility_check(data, channels={"alfa": "alpha"})
    with pytest.raises(ChannelError, match="'theta'"):
        compatibility_check(data.select(["ax", "az", "p", "q", "r", "v", "phi", "V", "alpha"]))


def test_accelerometer_away_from_cg_with_differentiated_rates(truth):
    """Accelerometer 1.5 m ahead of and 0.3 m below the CG; pdot, qdot, rdot differentiated."""
    from aerosid.models.kinematics import sensor_acceleration

    model, u, x, _ = truth
    r_acc = (1.5, 0.0, 0.3)
    data = _flight(truth, 7, {"ax": 0.12, "az": 0.15, "q": -0.003}, {"alpha_scale": 0.05,
                                                                    "theta_scale": 0.02})
    omega = [u[n] for n in ("p", "q", "r")]
    wdot = [np.gradient(w, T, edge_order=2) for w in omega]
    extra = sensor_acceleration((0.0, 0.0, 0.0), omega, wdot, r_acc)
    data = data.with_channels({n: data[n] + extra[i] for i, n in enumerate(("ax", "ay", "az"))})
    res = compatibility_check(data, longitudinal=True, positions={"acc": r_acc}, progress=False)
    assert "qdot" in res.estimation.inputs
    truth_ = {"ax_bias": 0.12, "az_bias": 0.15, "q_bias": -0.003, "alpha_scale": 0.05,
              "theta_scale": 0.02}
    for name, value in truth_.items():
        assert abs(res.errors[name] - value) < 3 * res.std[name], name
    # ignoring the lever arm biases the accelerometer estimates
    naive = compatibility_check(data, longitudinal=True, progress=False)
    assert abs(naive.errors["az_bias"] - 0.15) > 3 * naive.std["az_bias"]


@pytest.mark.parametrize("integrator", ["rk4", "ab3"])
def test_time_shift_of_alpha_is_estimated(truth, integrator):
    data = _flight(truth, 9, {"ax": 0.12, "az": 0.15, "q": -0.003}, {})
    late = np.interp(T - 0.06, T, data["alpha"])           # vane signal 60 ms late
    data = data.with_channels({"alpha": late}).slice(0.2, None)
    res = compatibility_check(data, longitudinal=True, estimate=["ax_bias", "az_bias", "q_bias"],
                              output_delay={"alpha": 0.02}, integrator=integrator,
                              progress=False)
    assert res.estimation.options["integrator"] == integrator
    assert abs(res.estimation.values["delay_alpha"] - 0.06) < max(3 * res.std["delay_alpha"],
                                                                 2e-3)
