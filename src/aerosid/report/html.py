"""The HTML report of one identification run: one self-contained file.

:func:`render_report` turns an estimation result (and optionally the case,
the model, validation predictions, reference values and coloured-residual
bounds) into one HTML page with every figure embedded as inline SVG
(:mod:`aerosid.report.svgfigures`: drawn by the browser, no matplotlib), inline
CSS and no scripts or external resources, so it opens offline in any browser
and can be mailed or archived as it is. Sections: case summary, data
provenance, settings, warnings, parameter table (value, std, std %, bound hit,
fixed), multi-start outcome, correlations, fit metrics for identification and validation data,
figures, software version.
:func:`write_report` writes it atomically.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from aerosid.estimation.results import table_notes
from aerosid.validation.metrics import result_metrics
from aerosid.validation.prediction import metrics_table

__all__ = ["WARN_STD_PERCENT", "eigenvalues", "figure_data", "render_report",
           "report_warnings", "write_report"]

#: relative standard deviation [%] above which a parameter is flagged
WARN_STD_PERCENT = 50.0
_CORR = 0.9

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0 auto;
max-width:1150px;padding:0 18px 40px;color:#1d232b;line-height:1.4}
h1{font-size:1.5em;border-bottom:2px solid #3b6ea5;padding-bottom:4px}
h2{font-size:1.15em;margin-top:1.6em;color:#2a527d}
table{border-collapse:collapse;font-size:.86em;margin:.4em 0}
th,td{border:1px solid #c9d1da;padding:2px 8px;text-align:right}
th{background:#eef2f6}td.l,th.l{text-align:left}
tr.fixed td{color:#777}tr.flag td{background:#fff3e0}
.warn{background:#fff3e0;border-left:4px solid #e08a00;padding:6px 10px;margin:.3em 0}
.ok{background:#e9f6ec;border-left:4px solid #2e8b57;padding:6px 10px}
.note{color:#555;font-size:.9em}
figure{margin:1em 0}figure img,figure svg{max-width:100%;height:auto;border:1px solid #dde3ea}
figcaption{font-size:.85em;color:#444}
code{background:#f2f4f7;padding:0 3px}
"""


def _e(x) -> str:
    return html.escape(str(x))


def _num(x, fmt: str = ".6g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, fmt)


def _table(head, rows, left: int = 1, row_classes=None) -> str:
    out = ["<table><thead><tr>"]
    out += [f'<th class="{"l" if i < left else ""}">{_e(h)}</th>' for i, h in enumerate(head)]
    out.append("</tr></thead><tbody>")
    for k, r in enumerate(rows):
        cls = f' class="{row_classes[k]}"' if row_classes and row_classes[k] else ""
        out.append(f"<tr{cls}>" + "".join(
            f'<td class="{"l" if i < left else ""}">{_e(c)}</td>' for i, c in enumerate(r))
            + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def eigenvalues(model, result):
    """Eigenvalues of the identified model's state matrix, and a caption.

    A :class:`~aerosid.models.LinearModel` gives A from ``model.matrices(p)``;
    a nonlinear model is linearised (∂f/∂x by JAX forward mode) at the first
    sample of maneuver 1 — the initial state and input, not necessarily a trim
    point. Returns ``(None, reason)`` when no model is given or it has no states.
    """
    if model is None:
        return None, "model not available: eigenvalues not shown"
    if not getattr(model, "states", ()):
        return None, "model has no states: eigenvalues not shown"
    values = {n: v for n, v in result.values.items() if n in dict(model.parameters)}
    if hasattr(model, "matrices"):
        A = np.asarray(model.matrices(values)[0])
        return np.linalg.eigvals(A), "eigenvalues of A of the identified linear model"
    from aerosid.models._jax import jax, jnp

    p = {k: jnp.asarray(v) for k, v in {**dict(model.parameters), **values}.items()}
    x0 = np.array([result.values.get(f"x0_{s}", result.values.get(f"x0_{s}@m1", 0.0))
                   for s in model.states])
    m = result.maneuvers[0]
    u0 = jnp.asarray(m.inputs[0]) if m.inputs.size else jnp.zeros(0)
    # compiled once as a whole: cheaper than running the Jacobian's operations one by one
    A = np.asarray(jax.jit(jax.jacfwd(lambda x: model.f(m.time[0], x, u0, p)))(jnp.asarray(x0)))
    if not np.all(np.isfinite(A)):
        return None, "linearisation not finite: eigenvalues not shown"
    return np.linalg.eigvals(A), ("eigenvalues of ∂f/∂x of the nonlinear model, linearised at "
                                  "the initial state and input of maneuver 1 (not a trim point)")


def report_warnings(result, *, validation: Mapping | None = None) -> list[str]:
    """The warnings shown at the top of the report (empty when there are none)."""
    w = []
    if not result.converged:
        w.append(f"estimation did not converge: {result.status.value} ({result.message})")
    for a, b, r in result.high_correlations(_CORR):
        w.append(f"high correlation |ρ({a}, {b})| = {abs(r):.3f} > {_CORR}")
    for n, pct in result.std_percent.items():
        if pct > WARN_STD_PERCENT:
            w.append(f"parameter {n}: std = {pct:.0f} % of its value (> {WARN_STD_PERCENT:g} %)")
    for n in result.at_bound:
        w.append(f"parameter {n} ended on a bound")
    for label, v in (validation or {}).items():
        if not v.converged:
            w.append(f"validation {label}: re-estimation did not converge ({v.message})")
    return w


def _img(fig, caption: str, key: str, dpi: int) -> str:
    from aerosid.report.figures import figure_png

    data = base64.b64encode(figure_png(fig, dpi=dpi)).decode("ascii")
    return (f'<figure id="fig-{key}"><img alt="{_e(caption)}" '
            f'src="data:image/png;base64,{data}"><figcaption>{_e(caption)}</figcaption>'
            "</figure>")


def figure_data(result, model=None) -> dict:
    """What the figures compute beyond the result itself, JSON-ready (for result.json).

    ``aerosid run`` stores it so that ``aerosid report`` draws the figures without
    the model, JAX or the spectral and statistical routines: the eigenvalues (or
    why they are missing) and their caption (:func:`eigenvalues`), the residual
    statistics (:func:`~aerosid.report.series.residual_statistics`) and the spectra
    of maneuver 1 (:func:`~aerosid.report.series.result_spectra`, or why not).
    """
    from aerosid.report.series import residual_statistics, result_spectra

    lam, caption = eigenvalues(model, result)
    data = {"eigenvalues": None if lam is None else {"real": np.real(lam).tolist(),
                                                      "imag": np.imag(lam).tolist()},
            "eigenvalue_caption": caption, "residuals": residual_statistics(result)}
    try:
        data["spectra"] = result_spectra(result)
    except Exception as exc:  # non-uniform sampling: say so instead of failing the report
        data["spectra"], data["spectra_note"] = None, f"spectra not shown: {exc}"
    return data


def _svg(fig, caption: str, key: str) -> str:
    return (f'<figure id="fig-{key}">{fig.svg(caption)}<figcaption>{_e(caption)}</figcaption>'
            "</figure>")


def _figures(result, data, reference, validation, notes):
    from aerosid.report import svgfigures as F

    out = [_svg(F.time_histories(result), "Measured (black) and model (red dashed) "
                "outputs with the inputs, identification data", "time")]
    for k, (label, v) in enumerate((validation or {}).items()):
        out.append(_svg(F.time_histories(v, title=f"validation: {label}"),
                        f"Validation ({label}): measured and predicted outputs", f"val{k}"))
    out.append(_svg(F.residuals(result, data["residuals"]),
                    "Residuals and their autocorrelation", "res"))
    if result.free_names:
        out.append(_svg(F.correlation(result), "Correlation matrix of the estimates", "corr"))
        out.append(_svg(F.estimates(result, reference=reference),
                        "Estimates with ±2σ bars" + (" and reference values" if reference
                                                     else ""), "est"))
    out.append(_svg(F.convergence(result), "Cost and parameter-change history", "conv"))
    lam, caption = data["eigenvalues"], data["eigenvalue_caption"]
    if lam is None:
        notes.append(caption)
    else:
        lam = np.asarray(lam["real"]) + 1j * np.asarray(lam["imag"])
        out.append(_svg(F.eigenvalue_plane(lam), caption, "eig"))
    if data.get("spectra") is None:
        notes.append(data.get("spectra_note", "spectra not shown"))
    else:
        out.append(_svg(F.spectra(result, data["spectra"]),
                        "Input and output spectra (maneuver 1)", "spec"))
    return "\n".join(out)


def _parameter_rows(result, corrected, reference):
    std, pct = result.std, result.std_percent
    cstd = dict(zip(corrected.names, corrected.std_corrected, strict=True)) if corrected else {}
    rows, classes = [], []
    for p in result.parameters:
        row = [p.name, p.role, _num(p.value), "?" if p.unit is None else (p.unit or "-")]
        if p.free:
            row += [_num(std[p.name], ".4g"), _num(pct[p.name], ".2f")]
            if corrected:
                row.append(_num(cstd.get(p.name), ".4g"))
            row += ["yes" if p.name in result.at_bound else "", ""]
        else:
            row += ["", ""] + ([""] if corrected else []) + ["", "fixed"]
        if reference:
            ref = reference.get(p.name)
            err = None if ref is None else p.value - ref
            row += [_num(ref, ".6g") if ref is not None else "",
                    _num(err, ".4g") if err is not None else "",
                    _num(100 * err / abs(ref), ".2f") if err is not None and ref else ""]
        rows.append(row)
        flag = p.free and (pct[p.name] > WARN_STD_PERCENT or p.name in result.at_bound)
        classes.append("fixed" if not p.free else ("flag" if flag else ""))
    head = ["parameter", "role", "value", "unit", "std", "std %"]
    head += ["std (coloured)"] if corrected else []
    head += ["at bound", "fixed"] + (["reference", "abs error", "rel error %"] if reference
                                     else [])
    return head, rows, classes


def _metrics_html(result, validation) -> str:
    results = {"identification": result, **{f"validation: {k}": v
                                           for k, v in (validation or {}).items()}}
    table = metrics_table(results)
    labels = list(results)
    head = ["output"] + [f"{m} {lab}" for m in ("fit %", "TIC") for lab in labels]
    head += ["R² identification", "RMS identification", "bias identification"]
    ident = result_metrics(result)
    rows = []
    for o, per in table.items():
        rows.append([o] + [f"{per[lab]['fit_percent']:.1f}" for lab in labels]
                    + [f"{per[lab]['tic']:.3f}" for lab in labels]
                    + [f"{ident[o]['r_squared']:.4f}", f"{ident[o]['rms']:.4g}",
                       f"{ident[o]['bias']:.3g}"])
    return _table(head, rows)


def _stages_html(stages, estimates) -> str:
    """One section per stage (status and its free parameters) and the final table."""
    parts = []
    for k, st in enumerate(stages):
        r = st["result"]
        params = r.get("parameters", {})
        rows = [[n, _num(params[n]["value"]), _num(params[n].get("std"), ".4g")]
                for n in st.get("free", ()) if n in params]
        status = (f"{'converged' if r.get('converged') else 'not converged'} after "
                  f"{r.get('iterations')} iterations; cost {_num(r.get('cost'))}")
        parts.append(f"<h3>Stage {k + 1}: {_e(st['name'])} ({_e(st['method'])})</h3>"
                     f"<p>{_e(status)}</p>"
                     + _table(["parameter", "value", "std"], rows, left=1))
    if estimates:
        rows = [[n, _num(e["value"]), _num(e.get("std"), ".4g"), e.get("stage", "")]
                for n, e in estimates.items()]
        parts.append("<h3>Final parameters</h3>"
                     + _table(["parameter", "value", "std", "estimated in stage"], rows,
                              left=1))
    return "<h2>Stages</h2>" + "".join(parts)


def _multistart_html(ms) -> str:
    """The ``[method] multistart`` outcome (airship study 6.5.3): one row per run."""
    verdict = "same optimum" if ms["same_optimum"] else "DIFFERENT optima"
    rows = [[str(k), "nominal" if k == 0 else "scattered", str(c), str(i), _num(cost),
             "yes" if r else "no"]
            for k, (c, i, cost, r) in enumerate(zip(ms["converged"], ms["iterations"],
                                                    ms["costs"], ms["reached"], strict=True))]
    spread = [[n, f"{d:.3g}"] for n, d in ms["deviation_std"].items()]
    return ("<h2>Multi-start</h2>"
            f"<div class='{'ok' if ms['same_optimum'] else 'warn'}'>{_e(verdict)}: "
            f"{ms['n_reached']} of {ms['n_runs']} runs at the best optimum (starts scattered "
            f"by θ₀(1 + {ms['spread']:g}·N(0, 1)), seed {ms['seed']}); cost spread "
            f"{ms['cost_spread']:.3g}, largest parameter deviation "
            f"{ms['max_deviation_std']:.3g} std</div>"
            + _table(["run", "start", "converged", "iterations", "cost", "at best"], rows)
            + _table(["parameter", "largest deviation [std]"], spread, left=1)
            + f"<p class='note'>at best: cost within {ms['rtol_cost']:g} (relative) and every "
            f"free parameter within {ms['tol_std']:g} Cramér–Rao std of the best run.</p>")


def render_report(result, *, case: Mapping | None = None, model=None,
                  validation: Mapping | None = None, reference: Mapping | None = None,
                  corrected=None, title: str | None = None,
                  stages=None, estimates: Mapping | None = None, sections=(),
                  figures: Mapping | None = None) -> str:
    """The self-contained HTML report of ``result``.

    Parameters
    ----------
    result : EstimationResult
    case : mapping, optional
        ``{'name', 'file', 'data', 'validation_data', 'model'}`` as written by
        ``aerosid run`` into ``result.json``.
    model : Model, optional
        The identified model (for the eigenvalue figure).
    validation : mapping label -> EstimationResult, optional
        Predictions of validation data (:func:`aerosid.validation.predict`).
    reference : mapping name -> value, optional
        Reference (peer or truth) values shown in the table and estimate figure.
    corrected : CorrectedBounds, optional
        Coloured-residual bounds (:func:`aerosid.validation.corrected_bounds`).
    title : str, optional
    stages : sequence of mapping, optional
        The ``stages`` records of a staged run (result.json): one section each.
    estimates : mapping, optional
        The final parameter table of a staged run (name -> value, std, stage).
    sections : sequence of str, optional
        Further HTML sections after the figures (e.g. the smoothing figures of
        :func:`aerosid.report.regression.smoothing_section`).
    figures : mapping, optional
        :func:`figure_data` of ``result`` (as stored in result.json); computed from
        ``result`` and ``model`` when not given.

    Returns
    -------
    str
        The HTML document.
    """
    from aerosid import __version__

    case = dict(case or {})
    name = title or case.get("name") or f"{result.method} — {result.model}"
    notes: list[str] = []
    figure_html = _figures(result, figures or figure_data(result, model), reference,
                           validation, notes)
    warnings = report_warnings(result, validation=validation)
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>{_e(name)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{_e(name)}</h1>"]
    summary = [["method", result.method], ["model", result.model],
               ["status", f"{result.status.value} after {result.iterations} iterations"],
               ["message", result.message], ["final cost", f"{result.cost:.6e}"],
               ["free parameters", str(len(result.free_names))],
               ["maneuvers", str(len(result.maneuvers))],
               ["samples", str(sum(m.time.size for m in result.maneuvers))]]
    if case.get("file"):
        summary.insert(0, ["case file", case["file"]])
    if case.get("model"):
        summary.insert(2, ["model source", case["model"]])
    parts.append("<h2>Case summary</h2>" + _table(["item", "value"], summary, left=2))
    prov = [[str(k + 1), m.source or "–", f"{m.time[0]:.3f} … {m.time[-1]:.3f}",
             str(m.time.size)] for k, m in enumerate(result.maneuvers)]
    parts.append("<h2>Data provenance</h2>" + _table(["maneuver", "source", "time [s]",
                                                      "samples"], prov, left=2))
    for label, v in (validation or {}).items():
        vprov = [[label, m.source or "–", f"{m.time[0]:.3f} … {m.time[-1]:.3f}",
                  str(m.time.size)] for m in v.maneuvers]
        parts.append(_table(["validation", "source", "time [s]", "samples"], vprov, left=2))
    settings = [[k, str(v)] for k, v in dict(result.options).items()]
    parts.append("<h2>Settings</h2>" + _table(["option", "value"], settings, left=2))
    parts.append("<h2>Warnings</h2>")
    parts.append("".join(f'<div class="warn">{_e(w)}</div>' for w in warnings)
                 if warnings else '<div class="ok">none</div>')
    head, rows, classes = _parameter_rows(result, corrected, reference)
    parts.append("<h2>Parameters</h2>" + "".join(
        f"<p class='note'>{_e(n)}</p>" for n in table_notes(result.parameters, corrected) if n)
                 + _table(head, rows, left=2, row_classes=classes)
                 + "<p class='note'>std: Cramér–Rao bound sqrt(diag M⁻¹)"
                 + ("; std (coloured): corrected for coloured residuals (Morelli–Klein)"
                    if corrected else "") + f"; rows flagged: std &gt; {WARN_STD_PERCENT:g} % "
                 "or on a bound.</p>")
    if stages:
        parts.append(_stages_html(stages, estimates))
    if result.extras.get("multistart"):
        parts.append(_multistart_html(result.extras["multistart"]))
    hc = result.high_correlations(_CORR)
    parts.append("<h2>Correlations</h2>" + (
        _table(["parameter", "parameter", "ρ"], [[a, b, f"{r:+.3f}"] for a, b, r in hc], left=2)
        if hc else f"<p>no pair with |ρ| &gt; {_CORR}</p>"))
    parts.append("<h2>Fit metrics</h2>" + _metrics_html(result, validation)
                 + "<p class='note'>fit % = 100 (1 − ‖z − y‖ / ‖z − mean z‖); TIC: Theil "
                 "inequality coefficient (0 perfect, &lt; 0.3 adequate); residual RMS and "
                 "bias in SI units.</p>")
    parts.append("<h2>Figures</h2><p class='note'>angles, rates and control deflections in "
                 "degrees.</p>" + figure_html)
    parts.extend(sections)
    if notes:
        parts.append("<h2>Notes</h2>" + "".join(f"<p class='note'>{_e(n)}</p>" for n in notes))
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts.append(f"<hr><p class='note'>aerosid {_e(__version__)} — report generated {stamp}"
                 "</p></body></html>")
    return "\n".join(parts)


def write_report(path, result, **options) -> Path:
    """Render the report (keywords of :func:`render_report`) and write it atomically."""
    from aerosid.io.results import write_text

    return write_text(Path(path), render_report(result, **options))
