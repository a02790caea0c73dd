"""The fleet report of a batch: every parameter against flight condition and item.

One self-contained HTML file (figures embedded as PNG): the counts, the failed
items with their errors, one figure per parameter (estimate ± 2σ against item
and against mean airspeed, the fleet's trend, outliers marked; see
:mod:`aerosid.batch.fleet` for the rule) and the table of every item.
"""

from __future__ import annotations

import base64
import html
import math

import numpy as np

from aerosid.batch.fleet import CONDITIONS, fleet_rows, fleet_trend, parameter_names

__all__ = ["plot_parameter_trend", "render_fleet_report", "write_fleet_report"]

_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #ccc;padding:2px 6px}
td{text-align:right}td.l{text-align:left}tr.bad td{background:#fde8e8}
tr.out td{background:#fff4d6}figure{margin:1em 0}figcaption{font-size:0.9em;color:#555}"""

_CONDITION_LABEL = {"mean_airspeed": "mean airspeed [m/s]", "mean_altitude": "mean altitude [m]",
                    "mass": "mass [kg]"}


def plot_parameter_trend(outcomes, name: str, *, condition: str = "mean_airspeed"):
    """Figure of one parameter across the fleet: against item, and against ``condition``.

    Outliers (off the trend by more than 3 combined std) are drawn in red.
    """
    from matplotlib.figure import Figure

    ok = [o for o in outcomes if o.ok and name in o.estimates]
    y = np.array([o.estimates[name] for o in ok])
    s = np.array([o.std.get(name, math.nan) for o in ok])
    c = np.array([o.conditions.get(condition, math.nan) for o in ok])
    has_c = np.isfinite(c).any()
    trend = fleet_trend(y, s, c if has_c else None, parameter=name, condition_name=condition)
    fig = Figure(figsize=(10.0, 3.0), layout="constrained")
    axes = fig.subplots(1, 2 if has_c else 1, squeeze=False)[0]
    idx = np.arange(1, len(ok) + 1)
    panels = [(axes[0], idx, "item")]
    if has_c:
        panels.append((axes[1], c, _CONDITION_LABEL.get(condition, condition)))
    for ax, x, label in panels:
        good = ~trend.outliers
        ax.errorbar(x[good], y[good], yerr=2 * np.nan_to_num(s[good]), fmt="o", ms=3,
                    color="tab:blue", ecolor="0.6", lw=0.8, label="estimate ± 2σ")
        if trend.outliers.any():
            ax.errorbar(x[~good], y[~good], yerr=2 * np.nan_to_num(s[~good]), fmt="o", ms=4,
                        color="tab:red", ecolor="tab:red", lw=0.8, label="outlier")
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(name)
    if has_c and np.isfinite(trend.intercept):
        xs = np.linspace(np.nanmin(c), np.nanmax(c), 2)
        axes[1].plot(xs, trend.at(xs), color="k", lw=1, label="fleet trend")
    elif np.isfinite(trend.intercept):
        axes[0].axhline(trend.intercept, color="k", lw=1, label="fleet mean")
    axes[-1].legend(fontsize=7, loc="best")
    return fig


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return html.escape("" if v is None else str(v))


def render_fleet_report(result, *, title: str = "aerosid batch", dpi: int = 80) -> str:
    """The fleet report of a :class:`~aerosid.batch.BatchResult` as one HTML string."""
    from aerosid.report.figures import figure_png

    outcomes = result.outcomes
    rows = fleet_rows(outcomes)
    names = parameter_names(outcomes)
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             f"</title><style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>",
             f"<p>{result.n_ok} of {len(outcomes)} items identified, {result.n_failed} failed"
             f" ({result.skipped} taken from an earlier run). Outliers: estimates more than 3 "
             "standard deviations (fleet scatter and the item's own Cramér–Rao bound "
             "together) off the fleet's trend against mean airspeed.</p>"]
    if result.failed:
        parts.append("<h2>Failed items</h2><ul>" + "".join(
            f"<li>{html.escape(o.label)}: {html.escape(o.error or '')}</li>"
            for o in result.failed) + "</ul>")
    if names:
        parts.append("<h2>Parameters across the fleet</h2>")
    for name in names:
        fig = plot_parameter_trend(outcomes, name)
        data = base64.b64encode(figure_png(fig, dpi=dpi)).decode()
        parts.append(f"<figure><img alt='{html.escape(name)} across the fleet' "
                     f"src='data:image/png;base64,{data}'><figcaption>{html.escape(name)}"
                     "</figcaption></figure>")
    columns = (["item", "status", "converged", "iterations", *CONDITIONS]
               + [k for k in (rows[0] if rows else {}) if k.startswith("fit_")]
               + [c for n in names for c in (n, f"{n}_std")] + ["outliers", "error"])
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = []
    for r in rows:
        cls = "bad" if r["status"] != "ok" else ("out" if r["outliers"] else "")
        cells = "".join(f"<td class='l'>{_cell(r[c])}</td>" if c in ("item", "status", "error",
                                                                     "outliers")
                        else f"<td>{_cell(r[c])}</td>" for c in columns)
        body.append(f"<tr class='{cls}'>{cells}</tr>")
    parts.append(f"<h2>Items</h2><table><tr>{head}</tr>{''.join(body)}</table></body></html>")
    return "".join(parts)


def write_fleet_report(result, path=None, **options):
    """Write :func:`render_fleet_report` atomically (default ``<output>/fleet.html``)."""
    from pathlib import Path

    from aerosid.io.results import write_text

    return write_text(Path(path) if path else Path(result.output) / "fleet.html",
                      render_fleet_report(result, **options))
