"""Adapters of the frequency-domain methods ``fd_equation_error`` and ``fd_output_error``.

Both take the analysis frequencies from the method table, either as a band with
a spacing or as an explicit list [Hz], all above zero::

    [method]
    name = "fd_output_error"       # or "fd_equation_error"
    band = [0.1, 1.5]              # Hz
    spacing = 0.02                 # Hz   (or: frequency = [0.1, 0.12, ...])
    # detrend = "endpoints", max_iterations, tol, r_tolerance, x0, u0

``fd_output_error`` needs a ``[model]`` and reads ``[parameters]`` (start values;
``free = false`` fixes a parameter); see :func:`aerosid.fd_output_error`.

``fd_equation_error`` regresses one dependent channel on transformed regressors
(:func:`aerosid.fd_regression`, SIDPAC example 7.1) from a ``[regression]``
table like ``least_squares``'s (``output``, ``terms``, ``constant``,
``channels``); it needs no ``[model]``.
"""

from __future__ import annotations

from aerosid.cases.job import Job, parameter_settings
from aerosid.cases.methods.equation_error import (
    regression_data,
    regression_table,
    regression_terms,
)

__all__ = ["run_fd_equation_error", "run_fd_output_error"]

_FREQUENCY_KEYS = ("frequency", "band", "spacing", "detrend")
_OE_KEYS = (*_FREQUENCY_KEYS, "max_iterations", "tol", "r_tolerance", "x0", "u0")
_EE_KEYS = (*_FREQUENCY_KEYS, "confidence")


def _numbers(job: Job, value, key: str) -> list[float]:
    if not isinstance(value, list) or not value:
        raise job.at.error(key, f"must be a non-empty list of numbers [Hz], got {value!r}")
    return [job.at.number(v, key) for v in value]


def _options(job: Job, accepted, overrides) -> dict:
    options = {**job.method.options, **{k: v for k, v in overrides.items() if k != "progress"}}
    job.at.keys(options, accepted)
    if "band" in options:
        band = _numbers(job, options["band"], "band")
        if len(band) != 2:
            raise job.at.error("band", f"must be [low, high] in Hz, got {list(band)}")
        options["band"] = tuple(band)
    if "frequency" in options:
        options["frequency"] = _numbers(job, options["frequency"], "frequency")
    return options


def run_fd_output_error(job: Job, **overrides):
    """``[method] name = "fd_output_error"``: :func:`aerosid.fd_output_error`."""
    from aerosid.estimation.frequency.output_error import fd_output_error

    values, fixed, bounds = parameter_settings(job.parameters)
    if bounds:
        raise job.at.error(None, f"parameter bounds {sorted(bounds)} are not supported by "
                                 "fd_output_error")
    options = _options(job, _OE_KEYS, overrides)
    free = [n for n in job.model.parameter_names if n not in fixed] if fixed else None
    return fd_output_error(job.model, list(job.data), parameters=values, free=free,
                           inputs=dict(job.inputs) or None, outputs=dict(job.outputs) or None,
                           **options)


def run_fd_equation_error(job: Job, **overrides):
    """``[method] name = "fd_equation_error"``: :func:`aerosid.fd_regression`."""
    from aerosid.estimation.frequency.equation_error import fd_regression

    table, w = regression_table(job, "least_squares")
    terms, constant = regression_terms(table, w)
    options = _options(job, _EE_KEYS, overrides)
    return fd_regression(regression_data(job, table, w), table["output"], terms,
                         constant=constant, **options)
