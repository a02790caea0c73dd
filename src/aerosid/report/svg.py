"""Vector figures as inline SVG text: panels of lines, markers and texts, drawn by the browser.

The HTML report of ``aerosid run`` embeds its figures as SVG elements written here in plain
Python (no matplotlib: importing and drawing with it cost more than the rest of the report),
so that the page stays one self-contained file without scripts; text is set by the browser
and stays sharp at any zoom. A :class:`Figure` is a canvas in points (1/72 in, shown at
96 CSS pixels per inch like any web image) holding :class:`Panel` s laid out on a grid with
fixed margins (:meth:`Figure.grid`, matplotlib's ``subplots_adjust`` rule); a panel collects
its data in data units and is mapped to the canvas when the figure is written
(:meth:`Figure.svg`): limits from the data with 5 % margins unless given, "nice" linear ticks
(steps 1, 2, 2.5, 5 × 10ⁿ) or decade ticks on a logarithmic axis, grid lines, tick labels and
axis labels. Lines with more points than the panel has quarter points across keep the first,
lowest, highest and last point of every quarter point (what the rasterised line would show).
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field, replace

import numpy as np

from aerosid.report.series import decade_label

__all__ = ["CYCLE", "Figure", "Panel", "diverging_colour", "legend_width", "nice_ticks",
           "text_width"]

#: matplotlib's default colour cycle ("tab10"), and its named colours used by the figures
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
         "#7f7f7f", "#bcbd22", "#17becf")
COLOURS = {"tab:blue": CYCLE[0], "tab:orange": CYCLE[1], "tab:green": CYCLE[2],
           "tab:red": CYCLE[3], "k": "#000000", "w": "#ffffff", "0.25": "#404040",
           "0.5": "#808080"}
#: ColorBrewer's RdBu, blue (−1) to red (+1) (matplotlib's "RdBu_r")
_RDBU_R = ("#053061", "#2166ac", "#4393c3", "#92c5de", "#d1e5f0", "#f7f7f7", "#fddbc7",
           "#f4a582", "#d6604d", "#b2182b", "#67001f")
_FONT = "DejaVu Sans,Verdana,Helvetica,Arial,sans-serif"
#: average advance width of a character of the font [em] (digits 0.64 em in DejaVu Sans)
_EM = 0.62
_TICK, _PAD = 3.5, 3.5            # tick length and tick-label pad [pt]


def _c(colour: str) -> str:
    return COLOURS.get(colour, colour)


def _e(text) -> str:
    return html.escape(str(text))


def text_width(texts, size: float) -> float:
    """Estimated width [pt] of the widest of ``texts`` at ``size`` [pt]."""
    return _EM * size * max((len(str(t)) for t in texts), default=0)


def diverging_colour(value: float) -> str:
    """Colour of ``value`` in [−1, 1] on the blue–white–red scale (``#rrggbb``)."""
    pos = (min(max(value, -1.0), 1.0) + 1.0) / 2.0 * (len(_RDBU_R) - 1)
    k = min(int(pos), len(_RDBU_R) - 2)
    a, b = (np.array([int(c[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)
            for c in _RDBU_R[k:k + 2])
    rgb = np.rint(a + (pos - k) * (b - a)).astype(int)
    return "#" + "".join(f"{v:02x}" for v in rgb)


def nice_ticks(lo: float, hi: float, nbins: int = 5, *, integer: bool = False) -> list[float]:
    """Ticks in [lo, hi] at the multiples of the smallest step (1, 2, 2.5, 5 × 10ⁿ; integers
    only: ``integer``) that leaves at most ``nbins`` intervals between them."""
    span = hi - lo
    if not (math.isfinite(span) and span > 0):
        return [lo] if math.isfinite(lo) else []
    exponent = math.floor(math.log10(span / (nbins + 1)))
    steps = [m * 10.0 ** e for e in (exponent, exponent + 1) for m in (1.0, 2.0, 2.5, 5.0)]
    for step in steps + [10.0 ** (exponent + 2)]:
        if integer and (step < 1 or step != round(step)):
            continue
        first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
        if last - first <= nbins:
            break
    return [k * step + 0.0 for k in range(first, last + 1)]


def _decimals(ticks) -> int:
    """Fewest decimals that write every tick exactly (to 1e-9 of the step)."""
    if len(ticks) < 2:
        return 0 if not ticks or ticks[0] == round(ticks[0]) else 3
    step = ticks[1] - ticks[0]
    for d in range(0, 13):
        if all(abs(t * 10 ** d - round(t * 10 ** d)) < 1e-6 * step * 10 ** d for t in ticks):
            return d
    return 12


def tick_labels(ticks) -> tuple[list[str], int]:
    """Labels of linear ``ticks`` and the power of ten they are written in (0: none;
    else each label is tick / 10ⁿ and the axis says ×10ⁿ), with matplotlib's minus."""
    big = max((abs(t) for t in ticks), default=0.0)
    power = math.floor(math.log10(big)) if big >= 1e5 or 0 < big < 1e-3 else 0
    scaled = [t / 10.0 ** power for t in ticks]
    d = _decimals(scaled)
    return [_minus(f"{t:.{d}f}") for t in scaled], power


def _minus(text: str) -> str:
    """``text`` with typographic minus signs (as matplotlib writes tick labels)."""
    return text.replace("-", "−")


def _superscript(power: int) -> str:
    return "×" + decade_label(10.0 ** power)


@dataclass
class _Axis:
    """One direction of a panel: limits, scale, ticks and their labels."""

    lim: tuple[float, float] | None = None
    log: bool = False
    ticks: tuple[list[float], list[str]] | None = None      # fixed (scaled) ticks, labels
    nbins: int | None = None           # most tick intervals (None: from the axis length)
    integer: bool = False
    margin: float = 0.05
    labels: bool = True
    rotate: bool = False               # x tick labels written upwards
    right: bool = False                # y ticks and labels on the right-hand side
    power: int = 0                     # labels are tick / 10ⁿ (set with the ticks)

    def scaled(self, v):
        v = np.asarray(v, dtype=float)
        if not self.log:
            return v
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan)

    def settle(self, values, length: float, per_bin: float) -> None:
        """Limits from ``values`` (scaled, finite ones) and the ticks: at most ``nbins``
        intervals, by default one per ``per_bin`` of the axis' ``length`` [pt] (3 to 9)."""
        if self.nbins is None:
            self.nbins = min(9, max(3, round(length / per_bin)))
        if self.lim is None:
            v = values[np.isfinite(values)] if values.size else values
            lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 1.0)
            if hi == lo:
                pad = abs(lo) * 0.05 if lo else 0.5
                lo, hi = lo - pad, hi + pad
            pad = self.margin * (hi - lo)
            self.lim = (lo - pad, hi + pad)
        else:
            self.lim = tuple(float(x) for x in self.scaled(self.lim))
        if self.ticks is None:
            self.ticks = self._log_ticks() if self.log else self._linear_ticks()

    def _linear_ticks(self):
        locs = nice_ticks(*self.lim, self.nbins, integer=self.integer)
        labels, power = tick_labels(locs)
        self.power = power
        return locs, labels

    def _log_ticks(self):
        lo, hi = self.lim
        decades = list(range(math.ceil(lo - 1e-9), math.floor(hi + 1e-9) + 1))
        if len(decades) < 2:                 # less than a decade: show the decades around
            lo, hi = math.floor(lo + 1e-9), math.ceil(hi - 1e-9)
            hi = max(hi, lo + 1)
            self.lim = (float(lo), float(hi))
            decades = list(range(lo, hi + 1))
        every = max(1, math.ceil(len(decades) / 6))
        decades = [d for d in decades if d % every == 0]
        return [float(d) for d in decades], [decade_label(10.0 ** d) for d in decades]

    def fraction(self, v):
        """Scaled values as fractions of the axis (0 at the lower limit)."""
        lo, hi = self.lim
        return (v - lo) / (hi - lo)


@dataclass
class Panel:
    """One panel (axes) of a :class:`Figure` at ``box`` = (left, top, width, height) [pt].

    Draw with the methods below in data units; set ``x``/``y`` (:class:`_Axis`: ``lim``,
    ``log``, ``ticks``, ``labels``, ``integer``, ``nbins``, ``margin``), ``xlabel``,
    ``ylabel``, ``title`` and ``grid`` (``"both"``, ``"x"``, ``"y"`` or ``""``) before the
    figure is written.
    """

    box: tuple[float, float, float, float]
    x: _Axis = field(default_factory=_Axis)
    y: _Axis = field(default_factory=_Axis)
    xlabel: str = ""
    ylabel: str = ""
    title: str = ""
    grid: str = "both"
    title_size: float = 9.0
    background: bool = True            # white fill under the data (off: a twin on top)
    items: list = field(default_factory=list)

    def line(self, x, y, *, colour: str = CYCLE[0], width: float = 1.0, dash: bool = False,
             marker: str = "", size: float = 3.0) -> None:
        """A polyline (broken at non-finite points) of stroke ``width`` [pt], dashed or not,
        with optional markers of ``size`` [pt] (``"o"``, ``"x"``, ``"D"``: open diamond)."""
        self.items.append(("line", np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                           dict(colour=_c(colour), width=width, dash=dash, marker=marker,
                                size=size)))

    def markers(self, x, y, marker: str, *, colour: str = CYCLE[0], size: float = 4.0,
                width: float = 1.0, thin: bool = False) -> None:
        """Markers only (``"o"``, ``"x"``, ``"D"``; ``"."``: a filled dot, without a line
        in a legend) of ``size`` [pt] and stroke ``width``; ``thin``: one marker per square
        of half ``size`` (those that would all but cover each other)."""
        self.items.append(("line", np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                           dict(colour=_c(colour), width=width, dash=False, marker=marker,
                                size=size, nolines=True, thin=thin)))

    def stems(self, x, y, *, colour: str = CYCLE[0], width: float = 1.0) -> None:
        """Vertical lines from 0 to ``y`` at ``x``."""
        self.items.append(("stems", np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                           dict(colour=_c(colour), width=width)))

    def hband(self, lo: float, hi: float, *, colour: str, opacity: float) -> None:
        """A band across the panel between ``lo`` and ``hi`` (y data units)."""
        self.items.append(("hband", np.array([]), np.array([lo, hi], dtype=float),
                           dict(colour=_c(colour), opacity=opacity)))

    def rule(self, value: float, *, vertical: bool, colour: str = "0.5",
             width: float = 0.6) -> None:
        """A line across the panel at x = ``value`` (``vertical``) or y = ``value``."""
        self.items.append(("rule", np.array([value] if vertical else []),
                           np.array([] if vertical else [value]),
                           dict(colour=_c(colour), width=width, vertical=vertical)))

    def xerrorbars(self, x, y, err, *, colour: str = CYCLE[0], cap: float = 3.0) -> None:
        """Horizontal bars x ± err at y, with caps of half-height ``cap`` [pt] and dots."""
        x, y, err = (np.asarray(a, dtype=float) for a in (x, y, err))
        self.items.append(("xerr", np.concatenate([x - err, x + err]), np.concatenate([y, y]),
                           dict(colour=_c(colour), cap=cap, n=x.size)))
        self.markers(x, y, "o", colour=colour, size=4.0)

    def text(self, x: float, y: float, text: str, *, size: float = 7.0,
             anchor: str = "start", dx: float = 0.0, dy: float = 0.0, colour: str = "k",
             middle: bool = False, axes: bool = False) -> None:
        """``text`` at data point (x, y) (``axes``: panel fractions), moved by (dx, dy) [pt,
        y up]; ``anchor``: start/middle/end; ``middle``: centred vertically on the point."""
        self.items.append(("text", np.array([x]), np.array([y]),
                           dict(text=text, size=size, anchor=anchor, dx=dx, dy=dy,
                                colour=_c(colour), middle=middle, axes=axes)))

    def cells(self, colours, *, values=None, boxed=()) -> None:
        """A heat map: ``colours[i][j]`` fills the unit cell centred on (j, i), row 0 at
        the top; ``boxed`` cells (i, j) get a frame and ``values[i][j]`` written in white."""
        rows, cols = len(colours), len(colours[0])
        self.items.append(("cells", np.array([-0.5, cols - 0.5]), np.array([-0.5, rows - 0.5]),
                           dict(colours=colours, values=values, boxed=tuple(boxed))))

    def colour_scale(self) -> None:
        """The panel filled with the blue–white–red scale of :func:`diverging_colour`,
        from its lower (−1) to its upper edge (+1)."""
        self.items.append(("scale", np.zeros(0), np.zeros(0), {}))

    # ----------------------------------------------------------------- writing
    def _extents(self):
        xs, ys = [], []
        for kind, x, y, style in self.items:
            if kind == "text" and style["axes"]:
                continue
            if kind == "stems":
                y = np.concatenate([y, [0.0]])
            if kind in ("hband", "rule") and self.y.log:
                continue
            xs.append(self.x.scaled(x))
            ys.append(self.y.scaled(y))
        return (np.concatenate(xs) if xs else np.zeros(0),
                np.concatenate(ys) if ys else np.zeros(0))

    def settle(self) -> None:
        """Limits and ticks of both axes from the panel's data (unless fixed)."""
        xs, ys = self._extents()
        self.x.settle(xs, self.box[2], 50.0)
        self.y.settle(ys, self.box[3], 24.0)

    def _to_canvas(self, x, y):
        left, top, w, h = self.box
        return (left + w * self.x.fraction(self.x.scaled(x)),
                top + h * (1.0 - self.y.fraction(self.y.scaled(y))))

    def svg(self) -> str:
        """The panel's SVG elements (call :meth:`settle` first, or let the figure do it)."""
        left, top, w, h = self.box
        out = [f'<rect x="{left:.2f}" y="{top:.2f}" width="{w:.2f}" height="{h:.2f}" '
               'fill="#fff"/>'] if self.background else []
        out += self._grid()
        for kind, x, y, style in self.items:
            out.append(getattr(self, f"_draw_{kind}")(x, y, style))
        out.append(f'<rect x="{left:.2f}" y="{top:.2f}" width="{w:.2f}" height="{h:.2f}" '
                   'fill="none" stroke="#000" stroke-width="0.8"/>')
        out += self._ticks()
        return "".join(out)

    def _grid(self):
        left, top, w, h = self.box
        parts = []
        if self.grid in ("both", "x"):
            parts += [f"M{left + w * f:.2f} {top:.2f}v{h:.2f}"
                      for f in self.x.fraction(np.asarray(self.x.ticks[0]))]
        if self.grid in ("both", "y"):
            parts += [f"M{left:.2f} {top + h * (1 - f):.2f}h{w:.2f}"
                      for f in self.y.fraction(np.asarray(self.y.ticks[0]))]
        return [f'<path d="{"".join(parts)}" stroke="#b0b0b0" stroke-width="0.3" '
                'fill="none"/>'] if parts else []

    def _ticks(self):
        left, top, w, h = self.box
        out, marks = [], []
        xf = self.x.fraction(np.asarray(self.x.ticks[0]))
        yf = self.y.fraction(np.asarray(self.y.ticks[0]))
        marks += [f"M{left + w * f:.2f} {top + h:.2f}v{_TICK}" for f in xf]
        edge, out_dir = (left + w, 1.0) if self.y.right else (left, -1.0)
        marks += [f"M{edge:.2f} {top + h * (1 - f):.2f}h{out_dir * _TICK}" for f in yf]
        if marks:
            out.append(f'<path d="{"".join(marks)}" stroke="#000" stroke-width="0.8"/>')
        if self.x.labels:
            base = top + h + _TICK + _PAD + 7.0 * 0.8
            rotate = self.x.rotate
            for f, label in zip(xf, self.x.ticks[1], strict=True):
                xx = left + w * f
                out.append(f'<text x="{xx:.2f}" y="{base:.2f}" text-anchor="middle">'
                           f"{_e(label)}</text>" if not rotate else
                           f'<text transform="translate({xx + 2.5:.2f} '
                           f'{top + h + _TICK + _PAD:.2f}) rotate(-90)" text-anchor="end">'
                           f"{_e(label)}</text>")
            if self.x.power:
                out.append(f'<text x="{left + w:.2f}" y="{base + 9:.2f}" text-anchor="end">'
                           f"{_superscript(self.x.power)}</text>")
        if self.y.labels:
            anchor = "start" if self.y.right else "end"
            for f, label in zip(yf, self.y.ticks[1], strict=True):
                out.append(f'<text x="{edge + out_dir * (_TICK + _PAD):.2f}" '
                           f'y="{top + h * (1 - f) + 2.5:.2f}" text-anchor="{anchor}">'
                           f"{_e(label)}</text>")
            if self.y.power:
                out.append(f'<text x="{left:.2f}" y="{top - 3:.2f}">'
                           f"{_superscript(self.y.power)}</text>")
        size = 8.0
        if self.xlabel:
            extent = (text_width(self.x.ticks[1], 7.0) if self.x.rotate
                      else 7.0) if self.x.labels else 0.0
            out.append(f'<text x="{left + w / 2:.2f}" '
                       f'y="{top + h + _TICK + _PAD + extent + 4 + size * 0.8:.2f}" '
                       f'text-anchor="middle" font-size="{size}">{_e(self.xlabel)}</text>')
        if self.ylabel:
            extent = text_width(self.y.ticks[1], 7.0) if self.y.labels else 0.0
            xx = edge + out_dir * (_TICK + _PAD + extent + 4) + (size * 0.8 if self.y.right
                                                                 else 0.0)
            out.append(f'<text transform="translate({xx:.2f} {top + h / 2:.2f}) rotate(-90)" '
                       f'text-anchor="middle" font-size="{size}">{_e(self.ylabel)}</text>')
        if self.title:
            out.append(f'<text x="{left + w / 2:.2f}" y="{top - 4:.2f}" text-anchor="middle" '
                       f'font-size="{self.title_size}">{_e(self.title)}</text>')
        return out

    # ------------------------------------------------------------ the items
    def _draw_line(self, x, y, s):
        px, py = self._to_canvas(x, y)
        out = []
        dash = f' stroke-dasharray="{3.7 * s["width"]:.2f} {1.6 * s["width"]:.2f}"' \
            if s["dash"] else ""
        if not s.get("nolines"):
            d = "".join(_polyline(px[a:b], py[a:b], self.box[2]) for a, b in _runs(px, py))
            if d:
                out.append(f'<path d="{d}" fill="none" stroke="{s["colour"]}" '
                           f'stroke-width="{s["width"]}" stroke-linejoin="round"{dash}/>')
        if s["marker"]:
            if s.get("thin"):
                px, py = _distinct(px, py, s["size"] / 2.0)
            out.append(_marker_path(px, py, s["marker"], s["size"], s["colour"],
                                    s["width"] if s.get("nolines") else 1.0))
        return "".join(out)

    def _draw_stems(self, x, y, s):
        px, py = self._to_canvas(x, y)
        _, p0 = self._to_canvas(x[:1], np.zeros(1))
        d = "".join(f"M{a:.2f} {p0[0]:.2f}V{b:.2f}" for a, b in zip(px, py, strict=True)
                    if math.isfinite(b))
        return f'<path d="{d}" stroke="{s["colour"]}" stroke-width="{s["width"]}"/>'

    def _draw_hband(self, x, y, s):
        left, _, w, _ = self.box
        _, (p_lo, p_hi) = self._to_canvas(np.zeros(2), y)
        return (f'<rect x="{left:.2f}" y="{min(p_lo, p_hi):.2f}" width="{w:.2f}" '
                f'height="{abs(p_lo - p_hi):.2f}" fill="{s["colour"]}" '
                f'fill-opacity="{s["opacity"]}"/>')

    def _draw_rule(self, x, y, s):
        left, top, w, h = self.box
        if s["vertical"]:
            px, _ = self._to_canvas(x, np.ones(1))
            d = f"M{px[0]:.2f} {top:.2f}v{h:.2f}"
        else:
            _, py = self._to_canvas(np.ones(1), y)
            d = f"M{left:.2f} {py[0]:.2f}h{w:.2f}"
        return f'<path d="{d}" stroke="{s["colour"]}" stroke-width="{s["width"]}"/>'

    def _draw_xerr(self, x, y, s):
        px, py = self._to_canvas(x, y)
        n, cap = s["n"], s["cap"]
        d = "".join(f"M{a:.2f} {c:.2f}H{b:.2f}M{a:.2f} {c - cap:.2f}v{2 * cap}"
                    f"M{b:.2f} {c - cap:.2f}v{2 * cap}"
                    for a, b, c in zip(px[:n], px[n:], py[:n], strict=True))
        return f'<path d="{d}" stroke="{s["colour"]}" stroke-width="1" fill="none"/>'

    def _draw_text(self, x, y, s):
        if s["axes"]:
            left, top, w, h = self.box
            px, py = left + w * x[0], top + h * (1 - y[0])
        else:
            (px,), (py,) = self._to_canvas(x, y)
        py += s["size"] * 0.35 if s["middle"] else 0.0
        return (f'<text x="{px + s["dx"]:.2f}" y="{py - s["dy"]:.2f}" '
                f'text-anchor="{s["anchor"]}" font-size="{s["size"]}" fill="{s["colour"]}">'
                f'{_e(s["text"])}</text>')

    def _draw_scale(self, x, y, s):
        left, top, w, h = self.box
        stops = "".join(f'<stop offset="{k / (len(_RDBU_R) - 1):.3f}" stop-color="{c}"/>'
                        for k, c in enumerate(reversed(_RDBU_R)))
        # the same id in every figure that has one: the definitions are the same
        return (f'<defs><linearGradient id="aerosid-rdbu" x1="0" y1="0" x2="0" y2="1">{stops}'
                f'</linearGradient></defs><rect x="{left:.2f}" y="{top:.2f}" width="{w:.2f}" '
                f'height="{h:.2f}" fill="url(#aerosid-rdbu)"/>')

    def _draw_cells(self, x, y, s):
        colours = s["colours"]
        left, top, w, h = self.box
        cw, ch = w / len(colours[0]), h / len(colours)
        out = [f'<rect x="{left + j * cw:.2f}" y="{top + i * ch:.2f}" width="{cw + 0.05:.2f}" '
               f'height="{ch + 0.05:.2f}" fill="{c}"/>'
               for i, row in enumerate(colours) for j, c in enumerate(row)]
        for i, j in s["boxed"]:
            out.append(f'<rect x="{left + j * cw:.2f}" y="{top + i * ch:.2f}" '
                       f'width="{cw:.2f}" height="{ch:.2f}" fill="none" stroke="#000" '
                       'stroke-width="1.6"/>')
            if s["values"] is not None:
                out.append(f'<text x="{left + (j + 0.5) * cw:.2f}" '
                           f'y="{top + (i + 0.5) * ch + 2.1:.2f}" text-anchor="middle" '
                           f'font-size="6" fill="#fff">{_minus(format(s["values"][i][j], ".2f"))}'
                           "</text>")
        return "".join(out)


def _runs(px, py):
    """(start, stop) of the runs of finite points."""
    ok = np.isfinite(px) & np.isfinite(py)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.view(np.int8), [0]])))
    return zip(edges[::2], edges[1::2], strict=True)


def _polyline(px, py, width: float) -> str:
    """Path data of one polyline; dense lines keep the first, lowest, highest and last point
    of each quarter point across (the look of the full line at any screen resolution)."""
    if px.size > 8 * width:
        px, py = _thin(px, py)
    if not px.size:
        return ""
    coords = np.empty(2 * px.size)
    coords[0::2], coords[1::2] = px, py
    body = " ".join(np.char.mod("%.2f", coords[2:]).tolist()) if px.size > 1 else ""
    return f"M{px[0]:.2f} {py[0]:.2f}" + (f"L{body}" if body else "")


def _thin(px, py):
    """The first, lowest, highest and last point of each quarter point across (px [pt])."""
    cell = np.floor(px * 4.0)
    starts = np.flatnonzero(np.concatenate([[True], cell[1:] != cell[:-1]]))
    ends = np.append(starts[1:], px.size)
    segment = np.repeat(np.arange(starts.size), ends - starts)
    keep = [starts, ends - 1]
    for extreme in (np.minimum, np.maximum):
        hit = np.flatnonzero(py == extreme.reduceat(py, starts)[segment])
        keep.append(hit[np.unique(segment[hit], return_index=True)[1]])   # first per cell
    idx = np.unique(np.concatenate(keep))
    return px[idx], py[idx]


def _distinct(px, py, cell: float):
    """The first of the points (px, py) [pt] in each square ``cell`` [pt] wide."""
    ok = np.isfinite(px) & np.isfinite(py)
    px, py = px[ok], py[ok]
    keys = np.floor(px / cell) * 1e6 + np.floor(py / cell)
    idx = np.sort(np.unique(keys, return_index=True)[1])
    return px[idx], py[idx]


def _marker_path(px, py, marker: str, size: float, colour: str, width: float) -> str:
    r = size / 2.0
    pts = [(a, b) for a, b in zip(px, py, strict=True) if math.isfinite(a) and math.isfinite(b)]
    if marker == ".":             # round caps of zero-length strokes: a short path per dot
        d = "".join(f"M{a:.1f} {b:.1f}h0" for a, b in pts)
        return (f'<path d="{d}" stroke="{colour}" stroke-width="{size}" '
                'stroke-linecap="round"/>')
    if marker == "o":
        d = "".join(f"M{a - r:.2f} {b:.2f}a{r} {r} 0 1 0 {2 * r} 0a{r} {r} 0 1 0 {-2 * r} 0"
                    for a, b in pts)
        return f'<path d="{d}" fill="{colour}" stroke="{colour}" stroke-width="0.5"/>'
    if marker == "x":
        d = "".join(f"M{a - r:.2f} {b - r:.2f}l{2 * r} {2 * r}M{a - r:.2f} {b + r:.2f}"
                    f"l{2 * r} {-2 * r}" for a, b in pts)
        return f'<path d="{d}" stroke="{colour}" stroke-width="{width}"/>'
    d = "".join(f"M{a:.2f} {b - r:.2f}l{r} {r}l{-r} {r}l{-r} {-r}z" for a, b in pts)
    return f'<path d="{d}" fill="none" stroke="{colour}" stroke-width="{width}"/>'


def _legend_widths(entries) -> list[float]:
    """Width [pt] of each legend entry: line, gap, label and spacing (7-pt labels)."""
    return [14.0 + 4.0 + text_width([e[0]], 7.0) + 8.0 for e in entries]


def legend_width(entries) -> float:
    """Width [pt] of a one-row legend of ``entries`` (see :meth:`Figure.legend`)."""
    return sum(_legend_widths(entries)) + 6.0


class Figure:
    """A canvas of ``width`` × ``height`` [in] holding panels, texts and legends."""

    def __init__(self, width: float, height: float):
        self.width, self.height = 72.0 * width, 72.0 * height     # [pt]
        self.panels: list[Panel] = []
        self.extra: list[str] = []

    def grid(self, nrows: int, ncols: int, *, left: float = 0.85, right: float = 0.2,
             top: float = 0.6, bottom: float = 0.5, hspace: float = 0.25,
             wspace: float = 0.28, width_ratios=None) -> list[list[Panel]]:
        """Panels on a grid with margins [in] and gaps (fractions of the mean panel height,
        width) as matplotlib's ``subplots_adjust``; rows top to bottom."""
        inner_w = self.width - 72.0 * (left + right)
        inner_h = self.height - 72.0 * (top + bottom)
        h = inner_h / (nrows + hspace * (nrows - 1))
        ratios = np.asarray(width_ratios or [1.0] * ncols, dtype=float)
        mean_w = inner_w / (ncols + wspace * (ncols - 1))
        widths = mean_w * ncols * ratios / ratios.sum()
        lefts = 72.0 * left + np.concatenate([[0.0], np.cumsum(widths[:-1] + wspace * mean_w)])
        rows = [[Panel((float(lefts[c]), 72.0 * top + r * h * (1 + hspace), float(widths[c]), h))
                 for c in range(ncols)] for r in range(nrows)]
        self.panels += [p for row in rows for p in row]
        return rows

    def text(self, x: float, y: float, text: str, *, size: float = 10.0,
             anchor: str = "middle") -> None:
        """``text`` at (x, y) [fractions of the figure, y down to the baseline]."""
        self.extra.append(f'<text x="{self.width * x:.2f}" y="{self.height * y:.2f}" '
                          f'text-anchor="{anchor}" font-size="{size}">{_e(text)}</text>')

    def legend(self, entries, *, right: float, top: float, columns: int = 1,
               frame: bool = False) -> None:
        """A legend: ``entries`` of (label, colour, dashed, marker) with its upper right
        corner at (right, top) [pt]; one column or all in one row (``columns`` > 1)."""
        size, line = 7.0, 14.0
        widths = _legend_widths(entries)
        if columns > 1:
            total, height = sum(widths), size + 6
        else:
            total, height = max(widths, default=0), len(entries) * (size + 4) + 4
        x0, y0 = right - total - 4, top + 2
        out = [f'<rect x="{x0:.2f}" y="{y0:.2f}" width="{total + 2:.2f}" height="{height:.2f}" '
               'fill="#fff" fill-opacity="0.8" stroke="#ccc" stroke-width="0.6" rx="2"/>'
               ] if frame else []
        for k, (label, colour, dashed, marker) in enumerate(entries):
            x = x0 + 4 + (sum(widths[:k]) if columns > 1 else 0.0)
            y = y0 + 2 + size * 0.75 + (0.0 if columns > 1 else k * (size + 4))
            mid = y - size * 0.35
            dash = ' stroke-dasharray="3.7 1.6"' if dashed else ""
            if marker:
                out.append(_marker_path([x + line / 2], [mid], marker, 4.0, _c(colour), 1.0))
                out.append(f'<path d="M{x:.2f} {mid:.2f}h{line}" stroke="{_c(colour)}" '
                           'stroke-width="1"/>' if marker == "o" else "")
            else:
                out.append(f'<path d="M{x:.2f} {mid:.2f}h{line}" stroke="{_c(colour)}" '
                           f'stroke-width="1"{dash}/>')
            out.append(f'<text x="{x + line + 4:.2f}" y="{y:.2f}" font-size="{size}">'
                       f"{_e(label)}</text>")
        self.extra.append("".join(out))

    def twin(self, panel: Panel) -> Panel:
        """A second y scale on the right of ``panel`` (matplotlib's ``twinx``): a panel
        on the same box drawn over it, without background and grid, with the x axis of
        ``panel`` (set its limits first) and no x tick labels."""
        twin = Panel(panel.box, x=replace(panel.x, labels=False), y=_Axis(right=True),
                     grid="", background=False)
        self.panels.append(twin)
        return twin

    def svg(self, label: str) -> str:
        """The ``<svg>`` element (``label``: its accessible name)."""
        for p in self.panels:
            p.settle()
        body = "".join(p.svg() for p in self.panels) + "".join(self.extra)
        w, h = self.width, self.height
        return (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w:.1f} {h:.1f}" '
                f'width="{w * 4 / 3:.0f}" height="{h * 4 / 3:.0f}" role="img" '
                f'aria-label="{_e(label)}" font-family="{_FONT}" font-size="7">'
                f'<rect width="100%" height="100%" fill="#fff"/>{body}</svg>')
