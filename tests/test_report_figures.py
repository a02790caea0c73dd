"""The report's fixed ticks (report.figures._fixed_ticks) draw what matplotlib's own would."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator, NullLocator

from aerosid.report.figures import _fixed_ticks, _TickLabels
from aerosid.report.series import decade_label as _decade


def _panels():
    """Two stacked panels sharing x (the upper one without x labels), the lower one log-y."""
    fig = Figure(figsize=(5.0, 4.0))
    top, low = fig.subplots(2, 1, sharex=True)
    t = np.linspace(0.0, 61.3, 400)
    top.plot(t, 11600.0 + 90.0 * np.sin(0.3 * t))      # values that need no offset text
    low.semilogy(t, np.exp(-0.3 * t) + 1e-6)
    low.yaxis.set_minor_locator(NullLocator())
    low.yaxis.set_major_formatter(FuncFormatter(_decade))
    for ax in (top, low):
        ax.tick_params(labelsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=6))
        ax.grid(True, lw=0.3)
    top.yaxis.set_major_locator(MaxNLocator(nbins=4))
    top.set_ylabel("thrust [N]")
    return fig, (top, low)


def _drawn(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _matplotlib_ticks(ax, axis):
    """(label, display position along the axis) of the tick labels matplotlib draws: its
    locator's ticks within the limits, labelled by its formatter (``get_ticklabels`` also
    lists stale ticks outside the limits, which are not drawn)."""
    pos = 0 if axis is ax.xaxis else 1
    trans = ax.transData.transform
    lo, hi = sorted(trans(np.array([ax.get_xlim(), ax.get_ylim()]).T)[:, pos])
    locs = [v for v in axis.get_majorticklocs()
            if lo - 0.01 <= trans([(v, 1.0)] if pos == 0 else [(1.0, v)])[0, pos] <= hi + 0.01]
    labels = axis.get_major_formatter().format_ticks(locs)
    return [(t, trans([(v, 1.0)] if pos == 0 else [(1.0, v)])[0, pos])
            for v, t in zip(locs, labels, strict=True) if t and axis.get_tick_params().get(
                "labelbottom" if pos == 0 else "labelleft", True)]


def _label_boxes(ax, renderer):
    """(label, display box) of every tick label the fixed ticks drew on ``ax``."""
    return [placed for a in ax.get_children() if isinstance(a, _TickLabels)
            for placed in a.placed(renderer)]


def _fixed_labels(ax, along, renderer):
    pos = 0 if along == "x" else 1
    offset = ax.transAxes.transform((0.0, 0.0))[1 - pos]  # labels sit outside the axes
    found = []
    for text, box in _label_boxes(ax, renderer):
        centre = box.get_points().mean(axis=0)
        outside = centre[1 - pos] < offset
        if outside:
            found.append((text, centre[pos]))
    return found


def test_fixed_ticks_match_matplotlibs_labels_positions_and_grid():
    ref, ref_axes = _panels()
    _drawn(ref)
    fig, axes = _panels()
    _fixed_ticks(axes)
    renderer = _drawn(fig)
    top, low = axes
    # the upper panel's x ticks have no labels (shared x); its y labels are matplotlib's
    for (ax_ref, ax), along in [((ref_axes[0], top), "y"), ((ref_axes[1], low), "x"),
                                ((ref_axes[1], low), "y")]:
        want = _matplotlib_ticks(ax_ref, ax_ref.xaxis if along == "x" else ax_ref.yaxis)
        got = sorted(_fixed_labels(ax, along, renderer), key=lambda p: p[1])
        assert [w[0] for w in sorted(want, key=lambda p: p[1])] == [g[0] for g in got]
        np.testing.assert_allclose([g[1] for g in got],
                                   sorted(w[1] for w in want), atol=2.0)  # pixels (bbox centre)
    assert _matplotlib_ticks(ref_axes[0], ref_axes[0].xaxis) == []
    assert not [t for t, _ in _label_boxes(top, renderer) if t in ("0", "20", "40", "60")]
    assert not top.texts                        # the labels are one artist per axis
    # and the pictures agree: each label within a pixel of where matplotlib draws it (its
    # glyphs are rendered at whole pixels, matplotlib's at sub-pixel offsets), everything
    # else but for a few pixels
    a, b = (np.asarray(_drawn(f).buffer_rgba(), dtype=float)[..., :3] for f in (ref, fig))
    height = a.shape[0]
    boxes = [t.get_window_extent() for ax in ref_axes for axis in (ax.xaxis, ax.yaxis)
             for t in axis.get_ticklabels() if t.get_text() and t.get_visible()]
    inside = np.zeros(a.shape[:2], dtype=bool)
    for box in boxes:
        r0, r1 = int(height - box.y1) - 3, int(height - box.y0) + 3
        c0, c1 = int(box.x0) - 3, int(box.x1) + 3
        if r0 < 4 or c0 < 4 or r1 > height - 4 or c1 > a.shape[1] - 4:
            continue                                   # stale tick outside the figure
        inside[r0:r1, c0:c1] = True
        cost = {(dy, dx): np.abs(a[r0:r1, c0:c1] - b[r0 + dy:r1 + dy, c0 + dx:c1 + dx]).sum()
                for dy in range(-3, 4) for dx in range(-3, 4)}
        if cost[0, 0]:                                # else the same pixels (none drawn)
            assert max(map(abs, min(cost, key=cost.get))) <= 1
    assert inside.any()
    assert np.mean((np.abs(a - b).max(axis=2) > 25) & ~inside) < 0.002
    # one collection of grid lines per axis, at the tick positions
    grids = [c for c in top.collections if c.get_zorder() == 1.5]
    assert len(grids) == 2
    xs = sorted(seg[0][0] for seg in grids[0].get_segments())
    assert xs == pytest.approx([v for v in ref_axes[0].get_xticks() if 0.0 <= v <= 61.3 * 1.05])
    # no tick objects left to build; limits frozen at matplotlib's autoscaled ones
    assert isinstance(top.xaxis.get_major_locator(), NullLocator)
    assert top.get_ylim() == pytest.approx(ref_axes[0].get_ylim())
    assert low.get_ylim() == pytest.approx(ref_axes[1].get_ylim())


def test_axis_label_moves_out_past_the_tick_labels():
    fig, (top, _) = _panels()
    _fixed_ticks(fig.axes)
    renderer = _drawn(fig)
    label = top.yaxis.label.get_window_extent()
    boxes = [box for _, box in _label_boxes(top, renderer)]
    widest = max(box.width for box in boxes)
    ticks_left = min(box.x0 for box in boxes)
    assert widest > 10.0                        # "11650" at 7 pt and 100 dpi
    assert label.x1 < ticks_left                # the y label is clear of the tick labels
    assert ticks_left - label.x1 < 12.0         # and not far from them


def test_tick_labels_reach_vector_files(tmp_path):
    """On a canvas other than Agg (SVG here) each label is drawn as text, the same labels."""
    import re

    from aerosid.report.figures import save_figure

    fig, (top, low) = _panels()
    _fixed_ticks(fig.axes)
    renderer = _drawn(fig)
    want = sorted(t for ax in (top, low) for t, _ in _label_boxes(ax, renderer))
    svg = save_figure(fig, tmp_path / "panels.svg").read_text(encoding="utf-8")
    drawn = re.findall(r"<!-- (.*?) -->", svg)             # one comment per text drawn
    assert want and sorted(t for t in drawn if t in want) == want
    assert "11600" in want and "10⁻³" in want
