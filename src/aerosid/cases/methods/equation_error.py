"""Adapters of the equation-error methods ``least_squares`` and ``stepwise``.

They need no ``[model]`` table; what to regress is in ``[regression]`` and how
in the method table::

    [regression]
    output = "Cn"                              # dependent channel
    terms = ["beta", "phat", "rhat", "da", "dr"]   # least_squares: the model terms
    constant = true                            # least_squares: append 'const' (default)
    # stepwise: the candidate pool instead of terms
    # pool = { families = ["beta", "rates"], variables = { p = "phat", r = "rhat" },
    #          extra = ["da", "dr"], pitch_rate = "q" }   # or "q+alpha_dot"
    channels = { x1 = "x_1" }                  # optional: variable name -> data channel

    [method]
    name = "least_squares"                     # or "stepwise"
    variant = "ols"                            # least_squares: "ols" | "tls"; colored,
                                               # confidence, exact, error_scale
    # stepwise: default_model, colored and the StepwiseOptions fields (f_in, f_out,
    # partial_correlation_limit, min_correlation, r2_improvement, adjusted_r2, pse,
    # exclusion_limit, max_terms, time_limit)

Several data files are concatenated (data partitioning). Term names use the
regressor grammar of :mod:`aerosid.estimation.regressors` (``alpha^2*de``,
``(alpha-0.1)+``). The result is an
:class:`~aerosid.estimation.equation_error.EquationErrorResult`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from aerosid.cases._check import Where
from aerosid.cases.job import Job

__all__ = ["regression_data", "regression_table", "regression_terms", "run_least_squares",
           "run_stepwise"]

_REGRESSION_KEYS = {"least_squares": ("output", "terms", "constant", "channels"),
                    "stepwise": ("output", "pool", "channels"),
                    "coefficients": ("coefficients", "defaults", "channels"),
                    "orthogonal": ("output", "variables", "channels")}
#: what each kind's [regression] table must hold, for the error of a missing table
_REGRESSION_NEEDS = {
    "least_squares": "output = \"CHANNEL\" and terms = [...]",
    "stepwise": "output = \"CHANNEL\" and pool = { families = [...], variables = {...}, "
                "extra = [...] }",
    "coefficients": "[regression.coefficients.NAME] tables (terms = [...] or pool = {...})",
    "orthogonal": "output = \"CHANNEL\" and variables = [\"alpha\", ...]"}
_POOL_KEYS = ("families", "variables", "extra", "pitch_rate")
_LS_OPTIONS = ("variant", "colored", "confidence", "exact", "error_scale", "tls_std", "r2")


def regression_table(job: Job, kind: str) -> tuple[dict, Where]:
    """The [regression] table of a ``kind`` of regression (a key of ``_REGRESSION_KEYS``),
    its keys checked, and the ``Where`` naming it (with the stage in a staged case)."""
    w = Where(job.case.path, "regression" if job.stage is None else
              f"stage {job.stage + 1} regression")
    table = job.case.tables.get("regression")
    if table is None:
        raise w.error(None, f"method {job.method.name!r} needs a [regression] table with "
                            + _REGRESSION_NEEDS[kind])
    w.keys(table, _REGRESSION_KEYS[kind])
    if "output" in _REGRESSION_KEYS[kind]:
        if "output" not in table:
            raise w.error("output", "missing: give output = \"CHANNEL\" (the dependent "
                                    "variable, e.g. \"Cn\")")
        w.string(table["output"], "output")
    return table, w


def regression_terms(table: Mapping, w: Where) -> tuple[list[str], bool]:
    """The ``terms`` and ``constant`` of a least-squares ``[regression]`` table, checked."""
    if "terms" not in table:
        raise w.error("terms", "missing: give terms = [\"alpha\", \"q\", ...]")
    terms = list(w.strings(table["terms"], "terms"))
    constant = w.boolean(table.get("constant", True), "constant")
    if not terms and not constant:
        raise w.error("terms", "is empty and constant = false: the regression has no terms")
    return terms, constant


def _check_unused_tables(job: Job) -> None:
    for key in ("parameters", "initial_state", "biases", "validation"):
        if job.case.raw.get(key):
            raise Where(job.case.path, key).error(
                None, f"does not apply to method {job.method.name!r} (equation error has no "
                      "model simulation)")


def regression_data(job: Job, table: Mapping, w: Where):
    """The job's maneuvers with the ``[regression] channels`` aliases added."""
    aliases = w.string_table(table.get("channels", {}), "channels")
    out = []
    for d in job.data:
        missing = sorted(c for c in aliases.values() if c not in d)
        if missing:
            name = str(d.metadata.get("source", "the data")).split("/")[-1]
            raise w.error("channels", f"{name} has no channel(s) {missing}; channels: "
                                      f"{', '.join(d.names)}")
        units = {a: d.channel(c).unit for a, c in aliases.items()}
        out.append(d.with_channels({a: d[c] for a, c in aliases.items()}, units=units)
                   if aliases else d)
    return out


def _pool(table: Mapping, w: Where):
    from aerosid.estimation.regressors import family_pool

    spec = table.get("pool")
    if spec is None:
        raise w.error("pool", "missing: give pool = { families = [...], variables = {...}, "
                              "extra = [...] }")
    spec = w.mapping(spec, "pool")
    w.keys({f"pool.{k}": v for k, v in spec.items()}, [f"pool.{k}" for k in _POOL_KEYS])
    families = w.strings(spec.get("families", []), "pool.families")
    extra = w.strings(spec.get("extra", []), "pool.extra")
    variables = w.string_table(spec.get("variables", {}), "pool.variables")
    if not families and not extra:
        raise w.error("pool", "holds no terms (give families and/or extra)")
    pitch_rate = w.string(spec.get("pitch_rate", "q"), "pool.pitch_rate",
                          choices=("q", "q+alpha_dot"))
    return family_pool(list(families), variables=variables, extra=list(extra),
                       pitch_rate=pitch_rate)


def _options(job: Job, accepted, overrides: Mapping[str, Any]) -> dict:
    options = {**job.method.options, **{k: v for k, v in overrides.items() if k != "progress"}}
    job.at.keys(options, accepted)
    return options


def run_least_squares(job: Job, **overrides):
    """``[method] name = "least_squares"``: equation-error OLS or TLS."""
    from aerosid.estimation.equation_error import as_estimation_result
    from aerosid.estimation.regression import least_squares_data
    from aerosid.estimation.regressors import stack_maneuvers
    from aerosid.estimation.results import Status

    if job.stage is None:
        _check_unused_tables(job)
    table, w = regression_table(job, "least_squares")
    terms, constant = regression_terms(table, w)
    options = _options(job, _LS_OPTIONS, overrides)
    keywords = dict(options)
    if "variant" in keywords:
        keywords["method"] = job.at.string(keywords.pop("variant"), "variant",
                                           choices=("ols", "tls"))
    data = regression_data(job, table, w)
    output = table["output"]
    fit = least_squares_data(data, output, terms, constant=constant, **keywords)
    source, _ = stack_maneuvers(data)
    return as_estimation_result(
        "least_squares", fit, fit, data, source, output=output, status=Status.CONVERGED,
        message="closed-form least-squares solution", iterations=1,
        cost_history=[fit.fit_error], options={"variant": fit.method, **options})


def run_stepwise(job: Job, **overrides):
    """``[method] name = "stepwise"``: automatic stepwise regression."""
    from aerosid.estimation.equation_error import as_estimation_result
    from aerosid.estimation.regressors import stack_maneuvers
    from aerosid.estimation.results import Status
    from aerosid.estimation.stepwise import StepwiseOptions, stepwise_data

    if job.stage is None:
        _check_unused_tables(job)
    table, w = regression_table(job, "stepwise")
    pool = _pool(table, w)
    accepted = ("default_model", "colored", *StepwiseOptions.__dataclass_fields__)
    options = _options(job, accepted, overrides)
    data = regression_data(job, table, w)
    output = table["output"]
    res = stepwise_data(data, output, pool, **options)
    source, _ = stack_maneuvers(data)
    limit = res.stop_reason.startswith("time limit")
    if res.fit is None:
        status = Status.STALLED
    else:
        status = Status.MAX_ITERATIONS if limit else Status.CONVERGED
    history = [s.fit_error for s in res.steps if s.action in ("start", "enter", "remove",
                                                                "default")]
    return as_estimation_result(
        "stepwise", res.fit, res, data, source, output=output, status=status,
        message=res.message, iterations=len(res.steps) - 1, cost_history=history,
        options={"pool_size": len(pool), **options})
