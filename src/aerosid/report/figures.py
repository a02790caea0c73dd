"""Matplotlib figures for image files (the only aerosid module that imports matplotlib).

The channels of a flight-data file (``aerosid inspect --plot``), designed inputs'
energy spectra (``aerosid design --plot``), and the drawing helpers of the regression,
frequency-response, flight-log and airship figures: :func:`save_figure` writes any of
them (PNG, SVG, PDF), :func:`figure_png` gives PNG bytes (the regression and fleet
reports embed them). The HTML report of ``aerosid run`` draws its result figures as
inline SVG without matplotlib (:mod:`aerosid.report.svgfigures`).

Figures are drawn on the non-interactive Agg canvas (attached per figure, so the
process-wide matplotlib backend of a user's session is left alone; pyplot is never
imported) and written atomically: to
a temporary file in the target folder, then moved into place with
:func:`os.replace`, so a reader never sees a half-written PNG.
"""

from __future__ import annotations

import functools
import io
import math
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator
from matplotlib.transforms import Bbox

from aerosid.data import FlightData
from aerosid.io.results import write_bytes

__all__ = [
    "figure_png",
    "fixed_ticks",
    "plot_channels",
    "plot_input_energy_spectra",
    "save_figure",
]


def save_figure(fig: Figure, path, *, dpi: int = 100) -> Path:
    """Write ``fig`` to ``path`` atomically (format from the extension); return the path."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    if fmt == "png":
        return write_bytes(path, figure_png(fig, dpi=dpi))  # atomic, with the usual mode
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return write_bytes(path, buf.getvalue())


def _panel_figure(width: float, height: float, *, left: float = 0.85, right: float = 0.2,
                  top: float = 0.6, bottom: float = 0.5, hspace: float = 0.25,
                  wspace: float = 0.28) -> Figure:
    """A figure of panel grids with fixed margins in inches.

    Fixed margins instead of matplotlib's constrained layout: the layout solver
    measures every tick label twice and costs more than drawing the panels, and
    stacked time-history panels need no solver.
    """
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(left=left / width, right=1 - right / width, top=1 - top / height,
                        bottom=bottom / height, hspace=hspace, wspace=wspace)
    return fig


def _label_lowest_panels(axes, label: str) -> None:
    """Tick labels and ``label`` on the lowest visible panel of each column (shared x)."""
    for col in axes.T:
        visible = [a for a in col if a.get_visible()]
        if visible:
            visible[-1].xaxis.set_tick_params(labelbottom=True)
            visible[-1].set_xlabel(label, fontsize=8)


def _title(ax, text: str, fontsize: float) -> None:
    """Axes title at the top edge (a fixed ``y`` skips matplotlib's overlap search,
    which measures every tick label of the panel; the title lands where it would anyway)."""
    ax.set_title(text, fontsize=fontsize, y=1.0)


def fixed_ticks(axes) -> None:
    """The left and bottom ticks of ``axes`` as a few plain artists (:func:`_fixed_ticks`),
    logarithmic axes labelled by decade in plain text (10⁻³: no mathtext) without minor
    ticks. Call it once the panels' data and limits are final; axes with ticks on the
    right (``twinx``) are left as they are."""
    from matplotlib.ticker import FuncFormatter

    from aerosid.report.series import decade_label

    mine = [ax for ax in axes if ax.yaxis.get_ticks_position() != "right"]
    for ax in mine:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_formatter(FuncFormatter(decade_label))
    _fixed_ticks(mine)


def _fixed_ticks(axes) -> None:
    """Draw the ticks, grid lines and tick labels of ``axes`` as a few plain artists.

    Matplotlib builds five artists per tick (tick mark, grid line, label and their
    twins on the other side) anew for every drawing: in a figure of small panels that
    is two thirds of the drawing time. Here each axis gets one line of tick-mark
    markers, one collection of grid lines and one artist for its labels
    (:class:`_TickLabels`), at the ticks and with
    the labels that matplotlib would draw for the final limits (its locator and
    formatter, its label visibility and grid settings, its sizes and pads); the axis
    itself then has no ticks, and its label is moved out by the tick labels' width.
    Call it once the panels' data and limits are final: the ticks no longer follow
    later changes of the limits.
    """
    fixed = [(ax, axis) for ax in axes if ax.get_visible() and ax.axison
             for axis in (ax.xaxis, ax.yaxis)]
    # ticks first, for all axes: shared axes share one locator, which is then set to none
    ticks = [_axis_ticks(ax, axis) for ax, axis in fixed]
    for (ax, axis), (locs, labels, offset) in zip(fixed, ticks, strict=True):
        _draw_ticks(ax, axis, locs, labels, offset)


def _axis_ticks(ax, axis) -> tuple[list, list, str]:
    """Tick locations inside the final limits (which it freezes), their labels and the
    formatter's offset text (``''`` when none)."""
    view = axis.get_view_interval()
    x = axis is ax.xaxis
    if ax.get_autoscalex_on() if x else ax.get_autoscaley_on():   # else frozen already (a
        (ax.set_xlim if x else ax.set_ylim)(*view)   # shared sibling's): no more autoscaling
    scale = axis.get_transform().transform
    lo, hi = sorted(scale(np.asarray(view, dtype=float)))
    slack = 1e-9 * (hi - lo)
    every = np.asarray(axis.get_majorticklocs(), dtype=float)
    formatter = axis.get_major_formatter()
    labels = formatter.format_ticks(every)        # all of them, as matplotlib formats them
    inside = (scale(every) >= lo - slack) & (scale(every) <= hi + slack)
    return (every[inside].tolist(), [t for t, keep in zip(labels, inside, strict=True) if keep],
            formatter.get_offset() if hasattr(formatter, "get_offset") else "")


def _draw_ticks(ax, axis, locs, labels, offset) -> None:
    """Tick marks, grid lines and labels of one axis as plain artists (see _fixed_ticks)."""
    from matplotlib import markers, rcParams
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.transforms import ScaledTranslation

    x = axis is ax.xaxis
    name = "xtick" if x else "ytick"
    kw = axis.get_tick_params()
    axis.set_major_locator(NullLocator())
    axis.set_minor_locator(NullLocator())
    if not locs:
        return
    blend = ax.get_xaxis_transform() if x else ax.get_yaxis_transform()
    if kw.get("gridOn"):
        ends = [[(v, 0.0), (v, 1.0)] if x else [(0.0, v), (1.0, v)] for v in locs]
        ax.add_collection(LineCollection(
            ends, transform=blend, colors=kw.get("grid_color", rcParams["grid.color"]),
            linewidths=kw.get("grid_lw", rcParams["grid.linewidth"]), zorder=1.5),
            autolim=False)
    size, pad = rcParams[f"{name}.major.size"], rcParams[f"{name}.major.pad"]
    if kw.get("bottom" if x else "left", True):
        zeros = [0.0] * len(locs)
        ax.add_artist(Line2D(locs if x else zeros, zeros if x else locs, ls="none",
                             marker=markers.TICKDOWN if x else markers.TICKLEFT, ms=size,
                             mew=rcParams[f"{name}.major.width"],
                             color=rcParams[f"{name}.color"], transform=blend,
                             clip_on=False, zorder=2.5))
    fontsize = kw.get("labelsize", rcParams[f"{name}.labelsize"])
    if not kw.get("labelbottom" if x else "labelleft", True):
        return
    gap = (size + pad) / 72.0
    shift = ScaledTranslation(0.0, -gap, ax.figure.dpi_scale_trans) if x else \
        ScaledTranslation(-gap, 0.0, ax.figure.dpi_scale_trans)
    rotation = kw.get("rotation", 0.0)
    if rotation % 360 == 0:
        ax.add_artist(_TickLabels(locs, labels, x=x, transform=blend + shift, fontsize=fontsize))
    else:
        for v, text in zip(locs, labels, strict=True):
            ax.text(v if x else 0.0, 0.0 if x else v, text, transform=blend + shift,
                    fontsize=fontsize, ha="center" if x else "right",
                    va="top" if x else "center_baseline", rotation=rotation, clip_on=False)
    if offset:
        ax.annotate(offset, (1.0, 0.0) if x else (0.0, 1.0), xycoords="axes fraction",
                    fontsize=fontsize, ha="right" if x else "left", va="top" if x else "bottom",
                    xytext=(0.0, -(size + pad) - 1.4 * fontsize) if x else (0.0, 2.0),
                    textcoords="offset points")
    across = x == (rotation % 180 == 0)               # the labels' extent away from the axis
    extent = 0.9 * fontsize if across else _text_width(labels, fontsize)
    axis.labelpad = rcParams["axes.labelpad"] + size + pad + extent


class _TickLabels(Artist):
    """The tick labels of one axis as one artist: upright texts centred below their tick (x)
    or right-aligned and centred on it (y), placed as matplotlib's ``Text`` places them.

    A ``Text`` per label lays out and renders its glyphs one by one at every drawing; on
    the Agg canvas this artist renders each distinct label once per process (size,
    resolution and colour alike, :func:`_label_bitmap`) and copies the bitmap, the pixels
    ``Text`` draws at a whole-pixel position. Other canvases (SVG, PDF) get
    ``renderer.draw_text`` for each label.

    Parameters
    ----------
    locs : sequence of float
        Tick positions along the axis (data units).
    labels : sequence of str
    x : bool
        Labels of the x axis (else the y axis).
    transform : Transform
        From (position along the axis, 0) to the labels' anchor points in display units.
    fontsize : float or str
    """

    def __init__(self, locs, labels, *, x: bool, transform, fontsize):
        from matplotlib import rcParams
        from matplotlib.colors import to_rgb
        from matplotlib.font_manager import FontProperties, findfont

        super().__init__()
        self._x, self.labels = x, [str(t) for t in labels]
        along = np.asarray(locs, dtype=float)
        self._anchors = np.column_stack([along, np.zeros_like(along)] if x else
                                        [np.zeros_like(along), along])
        self._prop = FontProperties(size=fontsize)
        self._font, self._size = findfont(self._prop), self._prop.get_size_in_points()
        self._color = rcParams["text.color"]
        self._rgb = tuple(round(255 * c) for c in to_rgb(self._color))
        self._antialiased = bool(rcParams["text.antialiased"])
        self.set_transform(transform)
        self.set_clip_on(False)
        self.set_zorder(3)

    def placed(self, renderer) -> list[tuple[str, Bbox]]:
        """``(label, box)`` of each label drawn on ``renderer``: its line box in display
        units, the box ``Text.get_window_extent`` gives for the same label."""
        return [(label, Bbox([[left, base - descent], [left + width, base + ascent]]))
                for label, left, base, width, ascent, descent in self._layout(renderer)]

    def _stamped(self, renderer) -> bool:
        """Whether the labels are copied bitmaps (Agg, antialiased text) on ``renderer``."""
        return self._antialiased and isinstance(renderer, RendererAgg)

    def _layout(self, renderer):
        agg = self._stamped(renderer)
        ascent, descent = _line_box(self._font, self._size, renderer,
                                    self.get_figure(root=True))
        for label, (x, y) in zip(self.labels, self.get_transform().transform(self._anchors),
                                 strict=True):
            if label:
                width = (self._bitmap(label, renderer)[3] if agg else
                         renderer.get_text_width_height_descent(label, self._prop,
                                                                ismath=False)[0])
                yield ((label, x - width / 2.0, y - ascent, width, ascent, descent) if self._x
                       else (label, x - width, y - ascent / 2.0, width, ascent, descent))

    def _bitmap(self, label, renderer):
        from matplotlib.backends.backend_agg import get_hinting_flag

        return _label_bitmap(label, self._font, self._size, renderer.dpi, self._rgb,
                             get_hinting_flag())

    def draw(self, renderer) -> None:
        if not self.get_visible() or not self.labels:
            return
        gc = renderer.new_gc()
        gc.set_foreground(self._color)
        gc.set_antialiased(self._antialiased)
        agg = self._stamped(renderer)
        height = renderer.get_canvas_width_height()[1]
        for label, left, base, *_ in self._layout(renderer):
            if agg:
                image, dx, dy, _ = self._bitmap(label, renderer)
                renderer.draw_image(gc, round(left + dx), round(base - dy) - 1, image)
            else:
                renderer.draw_text(gc, left, height - base if renderer.flipy() else base,
                                   label, self._prop, 0.0)
        gc.restore()
        self.stale = False


#: (canvas kind, font file, size, dpi) -> (ascent, descent) of a one-line Text
_LINE_BOXES: dict = {}


def _line_box(font: str, size: float, renderer, figure) -> tuple[float, float]:
    """``(ascent, descent)`` [display units] of the line box of a one-line ``Text`` in the
    font file ``font`` at ``size`` [pt] about its baseline (at least the font's own ascent
    and descent), on ``renderer`` drawing ``figure``; measured once per kind of canvas,
    font, size and resolution."""
    key = (type(renderer).__name__, font, size, figure.dpi)
    box = _LINE_BOXES.get(key)
    if box is None:
        from matplotlib.font_manager import FontProperties
        from matplotlib.text import Text

        probe = Text(0.0, 0.0, "0", fontproperties=FontProperties(fname=font, size=size),
                     va="baseline")
        probe.set_figure(figure)
        extent = probe.get_window_extent(renderer)   # about the baseline at 0
        box = _LINE_BOXES[key] = (extent.y1, -extent.y0)
    return box


@functools.lru_cache(maxsize=2048)
def _label_bitmap(label: str, font: str, size: float, dpi: float, rgb: tuple[int, int, int],
                  hinting):
    """``(RGBA image, dx, dy, width)``: ``label`` in the font file ``font`` at ``size`` [pt]
    and ``dpi`` rendered (antialiased, FreeType ``hinting`` flags) as the Agg canvas renders
    text, to be drawn with its lower left corner at (left + dx, baseline − dy), and its
    advance width (that of ``RendererAgg.get_text_width_height_descent``) [pixels, y up]."""
    from matplotlib.font_manager import get_font

    font = get_font(font)
    font.clear()
    font.set_size(size, dpi)
    font.set_text(label, 0.0, flags=hinting)
    font.draw_glyphs_to_bitmap(antialiased=True)
    alpha = np.asarray(font.get_image())
    image = np.empty(alpha.shape + (4,), dtype=np.uint8)
    image[..., :3] = rgb
    image[..., 3] = alpha
    image = image[::-1]                       # draw_image takes the bottom row first
    image.setflags(write=False)
    return (image, font.get_bitmap_offset()[0] / 64.0, font.get_descent() / 64.0,
            font.get_width_height()[0] / 64.0)


def _text_width(texts, fontsize: float) -> float:
    """Width [pt] of the widest of ``texts`` in the default font (measured: the strings
    within three characters of the longest)."""
    from matplotlib.font_manager import FontProperties, findfont

    prop = FontProperties(size=fontsize)
    return _widest(frozenset(t for t in texts if t), prop.get_size_in_points(), findfont(prop))


@functools.lru_cache(maxsize=1024)
def _widest(texts: frozenset, size: float, font: str) -> float:
    """:func:`_text_width` in ``size`` [pt] of the font file ``font`` (the panels of a report
    repeat their labels)."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    prop = FontProperties(fname=font, size=size)
    most = max(map(len, texts), default=0)
    return max((text_to_path.get_text_width_height_descent(t, prop, ismath=False)[0]
                for t in texts if len(t) >= most - 3), default=0.0)


def plot_channels(data: FlightData, path, *, max_rows: int = 10, max_columns: int = 4,
                  dpi: int = 100) -> Path:
    """Plot every channel of ``data`` against time, one small panel each, to a PNG.

    Parameters
    ----------
    data : FlightData
        The maneuver; values are plotted in their stored SI units (labelled).
    path : str or Path
        Output image (``.png``).
    max_rows : int, default 10
        Panels per column of the grid; further channels go into more columns,
        at most ``max_columns`` (then the columns grow longer, so that 100
        channels stay legible: 4 columns of 25 panels).
    max_columns : int, default 4
    dpi : int, default 100
        Resolution.

    Returns
    -------
    Path
        The file written.
    """
    n = max(len(data.channels), 1)
    ncols = min(math.ceil(n / max_rows), max_columns)
    nrows = math.ceil(n / ncols)
    fig = _panel_figure(4.5 * ncols + 0.6, 1.4 * nrows + 0.8)
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    for k, ax in enumerate(axes.T.flat):
        if k >= len(data.channels):
            ax.set_visible(False)
            continue
        ch = data.channels[k]
        ax.plot(data.time, data.values[:, k], lw=0.8)
        ax.set_ylabel(f"{ch.name} [{ch.unit}]" if ch.unit else ch.name, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3)
    _label_lowest_panels(axes, "time [s]")
    _fixed_ticks(axes.flat)
    src = data.metadata.get("source", "")
    fig.suptitle(Path(str(src)).name if src else "flight data", fontsize=10)
    return save_figure(fig, path, dpi=dpi)


def figure_png(fig: Figure, *, dpi: int = 80) -> bytes:
    """The figure as PNG bytes, drawn on the Agg canvas at ``dpi``.

    Written as RGB (the figures are opaque: an alpha channel only adds bytes) with zlib
    level 3 (PIL's default 6 takes a quarter longer for 1 % smaller files).
    """
    from PIL import Image

    canvas = FigureCanvasAgg(fig)
    saved = fig.dpi
    fig.set_dpi(dpi)
    try:
        canvas.draw()
        image = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(),
                                 "raw", "RGBA", 0, 1).convert("RGB")
    finally:
        fig.set_dpi(saved)
    buf = io.BytesIO()
    image.save(buf, format="png", compress_level=3)
    return buf.getvalue()


def plot_input_energy_spectra(spectra, *, bands=None, title: str | None = None) -> Figure:
    """Normalised energy spectra of designed inputs, with their useful bandwidth shaded.

    Parameters
    ----------
    spectra : mapping of str to aerosid.design.spectra.Spectrum
        One spectrum per input channel (e.g. from
        :func:`aerosid.design.spectra.energy_spectrum`); each is drawn normalised to
        its own peak, :math:`E(\\omega)/\\max E`, against :math:`\\omega` [rad/s].
    bands : mapping of str to aerosid.design.spectra.Band, optional
        Band per channel to shade (e.g. ``spectrum.bandwidth(0.5)``).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    bands = dict(bands or {})
    fig = Figure(figsize=(6.0, 3.6), layout="constrained")
    ax = fig.subplots()
    for k, (name, sp) in enumerate(dict(spectra).items()):
        color = f"C{k % 10}"
        ax.plot(sp.omega, sp.normalised, lw=1.0, color=color, label=name)
        band = bands.get(name)
        if band is not None:
            ax.axvspan(band.low, band.high, color=color, alpha=0.12, lw=0)
            ax.axhline(band.level, color="0.5", lw=0.5, ls=":")
    ax.set_xlabel("angular frequency ω [rad/s]", fontsize=8)
    ax.set_ylabel("energy / peak energy", fontsize=8)
    ax.set_ylim(0.0, 1.05)
    ax.set_xlim(left=0.0)
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, loc="upper right")
    _title(ax, title or "normalised input energy spectra", fontsize=9)
    return fig
