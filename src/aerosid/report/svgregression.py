"""The figures of the regression report and its pipeline sections, as inline SVG (:mod:`.svg`).

The vector counterparts of :mod:`aerosid.report.regression`'s matplotlib figures as the HTML
report shows them (the report then needs no matplotlib): the smoothing figures of a
``smooth`` step (study figs. 6 and 7, :func:`smoothing`), the coefficient spectra of a
``clip`` step (figs. 3 and 5, :func:`coefficient_psd`) and the measured coefficients against
the identified models (figs. 10–15, :func:`coefficient_fits`). Each returns a
:class:`~aerosid.report.svg.Figure` (write it with its ``svg`` method).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from aerosid.report.series import column, display_unit, signal_label
from aerosid.report.svg import Figure

__all__ = ["coefficient_fits", "coefficient_psd", "smoothing"]

#: line colours of the data sets of :func:`coefficient_psd`, in order
_PSD_COLOURS = ("#595959", "tab:red", "tab:blue", "tab:green")


def _sine_coefficients(fig: Figure, p, result, j: int, name: str) -> None:
    """|b_k| (dots, log scale), cut-off, noise floor and the Wiener filter (right-hand
    scale 0..1) of channel ``j`` in panel ``p``, with its legend."""
    f = np.asarray(result.frequencies, dtype=float)
    fc = float(np.atleast_1d(result.cutoff_hz)[j])
    floor = float(np.atleast_1d(result.noise_floor)[j])
    top = min(f[-1], 6 * fc) if fc > 0 else f[-1]
    shown = f <= top
    p.x.lim, p.x.margin = (0.0, float(top)), 0.0
    p.y.log = True
    p.markers(f[shown], np.maximum(np.abs(column(result.coefficients, j))[shown], 1e-300), ".",
              colour="#4d4d4d", size=2.0, thin=True)
    p.rule(fc, vertical=True, colour="tab:red", width=1.0)
    entries = [("|b_k|", "#4d4d4d", False, "."), (f"cut-off {fc:.4g} Hz", "tab:red", False, "")]
    if floor > 0:
        p.line([0.0, top], [floor, floor], colour="tab:green", width=0.8, dash=True)
        entries.append(("noise floor", "tab:green", True, ""))
    w = fig.twin(p)
    w.y.lim, w.y.margin = (0.0, 1.05), 0.0
    w.y.ticks = ([0.0, 0.5, 1.0], ["0", "0.5", "1"])
    w.line(f[shown], column(result.weights, j)[shown], colour="tab:blue", width=0.9)
    w.ylabel = "Wiener filter"
    entries.append(("Wiener filter", "tab:blue", False, ""))
    p.ylabel = "|b_k|"
    p.title = (f"{name}: frequency cut-off at {fc:.4g} Hz "
               f"({'automatic' if result.automatic else 'manual'})")
    p.title_size = 8.0
    left, top_pt, width, _ = p.box
    fig.legend(entries, right=left + width - 2.0, top=top_pt + 2.0, frame=True)


def smoothing(result, time, raw, *, names: Sequence[str] | None = None) -> Figure:
    """Sine coefficients with the Wiener filter (left, fig. 6) and smoothed against raw
    channels (right, fig. 7), one row per channel.

    Parameters
    ----------
    result : FourierSmoothResult
        Of :func:`aerosid.preprocess.fourier_smooth` on ``raw``.
    time : array_like, shape (N,)
        [s]
    raw : array_like, shape (N,) or (N, m)
        The channels as measured (angles and rates shown in degrees).
    names : sequence of str, optional
        Channel names.
    """
    raw = np.atleast_2d(np.asarray(raw, dtype=float).T).T
    smoothed = np.atleast_2d(np.asarray(result.smoothed, dtype=float).T).T
    m = raw.shape[1]
    names = list(names or [f"channel {j + 1}" for j in range(m)])
    time = np.asarray(time, dtype=float)
    fig = Figure(11.0, 1.75 * m + 0.9)
    rows = fig.grid(m, 2, top=0.45, bottom=0.45, left=0.75, hspace=0.32, wspace=0.24)
    for j, (left, right) in enumerate(rows):
        _sine_coefficients(fig, left, result, j, names[j])
        s, _ = display_unit(names[j], None)
        right.x.lim, right.x.margin = (float(time[0]), float(time[-1])), 0.0
        right.line(time, s * raw[:, j], colour="#999999", width=0.6)
        right.line(time, s * smoothed[:, j], colour="tab:red", width=1.0)
        right.ylabel = signal_label(names[j])
        if j < m - 1:
            right.x.labels = False
    rows[-1][0].xlabel, rows[-1][1].xlabel = "frequency [Hz]", "time [s]"
    left, top, width, _ = rows[0][1].box
    fig.legend([("measured", "#999999", False, ""), ("smoothed", "tab:red", False, "")],
               right=left + width - 2.0, top=top + 2.0, frame=True)
    return fig


def coefficient_psd(spectra: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]]
                    ) -> Figure:
    """PSDs of the in-flight coefficients for several data sets (figs. 3 and 5), log scale.

    Parameters
    ----------
    spectra : mapping label -> mapping coefficient -> (frequency [Hz], psd [1/Hz])
        E.g. ``{"whole record": {...}, "clipped": {...}}`` from
        :func:`~aerosid.estimation.collinearity.coefficient_psd`.
    """
    labels = list(spectra)
    coefs = list(dict.fromkeys(c for v in spectra.values() for c in v))
    nrows = max(1, math.ceil(len(coefs) / 2))
    fig = Figure(8.0, 1.8 * nrows + 0.7)
    grid = fig.grid(nrows, 2, top=0.35, bottom=0.5, hspace=0.2, wspace=0.3)
    top_f = max((float(np.max(f)) for v in spectra.values() for f, _ in v.values()),
                default=1.0)
    for k, p in enumerate(p for row in grid for p in row):
        if k >= len(coefs):
            fig.panels.remove(p)
            continue
        c = coefs[k]
        p.y.log, p.x.lim, p.x.margin = True, (0.0, top_f), 0.0
        for i, lab in enumerate(labels):
            if c in spectra[lab]:
                f, psd = spectra[lab][c]
                p.line(f, np.maximum(psd, 1e-300), colour=_PSD_COLOURS[i % 4], width=0.9)
        p.ylabel = f"{c} [1/Hz]"
        p.x.labels = k >= len(coefs) - 2
        p.xlabel = "frequency [Hz]" if p.x.labels else ""
    left, top, width, _ = grid[0][0].box
    fig.legend([(lab, _PSD_COLOURS[i % 4], False, "") for i, lab in enumerate(labels)],
               right=left + width - 2.0, top=top + 2.0, frame=True)
    return fig


def coefficient_fits(result) -> Figure:
    """Measured coefficient (grey) and model (red dashed) against sample number, one panel
    per coefficient with a model (figs. 10–15).

    Parameters
    ----------
    result : CoefficientsResult
        Of :func:`aerosid.estimation.coefficients.regress_coefficients` (its fits must
        keep their fitted values).
    """
    coefs = [c for c, f in result.fits.items() if f is not None]
    nrows = max(1, math.ceil(len(coefs) / 2))
    fig = Figure(9.0, 2.0 * nrows + 0.6)
    grid = fig.grid(nrows, 2, top=0.4, bottom=0.5, left=0.75, hspace=0.4, wspace=0.2)
    for k, p in enumerate(p for row in grid for p in row):
        if k >= len(coefs):
            fig.panels.remove(p)
            continue
        fit = result.fits[coefs[k]]
        n = np.arange(fit.n_samples)
        p.x.lim, p.x.margin = (0.0, float(max(fit.n_samples - 1, 1))), 0.0
        p.line(n, fit.fitted + fit.residuals, colour="#666666", width=0.6)
        p.line(n, fit.fitted, colour="tab:red", width=0.9, dash=True)
        p.ylabel = coefs[k]
        p.title, p.title_size = f"{coefs[k]}: R² = {100 * fit.r2:.2f} %", 8.0
        p.xlabel = "sample" if k >= len(coefs) - 2 else ""
    left, top, width, _ = grid[0][0].box
    fig.legend([("flight data", "#666666", False, ""), ("model", "tab:red", True, "")],
               right=left + width - 2.0, top=top + 2.0, frame=True)
    return fig
