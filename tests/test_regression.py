"""Least squares: SIDPAC example 5.1 (Twin Otter), closed forms, coloured residuals, TLS."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io as sio
from scipy import signal

from aerosid.data import FlightData
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.regression import (
    RegressionResult,
    colored_residual_covariance,
    least_squares,
    least_squares_data,
)
from conftest import shared_file

DTR = np.pi / 180.0

# SIDPAC 2.0 example 5.1 under Octave (../shared/data/README.md): estimates, conventional
# std, std corrected for coloured residuals, R^2 [%]; constant last.
TWIN_OTTER_REF = {
    "Cn": (["beta", "phat", "rhat", "da", "dr"],
           [0.0854368, -0.0515108, -0.197585, 0.00233649, -0.130535, 4.59883e-4],
           [3.576e-4, 1.435e-3, 1.302e-3, 4.998e-4, 5.974e-4, 7.421e-6],
           [1.161e-3, 4.008e-3, 3.665e-3, 1.267e-3, 1.881e-3, 2.712e-5], 99.622),
    "CY": (["beta", "rhat", "dr"],
           [-0.845134, 0.963112, 0.34262, -5.14596e-3],
           [2.692e-3, 1.673e-2, 7.941e-3, 1.002e-4],
           [7.411e-3, 5.534e-2, 2.895e-2, 1.764e-4], 99.073),
    "Cl": (["beta", "phat", "rhat", "da", "dr"],
           [-0.105131, -0.528347, 0.192587, -0.211685, 0.0299433, -2.07957e-4],
           [1.324e-3, 5.313e-3, 4.820e-3, 1.851e-3, 2.212e-3, 2.748e-5],
           [2.544e-3, 9.933e-3, 8.332e-3, 3.388e-3, 3.858e-3, 3.265e-5], 95.511),
}


def twin_otter() -> FlightData:
    """Twin Otter flight 017 as FlightData: regressors in rad / nondimensional rates."""
    m = sio.loadmat(shared_file("sidpac/totter_f1_017_data.mat"), squeeze_me=True,
                    struct_as_record=False)
    f = m["fdata"]
    col = lambda k: f[:, k - 1]  # README columns are 1-based
    return FlightData.from_arrays(m["t"], {
        "beta": col(3) * DTR, "phat": col(71), "rhat": col(73), "da": col(15) * DTR,
        "dr": col(16) * DTR, "CY": col(62), "Cl": col(64), "Cn": col(66)})


def sig_close(actual, expected, digits=4):
    """Agreement to ``digits`` significant digits (half a unit in the last one)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    np.testing.assert_allclose(actual, expected, rtol=0.5 * 10.0 ** (1 - digits), atol=0)


@pytest.mark.parametrize("coef", sorted(TWIN_OTTER_REF))
def test_twin_otter_example_5_1(coef):
    terms, est, std, std_c, r2 = TWIN_OTTER_REF[coef]
    res = least_squares_data(twin_otter(), coef, terms)
    assert res.names == (*terms, "const")
    sig_close(res.estimates, est, 5)
    sig_close(res.std, std)
    sig_close(res.std_colored, std_c)
    assert round(100 * res.r2, 3) == pytest.approx(r2, abs=1e-9)


def test_closed_form_exact_and_statistics():
    rng = np.random.default_rng(3)
    n = 300
    x = rng.normal(size=(n, 2))
    X = np.column_stack([x, np.ones(n)])
    z = X @ [1.5, -0.7, 0.3] + 0.1 * rng.normal(size=n)
    res = least_squares(X, z, ["a", "b", "const"])
    theta = np.linalg.solve(X.T @ X, X.T @ z)
    np.testing.assert_allclose(res.estimates, theta, rtol=1e-12)
    v = z - X @ theta
    s2 = v @ v / (n - 3)
    np.testing.assert_allclose(res.covariance, s2 * np.linalg.inv(X.T @ X), rtol=1e-10)
    sst = np.sum((z - z.mean()) ** 2)
    assert res.r2 == pytest.approx(1 - v @ v / sst, rel=1e-12)
    assert res.r2_adjusted == pytest.approx(1 - (1 - res.r2) * (n - 1) / (n - 3), rel=1e-12)
    assert res.fit_error == pytest.approx(np.sqrt(s2), rel=1e-12)
    np.testing.assert_allclose(res.f_partial, res.t_values ** 2, rtol=1e-12)
    assert res.pse == pytest.approx(v @ v / n + (sst / n) * 3 / n, rel=1e-12)
    assert res.f_total == pytest.approx(((sst - v @ v) / 2) / s2, rel=1e-10)
    # confidence interval: Student t on the coloured std
    from scipy import stats

    half = stats.t.ppf(0.975, n - 3) * res.std_colored
    np.testing.assert_allclose(res.ci_upper - res.estimates, half, rtol=1e-12)


def test_colored_covariance_equals_dense_toeplitz_sum():
    rng = np.random.default_rng(4)
    n = 257
    X = np.column_stack([rng.normal(size=n), np.sin(np.arange(n) / 9), np.ones(n)])
    v = signal.lfilter([1.0], [1.0, -0.8], rng.normal(size=n))
    xtx_inv = np.linalg.inv(X.T @ X)
    from scipy.linalg import toeplitz

    r = np.array([v[: n - k] @ v[k:] for k in range(n)]) / n
    dense = xtx_inv @ X.T @ toeplitz(r) @ X @ xtx_inv
    np.testing.assert_allclose(colored_residual_covariance(X, v, xtx_inv), dense, rtol=1e-10,
                               atol=1e-18)
    # two segments: block-diagonal Toeplitz
    a = 100
    r1 = np.array([v[:a][: a - k] @ v[:a][k:] for k in range(a)]) / a
    r2 = np.array([v[a:][: n - a - k] @ v[a:][k:] for k in range(n - a)]) / (n - a)
    from scipy.linalg import block_diag

    dense2 = xtx_inv @ X.T @ block_diag(toeplitz(r1), toeplitz(r2)) @ X @ xtx_inv
    np.testing.assert_allclose(colored_residual_covariance(X, v, xtx_inv, [a, n - a]), dense2,
                               rtol=1e-10, atol=1e-18)


def test_monte_carlo_std_white_and_colored():
    """Reported std matches the spread of the estimates; coloured std when residuals are AR(1)."""
    rng = np.random.default_rng(5)
    n, reps = 1000, 300
    u = signal.lfilter([0.2], [1.0, -0.8], rng.normal(size=(n, 2)), axis=0)  # broadband
    X = np.column_stack([u, np.ones(n)])
    est_w, est_c, std_w, std_c, std_cc = [], [], [], [], []
    for _ in range(reps):
        e = rng.normal(size=n)
        rw = least_squares(X, X @ [1, 2, 3] + 0.1 * e, colored=False)
        ec = signal.lfilter([1.0], [1.0, -0.8], e) * 0.1
        rc = least_squares(X, X @ [1, 2, 3] + ec)
        est_w.append(rw.estimates)
        est_c.append(rc.estimates)
        std_w.append(rw.std)
        std_c.append(rc.std)
        std_cc.append(rc.std_colored)
    mc_w = np.std(est_w, axis=0)
    mc_c = np.std(est_c, axis=0)
    np.testing.assert_allclose(np.mean(std_w, axis=0), mc_w, rtol=0.15)
    # conventional std is far too small for coloured residuals; the corrected one is not
    assert np.all(np.mean(std_c, axis=0) < 0.5 * mc_c)
    # (the method is optimistic for the constant, whose regressor has all its power at zero
    # frequency, where the fit has removed the residual power; so it is for pure sinusoids)
    # (compare variances: the estimate rests on periodogram ordinates, so its square root is
    # biased low by Jensen's inequality even where the variance is right)
    np.testing.assert_allclose(np.sqrt(np.mean(np.square(std_cc), axis=0))[:2], mc_c[:2], rtol=0.2)


def test_tls_removes_errors_in_variables_bias():
    rng = np.random.default_rng(6)
    n = 4000
    x0 = rng.normal(size=n)
    x = x0 + 0.3 * rng.normal(size=n)          # regressor measured with error
    z = 2.0 * x0 + 1.0 + 0.3 * rng.normal(size=n)
    X = np.column_stack([x, np.ones(n)])
    ols = least_squares(X, z, ["x", "const"])
    tls = least_squares(X, z, ["x", "const"], method="tls")
    assert abs(ols["x"] - 2.0) > 10 * ols.std[0]          # attenuated by 1/(1 + 0.09)
    assert abs(tls["x"] - 2.0) < 3 * tls.std[0]
    assert abs(tls["const"] - 1.0) < 3 * tls.std[1]
    # equal error variances can be declared instead of assumed
    tls2 = least_squares(X, z, ["x", "const"], method="tls", error_scale=[0.3, 1.0, 0.3])
    np.testing.assert_allclose(tls2.estimates, tls.estimates, rtol=1e-10)


def test_data_partitioning_matches_stacked_arrays():
    d = twin_otter()
    a, b = d.slice(0.0, 8.0), d.slice(8.02, None)
    res = least_squares_data([a, b], "Cn", ["beta", "rhat", "dr"])
    X = np.column_stack([d.matrix(["beta", "rhat", "dr"]), np.ones(d.n_samples)])
    ref = least_squares(X, d["Cn"], segments=[a.n_samples, b.n_samples])
    np.testing.assert_allclose(res.estimates, ref.estimates, rtol=1e-12)
    np.testing.assert_allclose(res.std_colored, ref.std_colored, rtol=1e-12)
    assert res.segments == (a.n_samples, b.n_samples)
    whole = least_squares(X, d["Cn"])
    assert not np.allclose(whole.std_colored, res.std_colored)


def test_result_round_trip_and_summary():
    rng = np.random.default_rng(7)
    X = np.column_stack([rng.normal(size=50), np.ones(50)])
    res = least_squares(X, X @ [1.0, 2.0] + rng.normal(size=50), ["x", "const"], output="CL")
    back = RegressionResult.from_json(res.to_json())
    np.testing.assert_array_equal(back.estimates, res.estimates)
    np.testing.assert_array_equal(back.residuals, res.residuals)
    assert back.summary() == res.summary()
    text = res.summary()
    assert "std %" in text and "const" in text and "R^2" in text
    assert "fitted" not in res.to_dict(include_series=False)
    with pytest.raises(AttributeError):
        res.r2 = 0.0  # frozen
    assert not res.estimates.flags.writeable


def test_front_door_errors():
    X = np.ones((10, 2))
    with pytest.raises(EstimationError, match="linearly dependent"):
        least_squares(np.column_stack([np.arange(10.0), np.ones(10), np.ones(10)]),
                      np.arange(10.0), ["a", "b", "c"])
    with pytest.raises(EstimationError, match="z must be 1-D"):
        least_squares(X, np.ones(9))
    with pytest.raises(EstimationError, match="names"):
        least_squares(X, np.ones(10), ["a"])
    with pytest.raises(OptionError, match="method"):
        least_squares(X, np.ones(10), method="ridge")
    with pytest.raises(OptionError, match="segments"):
        least_squares(np.column_stack([np.arange(10.0), np.ones(10)]), np.arange(10.0),
                      segments=[3, 3])
    with pytest.raises(EstimationError, match="non-finite"):
        least_squares(np.column_stack([np.r_[np.nan, np.arange(9.0)], np.ones(10)]),
                      np.arange(10.0), ["alpha", "const"])
    with pytest.raises(EstimationError, match="no output channel"):
        least_squares_data(FlightData.from_arrays(np.arange(5.0), {"a": np.arange(5.0)}),
                           "Cm", ["a"])


def _errors_in_variables(seed, n=3000, sigma=0.2):
    """Two outputs of the same two regressors, every column measured with error sigma."""
    rng = np.random.default_rng(seed)
    x0 = rng.normal(size=(n, 2))
    theta = np.array([[2.0, -1.0], [0.5, 1.5], [1.0, 0.2]])      # rows x1, x2, const
    Z0 = np.column_stack([x0, np.ones(n)]) @ theta
    X = np.column_stack([x0 + sigma * rng.normal(size=(n, 2)), np.ones(n)])
    return X, Z0 + sigma * rng.normal(size=Z0.shape), theta


@pytest.mark.parametrize("seed", [1, 2])
def test_multivariate_tls_one_svd_recovers_the_truth(seed):
    from aerosid.estimation.regression import total_least_squares

    X, Z, theta = _errors_in_variables(seed)
    res = total_least_squares(X, Z, ["x1", "x2", "const"], ["CL", "Cm"])
    assert [r.output for r in res] == ["CL", "Cm"]
    for j, r in enumerate(res):
        assert np.all(np.abs(r.estimates - theta[:, j]) < 3 * r.std)
        # FVSysID's definition (OLS formula at the TLS estimate) is smaller here
        fv = total_least_squares(X, Z, ["x1", "x2", "const"], ["CL", "Cm"],
                                 tls_std="fvsysid")[j]
        np.testing.assert_array_equal(fv.estimates, r.estimates)
        v = Z[:, j] - X @ r.estimates
        np.testing.assert_allclose(
            fv.std, np.sqrt(np.diag(v @ v / (X.shape[0] - 3) * np.linalg.inv(X.T @ X))),
            rtol=1e-10)
        assert np.all(fv.std[:2] < r.std[:2])
    # one output: the multivariate form is the univariate TLS
    one = total_least_squares(X, Z[:, 0], ["x1", "x2", "const"], ["CL"])[0]
    uni = least_squares(X, Z[:, 0], ["x1", "x2", "const"], method="tls")
    np.testing.assert_allclose(one.estimates, uni.estimates, rtol=1e-12)
    np.testing.assert_allclose(one.std, uni.std, rtol=1e-12)
    # FVSysID treats the constant as noisy too (exact=[]): a different, consistent estimate
    allnoisy = total_least_squares(X, Z, ["x1", "x2", "const"], exact=[])
    assert not np.allclose(allnoisy[0].estimates, res[0].estimates)


def test_r2_definitions_press_and_prediction_interval():
    X, Z, _ = _errors_in_variables(3, n=400)
    z = Z[:, 0]
    tls = least_squares(X, z, method="tls")
    tls_e = least_squares(X, z, method="tls", r2="explained")
    fc = tls.fitted - z.mean()
    zc = z - z.mean()
    assert tls_e.r2 == pytest.approx(fc @ fc / (zc @ zc), rel=1e-12)
    assert tls_e.r2 != pytest.approx(tls.r2, rel=1e-6)
    ols = least_squares(X, z)
    ols_e = least_squares(X, z, r2="explained")
    assert ols_e.r2 == pytest.approx(ols.r2, rel=1e-12)     # equal for OLS with a constant
    # PRESS equals brute-force leave-one-out
    sub = least_squares(X[:40], z[:40])
    loo = [z[i] - X[i] @ np.linalg.lstsq(np.delete(X[:40], i, 0), np.delete(z[:40], i),
                                         rcond=None)[0] for i in range(40)]
    assert sub.press == pytest.approx(float(np.sum(np.square(loo))), rel=1e-10)
    # 95 % prediction intervals cover fresh measurements about 95 % of the time
    rng = np.random.default_rng(9)
    Xc = np.column_stack([rng.normal(size=(400, 2)), np.ones(400)])
    truth = Xc @ np.array([1.0, -2.0, 0.5])
    fit = least_squares(Xc, truth + 0.1 * rng.normal(size=400))
    lo, hi = fit.prediction_interval()
    fresh = truth + 0.1 * rng.normal(size=400)
    assert 0.92 < np.mean((fresh > lo) & (fresh < hi)) < 0.98
    assert RegressionResult.from_json(fit.to_json()).press == fit.press
    with pytest.raises(OptionError, match="tls_std"):
        least_squares(X, z, method="tls", tls_std="sidpac")
    with pytest.raises(OptionError, match="apply to method='tls' only"):
        least_squares(X, z, tls_std="fvsysid")
    with pytest.raises(OptionError, match="r2 must be"):
        least_squares(X, z, r2="adjusted")
