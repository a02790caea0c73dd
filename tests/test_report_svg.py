"""The report's vector figures (report.svg, report.svgfigures): ticks, colours, geometry and
what each figure of the HFB-320 result draws."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from aerosid.estimation import EstimationResult
from aerosid.report import svgfigures
from aerosid.report.svg import (
    Figure,
    _thin,
    diverging_colour,
    nice_ticks,
    tick_labels,
)


@pytest.mark.parametrize(("lo", "hi", "nbins", "integer", "ticks"), [
    (0.0, 60.0, 5, False, [0.0, 20.0, 40.0, 60.0]),
    (0.0, 60.0, 8, False, [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]),
    (-1.05, 1.05, 4, False, [-1.0, -0.5, 0.0, 0.5, 1.0]),
    (-1.05, 1.05, 3, False, [-1.0, 0.0, 1.0]),
    (-0.3, 0.9, 5, False, [-0.2, 0.0, 0.2, 0.4, 0.6, 0.8]),
    (-0.3, 0.9, 3, False, [0.0, 0.5]),
    (11512.0, 11768.0, 5, False, [11550.0, 11600.0, 11650.0, 11700.0, 11750.0]),
    (-0.25, 5.25, 6, True, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]),
    (0.7, 2.2, 6, True, [1.0, 2.0]),
])
def test_nice_ticks(lo, hi, nbins, integer, ticks):
    assert nice_ticks(lo, hi, nbins, integer=integer) == pytest.approx(ticks, abs=1e-12)


def test_tick_labels_as_matplotlib_writes_them():
    assert tick_labels([-0.25, 0.0, 0.25, 0.5]) == (["−0.25", "0.00", "0.25", "0.50"], 0)
    assert tick_labels([-1.0, 0.0, 1.0]) == (["−1", "0", "1"], 0)
    assert tick_labels([11550.0, 11600.0]) == (["11550", "11600"], 0)
    # large and small values: the labels in units of 10ⁿ, the axis says ×10ⁿ
    assert tick_labels([0.0, 2e5, 4e5]) == (["0", "2", "4"], 5)
    assert tick_labels([0.0, 2e-4, 4e-4]) == (["0", "2", "4"], -4)


def test_diverging_colours_of_rdbu():
    assert diverging_colour(-1.0) == "#053061"
    assert diverging_colour(0.0) == "#f7f7f7"
    assert diverging_colour(1.0) == "#67001f"
    assert diverging_colour(2.0) == "#67001f"
    # half way between the white and the first pink of the scale
    assert diverging_colour(0.1) == "#fae9df"


def test_dense_lines_keep_each_quarter_points_extremes():
    px = np.linspace(0.0, 50.0, 5001)
    py = np.sin(7.0 * px) + 0.01 * px
    x, y = _thin(px, py)
    assert x.size <= 4 * 201 and x[0] == px[0] and x[-1] == px[-1]
    assert np.all(np.diff(x) > 0)
    # every quarter point keeps its lowest and highest point
    cell = np.floor(px * 4.0)
    for c in (0.0, 37.0, 123.0, 199.0):
        sel = cell == c
        kept = np.floor(x * 4.0) == c
        assert y[kept].min() == py[sel].min() and y[kept].max() == py[sel].max()


def test_grid_geometry_is_subplots_adjust():
    fig = Figure(6.0, 4.0)
    rows = fig.grid(2, 2, left=0.85, right=0.2, top=0.6, bottom=0.5, hspace=0.25, wspace=0.28,
                    width_ratios=[2.0, 1.0])
    inner_w, inner_h = 72.0 * (6.0 - 1.05), 72.0 * (4.0 - 1.1)
    h = inner_h / (2 + 0.25)
    mean_w = inner_w / (2 + 0.28)
    (a, b), (c, d) = rows
    assert a.box == pytest.approx((61.2, 43.2, 2 * mean_w * 2 / 3, h))
    assert b.box[0] == pytest.approx(61.2 + 2 * mean_w * 2 / 3 + 0.28 * mean_w)
    assert b.box[0] + b.box[2] == pytest.approx(72.0 * (6.0 - 0.2))
    assert c.box[1] == pytest.approx(43.2 + 1.25 * h)
    assert d.box[1] + d.box[3] == pytest.approx(72.0 * (4.0 - 0.5))


def test_panel_maps_data_to_the_canvas():
    fig = Figure(4.0, 3.0)
    (p,), = fig.grid(1, 1)
    p.x.lim, p.y.lim = (0.0, 10.0), (-1.0, 1.0)
    p.line([0.0, 5.0, 10.0], [-1.0, 0.0, 1.0])
    svg = fig.svg("test")
    left, top, w, h = p.box
    assert f'M{left:.2f} {top + h:.2f}L{left + w / 2:.2f} {top + h / 2:.2f} ' \
           f'{left + w:.2f} {top:.2f}"' in svg
    assert 'viewBox="0 0 288.0 216.0" width="384" height="288"' in svg


def test_log_axis_has_decade_ticks():
    fig = Figure(4.0, 3.0)
    (p,), = fig.grid(1, 1)
    p.y.log = True
    p.line([0.0, 1.0, 2.0], [1e-5, 3e-3, 2e-1])
    fig.svg("log")
    locs, labels = p.y.ticks
    assert locs == [-5.0, -4.0, -3.0, -2.0, -1.0]
    assert labels == ["10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²", "10⁻¹"]
    lo, hi = p.y.lim                 # 5 % margins of the decades spanned
    assert (lo, hi) == pytest.approx((-5.0 - 0.05 * 4.3, np.log10(0.2) + 0.05 * 4.3), rel=1e-3)


@pytest.fixture(scope="module")
def hfb320(hfb320_cli_run):
    record = json.loads((hfb320_cli_run / "result.json").read_text())
    return EstimationResult.from_dict(record), record["figures"]


def test_time_histories_draw_every_output_and_input(hfb320):
    result, _ = hfb320
    fig = svgfigures.time_histories(result)
    n = len(result.outputs) + len(result.inputs)
    assert len(fig.panels) == n
    lines = [[it for it in p.items if it[0] == "line"] for p in fig.panels]
    assert [len(k) for k in lines] == [2] * len(result.outputs) + [1] * len(result.inputs)
    m = result.maneuvers[0]
    alpha = result.outputs.index("alpha")
    np.testing.assert_allclose(lines[alpha][0][2], np.degrees(m.measured[:, alpha]))
    np.testing.assert_allclose(lines[alpha][1][2], np.degrees(m.simulated[:, alpha]))
    assert fig.panels[0].title == "hfb320_1_10.asc"
    assert fig.panels[alpha].ylabel == "alpha [deg]"
    svg = fig.svg("t")
    assert svg.count("<path d=\"M") >= 2 * len(result.outputs) + len(result.inputs)
    assert all(p.x.lim == (m.time[0], m.time[-1]) for p in fig.panels)   # shared, tight


def test_residual_and_spectrum_figures_use_the_stored_data(hfb320):
    result, figures = hfb320
    fig = svgfigures.residuals(result, figures["residuals"])
    right = fig.panels[1::2]
    stems = [next(it for it in p.items if it[0] == "stems") for p in right]
    np.testing.assert_array_equal(stems[0][2], figures["residuals"]["outputs"]["V"]["rho"])
    band = next(it for it in right[0].items if it[0] == "hband")[2]
    assert band.tolist() == [-figures["residuals"]["band"], figures["residuals"]["band"]]
    assert right[0].title.startswith("Ljung–Box p = ")
    spec = svgfigures.spectra(result, figures["spectra"])
    assert len(spec.panels) == len(result.inputs) + len(result.outputs)      # none empty
    assert all(p.y.log for p in spec.panels)


def test_correlation_boxes_the_high_pairs(hfb320):
    result, _ = hfb320
    fig = svgfigures.correlation(result)
    svg = fig.svg("c")
    assert svg.count('stroke-width="1.6"') == 6      # three pairs, both triangles
    assert re.search(r'fill="#fff">−0\.98</text>', svg)
    assert 'url(#aerosid-rdbu)' in svg


def test_eigenvalues_annotated_with_frequency_and_damping(hfb320):
    _, figures = hfb320
    lam = np.array(figures["eigenvalues"]["real"]) + 1j * np.array(figures["eigenvalues"]["imag"])
    fig = svgfigures.eigenvalue_plane(lam)
    (p,) = fig.panels
    texts = [it[3]["text"] for it in p.items if it[0] == "text"]
    upper = lam[lam.imag >= 0]
    assert texts == [f"ωn={abs(z):.3g}, ζ={-z.real / abs(z):.3g}" for z in upper]
    r = 1.25 * np.max(np.abs(lam))
    assert p.y.lim == pytest.approx((-r, r))


def test_lines_break_at_missing_samples_and_skip_them_in_the_limits():
    fig = Figure(4.0, 3.0)
    (p,), = fig.grid(1, 1)
    p.line([0.0, 1.0, 2.0, 3.0, 4.0], [0.0, 1.0, np.nan, 3.0, 4.0])
    svg = fig.svg("gap")
    path = re.search(r'<path d="(M[^"]*)" fill="none" stroke="#1f77b4"', svg).group(1)
    assert path.count("M") == 2 and "nan" not in svg
    assert p.y.lim == pytest.approx((-0.2, 4.2))


def test_twin_panel_shares_the_box_and_x_and_scales_y_on_the_right():
    fig = Figure(4.0, 3.0)
    (p,), = fig.grid(1, 1)
    p.x.lim = (0.0, 10.0)
    p.y.log = True
    p.line([0.0, 10.0], [1e-3, 1e-1])
    w = fig.twin(p)
    w.y.lim, w.y.margin = (0.0, 1.0), 0.0
    w.line([0.0, 10.0], [0.0, 1.0])
    svg = fig.svg("twin")
    left, top, width, h = p.box
    assert w.box == p.box and w.x.lim == p.x.lim and not w.x.labels and w.y.right
    assert f'M{left:.2f} {top + h:.2f}L{left + width:.2f} {top:.2f}"' in svg   # 0..1 full height
    assert svg.count('fill="#fff"/>') == 2              # the canvas and the first panel only
    assert f'x="{left + width + 7.0:.2f}"' in svg       # the twin's tick labels on the right


def test_dots_are_round_capped_strokes_and_thinning_keeps_one_per_half_size():
    fig = Figure(4.0, 3.0)
    (p,), = fig.grid(1, 1)
    p.x.lim, p.y.lim = (0.0, 1.0), (0.0, 1.0)
    x = np.concatenate([np.full(50, 0.5), [0.1]])
    p.markers(x, np.full(51, 0.5), ".", size=2.0, thin=True)
    svg = fig.svg("dots")
    d = re.search(r'<path d="([^"]*)" stroke="#1f77b4" stroke-width="2.0" '
                  'stroke-linecap="round"/>', svg).group(1)
    assert d.count("h0") == 2                            # 50 coincident dots drawn once
    left, top, w, h = p.box
    assert d.startswith(f"M{left + 0.5 * w:.1f} {top + 0.5 * h:.1f}h0")
