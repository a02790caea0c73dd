"""Figures of equation-error work: smoothing cut-off, coefficient spectra, model fits.

The figures of the gliding-vehicle study's tool chain (Kutluay et al. 2009) and of
orthogonal-function modelling:

* :func:`plot_sine_coefficients` — |b_k| of the Fourier sine series against
  frequency with the Wiener filter and its cut-off (study fig. 6), to choose the
  smoothing cut-off by eye;
* :func:`plot_smoothed` — smoothed against raw signal (study fig. 7);
* :func:`plot_orthogonal_fit` — a model of :func:`~aerosid.estimation.orthogonal.orthogonal_fit`
  as a surface (two variables) or curves (one variable) over the data.

All return a matplotlib :class:`~matplotlib.figure.Figure` (Agg canvas, pyplot never
imported); write them with :func:`aerosid.report.figures.save_figure`. The coefficient
spectra before and after clipping (study figs. 3 and 5) and the coefficient fits (figs.
10–15) are vector figures only (:mod:`aerosid.report.svgregression`; an SVG file is their
``svg`` text).

The HTML side: :func:`render_regression_report` is the self-contained report of a
case run whose result is not a model estimate (``coefficients``: the study's
Tables 3–8 with R², fit error, PRESS, prediction intervals, the notes on skipped,
excluded and stand-in terms, and the fits of figs. 10–15; ``orthogonal``: the term
table and the fitted surface over the data); :func:`smoothing_section` gives the
figs. 6 and 7 of every ``smooth`` step of a case's pipeline and
:func:`clipping_section` the collinearity diagnostics and figs. 3 and 5 of every
``clip`` step, shown in any report (:func:`pipeline_sections`). Those figures are inline
SVG (:mod:`aerosid.report.svgregression`: no matplotlib); only the orthogonal-function
surface is a matplotlib image.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from aerosid.report.series import column, display_unit

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "plot_orthogonal_fit",
    "plot_sine_coefficients",
    "plot_smoothed",
    "plot_smoothing",
    "clipping_section",
    "pipeline_sections",
    "render_regression_report",
    "smoothing_section",
    "write_regression_report",
]


def _figure(width: float, height: float) -> Figure:
    """A matplotlib figure of ``width`` × ``height`` [in] (matplotlib imported on first use:
    a report without these figures does without it)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height))


def plot_sine_coefficients(result, *, names: Sequence[str] | None = None,
                           figure=None) -> Figure:
    """|b_k| against f_k with the Wiener filter, its cut-off and the noise floor (fig. 6).

    Parameters
    ----------
    result : FourierSmoothResult
        Of :func:`aerosid.preprocess.fourier_smooth` (one or several channels).
    names : sequence of str, optional
        Channel names for the panel titles.
    figure : Figure or SubFigure, optional
        Draw into this (e.g. one half of ``Figure.subfigures(1, 2)``).
    """
    b = np.asarray(result.coefficients)
    m = 1 if b.ndim == 1 else b.shape[1]
    names = list(names or [f"channel {j + 1}" for j in range(m)])
    fig = figure if figure is not None else _figure(7.0, 2.4 * m + 0.4)
    axes = fig.subplots(m, 1, squeeze=False)[:, 0]
    f = result.frequencies
    for j, ax in enumerate(axes):
        ab = np.abs(column(b, j))
        fc = float(np.atleast_1d(result.cutoff_hz)[j])
        floor = float(np.atleast_1d(result.noise_floor)[j])
        w = column(result.weights, j)
        ax.semilogy(f, np.maximum(ab, 1e-300), ".", ms=2.0, color="0.3", label="|b_k|")
        ax.axvline(fc, color="tab:red", lw=1.0, label=f"cut-off {fc:.4g} Hz")
        if floor > 0:
            ax.axhline(floor, color="tab:green", lw=0.8, ls="--", label="noise floor")
        ax2 = ax.twinx()
        ax2.plot(f, w, color="tab:blue", lw=0.9)
        ax2.set_ylim(0, 1.05)
        ax2.set_ylabel("Wiener filter", fontsize=7, color="tab:blue")
        ax2.tick_params(labelsize=7)
        ax.set_xlim(0, min(f[-1], 6 * fc) if fc > 0 else f[-1])
        ax.set_ylabel("|b_k|", fontsize=8)
        ax.set_title(f"{names[j]}: frequency cut-off at {fc:.4g} Hz "
                     f"({'automatic' if result.automatic else 'manual'})", fontsize=8,
                     y=1.0)  # a fixed y skips the overlap search over every tick label
        ax.grid(True, lw=0.3, which="both")
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("frequency [Hz]", fontsize=8)
    fig.subplots_adjust(hspace=0.45, left=0.12, right=0.88, top=0.93, bottom=0.12)
    from aerosid.report.figures import fixed_ticks  # (imports matplotlib)

    fixed_ticks(axes)
    return fig


def plot_smoothed(time, raw, smoothed, *, names: Sequence[str] | None = None,
                  figure=None) -> Figure:
    """Smoothed against raw time histories, one panel per channel (fig. 7).

    Angles and rates are shown in degrees (:func:`~aerosid.report.series.display_unit`);
    ``figure`` as in :func:`plot_sine_coefficients`.
    """
    raw = np.atleast_2d(np.asarray(raw).T).T
    smoothed = np.atleast_2d(np.asarray(smoothed).T).T
    m = raw.shape[1]
    names = list(names or [f"channel {j + 1}" for j in range(m)])
    fig = figure if figure is not None else _figure(7.0, 1.9 * m + 0.5)
    axes = fig.subplots(m, 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        s, u = display_unit(names[j], None)
        ax.plot(time, s * raw[:, j], lw=0.6, color="0.6", label="measured")
        ax.plot(time, s * smoothed[:, j], lw=1.0, color="tab:red", label="smoothed")
        ax.set_ylabel(f"{names[j]} [{u}]" if u else names[j], fontsize=8)
        ax.grid(True, lw=0.3)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time [s]", fontsize=8)
    fig.subplots_adjust(hspace=0.15, left=0.12, right=0.97, top=0.96, bottom=0.1)
    from aerosid.report.figures import fixed_ticks  # (imports matplotlib)

    fixed_ticks(axes)
    return fig


def plot_smoothing(result, time, raw, *, names: Sequence[str] | None = None) -> Figure:
    """Both smoothing figures side by side: sine coefficients (left), smoothed vs raw (right).

    ``result`` is the :class:`~aerosid.preprocess.smoothing.FourierSmoothResult` of ``raw``.
    """
    m = np.atleast_2d(np.asarray(raw).T).shape[0]
    fig = _figure(14.0, 2.4 * m + 0.5)
    left, right = fig.subfigures(1, 2)
    plot_sine_coefficients(result, names=names, figure=left)
    plot_smoothed(time, raw, result.smoothed, names=names, figure=right)
    return fig


def plot_orthogonal_fit(result, x=None, z=None, *, grid: int = 30) -> Figure:
    """An orthogonal-function model over its data: surface (2 variables) or curves (1).

    Parameters
    ----------
    result : OrthogonalFitResult
    x : array_like, shape (N, n_var), optional
        The independent variables of the fit (default: the result's ``x``).
    z : array_like, shape (N,), optional
        The dependent variable (default: the result's fitted values plus residuals).
    grid : int
        Points per axis of the model surface.
    """
    x = result.x if x is None else x
    z = np.asarray(result.fitted) + np.asarray(result.residuals) if z is None else z
    x = np.asarray(x, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    z = np.asarray(z, dtype=np.float64)
    names = result.variables
    if x.shape[1] == 1:
        fig = _figure(6.0, 4.0)
        ax = fig.add_subplot(1, 1, 1)
        order = np.argsort(x[:, 0])
        ax.plot(x[:, 0], z, ".", ms=3, color="0.4", label="data")
        ax.plot(x[order, 0], result.predict(x[order]), color="tab:red", label="model")
        ax.set_xlabel(names[0])
        ax.set_ylabel(result.output)
        ax.legend(fontsize=8)
        ax.grid(True, lw=0.3)
        return fig
    if x.shape[1] != 2:
        from aerosid.errors import OptionError

        raise OptionError("plot_orthogonal_fit: one or two independent variables only")
    fig = _figure(7.5, 5.5)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    g0 = np.linspace(x[:, 0].min(), x[:, 0].max(), grid)
    g1 = np.linspace(x[:, 1].min(), x[:, 1].max(), grid)
    G0, G1 = np.meshgrid(g0, g1)
    Zm = result.predict(np.column_stack([G0.ravel(), G1.ravel()])).reshape(G0.shape)
    ax.plot_surface(G0, G1, Zm, cmap="viridis", alpha=0.55, linewidth=0)
    ax.scatter(x[:, 0], x[:, 1], z, s=5, color="k", label="data")
    ax.set_xlabel(names[0], fontsize=8)
    ax.set_ylabel(names[1], fontsize=8)
    ax.set_zlabel(result.output, fontsize=8)
    ax.set_title(f"{result.output} = {' + '.join(result.names)}  (PSE {result.pse:.4g})",
                 fontsize=8)
    ax.tick_params(labelsize=7)
    return fig


# ----------------------------------------------------------------------------- HTML
def _pre(text: str) -> str:
    from aerosid.report.html import _e

    return f"<pre>{_e(text)}</pre>"


def _coefficient_sections(result) -> list[str]:
    from aerosid.report.html import _e, _num, _svg, _table
    from aerosid.report.svgregression import coefficient_fits

    rows = [[r.coefficient, "static term" if r.term == "const" else r.term,
             _num(r.estimate, ".5g"), _num(r.std, ".3g"), _num(r.std_percent, ".1f"),
             _num(r.reference, ".5g") if np.isfinite(r.reference) else "",
             _num(r.error_percent, ".1f") if np.isfinite(r.error_percent) else ""]
            for r in result.rows()]
    parts = ["<h2>Coefficients (the study's Tables 3–8 layout)</h2>"
             + _table(["coefficient", "term", "estimate", "std", "std %", "reference",
                       "error %"], rows, left=2)
             + "<p class='note'>std: conventional least-squares standard error s·sqrt(diag "
               "(XᵀX)⁻¹); error % = |estimate − reference| / |reference|.</p>"]
    stats = []
    for coef, fit in result.fits.items():
        if fit is None:
            stats.append([coef, "no model", "", "", "", "", ""])
            continue
        lo, hi = fit.prediction_interval()
        stats.append([coef, str(fit.n_samples), f"{100 * fit.r2:.2f}", _num(fit.fit_error, ".4g"),
                      _num(fit.press, ".4g"), _num(float(np.mean(hi - lo)) / 2, ".4g"),
                      f"{100 * fit.confidence:g} %"])
    parts.append("<h2>Fit statistics</h2>" + _table(
        ["coefficient", "N", "R² %", "fit error s", "PRESS", "mean prediction ± half-width",
         "level"], stats, left=1))
    notes = [(c, n) for c, ns in result.notes.items() for n in ns]
    if notes:
        parts.append("<h2>Model-structure notes</h2>" + "".join(
            f"<p class='note'><b>{_e(c)}</b>: {_e(n)}</p>" for c, n in notes))
    if any(f is not None and np.isfinite(f.fitted).all() for f in result.fits.values()):
        parts.append("<h2>Figures</h2>" + _svg(coefficient_fits(result),
                     "Measured coefficients and the identified models (study figs. 10–15)",
                     "fits"))
    return parts


def _orthogonal_sections(result, dpi: int) -> list[str]:
    from aerosid.report.html import _img, _num, _table

    pct = [100.0 * sd / abs(v) if v != 0 else np.inf for v, sd in zip(result.estimates,
                                                                         result.std, strict=True)]
    rows = [[n, str(c), _num(float(v)), _num(float(sd), ".4g"), _num(float(sd) ** 2, ".4g"),
             _num(float(p), ".2f")]
            for n, c, v, sd, p in zip(result.names, result.codes, result.estimates, result.std,
                                      pct, strict=True)]
    parts = ["<h2>Polynomial terms</h2>" + _table(
        ["term", "SIDPAC code", "estimate", "std", "variance", "std %"], rows, left=1)
        + f"<p class='note'>{result.n_functions} orthogonal functions retained by minimum "
          f"predicted squared error PSE = {result.pse:.6g} (σ²max = {result.noise_bound:.4g});"
          f" R² = {100 * result.r2:.3f} %, fit error s = {result.fit_error:.4g}; candidates "
          f"up to orders {list(result.max_orders)}, total order {result.max_total_order}."
          "</p>"]
    if result.x is not None and result.x.shape[1] <= 2 and np.isfinite(result.fitted).all():
        parts.append("<h2>Figures</h2>" + _img(plot_orthogonal_fit(result),
                     f"The model of {result.output} over the data", "orthogonal", dpi))
    return parts


def render_regression_report(result, *, case: Mapping | None = None, title: str | None = None,
                             dpi: int = 80, sections: Sequence[str] = ()) -> str:
    """The self-contained HTML report of a ``coefficients`` or ``orthogonal`` result.

    Parameters
    ----------
    result : CoefficientsResult or OrthogonalFitResult
    case : mapping, optional
        The case summary of result.json (``name``, ``file``, ``data``).
    title : str, optional
    dpi : int
        Resolution of the embedded figures.
    sections : sequence of str
        Further HTML sections (e.g. :func:`smoothing_section`), after the figures.
    """
    from aerosid import __version__
    from aerosid.errors import OptionError
    from aerosid.estimation.coefficients import CoefficientsResult
    from aerosid.estimation.orthogonal import OrthogonalFitResult
    from aerosid.report.html import _CSS, _e, _table

    case = dict(case or {})
    if isinstance(result, CoefficientsResult):
        kind, body = "coefficients", _coefficient_sections(result)
    elif isinstance(result, OrthogonalFitResult):
        kind, body = "orthogonal", _orthogonal_sections(result, dpi)
    else:
        raise OptionError(f"render_regression_report: no report for {type(result).__name__}")
    name = title or case.get("name") or kind
    summary = [["method", kind]] + [[k, str(case[k])] for k in ("file", "data") if case.get(k)]
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{_e(name)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{_e(name)}</h1>", "<h2>Case summary</h2>"
             + _table(["item", "value"], summary, left=2),
             *body, *sections, "<h2>Console table</h2>" + _pre(result.summary()),
             f"<hr><p class='note'>aerosid {_e(__version__)}</p></body></html>"]
    return "\n".join(parts)


def write_regression_report(path, result, **options):
    """:func:`render_regression_report` written atomically to ``path``; returns the path."""
    from pathlib import Path

    from aerosid.io.results import write_text

    return write_text(Path(path), render_regression_report(result, **options))


def _first_maneuver(case) -> list:
    """``[(label, maneuver)]`` of the first maneuver of ``case``'s data, as read."""
    from aerosid.cases._check import Where
    from aerosid.cases.data import read_maneuvers

    return read_maneuvers(case.data[:1], where=Where(case.path, "data"))[:1]


def _before_steps(case, name: str, first=None):
    """``(k, label, maneuver)`` for every step ``name`` of ``case``'s pipeline: the first
    maneuver (``first``, read when not given) taken through the pipeline up to (not
    including) step ``k``."""
    from aerosid.cases.pipeline import apply_pipeline

    steps = list(case.pipeline)
    at = [k for k, s in enumerate(steps) if s.name == name]
    if not at:
        return []
    first = _first_maneuver(case) if first is None else first
    return [(k, *apply_pipeline(first, steps[:k], path=case.path, constants=case.constants)[0])
            for k in at]


def smoothing_section(case, *, first=None) -> str:
    """Figs. 6 and 7 of every ``smooth`` step in ``case``'s pipeline ("" when it has none).

    The first maneuver is read and taken through the pipeline up to each ``smooth``
    step; the step's channels and options then give the same
    :func:`~aerosid.preprocess.fourier_smooth` call as the step itself, drawn by
    :func:`aerosid.report.svgregression.smoothing` (sine coefficients with the Wiener
    cut-off, smoothed against raw).

    Parameters
    ----------
    case : aerosid.cases.Case
    first : list, optional
        ``[(label, maneuver)]``: the case's first maneuver as read (read when not given).
    """
    steps = _before_steps(case, "smooth", first)
    if not steps:
        return ""
    from aerosid.preprocess import fourier_smooth
    from aerosid.report.html import _svg
    from aerosid.report.svgregression import smoothing

    parts = []
    for k, label, d in steps:
        options = dict(case.pipeline[k].options)
        names = options.pop("names")
        names = [names] if isinstance(names, str) else list(names)
        raw = d.matrix(names)
        res = fourier_smooth(d.time, raw, **options)
        parts.append(_svg(smoothing(res, d.time, raw, names=names),
                          f"Pipeline step {k + 1} (smooth) on {label}: Fourier sine coefficients "
                          "with the Wiener filter and its cut-off (left, study fig. 6) and the "
                          "smoothed against the raw channels (right, fig. 7)", f"smooth{k}"))
    return "<h2>Smoothing</h2>" + "".join(parts) if parts else ""


#: channels the clipping section analyses, where the data have them
_COEFFICIENTS = ("CD", "CY", "CL", "Cl", "Cm", "Cn", "CX", "CZ")
_REGRESSORS = ("alpha", "beta", "phat", "qhat", "rhat", "de", "da", "dr", "mach")


def clipping_section(case, *, first=None) -> str:
    """Collinearity and spectra before and after every ``clip`` step (study figs. 3, 5).

    The first maneuver is taken through the pipeline up to each ``clip`` step and
    clipped with the step's options; shown are the collinearity diagnostics
    (:func:`~aerosid.estimation.collinearity.collinearity_diagnostics`) of the
    regressors present (α, β, p̂, q̂, r̂, δe, δa, δr, Mach) on the whole record and on
    the kept portions, the clipping summary, and the PSDs of the coefficients
    present on the whole record and on the longest portion. "" without a clip step;
    ``first`` as in :func:`smoothing_section`.
    """
    steps = _before_steps(case, "clip", first)
    if not steps:   # the collinearity module (and its scipy imports) only where needed
        return ""
    from aerosid.estimation.collinearity import (
        clip,
        coefficient_psd,
        collinearity_diagnostics,
    )
    from aerosid.report.html import _svg
    from aerosid.report.svgregression import coefficient_psd as psd_figure

    def psd(d, names):
        f, p = coefficient_psd(d.time, d.matrix(names))
        return {n: (f, p[:, j]) for j, n in enumerate(names)}

    parts = []
    for k, label, d in steps:
        options = dict(case.pipeline[k].options)
        if "windows" in options:                      # as the step passes them
            options["windows"] = [tuple(w) for w in options["windows"]]
        result = clip(d, **options)
        pieces = list(result.segments)
        cols = [c for c in _REGRESSORS if c in d]
        text = []
        if cols:
            text += [collinearity_diagnostics(d.matrix(cols), cols).summary(), "",
                     collinearity_diagnostics(np.vstack([s.matrix(cols) for s in pieces]),
                                              cols).summary(), ""]
        text.append(result.summary())
        parts.append(f"<h3>Pipeline step {k + 1} (clip) on {label}: whole record, then the "
                     f"kept portions</h3>" + _pre("\n".join(text)))
        coefs = [c for c in _COEFFICIENTS if c in d]
        if coefs:
            longest = max(pieces, key=lambda s: s.n_samples)
            parts.append(_svg(psd_figure({"whole record": psd(d, coefs),
                                          "clipped (longest portion)": psd(longest, coefs)}),
                              f"Power spectral densities of the coefficients before and after "
                              f"clipping (study figs. 3 and 5), step {k + 1}", f"clip{k}"))
    return "<h2>Collinearity and clipping</h2>" + "".join(parts) if parts else ""


def pipeline_sections(case) -> list[str]:
    """The report sections of ``case``'s pipeline: :func:`smoothing_section` and
    :func:`clipping_section`, those that apply (the first maneuver read once for both)."""
    if not any(s.name in ("smooth", "clip") for s in case.pipeline):
        return []
    first = _first_maneuver(case)
    return [s for s in (smoothing_section(case, first=first), clipping_section(case, first=first))
            if s]
