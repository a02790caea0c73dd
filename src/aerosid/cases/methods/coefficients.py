"""Adapter of ``[method] name = "coefficients"``: several coefficients in one run.

The case names the coefficients in ``[regression.coefficients]``, each with its
``terms`` (least squares) or ``pool`` (stepwise) and its own options;
``[regression] defaults`` and the ``[method]`` options apply to every coefficient
(each only where it is an option of that coefficient's method)::

    [regression]
    channels = { x1 = "x_1" }                  # optional: variable name -> data channel
    defaults = { colored = true }              # shared (also: pool = {...}, f_in, ...)

    [regression.coefficients.Cn]
    terms = ["beta", "phat", "rhat", "da", "dr"]
    reference = { beta = 0.085 }               # the percent-error column

    [regression.coefficients.CY]
    pool = { families = ["beta"], extra = ["rhat", "dr"] }
    default_model = true                       # the gliding-vehicle study's Table 2 model

    [method]
    name = "coefficients"

It calls :func:`~aerosid.estimation.coefficients.regress_coefficients`; the result is
a :class:`~aerosid.estimation.coefficients.CoefficientsResult` (result.json holds
its ``to_dict()``, the console its summary: the study's Tables 3–8 layout; the HTML
report, :func:`aerosid.report.regression.render_regression_report`, the same table
with R², fit error, PRESS, prediction intervals, the notes and the fit figures).
"""

from __future__ import annotations

from aerosid.cases.job import Job
from aerosid.cases.methods.equation_error import regression_data, regression_table

__all__ = ["run_coefficients"]


def run_coefficients(job: Job, **overrides):
    """``[method] name = "coefficients"``: several coefficients on the same data."""
    from aerosid.errors import OptionError
    from aerosid.estimation.coefficients import regress_coefficients

    table, w = regression_table(job, "coefficients")
    coefs = w.mapping(table.get("coefficients", {}), "coefficients")
    if not coefs:
        raise w.error("coefficients", "missing: give [regression.coefficients.NAME] tables")
    specs = {str(k): w.mapping(v, f"coefficients.{k}") for k, v in coefs.items()}
    defaults = {**w.mapping(table.get("defaults", {}), "defaults"), **job.method.options,
                **{k: v for k, v in overrides.items() if k != "progress"}}
    data = regression_data(job, table, w)
    try:
        return regress_coefficients(data, specs, defaults=defaults)
    except OptionError as exc:
        raise w.error("coefficients", str(exc)) from None
