"""Smoothed differentiation: seeded noisy sinusoids and HFB-320 q vs measured q-dot."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.errors import ChannelError, OptionError, TimeVectorError
from aerosid.preprocess import (
    METHODS,
    Butterworth,
    FourierSmoother,
    differentiate,
    differentiate_channels,
)
from conftest import shared_file

DT = 0.02
T = DT * np.arange(1001)
F1, F2 = 0.5, 1.2
TRUTH = np.sin(2 * np.pi * F1 * T) + 0.3 * np.sin(2 * np.pi * F2 * T + 1.0)
TRUTH_DOT = (2 * np.pi * F1 * np.cos(2 * np.pi * F1 * T)
             + 0.3 * 2 * np.pi * F2 * np.cos(2 * np.pi * F2 * T + 1.0))

# method, options, bound on RMS(error)/RMS(truth_dot) over the whole record for noise
# sigma = 0.01 and 0.05 (measured over seeds 0 and 1: see the comments)
SINUSOID_CASES = [
    ("savgol", {}, 0.06, 0.28),  # 0.044, 0.220 (0.2 s window: little smoothing)
    ("savgol", {"window_s": 0.6}, 0.06, 0.09),  # 0.043, 0.068
    ("fourier", {"endpoint_cutoff_hz": None}, 0.035, 0.075),  # 0.024, 0.056
    ("central", {"smoother": FourierSmoother(endpoint_cutoff_hz=None)}, 0.035, 0.075),
    ("central", {"smoother": Butterworth(3.0)}, 0.035, 0.09),  # 0.025, 0.069
    ("central", {"smoother": None}, 0.14, 0.70),  # 0.128, 0.645: raw differences
]


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize(("method", "options", "bound_low", "bound_high"), SINUSOID_CASES,
                         ids=lambda x: str(x))
def test_noisy_sinusoids(method, options, bound_low, bound_high, seed):
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(T.size)
    scale = np.sqrt(np.mean(TRUTH_DOT**2))
    for sigma, bound in ((0.01, bound_low), (0.05, bound_high)):
        d = differentiate(T, TRUTH + sigma * noise, method=method, **options)
        err = d - TRUTH_DOT
        assert np.sqrt(np.mean(err**2)) / scale < bound
        assert abs(np.mean(err)) / scale < 0.02  # no bias


@pytest.mark.parametrize(("window", "polyorder", "dt", "n"),
                         [(11, 3, 0.02, 500), (25, 3, 0.02, 3000), (5, 2, 0.1, 40),
                          (7, 4, 0.01, 100), (3, 1, 1.0, 10), (9, 2, 0.02, 9), (5, 4, 0.5, 5)])
def test_savgol_is_scipys_savgol_filter_to_the_bit(window, polyorder, dt, n):
    from scipy import signal

    v = np.random.default_rng(window).normal(size=(n, 3)).cumsum(axis=0)
    t = dt * np.arange(n)
    np.testing.assert_array_equal(
        differentiate(t, v, method="savgol", window=window, polyorder=polyorder),
        signal.savgol_filter(v, window, polyorder, deriv=1, delta=dt, axis=0, mode="interp"))


def test_savgol_does_not_import_scipy_signal():
    import subprocess
    import sys

    code = ("import sys\nimport numpy as np\n"
            "from aerosid.preprocess.differentiation import differentiate\n"
            "t = 0.02 * np.arange(300)\n"
            "d = differentiate(t, np.sin(t), method='savgol', window_s=0.5)\n"
            "print(repr(float(d[7])), 'scipy.signal' in sys.modules,"
            " 'scipy.ndimage' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    d = differentiate(0.02 * np.arange(300), np.sin(0.02 * np.arange(300)), method="savgol",
                      window_s=0.5)
    assert proc.stdout.split() == [repr(float(d[7])), "False", "False"]


def test_smoothing_pays_off_in_noise():
    """At sigma = 0.05 every smoothed method beats raw differences by > 8x."""
    z = TRUTH + 0.05 * np.random.default_rng(0).standard_normal(T.size)
    raw = np.sqrt(np.mean((differentiate(T, z, method="central", smoother=None)
                           - TRUTH_DOT) ** 2))
    for method, options in (("savgol", {"window_s": 0.6}),
                            ("fourier", {"endpoint_cutoff_hz": None})):
        e = differentiate(T, z, method=method, **options) - TRUTH_DOT
        assert raw / np.sqrt(np.mean(e**2)) > 8


def test_fourier_endpoint_smoothing_is_for_trimmed_ends():
    """With SIDPAC's default end-point smoothing the interior is fine (measured 0.016),
    but a record ending mid-oscillation gets biased end slopes (ends up to 2x RMS)."""
    z = TRUTH + 0.01 * np.random.default_rng(0).standard_normal(T.size)
    e = differentiate(T, z, method="fourier") - TRUTH_DOT
    scale = np.sqrt(np.mean(TRUTH_DOT**2))
    assert np.sqrt(np.mean(e[25:-25] ** 2)) / scale < 0.025
    assert np.max(np.abs(e[[0, -1]])) / scale > 1.0


def test_exact_cases():
    t = 0.1 * np.arange(60)
    cubic = 1.0 - 0.5 * t + 0.2 * t**2 - 0.03 * t**3
    cubic_dot = -0.5 + 0.4 * t - 0.09 * t**2
    np.testing.assert_allclose(differentiate(t, cubic, method="savgol", window=7),
                               cubic_dot, atol=1e-10)
    quad = 2.0 + 0.3 * t - 0.1 * t**2
    np.testing.assert_allclose(differentiate(t, quad, method="central", smoother=None),
                               0.3 - 0.2 * t, atol=1e-10)
    s = np.sin(2 * np.pi * 0.2 * T)
    d = differentiate(T, s, method="fourier", cutoff_hz=5.0, endpoint_cutoff_hz=None)
    np.testing.assert_allclose(d[5:-5], 2 * np.pi * 0.2 * np.cos(2 * np.pi * 0.2 * T[5:-5]),
                               atol=2e-3)


@pytest.fixture(scope="module")
def hfb():
    data = np.loadtxt(shared_file("fvsysid/hfb320_1_10.asc"))
    return data[:, 0], data[:, 7], data[:, 8]  # t, q [rad/s], qdot [rad/s²]


# method, options, RMS bound [rad/s²], correlation bound (measured RMS, correlation)
HFB_CASES = [
    ("savgol", {}, 0.0065, 0.95),  # 0.00585, 0.955
    ("savgol", {"window": 7}, 0.0045, 0.975),  # 0.00381, 0.981
    ("fourier", {}, 0.0075, 0.93),  # 0.00685, 0.938 (automatic cut-off 1.00 Hz)
    ("central", {}, 0.0075, 0.93),  # 0.00696, 0.937
    ("central", {"smoother": Butterworth(2.0)}, 0.0050, 0.97),  # 0.00456, 0.973
    ("central", {"smoother": None}, 0.0018, 0.995),  # 0.00152, 0.997
]


@pytest.mark.parametrize(("method", "options", "rms_bound", "corr_bound"), HFB_CASES,
                         ids=lambda x: str(x))
def test_hfb320_pitch_acceleration(hfb, method, options, rms_bound, corr_bound):
    """Differentiate the HFB-320 pitch rate and compare with the measured q-dot.

    RMS of q-dot is 0.0197 rad/s². Raw central differences agree best: the pitch
    rate of this record is nearly noise-free, so smoothing only removes signal above
    its cut-off (about 1 Hz) that the measured q-dot still carries.
    """
    t, q, qdot = hfb
    d = differentiate(t, q, method=method, **options)
    assert np.sqrt(np.mean((d - qdot) ** 2)) < rms_bound
    assert np.corrcoef(d, qdot)[0, 1] > corr_bound


def test_shapes_and_channels(hfb):
    t, q, qdot = hfb
    v = np.column_stack([q, 2 * q])
    for method in METHODS:
        d = differentiate(t, v, method=method)
        assert d.shape == v.shape
        np.testing.assert_allclose(d[:, 1], 2 * d[:, 0], atol=1e-12)
    data = FlightData.from_arrays(t, {"q": q, "qdot": qdot}, units={"q": "rad/s"})
    out = differentiate_channels(data, ["q"], method="savgol")
    assert out.names == ("q", "qdot", "q_dot")
    assert out.channel("q_dot").unit == "rad/s/s"
    np.testing.assert_allclose(out["q_dot"], differentiate(t, q))


def test_front_door_errors():
    t = 0.1 * np.arange(50)
    x = np.sin(t)
    jitter = t.copy()
    jitter[20] += 0.01
    with pytest.raises(TimeVectorError, match="uniformly sampled"):
        differentiate(jitter, x)
    with pytest.raises(TimeVectorError, match="strictly increasing"):
        differentiate(t[::-1], x)
    with pytest.raises(OptionError, match="method must be one of"):
        differentiate(t, x, method="spline")
    with pytest.raises(OptionError, match=r"\['cutoff_hz'\] do not apply to method='savgol'"):
        differentiate(t, x, method="savgol", cutoff_hz=1.0)
    with pytest.raises(OptionError, match="longer than the record"):
        differentiate(t, x, window=51)
    with pytest.raises(ChannelError, match="shape"):
        differentiate(t, np.ones((49, 2)))
