"""Transfer functions and LOES: SIDPAC tfest_demo within 0.1 std, delay recovery on simulation."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io as sio
from scipy import signal

from aerosid.data import FlightData
from aerosid.errors import OptionError
from aerosid.estimation.frequency import loest, tfest
from aerosid.estimation.frequency._spectra import transforms
from aerosid.estimation.frequency.transfer import _regression
from aerosid.estimation.regression import least_squares
from aerosid.preprocess.fourier import fourier_transform
from conftest import shared_file

F_DEMO = np.arange(0.1, 1.5 + 1e-9, 0.05)


@pytest.fixture(scope="module")
def demo():
    d = sio.loadmat(shared_file("sidpac/tfest_demo_data.mat"), squeeze_me=True,
                    struct_as_record=False)
    fd = d["fdata"]
    return FlightData.from_arrays(d["t"], {"da": fd[:, 14], "p": np.deg2rad(fd[:, 4])})


def test_tfest_demo_matches_sidpac(demo):
    res = tfest(demo, "da", "p", numerator_order=0, denominator_order=1, frequency=F_DEMO)
    # ../shared/data/README.md: Lda = b0 = -0.710394 +- 0.01481, Lp = a0 = 3.40113 +- 0.1105
    for name, value, std in (("b0", -0.710394, 0.01481), ("a0", 3.40113, 0.1105)):
        k = res.names.index(name)
        assert abs(res.estimates[k] - value) < 0.1 * std
        assert abs(res.std[k] / std - 1) < 2e-3
    assert abs(res.fit_variance / 4.657e-3 - 1) < 1e-3
    assert abs(100 * res.r2 - 98.77) < 0.01
    np.testing.assert_allclose(res.natural_frequency, [res["a0"]])
    np.testing.assert_allclose(res.damping, [1.0])


def test_euler_sum_shifts_the_std_by_about_two_percent(demo):
    """The reason for the end-point corrections: a plain sum moves the std by ~2 %."""
    cubic = tfest(demo, "da", "p", numerator_order=0, denominator_order=1, frequency=F_DEMO)
    U, Z = (fourier_transform(demo.time, demo[c], F_DEMO, method="sum") for c in ("da", "p"))
    zr, xr = _regression(U, Z, 2j * np.pi * F_DEMO, 0, 1, 0.0)
    plain = least_squares(xr, zr)
    shift = np.abs(plain.std / cubic.std - 1)
    assert np.all((shift > 0.01) & (shift < 0.03))


@pytest.fixture(scope="module")
def delayed_system():
    rng = np.random.default_rng(21)
    t = np.arange(0.0, 20.0 + 1e-9, 0.02)
    u = signal.chirp(t, f0=0.1, f1=2.5, t1=20.0, method="logarithmic") * np.deg2rad(2.0)
    wn, zeta, gain, tau = 4.0, 0.5, 16.0, 0.08
    ud = np.interp(t - tau, t, u, left=0.0)
    _, y, _ = signal.lsim(([gain], [1.0, 2 * zeta * wn, wn ** 2]), ud, t)
    data = FlightData.from_arrays(t, {"de": u, "q": y + 0.002 * rng.standard_normal(t.size)})
    return data, {"b0": gain, "a1": 2 * zeta * wn, "a0": wn ** 2, "tau": tau}


def test_loest_recovers_delay_and_modes(delayed_system):
    data, truth = delayed_system
    res = loest(data, "de", "q", numerator_order=0, denominator_order=2, band=(0.1, 2.5),
                spacing=0.05, max_delay=0.3)
    assert res.names == ("b0", "a1", "a0", "tau")
    err = [(res[n] - v) / res.std[res.names.index(n)] for n, v in truth.items()]
    assert np.all(np.abs(err) < 3), err
    assert abs(res.natural_frequency[0] - 4.0) < 0.1 and abs(res.damping[0] - 0.5) < 0.05
    assert res.r2 > 0.99
    oe = loest(data, "de", "q", numerator_order=0, denominator_order=2, band=(0.1, 2.5),
               spacing=0.05, max_delay=0.3, fit="output_error")
    err = [(oe[n] - v) / oe.std[oe.names.index(n)] for n, v in truth.items()]
    assert np.all(np.abs(err) < 3), err


def test_front_door(demo):
    with pytest.raises(OptionError, match="numerator_order"):
        tfest(demo, "da", "p", numerator_order=2, denominator_order=1, frequency=F_DEMO)
    with pytest.raises(OptionError, match="fit"):
        tfest(demo, "da", "p", numerator_order=0, denominator_order=1, frequency=F_DEMO,
              fit="magnitude")
    assert transforms([demo], ["da"], F_DEMO, detrend="none", where="x").shape == (29, 1)
