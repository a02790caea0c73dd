"""Collinearity diagnostics (VIF, condition number, correlation) and clipping."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.data import FlightData
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.collinearity import (
    clip,
    coefficient_psd,
    collinearity_diagnostics,
    condition_number,
    regressor_correlation,
    running_mean,
    variance_inflation_factors,
)
from aerosid.estimation.regression import least_squares


def collinear_set(n=500, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=n)
    b = 0.95 * a + 0.3 * rng.normal(size=n)
    c = rng.normal(size=n)
    return np.column_stack([a, b, c, np.ones(n)])


@pytest.mark.parametrize(("n", "size"), [(1800, 36), (1800, 37), (100, 3), (50, 60), (7, 4)])
def test_running_mean_is_ndimage_uniform_filter1d_to_the_bit(n, size):
    from scipy import ndimage

    v = np.random.default_rng(size).normal(size=(n, 3)).cumsum(axis=0) + 3.0
    for x in (v, v * v):
        np.testing.assert_array_equal(
            running_mean(x, size), ndimage.uniform_filter1d(x, size, axis=0, mode="nearest"))


def test_vif_equals_one_over_one_minus_r2():
    X = collinear_set()
    vif = variance_inflation_factors(X)
    assert vif.shape == (3,)                          # the constant column is ignored
    for j in range(3):
        others = [k for k in range(4) if k != j]
        r2 = least_squares(X[:, others], X[:, j], colored=False).r2
        assert vif[j] == pytest.approx(1 / (1 - r2), rel=1e-10)


def test_correlation_and_condition_number():
    X = collinear_set()
    c = regressor_correlation(X)
    np.testing.assert_allclose(c, np.corrcoef(X[:, :3].T), atol=1e-12)
    s = np.linalg.svd((X[:, :3] - X[:, :3].mean(0)) / np.linalg.norm(
        X[:, :3] - X[:, :3].mean(0), axis=0), compute_uv=False)
    assert condition_number(X) == pytest.approx(s[0] / s[-1], rel=1e-12)
    d = collinearity_diagnostics(X, ["a", "b", "c", "const"])
    assert d.names == ("a", "b", "c")
    assert [(p[0], p[1]) for p in d.high_pairs] == [("a", "b")]
    assert "VIF" in d.summary() and d.to_dict()["names"] == ["a", "b", "c"]
    assert condition_number(np.column_stack([np.arange(9.0), np.ones(9)])) == 1.0
    with pytest.raises(EstimationError):
        regressor_correlation(np.ones(5))


def bursts(n=3000, dt=0.02, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    x = 0.01 * rng.normal(size=n)
    for t0 in (10.0, 40.0):
        sel = (t >= t0) & (t < t0 + 5.0)
        x[sel] += np.sin(2 * np.pi * 1.0 * t[sel])
    return FlightData.from_arrays(t, {"x": x, "y": 2 * x})


def test_clip_by_threshold_and_by_windows():
    d = bursts()
    res = clip(d, channels=["x"], threshold=1.0, window=2.0)
    assert len(res.segments) == 2
    for (a, b), t0 in zip(res.windows, (10.0, 40.0), strict=True):
        assert a == pytest.approx(t0, abs=1.2) and b == pytest.approx(t0 + 5.0, abs=1.2)
    assert res.power_gain["x"] == pytest.approx(
        np.var(d["x"][res.mask]) / np.var(d["x"]), rel=1e-12)
    assert res.power_gain["x"] > 3.0
    assert res.fraction == pytest.approx(res.mask.mean())
    user = clip(d, windows=[(10.0, 15.0), (40.0, 45.0)], gain_channels=["y"])
    assert [s.n_samples for s in user.segments] == [251, 251]
    assert set(user.power_gain) == {"y"} and "segment" in user.summary()
    with pytest.raises(OptionError):
        clip(d)
    with pytest.raises(OptionError):
        clip(d, windows=[(5.0, 1.0)])
    with pytest.raises(EstimationError, match="no data portion"):
        clip(d, channels=["x"], threshold=1e6)


def test_psd_shows_the_power_gain():
    d = bursts()
    f, p_all = coefficient_psd(d.time, d["x"], segment_s=2.0)
    seg = clip(d, channels=["x"]).segments[0]
    f2, p_seg = coefficient_psd(seg.time, seg["x"], segment_s=2.0)
    np.testing.assert_array_equal(f, f2)
    k = np.argmin(np.abs(f - 1.0))
    assert p_seg[k] > 3 * p_all[k]                          # the 1 Hz mode stands out
    # integrated PSD = variance: the spectral gain is the power gain
    assert np.trapezoid(p_all, f) == pytest.approx(np.var(d["x"]), rel=0.15)
    with pytest.raises(EstimationError, match="uniform"):
        both = clip(d, channels=["x"])
        t = np.concatenate([s.time for s in both.segments])
        coefficient_psd(t, np.concatenate([s["x"] for s in both.segments]))


@pytest.mark.parametrize(("n", "segment_s", "m"), [(7501, 18.74, 3), (441, 1.1, 1), (100, 0.66, 0)])
def test_psd_is_scipy_welch(n, segment_s, m):
    """The numpy Welch estimate is scipy.signal.welch's (Hann, half overlap, density)."""
    from scipy.signal import welch

    t = 0.02 * np.arange(n)
    v = 3.0 + np.random.default_rng(n).standard_normal((n, m) if m else n)
    f, p = coefficient_psd(t, v, segment_s=segment_s)
    f_ref, p_ref = welch(v, fs=50.0, nperseg=int(round(segment_s / 0.02)), axis=0,
                         detrend="constant")
    np.testing.assert_array_equal(f, f_ref)
    np.testing.assert_allclose(p, p_ref, rtol=1e-13, atol=1e-15 * np.max(p_ref))
