"""Adapter of ``[method] name = "orthogonal"``: multivariate orthogonal function modelling.

What to model is in ``[regression]``, the orders in the method table::

    [regression]
    output = "z"                               # dependent channel
    variables = ["alpha", "mach"]              # independent variables (channels)
    channels = { alpha = "x_1", mach = "x_2" } # optional: variable name -> data channel

    [method]
    name = "orthogonal"
    max_orders = [4, 4]                        # largest power of each variable (SIDPAC nord)
    max_total_order = 6                        # largest total degree (SIDPAC maxord)
    # noise_variance = 0.0025                  # optional: independent noise variance of z

It calls :func:`~aerosid.estimation.orthogonal.orthogonal_fit_data` on the
concatenated maneuvers; the data may be a time-less table (a MAT file without a
time vector, e.g. SIDPAC's ``offit_demo_data.mat``). The result is an
:class:`~aerosid.estimation.orthogonal.OrthogonalFitResult` (result.json holds its
``to_dict()``, the report its term table and the fitted surface over the data).
"""

from __future__ import annotations

from aerosid.cases.job import Job
from aerosid.cases.methods.equation_error import regression_data, regression_table

__all__ = ["run_orthogonal"]

def run_orthogonal(job: Job, **overrides):
    """``[method] name = "orthogonal"``: polynomial model by orthogonal functions."""
    from aerosid.estimation.orthogonal import orthogonal_fit_data

    table, w = regression_table(job, "orthogonal")
    if "variables" not in table:
        raise w.error("variables", "missing: give variables = [\"alpha\", ...]")
    output = w.string(table["output"], "output")
    variables = list(w.strings(table["variables"], "variables", allow_empty=False))
    options = {**job.method.options, **{k: v for k, v in overrides.items() if k != "progress"}}
    job.at.keys(options, ("max_orders", "max_total_order", "noise_variance"))
    for key in ("max_orders", "max_total_order"):
        if key not in options:
            raise job.at.error(key, "missing: give max_orders = [n1, n2, ...] (one per "
                                    "variable) and max_total_order = N")
    orders = options["max_orders"]
    if not isinstance(orders, list) or len(orders) != len(variables):
        raise job.at.error("max_orders", f"needs one integer per variable ({len(variables)}: "
                                         f"{', '.join(variables)}), got {orders!r}")
    options["max_orders"] = [job.at.integer(o, f"max_orders[{k + 1}]", minimum=0)
                             for k, o in enumerate(orders)]
    options["max_total_order"] = job.at.integer(options["max_total_order"], "max_total_order",
                                                minimum=1)
    if "noise_variance" in options:
        options["noise_variance"] = job.at.number(options["noise_variance"], "noise_variance",
                                                  positive=True)
    return orthogonal_fit_data(regression_data(job, table, w), output, variables, **options)
