"""Validation metrics against hand-computed values; residual tests; coloured-residual bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from aerosid.errors import EstimationError
from aerosid.validation import (
    autocorrelation,
    bandwidth_factor,
    colored_residual_covariance,
    cross_correlation,
    fit_metrics,
    ljung_box,
    r_squared,
    residual_bias,
    residual_psd,
    residual_rms,
    theil_inequality,
    whiteness_band,
)

Z = np.array([1.0, 2.0, 3.0, 4.0])
Y = np.array([1.0, 2.0, 3.0, 5.0])  # e = z - y = [0, 0, 0, -1]


def test_fit_metrics_hand_computed():
    m = fit_metrics(Y, Z, ["q"])["q"]
    assert m["rms"] == pytest.approx(0.5)
    assert m["bias"] == pytest.approx(-0.25)
    assert m["r_squared"] == pytest.approx(1 - 1 / 5)  # Σ(z - z̄)² = 5
    assert m["fit_percent"] == pytest.approx(100 * (1 - 1 / math.sqrt(5)))
    assert m["tic"] == pytest.approx(0.5 / (math.sqrt(39 / 4) + math.sqrt(30 / 4)))
    assert r_squared(Y, Z)[0] == pytest.approx(0.8)
    assert residual_rms(Y, Z)[0] == pytest.approx(0.5)
    assert residual_bias(Y, Z)[0] == pytest.approx(-0.25)
    assert theil_inequality(Z, Z)[0] == 0.0


def test_fit_metrics_columns_and_errors():
    two = fit_metrics(np.column_stack([Y, Z]), np.column_stack([Z, Z]))
    assert list(two) == ["y1", "y2"]
    assert two["y2"]["fit_percent"] == pytest.approx(100.0)
    assert two["y2"]["r_squared"] == pytest.approx(1.0)
    with pytest.raises(EstimationError, match="same shape"):
        fit_metrics(Y, Z[:3])
    with pytest.raises(EstimationError, match="NaN"):
        fit_metrics([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(EstimationError, match="names"):
        fit_metrics(Y, Z, ["a", "b"])


def test_autocorrelation_and_ljung_box_hand_computed():
    e = np.array([1.0, -1.0, 1.0, -1.0])
    rho = autocorrelation(e, 2)
    np.testing.assert_allclose(rho, [1.0, -0.75, 0.5])
    lb = ljung_box(e, 2)
    q = 4 * 6 * (0.75**2 / 3 + 0.5**2 / 2)  # N (N + 2) Σ ρ_k² / (N - k)
    assert lb.statistic == pytest.approx(q)
    assert lb.dof == 2
    assert lb.pvalue == pytest.approx(math.exp(-q / 2))  # χ²₂ survival function
    assert whiteness_band(100) == pytest.approx(1.959964 / 10, rel=1e-6)


def test_ljung_box_white_vs_ar1():
    rng = np.random.default_rng(3)
    w = rng.standard_normal((3000, 2))
    ar = lfilter([1.0], [1.0, -0.8], w, axis=0)
    white, colored = ljung_box(w, 10), ljung_box(ar, 10)
    assert all(r.white for r in white)
    assert not any(r.white for r in colored)
    assert colored[0].pvalue < 1e-10
    with pytest.raises(EstimationError, match="max_lag"):
        autocorrelation(w, 5000)
    with pytest.raises(EstimationError, match="n_params"):
        ljung_box(w[:, 0], 5, n_params=5)


def test_residual_psd_parseval():
    rng = np.random.default_rng(4)
    t = np.arange(4000) * 0.01
    e = rng.standard_normal(t.size) * 0.1
    sp = residual_psd(t, e)
    var = np.trapezoid(sp.density, sp.frequency)
    assert var == pytest.approx(0.01, rel=0.1)


def test_bandwidth_factor_eq_4_38():
    assert bandwidth_factor(2.5, 0.02) == pytest.approx(10.0)
    assert bandwidth_factor(25.0, 0.02) == pytest.approx(1.0)  # cut-off at Nyquist
    with pytest.raises(EstimationError, match="cutoff_hz"):
        bandwidth_factor(0.0, 0.02)


def _brute_force(S, V, R, symmetry):
    """Σ_i Σ_j G_iᵀ R_vv(i−j) G_j by explicit double loop (small arrays only)."""
    n = V.shape[0]
    r = cross_correlation(V)
    W = np.linalg.inv(R)
    G = np.einsum("ij,njp->nip", W, S)
    M = np.einsum("nip,niq->pq", S, G)
    mid = np.zeros((S.shape[2], S.shape[2]))
    for i in range(n):
        for j in range(n):
            k = i - j
            Rk = r[k] if k >= 0 else (r[-k] if symmetry == "sidpac" else r[-k].T)
            mid += G[i].T @ Rk @ G[j]
    Minv = np.linalg.inv(M)
    return Minv @ mid @ Minv


@pytest.mark.parametrize("symmetry", ["transpose", "sidpac"])
def test_colored_covariance_matches_brute_force(symmetry):
    rng = np.random.default_rng(5)
    n, m, p = 40, 2, 3
    S = rng.standard_normal((n, m, p))
    V = lfilter([1.0], [1.0, -0.6], rng.standard_normal((n, m)), axis=0)
    V[:, 1] += 0.5 * np.roll(V[:, 0], 2)  # lagged cross-correlation
    R = np.diag(np.mean(V**2, axis=0))
    cov, conv = colored_residual_covariance([S], [V], R, lag_symmetry=symmetry)
    ref = _brute_force(S, V, R, symmetry)
    np.testing.assert_allclose(cov, 0.5 * (ref + ref.T), rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(conv, np.linalg.inv(np.einsum("nip,ij,njq->pq", S,
                                                             np.linalg.inv(R), S)), rtol=1e-9)


def test_colored_covariance_lag_zero_is_conventional():
    rng = np.random.default_rng(6)
    S = rng.standard_normal((200, 2, 2))
    V = rng.standard_normal((200, 2))
    R0 = V.T @ V / 200  # the lag-0 correlation used as the weight
    cov, conv = colored_residual_covariance([S], [V], R0, max_lag=0)
    np.testing.assert_allclose(cov, conv, rtol=1e-10)


def test_colored_covariance_ar1_known_answer():
    """Least squares θ x + AR(1) noise: the corrected variance recovers xᵀΣx / (xᵀx)²."""
    n, phi = 2000, 0.9
    t = np.arange(n) * 0.02
    x = np.sin(2 * np.pi * 0.3 * t) + 0.5 * np.cos(2 * np.pi * 0.11 * t)
    k = np.arange(n)
    sigma = phi ** np.abs(k[:, None] - k[None, :]) / (1 - phi**2)
    true = x @ sigma @ x / (x @ x) ** 2
    rng = np.random.default_rng(7)
    corrected, conventional = [], []
    for _ in range(20):
        z = 2.0 * x + lfilter([1.0], [1.0, -phi], rng.standard_normal(n))
        e = z - (x @ z) / (x @ x) * x
        c, c0 = colored_residual_covariance([x[:, None, None]], [e[:, None]],
                                            np.array([[np.mean(e**2)]]), max_lag=200)
        corrected.append(c[0, 0])
        conventional.append(c0[0, 0])
    assert np.mean(corrected) == pytest.approx(true, rel=0.25)
    assert np.mean(conventional) < true / 10  # the white-noise bound is far too optimistic


def test_colored_covariance_errors():
    with pytest.raises(EstimationError, match="lag_symmetry"):
        colored_residual_covariance([np.zeros((3, 1, 1))], [np.zeros((3, 1))], [[1.0]],
                                    lag_symmetry="x")
    with pytest.raises(EstimationError, match="maneuver 1"):
        colored_residual_covariance([np.zeros((3, 2, 1))], [np.zeros((3, 1))], [[1.0]])
