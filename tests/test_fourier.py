"""Finite Fourier transforms: closed-form integrals, chirp-z vs direct sum, recursion."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.errors import OptionError, TimeVectorError
from aerosid.preprocess.fourier import RecursiveFourier, endpoint_detrend, fourier_transform


def damped_cosine_transform(a, b, T, f):
    """Exact integral of exp(-a t) cos(b t) exp(-i 2 pi f t) over [0, T]."""
    w = 2 * np.pi * np.asarray(f)
    s1, s2 = a + 1j * (w - b), a + 1j * (w + b)
    return 0.5 * ((1 - np.exp(-s1 * T)) / s1 + (1 - np.exp(-s2 * T)) / s2)


@pytest.fixture(scope="module")
def signal_case():
    t = np.linspace(0.0, 12.0, 601)                      # dt = 0.02 s
    x = np.exp(-0.4 * t) * np.cos(2.5 * t)
    return t, x


@pytest.mark.parametrize("f", [np.arange(0.05, 3.0, 0.05),           # even: chirp-z
                               np.array([0.0, 0.13, 0.61, 1.7, 4.9])])  # uneven: direct
def test_cubic_quadrature_matches_closed_form(signal_case, f):
    t, x = signal_case
    exact = damped_cosine_transform(0.4, 2.5, t[-1], f)
    cubic = fourier_transform(t, x, f)
    euler = fourier_transform(t, x, f, method="sum")
    scale = np.abs(exact).max()
    assert np.abs(cubic - exact).max() < 1e-7 * scale
    # the Euler sum keeps the end-point error dt * x(0) / 2 (x(0) = 1 here)
    assert np.abs(euler - exact).max() > 1e-3 * scale


def test_small_and_large_theta_rules_agree():
    from aerosid.preprocess.fourier import _correction_closed, _correction_series

    th = np.array([0.08, 0.1, 0.12])
    for a, b in zip(_correction_series(th), _correction_closed(th), strict=True):
        assert np.abs(a - b).max() < 1e-9


def test_chirp_z_equals_direct_sum(signal_case):
    t, x = signal_case
    f = np.arange(0.1, 2.0, 0.02)
    even = fourier_transform(t, np.column_stack([x, x ** 2]), f)
    direct = np.column_stack([fourier_transform(t, np.column_stack([x, x ** 2]), [fk])[0]
                              for fk in f]).T
    assert np.abs(even - direct).max() < 1e-10


def test_recursive_transform_equals_euler_sum(signal_case):
    t, x = signal_case
    f = [0.2, 0.7, 1.3]
    rf = RecursiveFourier.start(f, t[1] - t[0], 1)
    for xk in x:
        rf = rf.update([xk])
    assert rf.n_samples == t.size
    ref = fourier_transform(t, x, f, method="sum")
    np.testing.assert_allclose(rf.transform[:, 0], ref, rtol=1e-10, atol=1e-12)


def test_endpoint_detrend_zeroes_the_ends():
    v = np.column_stack([np.linspace(2, 5, 11) + np.sin(np.arange(11)), np.full(11, 3.0)])
    z = endpoint_detrend(v)
    np.testing.assert_allclose(z[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(z[:, 1], 0.0)


def test_front_door_errors(signal_case):
    t, x = signal_case
    with pytest.raises(OptionError, match="Nyquist"):
        fourier_transform(t, x, [30.0])
    with pytest.raises(OptionError, match="method"):
        fourier_transform(t, x, [1.0], method="fft")
    with pytest.raises(TimeVectorError):
        fourier_transform(t[::-1], x, [1.0])
    with pytest.raises(OptionError, match="sample"):
        RecursiveFourier.start([1.0], 0.02, 2).update([1.0])
