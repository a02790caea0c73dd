"""Zero-phase filters: zero delay, record length, end rules, FIR design response."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from aerosid import FlightData
from aerosid.errors import ChannelError, OptionError, TimeVectorError
from aerosid.preprocess import (
    AIRSHIP_FIR,
    SPENCER_15,
    Butterworth,
    FourierSmoother,
    SymmetricFIR,
    filter_channels,
    moving_average,
    zero_phase_filter,
)

DT = 0.05  # the airship's 20 Hz sample rate (dissertation, sec. 5.3.2)

FILTERS = [
    AIRSHIP_FIR,
    SPENCER_15,
    moving_average(9),
    Butterworth(2.0),
    Butterworth(1.0, order=2, ends="even"),
    FourierSmoother(),
    FourierSmoother(cutoff_hz=2.0),
]


def _test_signal(n=2000, seed=7):
    """Seeded multisine 0.1–3 Hz with random phases plus white noise."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(n)
    freqs = np.linspace(0.1, 3.0, 12)
    x = np.sin(2 * np.pi * freqs[:, None] * t + rng.uniform(0, 2 * np.pi, (12, 1))).sum(0)
    return t, x + 0.3 * rng.standard_normal(n)


def _lag(x, y):
    """Lag of y relative to x at the cross-correlation peak [samples].

    Returns the integer lag of the peak and a parabolic sub-sample refinement.
    """
    x = x - x.mean()
    y = y - y.mean()
    c = signal.correlate(y, x, mode="full")
    lags = signal.correlation_lags(y.size, x.size, mode="full")
    i = int(np.argmax(c))
    # parabola through the peak and its neighbours
    a, b, d = c[i - 1], c[i], c[i + 1]
    return lags[i], lags[i] + 0.5 * (a - d) / (a - 2 * b + d)


@pytest.mark.parametrize("filt", FILTERS, ids=lambda f: f.name)
def test_zero_delay_and_record_length(filt):
    t, x = _test_signal()
    y = zero_phase_filter(t, x, filt)
    assert y.shape == x.shape
    peak, refined = _lag(x, y)
    assert peak == 0
    # the parabolic estimate is limited by the finite random record, not by the filter
    assert abs(refined) < 0.025


def test_lag_detector_sees_a_causal_filter():
    """The check above would catch a delay: a causal moving average lags by (N-1)/2."""
    t, x = _test_signal()
    y = signal.lfilter(np.ones(9) / 9, 1.0, x)
    peak, refined = _lag(x, y)
    assert peak == 4
    assert refined == pytest.approx(4.0, abs=0.1)


def test_airship_fir_design_response():
    """DC gain 1, design cut-off f_c = 1 Hz at 20 Hz (-1 dB), -3 dB at 1.70 Hz."""
    taps = AIRSHIP_FIR.taps
    assert taps.size == 11
    np.testing.assert_allclose(taps[5:] * 338, [74, 67, 46, 21, 3, -5])
    np.testing.assert_allclose(taps, taps[::-1])
    # the thesis' divisor 216 cannot be right: it gives a DC gain of 338/216
    assert sum((74, 2 * 67, 2 * 46, 2 * 21, 2 * 3, -2 * 5)) / 216 == pytest.approx(1.5648, 1e-4)
    h = AIRSHIP_FIR.frequency_response([0.0, 1.0, 3.0, 10.0], DT)
    np.testing.assert_allclose(h, [1.0, 0.89474, 0.23530, 0.01775], atol=5e-5)
    f = np.linspace(0, 10, 20001)
    g = AIRSHIP_FIR.frequency_response(f, DT)
    f3db = f[np.argmax(g < 1 / np.sqrt(2))]
    assert f3db == pytest.approx(1.70, abs=0.01)
    # the ≈3 Hz propeller vibration is suppressed by 12.6 dB
    assert 20 * np.log10(h[2]) == pytest.approx(-12.57, abs=0.01)
    # and the response matches the filter's action on sinusoids (interior samples)
    t = DT * np.arange(4000)
    for freq in (0.5, 1.0, 2.0):
        x = np.sin(2 * np.pi * freq * t)
        y = zero_phase_filter(t, x, AIRSHIP_FIR)[100:-100]
        gain = np.dot(y, x[100:-100]) / np.dot(x[100:-100], x[100:-100])
        assert gain == pytest.approx(AIRSHIP_FIR.frequency_response(freq, DT), abs=1e-3)


def test_butterworth_forward_backward_gain():
    filt = Butterworth(2.0, order=4)
    assert filt.frequency_response([0.0, 2.0], DT) == pytest.approx([1.0, 0.5], abs=1e-9)


def test_spencer_passes_cubics_and_odd_ends_keep_lines():
    t = DT * np.arange(300)
    cubic = 0.3 - 0.2 * t + 0.05 * t**2 - 0.004 * t**3
    y = zero_phase_filter(t, cubic, SPENCER_15)
    np.testing.assert_allclose(y[7:-7], cubic[7:-7], atol=1e-10)
    line = 2.0 + 0.7 * t
    for filt in (AIRSHIP_FIR, SPENCER_15, moving_average(5)):
        np.testing.assert_allclose(zero_phase_filter(t, line, filt), line, atol=1e-12)
    # the even rule forces zero slope at the ends: the end sample is pulled inwards
    even = zero_phase_filter(t, line, replace(SPENCER_15, ends="even"))
    assert even[0] > line[0] + 0.01 and even[-1] < line[-1] - 0.01
    const = zero_phase_filter(t, line, AIRSHIP_FIR, ends="constant")
    assert const[0] > line[0]


def test_two_dimensional_values_and_named_kernels():
    t, x = _test_signal(500)
    v = np.column_stack([x, 2 * x])
    y = zero_phase_filter(t, v, "airship")
    assert y.shape == (500, 2)
    np.testing.assert_allclose(y[:, 1], 2 * y[:, 0])


def test_filter_channels_returns_new_flightdata():
    t, x = _test_signal(400)
    d = FlightData.from_arrays(t, {"q": x, "de": np.sin(t)}, units={"q": "rad/s", "de": "rad"})
    out = filter_channels(d, ["q"], AIRSHIP_FIR)
    assert out.names == ("q", "de") and out.units == ("rad/s", "rad")
    np.testing.assert_allclose(out["q"], zero_phase_filter(t, x, AIRSHIP_FIR))
    np.testing.assert_array_equal(out["de"], d["de"])
    assert "airship 11-tap FIR" in out.metadata["preprocessing"][-1]


def test_front_door_errors():
    t, x = _test_signal(100)
    with pytest.raises(TimeVectorError, match="uniformly sampled"):
        zero_phase_filter(np.r_[t[:50], t[50:] + 0.3 * DT], x, AIRSHIP_FIR)
    with pytest.raises(ChannelError, match="not finite at sample 3"):
        zero_phase_filter(t, np.where(np.arange(100) == 3, np.nan, x), AIRSHIP_FIR)
    with pytest.raises(ChannelError, match="shape"):
        zero_phase_filter(t, x[:-1], AIRSHIP_FIR)
    with pytest.raises(OptionError, match="ends must be one of"):
        zero_phase_filter(t, x, AIRSHIP_FIR, ends="wrap")
    with pytest.raises(OptionError, match="filt must be one of"):
        zero_phase_filter(t, x, "hanning")
    with pytest.raises(OptionError, match="Nyquist"):
        zero_phase_filter(t, x, Butterworth(15.0))
    with pytest.raises(OptionError, match="odd integer"):
        moving_average(4)
    with pytest.raises(OptionError, match="sum to zero"):
        SymmetricFIR("bad", (2.0, -1.0))
