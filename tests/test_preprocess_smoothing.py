"""Global Fourier smoothing: SIDPAC reproduction on the Twin Otter, seeded truth tests."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import loadmat

from aerosid import FlightData
from aerosid.errors import OptionError, TimeVectorError
from aerosid.preprocess import fourier_smooth, smooth_channels
from aerosid.preprocess.smoothing import (
    automatic_cutoff,
    endpoint_kernel,
    sine_coefficients,
    smooth_endpoints,
)
from conftest import shared_file


@pytest.fixture(scope="module")
def totter():
    mat = loadmat(shared_file("sidpac/totter_f1_017_data.mat"), squeeze_me=True,
                  struct_as_record=False)
    return mat["t"], mat["fdata"][:, 65], mat["fds"].smoo  # Cn is column 66 (1-based)


def _rel_rms(a, b):
    return np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2))


def test_manual_2hz_reproduces_sidpac_smoo(totter):
    """fds.smoo holds Cns, fco = 2, b (sine coefficients), f (their frequencies), rr."""
    t, cn, smoo = totter
    assert sorted(smoo._fieldnames) == ["Cns", "b", "f", "fco", "rr"]
    assert smoo.fco == 2
    r = fourier_smooth(t, cn, cutoff_hz=2.0)
    # smoothed signal: agreement to rounding (measured 2.7e-15 of the RMS)
    assert _rel_rms(r.smoothed, smoo.Cns) < 1e-12
    # SIDPAC stores n coefficients; the last two (k = n-1, n) vanish on the grid
    np.testing.assert_allclose(r.coefficients, smoo.b[:-2], rtol=0, atol=1e-15)
    assert np.all(np.abs(smoo.b[-2:]) < 1e-16)
    np.testing.assert_allclose(r.frequencies, smoo.f[:-2], rtol=1e-14)
    assert r.noise_variance == pytest.approx(smoo.rr, rel=1e-12)
    assert r.cutoff_hz == 2.0 and not r.automatic


def test_difference_terms_explained(totter):
    """Each step matters at a known size; leaving one out moves away from SIDPAC."""
    t, cn, smoo = totter
    # 1. without the 1e-4 weight floor SIDPAC's sum drops, 1.4e-8 of the RMS
    r0 = fourier_smooth(t, cn, cutoff_hz=2.0, weight_floor=0.0)
    assert _rel_rms(r0.smoothed, smoo.Cns) == pytest.approx(1.39e-8, rel=0.01)
    # 2. the end points are smoothed (1 Hz) before detrending: raw end points give
    #    coefficients that differ by 2 % of the largest
    v = cn[:, None]
    b_raw = sine_coefficients(v)[:, 0]
    assert np.max(np.abs(b_raw - smoo.b[:-2])) / np.max(np.abs(smoo.b)) == pytest.approx(
        0.0219, abs=5e-4)
    ends = smooth_endpoints(v, 0.02, 1.0)[[0, -1], 0]
    np.testing.assert_allclose(ends, smoo.Cns[[0, -1]], rtol=1e-12)
    np.testing.assert_allclose(smooth_endpoints(v, 0.02, 1.0)[1:-1, 0], cn[1:-1])
    # 3. the endpoint kernel has unit DC gain
    h0, h = endpoint_kernel(cn.size, 0.02, 1.0)
    assert h0 + 2 * h.sum() == pytest.approx(1.0, abs=1e-14)
    assert h.size == 500


def _last_half_power(r):
    """Frequency of the last coefficient with W >= 1/2: the cut-off SIDPAC prints."""
    k_last = np.flatnonzero(r.weights >= 0.5)[-1] + 1
    return k_last, r.frequencies[k_last - 1]


def test_automatic_cutoff_on_cn(totter):
    """SIDPAC's automatic mode picks 1.125 Hz; both rules agree on Cn."""
    t, cn, _ = totter
    r = fourier_smooth(t, cn, cutoff_rule="sidpac")
    assert r.automatic
    assert r.cutoff_hz == pytest.approx(1.1369, abs=1e-4)
    # the last coefficient with W >= 1/2 is k = 45, f = 1.125 Hz (what SIDPAC prints)
    assert _last_half_power(r) == (45, pytest.approx(1.125))
    assert r.noise_floor == pytest.approx(8.925e-5, rel=1e-3)
    rf = fourier_smooth(t, cn)           # default: fixed point
    assert rf.cutoff_hz == pytest.approx(1.1254, abs=1e-4)
    assert _last_half_power(rf)[0] == 45
    # the unbiased (all-coefficient) floor is lower, so the cut-off is higher
    rr = fourier_smooth(t, cn, noise_floor="rms", cutoff_rule="fixed-point")
    assert rr.noise_floor == pytest.approx(6.427e-5, rel=1e-3)
    assert rr.cutoff_hz == pytest.approx(1.2561, abs=1e-4)
    assert (rr.cutoff_hz / rf.cutoff_hz) ** 3 == pytest.approx(
        rf.noise_floor / rr.noise_floor, rel=0.02)


@pytest.mark.parametrize(("column", "sidpac_hz", "fixed_point_hz"), [
    (2, 1.75, 4.67),     # beta (fdata column 3)
    (6, 1.725, 3.12),    # r (column 7)
    (7, 1.225, 2.71),    # phi (column 8)
])
def test_automatic_cutoff_matches_sidpac_smoo_on_other_channels(totter, column, sidpac_hz,
                                                                 fixed_point_hz):
    """SIDPAC smoo (automatic) prints 1.75, 1.725, 1.225 Hz for beta, r, phi.

    The fixed-point rule gives 4.67, 3.12, 2.71 Hz on the same records: its noise
    band sits above a high first guess and its C is fitted to every peak below the
    cut-off; SIDPAC fits C at the knee of the peak envelope (module docstring).
    """
    t, _, _ = totter
    mat = loadmat(shared_file("sidpac/totter_f1_017_data.mat"), squeeze_me=True,
                  struct_as_record=False)
    z = mat["fdata"][:, column]
    r = fourier_smooth(t, z, cutoff_rule="sidpac")
    assert _last_half_power(r)[1] == pytest.approx(sidpac_hz)
    assert sidpac_hz <= r.cutoff_hz < sidpac_hz + r.frequencies[0]
    rf = fourier_smooth(t, z, cutoff_rule="fixed-point")
    assert rf.cutoff_hz == pytest.approx(fixed_point_hz, abs=0.005)


def _noisy_record(seed, sigma, n=1001, dt=0.02):
    """A manoeuvre from trim to trim (0.3 and 0.7 Hz under a sin² window) plus noise."""
    rng = np.random.default_rng(seed)
    t = dt * np.arange(n)
    window = np.sin(np.pi * t / t[-1]) ** 2
    truth = 0.4 + window * (np.sin(2 * np.pi * 0.3 * t) + 0.5 * np.sin(2 * np.pi * 0.7 * t + 0.3))
    return t, truth, truth + sigma * rng.standard_normal(n)


#: per rule: (RMS error / sigma, cut-off range [Hz], noise-variance tolerance), measured
#: 0.27-0.35 sigma / 2.0-3.5 Hz / -15 % (sidpac) and 0.24-0.28 sigma / 1.2-2.1 Hz / -9 %
#: (fixed point); the best manual cut-off gives 0.23-0.26 sigma
_SEEDED_BOUNDS = {"sidpac": (0.36, (1.5, 3.6), 0.17), "fixed-point": (0.3, (1.0, 2.5), 0.12)}


@pytest.mark.parametrize("rule", list(_SEEDED_BOUNDS))
@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("sigma", [0.02, 0.1])
def test_seeded_smoothing_beats_the_noise(sigma, seed, rule):
    """Error of the automatically smoothed signal vs the known truth (seeded).

    SIDPAC's envelope rule puts the cut-off higher than the fixed point on these
    records (its C comes from the last four envelope peaks, above the manoeuvre band),
    so it keeps more noise; end points are within 0.39 sigma with either rule.
    """
    rms_limit, (f_lo, f_hi), var_tol = _SEEDED_BOUNDS[rule]
    t, truth, z = _noisy_record(seed, sigma)
    r = fourier_smooth(t, z, cutoff_rule=rule)
    err = r.smoothed - truth
    assert np.sqrt(np.mean(err**2)) < rms_limit * sigma
    assert np.max(np.abs(err[[0, -1]])) < 0.5 * sigma
    assert f_lo < r.cutoff_hz < f_hi
    assert r.noise_variance == pytest.approx(sigma**2, rel=var_tol)


def test_endpoint_bias_on_a_slope_and_the_way_out():
    """Smoothed end points assume a flat end; with a slope keep the measured ones."""
    t = 0.01 * np.arange(801)
    z = np.sin(2 * np.pi * 0.5 * t) + 0.1 * t  # slope 3.24 /s at t = 0
    r = fourier_smooth(t, z, cutoff_hz=5.0)
    # bias ≈ slope x 0.09 s x (gain of the 1 Hz kernel): 0.25 at the start
    assert abs(r.smoothed[0] - z[0]) == pytest.approx(0.252, abs=0.005)
    r = fourier_smooth(t, z, cutoff_hz=5.0, endpoint_cutoff_hz=None)
    assert np.max(np.abs(r.smoothed - z)) < 1e-3


def test_two_channels_get_their_own_cutoff_and_channels_helper(totter):
    t, cn, smoo = totter
    v = np.column_stack([cn, 3.0 * cn + 1.0])
    r = fourier_smooth(t, v, cutoff_hz=2.0)
    assert r.smoothed.shape == (cn.size, 2) and r.coefficients.shape == (cn.size - 2, 2)
    np.testing.assert_allclose(r.smoothed[:, 1], 3.0 * smoo.Cns + 1.0, rtol=0, atol=1e-14)
    ra = fourier_smooth(t, v)
    # the automatic cut-off is scale invariant
    np.testing.assert_allclose(ra.cutoff_hz, [1.1254, 1.1254], atol=1e-4)
    d = FlightData.from_arrays(t, {"Cn": cn, "t2": t}, units={"Cn": ""})
    out = smooth_channels(d, ["Cn"], cutoff_hz=2.0)
    np.testing.assert_allclose(out["Cn"], smoo.Cns, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(out["t2"], t)
    assert "Cn 2 Hz" in out.metadata["preprocessing"][-1]


def test_automatic_cutoff_kernel_without_noise():
    k = np.arange(1, 200)
    b = 1.0 / k**3
    kc, c, sigma = automatic_cutoff(b)
    assert kc > 20 and c > 0 and sigma > 0


def test_errors():
    t = 0.02 * np.arange(100)
    z = np.sin(t)
    with pytest.raises(OptionError, match="cutoff_hz"):
        fourier_smooth(t, z, cutoff_hz=-1.0)
    with pytest.raises(OptionError, match="noise_floor must be one of"):
        fourier_smooth(t, z, noise_floor="median")
    with pytest.raises(OptionError, match="cutoff_rule must be one of"):
        fourier_smooth(t, z, cutoff_rule="eye")
    with pytest.raises(OptionError, match="weight_floor"):
        fourier_smooth(t, z, weight_floor=0.7)
    with pytest.raises(TimeVectorError, match="at least 16"):
        fourier_smooth(t[:10], z[:10])
    with pytest.raises(TimeVectorError, match="strictly increasing"):
        fourier_smooth(t[::-1], z)
