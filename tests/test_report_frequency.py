"""Frequency-domain figures draw the numbers of the results they are given."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from aerosid.data import FlightData
from aerosid.estimation.frequency import frequency_response, realtime_fd_regression, tfest
from aerosid.report.figures import save_figure
from aerosid.report.frequency import plot_bode, plot_estimate_history, plot_transfer_check


@pytest.fixture(scope="module")
def record():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 40.0, 0.02)
    u = signal.chirp(t, 0.1, 40.0, 2.0)
    y = signal.lsim(([2.0], [1.0, 1.5]), u, t)[1] + 1e-3 * rng.standard_normal(t.size)
    return FlightData.from_arrays(t, {"u": u, "y": y, "ydot": -1.5 * y + 2.0 * u})


def test_bode_lines_are_the_response(record, tmp_path):
    fr = frequency_response(record, ["u"], ["y"], band=(0.1, 2.0), points=25, window_s=20.0)
    tf = tfest(record, "u", "y", numerator_order=0, denominator_order=1,
               frequency=fr.frequency)
    fig = plot_bode(fr, model=tf)
    mag_ax, phase_ax, coh_ax = (fig.axes[k] for k in range(3))
    np.testing.assert_allclose(mag_ax.lines[0].get_ydata(), fr.magnitude_db[:, 0, 0])
    model_db = 20 * np.log10(np.abs(tf.response))
    np.testing.assert_allclose(mag_ax.lines[1].get_ydata(), model_db)
    np.testing.assert_allclose(coh_ax.lines[0].get_ydata(), fr.coherence[:, 0])
    assert save_figure(fig, tmp_path / "bode.png").stat().st_size > 5000
    check = plot_transfer_check(tf)
    np.testing.assert_allclose(check.axes[0].lines[1].get_ydata(), tf.simulated)


def test_estimate_history_lines(record):
    rt = realtime_fd_regression(record, "ydot", ["y", "u"], band=(0.1, 1.5), spacing=0.05)
    fig = plot_estimate_history(rt, truth={"y": -1.5, "u": 2.0})
    for k in range(2):
        np.testing.assert_allclose(fig.axes[k].lines[0].get_ydata(), rt.estimates[:, k])
