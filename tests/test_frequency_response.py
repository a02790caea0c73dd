"""Frequency responses of a known linear system agree with the exact response within ε."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError
from aerosid.estimation.frequency import frequency_response

H1 = ([4.0], [1.0, 1.2, 4.0])          # wn 2 rad/s, zeta 0.3
H2 = ([1.5], [1.0, 1.0])


def exact(sys, f):
    return signal.freqs(*sys, worN=2 * np.pi * f)[1]


@pytest.fixture(scope="module")
def record():
    rng = np.random.default_rng(42)
    dt = 0.02
    t = np.arange(0.0, 200.0, dt)
    b, a = signal.butter(4, 3.0, fs=1 / dt)
    x1 = signal.lfilter(b, a, rng.standard_normal(t.size))
    x2 = 0.6 * x1 + signal.lfilter(b, a, rng.standard_normal(t.size))   # correlated inputs
    y1 = signal.lsim(H1, x1, t)[1]
    y2 = signal.lsim(H2, x2, t)[1]
    y = y1 + y2 + 0.05 * rng.standard_normal(t.size)
    ys = y1 + 0.05 * rng.standard_normal(t.size)
    return FlightData.from_arrays(t, {"x1": x1, "x2": x2, "y": y, "ys": ys})


def _inside(est, truth, err, k=3.0):
    """Fraction of frequencies where |H_est - H| < k * sigma_|H|.

    98.9 % for unbiased Gaussian errors (Rayleigh at k = 3); the tests ask for 90-95 %:
    the error formula is asymptotic in the number of averages (8-18 here) and
    neighbouring frequencies share their errors.
    """
    sigma = err * np.abs(est)
    return np.mean(np.abs(est - truth) < k * sigma)


def test_siso_response_within_coherence_error(record):
    fr = frequency_response(record, ["x1"], ["ys"], band=(0.05, 2.0), points=60,
                            window_s=40.0)
    H, coh, err = fr.pair("ys", "x1")
    assert np.all(np.isfinite(H))
    assert _inside(H, exact(H1, fr.frequency), err) > 0.95
    assert np.mean(coh > 0.9) >= 0.75          # noise dominates only above ~1.5 Hz


def test_miso_conditioned_responses_and_coherence(record):
    fr = frequency_response(record, ["x1", "x2"], ["y"], band=(0.05, 2.0), points=60,
                            window_s=40.0)
    for name, sys in (("x1", H1), ("x2", H2)):
        H, pc, err = fr.pair("y", name)
        assert _inside(H, exact(sys, fr.frequency), err) >= 0.9, name
        assert np.all((pc >= 0) & (pc <= 1))
    # the partial coherences are below the multiple coherence
    assert np.all(fr.partial_coherence[:, 0, :] <= fr.coherence[:, :1] + 1e-9)


def test_composite_window_follows_the_better_window(record):
    kw = dict(band=(0.1, 2.0), points=40)
    long, short = (frequency_response(record, ["x1"], ["ys"], window_s=w, **kw)
                   for w in (40.0, 10.0))
    both = frequency_response(record, ["x1"], ["ys"], window_s=(40.0, 10.0), **kw)
    sel = both.frequency >= 0.2                                  # both windows valid
    e_long, e_short, e = (r.random_error[sel, 0, 0] for r in (long, short, both))
    assert np.all(e <= np.maximum(e_long, e_short) * (1 + 1e-9))
    assert np.median(e / np.minimum(e_long, e_short)) < 1.3   # weighted towards the better
    assert _inside(both.response[:, 0, 0], exact(H1, both.frequency),
                   both.random_error[:, 0, 0]) > 0.9


def test_front_door(record):
    with pytest.raises(ChannelError):
        frequency_response(record, ["nope"], ["y"])
    with pytest.raises(OptionError, match="window"):
        frequency_response(record, ["x1"], ["y"], window_s=1000.0)
