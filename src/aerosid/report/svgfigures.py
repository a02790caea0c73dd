"""The figures of the HTML report of an estimation result, as inline SVG (:mod:`.svg`).

Time histories, residuals and their autocorrelation, correlation heat map, estimates with
±2σ bars, convergence, eigenvalues and spectra, in the units of
:func:`~.series.display_unit` (angles, rates and control deflections in degrees);
each function returns a :class:`~aerosid.report.svg.Figure` (write it with its ``svg``
method). The residual statistics, spectra and eigenvalues come from
:func:`aerosid.report.html.figure_data` (as stored in result.json).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from aerosid.report.series import display_unit, signal_label
from aerosid.report.svg import CYCLE, Figure, diverging_colour, legend_width, text_width

__all__ = ["convergence", "correlation", "eigenvalue_plane", "estimates", "residuals",
           "spectra", "time_histories"]


def _columns_label(panels, label: str) -> None:
    """Tick labels and ``label`` on the lowest panel of each column; none above it."""
    for col in zip(*panels, strict=True):
        for p in col[:-1]:
            p.x.labels = False
        col[-1].xlabel = label


def _share_x(panels, lim) -> None:
    for p in panels:
        p.x.lim = lim


def _span(arrays) -> tuple[float, float]:
    """Smallest and largest finite value of ``arrays`` (tight limits of a shared axis)."""
    finite = [a[np.isfinite(a)] for a in map(np.asarray, arrays)]
    finite = [a for a in finite if a.size]
    if not finite:
        return (0.0, 1.0)
    lo, hi = min(float(a.min()) for a in finite), max(float(a.max()) for a in finite)
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def time_histories(result, *, units=None, max_maneuvers: int = 3, title: str | None = None
                   ) -> Figure:
    """Measured (black) vs model (red dashed) outputs, then the inputs (blue), one column
    per maneuver (at most ``max_maneuvers``; the title says how many are left out)."""
    fits = list(result.maneuvers)[:max_maneuvers]
    left_out = len(result.maneuvers) - len(fits)
    names = list(result.outputs) + list(result.inputs)
    nrows, ncols = max(len(names), 1), max(len(fits), 1)
    extra = f" ({left_out} more maneuvers not shown)" if left_out else ""
    heading = (title or "measured and model outputs, inputs") + extra
    entries = [("measured", "0.25", False, ""), ("model", "tab:red", True, "")] \
        if result.outputs else []
    width = 5.2 * ncols + 1.0
    # the legend right of the heading, or in a line of its own where that is too narrow
    beside = 72.0 * width / 2 - text_width([heading], 10.0) / 2 > legend_width(entries) + 24.0
    below = 0.0 if beside or not entries else 0.2
    fig = Figure(width, 1.35 * nrows + 1.0 + below)
    panels = fig.grid(nrows, ncols, top=0.6 + below)
    for c, m in enumerate(fits):
        col = [row[c] for row in panels]
        _share_x(col, _span([m.time]))
        for i, o in enumerate(result.outputs):
            s, _ = display_unit(o, units)
            col[i].line(m.time, s * m.measured[:, i], colour="0.25", width=0.9)
            col[i].line(m.time, s * m.simulated[:, i], colour="tab:red", width=1.0, dash=True)
        for j, u in enumerate(result.inputs):
            s, _ = display_unit(u, units)
            col[len(result.outputs) + j].line(m.time, s * m.inputs[:, j], colour="tab:blue",
                                              width=0.9)
        col[0].title = Path(m.source).name or f"maneuver {c + 1}"
    for r, n in enumerate(names):
        panels[r][0].ylabel = signal_label(n, units)
    _columns_label(panels, "time [s]")
    fig.text(0.5, 14.0 / fig.height, heading)
    if entries:
        fig.legend(entries, right=fig.width - 14.0, top=4.0 + 72.0 * below, columns=2)
    return fig


def residuals(result, statistics: dict, *, units=None) -> Figure:
    """Residual time histories (left; one colour per maneuver) and maneuver 1's
    autocorrelation with the 95 % white-noise band and the Ljung–Box p-value (right)."""
    ny = max(len(result.outputs), 1)
    fig = Figure(10.5, 1.4 * ny + 1.0)
    panels = fig.grid(ny, 2, hspace=0.45, width_ratios=[2.2, 1.0])
    band = statistics["band"]
    _share_x([row[0] for row in panels], _span([m.time for m in result.maneuvers]))
    lags = max((len(statistics["outputs"][o]["rho"]) for o in result.outputs), default=1)
    _share_x([row[1] for row in panels], (-0.05 * lags, 1.05 * (lags - 1)))
    for i, o in enumerate(result.outputs):
        s, _ = display_unit(o, units)
        left, right = panels[i]
        for k, m in enumerate(result.maneuvers):
            left.line(m.time, s * m.residuals[:, i], colour=CYCLE[k % len(CYCLE)], width=0.7)
        left.ylabel = signal_label(o, units)
        rho = np.asarray(statistics["outputs"][o]["rho"], dtype=float)
        right.hband(-band, band, colour="tab:green", opacity=0.15)
        right.stems(np.arange(rho.size), rho, width=1.0)
        right.y.lim = (-1.05, 1.05)
        pvalue = statistics["outputs"][o]["pvalue"]
        right.title = f"Ljung–Box p = {math.nan if pvalue is None else pvalue:.2g}"
        right.title_size = 7.0
    _columns_label(panels, "")
    panels[-1][0].xlabel, panels[-1][1].xlabel = "time [s]", "lag [samples] (maneuver 1)"
    fig.text(0.5, 14.0 / fig.height,
             "residuals z − y and their autocorrelation (band: 95 % white noise)")
    return fig


def correlation(result, *, threshold: float = 0.9) -> Figure:
    """Heat map of the parameter correlations with a colour bar; |ρ| > threshold boxed."""
    names = list(result.free_names)
    c = np.asarray(result.correlation)
    n = len(names)
    size = min(max(3.5, 0.42 * n + 2.0), 12.0)
    names_in = (text_width(names, 7.0) + 12.0) / 72.0
    fig = Figure(size + 1.2 + names_in, size + names_in)
    (ax, bar), = fig.grid(1, 2, left=names_in + 0.1, bottom=names_in + 0.1, top=0.35,
                          right=0.55, wspace=0.0, width_ratios=[size - 0.3, 0.55])
    ax_left, ax_top, ax_w, ax_h = ax.box
    side = min(ax_w, ax_h)
    ax.box = (ax_left, ax_top + (ax_h - side) / 2, side, side)
    big = [(i, j) for i in range(n) for j in range(n) if i != j and abs(c[i, j]) > threshold]
    ax.cells([[diverging_colour(c[i, j]) for j in range(n)] for i in range(n)],
             values=c, boxed=big)
    ax.x.lim, ax.y.lim = (-0.5, n - 0.5), (n - 0.5, -0.5)       # row 0 at the top
    ax.x.ticks = ax.y.ticks = (list(range(n)), names)
    ax.x.rotate, ax.grid = True, ""
    ax.title = f"parameter correlations (boxed: |ρ| > {threshold:g}, {len(big) // 2} pairs)"
    b_left = ax_left + side + 0.35 * 72.0
    bar.box = (b_left, ax.box[1] + 0.1 * side, 0.18 * 72.0, 0.8 * side)
    bar.colour_scale()
    bar.x.lim, bar.y.lim = (0.0, 1.0), (-1.0, 1.0)
    ticks = np.linspace(-1.0, 1.0, 9).tolist()
    bar.x.ticks, bar.x.labels = ([], []), False
    bar.y.ticks = (ticks, [f"{t:.2f}".replace("-", "−") for t in ticks])
    bar.y.right, bar.grid, bar.ylabel = True, "", "ρ"
    return fig


def estimates(result, *, reference=None) -> Figure:
    """Estimates with ±2σ bars normalised by |estimate|; reference values as diamonds."""
    names = list(result.free_names)
    vals, std = result.values, result.std
    n = max(len(names), 1)
    labels = [f"{k} = {vals[k]:.4g}" for k in names]
    fig = Figure(7.5, 0.32 * n + 1.4)
    (ax,), = fig.grid(1, 1, left=(text_width(labels, 7.0) + 12.0) / 72.0 + 0.1, top=0.35)
    y = np.arange(len(names))[::-1].astype(float)
    scale = np.array([abs(vals[k]) if vals[k] != 0 else 1.0 for k in names])
    est = np.array([vals[k] for k in names]) / scale if names else np.zeros(0)
    err = 2.0 * np.array([std[k] for k in names]) / scale if names else np.zeros(0)
    ax.rule(0.0, vertical=True)
    ax.xerrorbars(est, y, err)
    entries = [("estimate ± 2σ", "tab:blue", False, "o")]
    ref = {k: v for k, v in (reference or {}).items() if k in vals and k in names}
    if ref:
        idx = [names.index(k) for k in ref]
        ax.markers(np.array(list(ref.values())) / scale[idx], y[idx], "D", colour="tab:red",
                   size=6.0)
        entries.append(("reference", "tab:red", False, "D"))
    ax.y.ticks = (y.tolist(), labels)
    ax.y.lim = (-0.6, len(names) - 0.4)
    ax.grid, ax.xlabel = "x", "value / |estimate|"
    ax.title = "parameter estimates with ±2σ Cramér–Rao bounds"
    left, top, w, h = ax.box
    fig.legend(entries, right=left + w + 4.0, top=top + h + 20.0,
               columns=len(entries))        # right of the axis label: clear of the bars
    return fig


def convergence(result) -> Figure:
    """Cost and the largest relative parameter change per iteration (log scales)."""
    fig = Figure(8.0, 3.0)
    (a1, a2), = fig.grid(1, 2, top=0.35, wspace=0.35)
    cost = np.asarray(result.cost_history, dtype=float)
    a1.y.log = bool(cost.size and (cost > 0).all())
    a1.line(np.arange(cost.size), cost, marker="o", width=1.5)
    a1.xlabel, a1.ylabel = "iteration", "cost"
    a1.title = f"cost ({result.status.value})"
    H = np.asarray(result.parameter_history, dtype=float)
    if H.shape[0] > 1 and H.shape[1] > 0:
        d = np.max(np.abs(np.diff(H, axis=0)) / np.maximum(np.abs(H[1:]), 1e-12), axis=1)
        a2.y.log = True
        a2.line(np.arange(1, H.shape[0]), np.maximum(d, 1e-17), marker="o", width=1.5)
    else:
        a2.text(0.5, 0.5, "no iterations", anchor="middle", axes=True, size=10.0)
    a2.xlabel, a2.ylabel = "iteration", "max |Δθ/θ|"
    a2.title = "relative parameter change"
    for a in (a1, a2):
        a.x.integer, a.x.nbins = True, 6          # every iteration up to a dozen
    return fig


def eigenvalue_plane(eigenvalues, *, title: str = "eigenvalues of the identified model"
                     ) -> Figure:
    """Eigenvalues [1/s] in the complex plane, annotated with ω_n [rad/s] and ζ."""
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    fig = Figure(5.5, 4.2)
    (ax,), = fig.grid(1, 1, top=0.35, right=0.6)
    ax.rule(0.0, vertical=False)
    ax.rule(0.0, vertical=True)
    ax.markers(lam.real, lam.imag, "x", colour="tab:red", size=9.0, width=2.0)
    for z in lam:
        wn = abs(z)
        zeta = -z.real / wn if wn > 0 else float("nan")
        if z.imag >= 0:
            ax.text(z.real, z.imag, f"ωn={wn:.3g}, ζ={zeta:.3g}", dx=4.0, dy=4.0)
    r = max(1e-3, float(np.max(np.abs(lam)))) * 1.25 if lam.size else 1.0
    ax.x.lim = (-r, max(0.25 * r, float(np.max(lam.real, initial=0)) * 1.3))
    ax.y.lim = (-r, r)
    ax.xlabel, ax.ylabel, ax.title = "real [1/s]", "imaginary [rad/s]", title
    return fig


#: line style of each kind of spectrum: label -> (colour, dashed)
_SPECTRUM_STYLE = {"input": ("tab:blue", False), "measured": ("0.25", False),
                   "model": ("tab:red", True)}


def spectra(result, curves: dict, *, units=None) -> Figure:
    """Welch PSDs of the inputs, then of the measured and model outputs (maneuver 1)."""
    names = list(result.inputs) + list(result.outputs)
    n = max(len(names), 1)
    ncols = 2 if n > 3 else 1
    nrows = math.ceil(n / ncols)
    fig = Figure(5.0 * ncols + 0.5, 1.6 * nrows + 0.9)
    grid = fig.grid(nrows, ncols, wspace=0.3)
    flat = [grid[r][c] for c in range(ncols) for r in range(nrows)]      # down the columns
    lim = _span([curves[name]["frequency"] for name in names])
    shown = []
    for k, p in enumerate(flat):
        if k >= len(names):
            fig.panels.remove(p)
            continue
        name = names[k]
        _, u = display_unit(name, units)
        p.y.log, p.x.lim = True, lim
        frequency = np.asarray(curves[name]["frequency"], dtype=float)
        for label, (colour, dashed) in _SPECTRUM_STYLE.items():
            if label in curves[name]:
                p.line(frequency, np.asarray(curves[name][label], dtype=float), colour=colour,
                       width=0.9, dash=dashed)
                shown.append(label)
        p.ylabel = f"{name} [{u}²/Hz]" if u else f"{name} [1/Hz]"
        p.x.labels = k == len(names) - 1 or (k + 1) % nrows == 0
        p.xlabel = "frequency [Hz]" if p.x.labels else ""
    fig.text(0.5, 14.0 / fig.height, "power spectral densities (Welch), maneuver 1")
    order = [k for k in _SPECTRUM_STYLE if k in shown]
    fig.legend([(k, *_SPECTRUM_STYLE[k], "") for k in order], right=fig.width - 8.0,
               top=2.0, columns=len(order))
    return fig
