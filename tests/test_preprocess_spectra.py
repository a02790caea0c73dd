"""Spectra, sample-rate proposal, decimation and resampling."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aerosid import FlightData
from aerosid.errors import OptionError, TimeVectorError
from aerosid.preprocess import (
    decimate,
    fourier_coefficients,
    propose_sample_rate,
    psd,
    resample,
    significant_frequency,
)
from aerosid.preprocess.resampling import kaiser_lowpass, polyphase

DT = 0.01  # 100 Hz
T = DT * np.arange(4000)


def _data(seed=0):
    rng = np.random.default_rng(seed)
    slow = np.sin(2 * np.pi * 0.4 * T) + 0.5 * np.sin(2 * np.pi * 1.5 * T)
    fast = 0.8 * np.sin(2 * np.pi * 3.0 * T + 0.2)
    return FlightData.from_arrays(
        T,
        {"alpha": slow + 1e-3 * rng.standard_normal(T.size),
         "q": fast + 1e-3 * rng.standard_normal(T.size),
         "vib": 0.3 * np.sin(2 * np.pi * 30.0 * T)},
        units={"alpha": "rad", "q": "rad/s", "vib": "m/s^2"},
    )


def test_psd_peak_and_parseval():
    x = 2.0 * np.sin(2 * np.pi * 5.0 * T) + 0.1 * np.random.default_rng(1).standard_normal(
        T.size)
    p = psd(T, x, segment_s=10.0)
    assert p.segment_s == pytest.approx(10.0)
    assert p.frequency[np.argmax(p.density)] == pytest.approx(5.0, abs=0.1)
    df = p.frequency[1] - p.frequency[0]
    assert np.sum(p.density) * df == pytest.approx(np.var(x), rel=0.02)
    two = psd(T, np.column_stack([x, 3 * x]))
    np.testing.assert_allclose(two.density[:, 1], 9 * two.density[:, 0], rtol=1e-12)


def test_fourier_coefficients_of_a_sinusoid():
    """X(f) = dt sum x e^{-i 2 pi f t}: |X| = A T / 2 at the frequency of an integer
    number of periods, and it matches the FFT on the FFT grid."""
    x = 1.5 * np.cos(2 * np.pi * 2.0 * T)
    duration = T.size * DT
    xf = fourier_coefficients(T, x, [2.0, 2.5])
    assert abs(xf[0]) == pytest.approx(1.5 * duration / 2, rel=1e-9)
    assert abs(xf[1]) < 1e-9 * duration
    f = np.arange(10) / duration
    np.testing.assert_allclose(fourier_coefficients(T, x, f), DT * np.fft.fft(x)[:10],
                               atol=1e-9)


def test_significant_frequency_and_rate_proposal():
    d = _data()
    fsig = significant_frequency(d.time, d.matrix(["alpha", "q"]))
    # Welch resolution 0.1 Hz (10 s segments); Hann leakage moves 1 % of the power one bin up
    assert fsig[0] == pytest.approx(1.5, abs=0.15) and fsig[1] == pytest.approx(3.0, abs=0.15)
    prop = propose_sample_rate(d, ["alpha", "q"])
    assert prop.limiting_channel == "q"
    assert prop.current_rate_hz == pytest.approx(100.0)
    assert prop.sample_rate_hz == pytest.approx(2 * 1.25 * prop.significant_hz["q"])
    assert prop.sample_rate_hz == pytest.approx(7.75)  # q found at 3.1 Hz
    assert prop.decimation_factor == 12  # 100 Hz / 12 = 8.33 Hz >= 7.75 Hz
    with pytest.raises(OptionError, match="margin"):
        propose_sample_rate(d, ["q"], margin=0.5)
    with pytest.raises(OptionError, match="energy_fraction"):
        significant_frequency(T, d["q"], energy_fraction=1.0)


@pytest.mark.parametrize("ftype", ["fir", "iir"])
def test_decimate_removes_aliases_and_keeps_signal(ftype):
    d = _data()
    q = 10  # 10 Hz: the 30 Hz vibration would alias to 0 Hz without the filter
    out = decimate(d, q, ftype=ftype)
    np.testing.assert_array_equal(out.time, d.time[::q])
    assert out.names == d.names and out.units == d.units
    # the 30 Hz vibration is gone except within the last second, where the record
    # stops mid-oscillation (measured: < 3.1e-3 before it, 0.049 fir / 0.037 iir at the
    # last sample); it starts at a zero crossing, so the start is clean
    assert np.max(np.abs(out["vib"][:-10])) < 4e-3
    assert np.max(np.abs(out["vib"])) < 0.06
    # the 0.4 / 1.5 Hz content passes with zero delay, also at the ends
    np.testing.assert_allclose(out["alpha"], d["alpha"][::q], atol=0.015)
    assert "decimated by 10" in out.metadata["preprocessing"][-1]
    # naive slicing aliases the vibration: 0.3 sin(2 pi 30 t) sampled at 10 Hz is 0, but
    # at 100/7 Hz it is not
    assert np.max(np.abs(d["vib"][::7])) > 0.2
    assert np.max(np.abs(decimate(d, 7, ftype=ftype)["vib"][:-14])) < 3e-3


def test_resample_to_rate():
    d = _data()
    out = resample(d, 25.0)
    assert out.dt == pytest.approx(0.04)
    assert out.time[0] == d.time[0] and out.time[-1] <= d.time[-1]
    assert d.time[-1] - out.time[-1] < 0.04
    np.testing.assert_allclose(out["alpha"], np.interp(out.time, d.time, d["alpha"]),
                               atol=0.01)
    assert np.max(np.abs(out["vib"][:-25])) < 1e-4
    assert resample(d, 100.0) is d
    with pytest.raises(OptionError, match="rate_hz"):
        resample(d, -1.0)


@pytest.mark.parametrize(("up", "down", "n"), [(6, 25, 750), (1, 3, 100), (3, 2, 51),
                                              (7, 3, 40), (2, 7, 333)])
def test_polyphase_is_scipys_resample_poly_to_the_bit(up, down, n):
    from scipy import signal

    x = np.random.default_rng(up).standard_normal((n, 2)).cumsum(axis=0)
    taps = kaiser_lowpass(up, down)
    np.testing.assert_array_equal(
        taps, signal.firwin(taps.size, 1.0 / max(up, down), window=("kaiser", 5.0)) * up)
    n_out = -(-n * up // down)
    np.testing.assert_array_equal(polyphase(x, taps, up, down, 0, n_out),
                                  signal.resample_poly(x, up, down, axis=0))
    # a window of outputs is the same window of the whole
    np.testing.assert_array_equal(polyphase(x, taps, up, down, 5, 7),
                                  signal.resample_poly(x, up, down, axis=0)[5:12])


def test_resampling_fourier_differentiation_and_clipping_do_not_import_scipy_signal():
    """The glider case's chain: scipy.signal (≈ 0.5 s to import) stays unloaded."""
    code = (
        "import sys\nimport numpy as np\nfrom aerosid import FlightData\n"
        "from aerosid.estimation.collinearity import clip\n"
        "from aerosid.preprocess import resample\n"
        "from aerosid.preprocess.differentiation import differentiate\n"
        "t = 0.02 * np.arange(1500)\nx = np.sin(0.7 * t) * np.exp(-0.1 * t)\n"
        "d = resample(FlightData.from_arrays(t, {'x': x}), 12.0)\n"
        "dx = differentiate(d.time, d['x'], method='fourier', cutoff_hz=2.0)\n"
        "kept = clip(d, channels=['x'], threshold=0.5, window=3.0)\n"
        "print(repr(float(d['x'][100])), repr(float(dx[100])), kept.fraction)\n"
        "print(sorted(m for m in ('scipy.signal', 'scipy.ndimage', 'scipy.stats', 'jax',\n"
        "                         'matplotlib') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    numbers, modules = proc.stdout.strip().split("\n")
    assert modules == "[]"
    from aerosid.estimation.collinearity import clip
    from aerosid.preprocess.differentiation import differentiate

    t = 0.02 * np.arange(1500)
    d = resample(FlightData.from_arrays(t, {"x": np.sin(0.7 * t) * np.exp(-0.1 * t)}), 12.0)
    dx = differentiate(d.time, d["x"], method="fourier", cutoff_hz=2.0)
    kept = clip(d, channels=["x"], threshold=0.5, window=3.0)
    assert numbers == f"{float(d['x'][100])!r} {float(dx[100])!r} {kept.fraction}"
    assert 0.1 < kept.fraction < 0.9


@settings(max_examples=25, deadline=None)
@given(rate=st.floats(min_value=2.0, max_value=80.0), n=st.integers(min_value=64, max_value=400))
def test_resampling_keeps_the_time_range(rate, n):
    t = 0.01 * np.arange(n) + 3.0
    d = FlightData.from_arrays(t, {"x": np.sin(t)})
    out = resample(d, rate)
    assert out.time[0] == t[0]
    assert out.time[-1] <= t[-1] + 1e-9
    assert t[-1] - out.time[-1] < out.dt + 1e-9


def test_errors():
    d = _data()
    with pytest.raises(OptionError, match="positive integer"):
        decimate(d, 2.5)
    with pytest.raises(OptionError, match="ftype must be one of"):
        decimate(d, 2, ftype="cheby")
    short = d.slice(0.0, 0.2)
    with pytest.raises(OptionError, match="ftype='fir'"):
        decimate(short, 2, ftype="iir")
    with pytest.raises(TimeVectorError, match="uniformly sampled"):
        psd(np.r_[T[:100], T[100:] + 0.005], np.ones(T.size))


@pytest.mark.parametrize(("n", "nper", "noverlap", "m"),
                         [(600, 150, 75, 3), (601, 151, 75, 2), (1000, 257, 100, 1),
                          (64, 64, 0, 2), (500, 16, 8, 4)])
def test_welch_is_scipy_welch(n, nper, noverlap, m):
    """aerosid's numpy Welch (no scipy.signal import) gives scipy's estimate to rounding,
    also in the bins far below the peak (a smooth signal's spectrum spans 1e-13)."""
    from scipy import signal

    from aerosid.preprocess.spectra import welch

    rng = np.random.default_rng(n)
    t = DT * np.arange(n)
    v = (rng.standard_normal((n, m)).cumsum(axis=0) + np.linspace(0.0, 5.0, n)[:, None]
         + np.sin(2 * np.pi * 0.3 * t)[:, None])
    smooth = np.exp(-((t - t.mean()) / (0.15 * t[-1])) ** 2)[:, None]  # steep spectrum
    for x in (v, smooth):
        f, p = welch(x, DT, nper, noverlap)
        f_ref, p_ref = signal.welch(x, fs=1.0 / DT, window="hann", nperseg=nper,
                                    noverlap=noverlap, detrend="linear", axis=0)
        np.testing.assert_array_equal(f, f_ref)
        np.testing.assert_allclose(p, p_ref, rtol=1e-12, atol=0.0)


def test_psd_windows_other_than_hann_and_short_segments():
    from scipy import signal

    x = np.random.default_rng(3).standard_normal(T.size)
    sp = psd(T, x, segment_s=2.0, window="hamming")
    _, p_ref = signal.welch(x, fs=1.0 / DT, window="hamming", nperseg=200, noverlap=100,
                            detrend="linear")
    np.testing.assert_allclose(sp.density, p_ref, rtol=1e-12, atol=0.0)
    with pytest.raises(OptionError, match="window"):
        psd(T, x, window="no-such-window")
    with pytest.raises(OptionError, match="two samples"):
        psd(T, x, segment_s=0.001)
