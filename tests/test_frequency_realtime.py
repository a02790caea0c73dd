"""Real-time frequency-domain estimation (rtpid): recursion equals batch, truth recovered."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from aerosid.data import FlightData
from aerosid.design.signals import doublet
from aerosid.errors import OptionError
from aerosid.estimation.frequency import realtime_fd_regression
from aerosid.estimation.regression import least_squares
from aerosid.preprocess.fourier import fourier_transform

LP, LDA = -2.5, -12.0
BAND = {"band": (0.1, 1.5), "spacing": 0.04}


@pytest.fixture(scope="module")
def roll():
    rng = np.random.default_rng(8)
    t = np.arange(0.0, 16.0 + 1e-9, 0.02)
    da = doublet(1.0, amplitude=np.deg2rad(4.0), t_start=1.0).sample(t) + doublet(
        0.6, amplitude=np.deg2rad(-3.0), t_start=7.0).sample(t)
    p = signal.lsim(([LDA], [1.0, -LP]), da, t)[1]
    pdot = LP * p + LDA * da
    return FlightData.from_arrays(t, {
        "da": da, "p": p + 1e-3 * rng.standard_normal(t.size),
        "pdot": pdot + 5e-3 * rng.standard_normal(t.size)})


def test_recursive_estimate_equals_batch_on_the_record_so_far(roll):
    rt = realtime_fd_regression(roll, "pdot", ["p", "da"], **BAND, start_s=3.0, update_s=2.0)
    np.testing.assert_allclose(rt.time, np.arange(3.0, 16.0 + 1e-9, 2.0))
    k = int(round(rt.time[-1] / roll.dt)) + 1
    sig = roll.matrix(["p", "da", "pdot"])[:k]
    T = fourier_transform(roll.time[:k], sig - sig[0], np.arange(0.1, 1.5 + 1e-9, 0.04),
                          method="sum")
    batch = least_squares(T[:, :2], T[:, 2], ["p", "da"])
    np.testing.assert_allclose(rt.estimates[-1], batch.estimates, rtol=1e-9)
    np.testing.assert_allclose(rt.std[-1], batch.std, rtol=1e-9)


def test_estimates_converge_to_truth(roll):
    rt = realtime_fd_regression(roll, "pdot", ["p", "da"], **BAND)
    err = (rt.estimates[-1] - [LP, LDA]) / rt.std[-1]
    assert np.all(np.abs(err) < 3), err
    assert np.all(rt.std[-1] < rt.std[0])
    deriv = realtime_fd_regression(roll, "p", ["p", "da"], **BAND, derivative=True)
    assert abs(deriv.estimates[-1, 0] / LP - 1) < 0.05
    assert abs(deriv.estimates[-1, 1] / LDA - 1) < 0.05


def test_front_door(roll):
    with pytest.raises(OptionError, match="update_s"):
        realtime_fd_regression(roll, "pdot", ["p"], **BAND, update_s=0.0)
    with pytest.raises(OptionError, match="beyond"):
        realtime_fd_regression(roll, "pdot", ["p"], **BAND, start_s=99.0)
