"""The report's fixed ticks (report.figures._fixed_ticks) draw what matplotlib's own would."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator, NullLocator

from aerosid.report.figures import _decade, _fixed_ticks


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


def _fixed_labels(ax, along):
    pos = 0 if along == "x" else 1
    offset = ax.transAxes.transform((0.0, 0.0))[1 - pos]  # labels sit outside the axes
    found = []
    for t in ax.texts:
        centre = t.get_window_extent().get_points().mean(axis=0)
        outside = centre[1 - pos] < offset
        if outside:
            found.append((t.get_text(), centre[pos]))
    return found


def test_fixed_ticks_match_matplotlibs_labels_positions_and_grid():
    ref, ref_axes = _panels()
    _drawn(ref)
    fig, axes = _panels()
    _fixed_ticks(axes)
    _drawn(fig)
    top, low = axes
    # the upper panel's x ticks have no labels (shared x); its y labels are matplotlib's
    for (ax_ref, ax), along in [((ref_axes[0], top), "y"), ((ref_axes[1], low), "x"),
                                ((ref_axes[1], low), "y")]:
        want = _matplotlib_ticks(ax_ref, ax_ref.xaxis if along == "x" else ax_ref.yaxis)
        got = sorted(_fixed_labels(ax, along), key=lambda p: p[1])
        assert [w[0] for w in sorted(want, key=lambda p: p[1])] == [g[0] for g in got]
        np.testing.assert_allclose([g[1] for g in got],
                                   sorted(w[1] for w in want), atol=2.0)  # pixels (bbox centre)
    assert _matplotlib_ticks(ref_axes[0], ref_axes[0].xaxis) == []
    assert not [t for t in top.texts if t.get_text() in ("0", "20", "40", "60")]
    # and the pictures agree but for sub-pixel shifts of the labels
    a, b = (np.asarray(_drawn(f).buffer_rgba(), dtype=float) for f in (ref, fig))
    assert np.mean(np.abs(a - b).max(axis=2) > 25) < 0.004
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
    _drawn(fig)
    label = top.yaxis.label.get_window_extent()
    widest = max(t.get_window_extent().x1 - t.get_window_extent().x0 for t in top.texts)
    ticks_left = min(t.get_window_extent().x0 for t in top.texts)
    assert widest > 10.0                        # "11650" at 7 pt and 100 dpi
    assert label.x1 < ticks_left                # the y label is clear of the tick labels
    assert ticks_left - label.x1 < 12.0         # and not far from them
