"""The SVG figures of the regression report (aerosid.report.svgregression)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from aerosid.preprocess import fourier_smooth
from aerosid.report import svgregression


@pytest.fixture(scope="module")
def smoothed():
    t = np.arange(0.0, 20.0, 0.02)
    rng = np.random.default_rng(3)
    raw = np.column_stack([np.sin(0.5 * t), 0.1 * np.cos(0.8 * t)]) \
        + 1e-3 * rng.standard_normal((t.size, 2))
    return t, raw, fourier_smooth(t, raw, cutoff_hz=2.0)


def test_smoothing_draws_coefficients_filter_cutoff_and_both_histories(smoothed):
    t, raw, res = smoothed
    fig = svgregression.smoothing(res, t, raw, names=["alpha", "V"])
    svg = fig.svg("smoothing")
    assert len(fig.panels) == 6              # 2 rows × (coefficients, history), then 2 twins
    coef, history, twin = fig.panels[0], fig.panels[1], fig.panels[4]
    assert coef.y.log and coef.x.lim == (0.0, 12.0)     # 6 × the cut-off, below Nyquist 25 Hz
    assert twin.y.lim == (0.0, 1.05) and twin.ylabel == "Wiener filter" and twin.y.right
    assert history.ylabel == "alpha [deg]" and history.x.lim == (0.0, float(t[-1]))
    assert "alpha: frequency cut-off at 2 Hz (manual)" in svg
    for text in ("|b_k|", "cut-off 2 Hz", "noise floor", "measured", "smoothed"):
        assert f">{text}</text>" in svg, text
    # the smoothed alpha in degrees: its largest value is the top of the history's data
    top = float(np.max(np.degrees(res.smoothed[:, 0])))
    assert max(np.max(np.degrees(raw[:, 0])), top) == pytest.approx(
        history.y.lim[1] - 0.05 * (history.y.lim[1] - history.y.lim[0]) / 1.1, rel=1e-9)
    kept = np.flatnonzero(res.frequencies <= 12.0).size     # one dot per shown coefficient
    dots = re.findall(r'<path d="([^"]*)" stroke="#4d4d4d" stroke-width="2.0"', svg)
    assert 0 < dots[0].count("h0") <= kept


def test_coefficient_psd_has_one_log_panel_per_coefficient_and_a_legend():
    f = np.linspace(0.0, 5.0, 11)
    spectra = {"whole record": {"CL": (f, 1.0 + f), "Cm": (f, 2.0 + f), "CD": (f, 1e-3 + f)},
               "clipped": {"CL": (f, 0.5 + f)}}
    fig = svgregression.coefficient_psd(spectra)
    svg = fig.svg("psd")
    assert [p.ylabel for p in fig.panels] == ["CL [1/Hz]", "Cm [1/Hz]", "CD [1/Hz]"]
    assert all(p.y.log and p.x.lim == (0.0, 5.0) for p in fig.panels)
    assert [p.x.labels for p in fig.panels] == [False, True, True]
    assert ">whole record</text>" in svg and ">clipped</text>" in svg
    assert fig.panels[0].y.ticks[0] == [-1.0, 0.0, 1.0]   # 0.5 .. 6: the decades around
    assert svg.count('stroke="#d62728"') == 2           # clipped CL, and its legend line


def test_coefficient_fits_title_every_fit_with_its_r2(tmp_path):
    from aerosid.estimation.coefficients import CoefficientsResult

    class Fit:
        def __init__(self, r2):
            self.n_samples, self.r2 = 5, r2
            self.fitted = np.array([0.0, 1.0, 2.0, 1.0, 0.0])
            self.residuals = np.array([0.1, -0.1, 0.0, 0.1, -0.1])

    result = CoefficientsResult.__new__(CoefficientsResult)
    object.__setattr__(result, "fits", {"CL": Fit(0.9876), "Cm": None, "Cn": Fit(0.5)})
    fig = svgregression.coefficient_fits(result)
    svg = fig.svg("fits")
    assert [p.ylabel for p in fig.panels] == ["CL", "Cn"]
    assert "CL: R² = 98.76 %" in svg and "Cn: R² = 50.00 %" in svg
    assert fig.panels[0].x.lim == (0.0, 4.0) and fig.panels[0].y.lim[1] > 2.0
