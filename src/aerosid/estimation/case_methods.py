"""Case-file runners of the equation-error methods (``least_squares``, ``stepwise``).

These are the :data:`aerosid.estimation.runner.METHODS` entries for equation error.
They need no ``[model]`` table; what to regress is in ``[regression]`` and how
in ``[method]``::

    [data]                       # as for output error; several files are concatenated
    files = ["totter_f1_017_data.mat"]
    preset = "sidpac-standard"

    [regression]
    output = "Cn"                              # dependent channel
    terms = ["beta", "phat", "rhat", "da", "dr"]   # least_squares: the model terms
    constant = true                            # least_squares: append 'const' (default)
    # stepwise: the candidate pool instead of terms
    # pool = { families = ["beta", "rates"], variables = { p = "phat", r = "rhat" },
    #          extra = ["da", "dr"] }
    channels = { x1 = "x_1" }                  # optional: variable name -> data channel

    [method]
    name = "least_squares"                     # or "stepwise"
    variant = "ols"                            # least_squares: "ols" | "tls"; colored,
                                               # confidence, exact, error_scale
    # stepwise: default_model, colored and the StepwiseOptions fields (f_in, f_out,
    # partial_correlation_limit, min_correlation, r2_improvement, adjusted_r2, pse,
    # exclusion_limit, max_terms, time_limit)

Term names use the regressor grammar of :mod:`aerosid.estimation.regressors`
(``alpha^2*de``, ``(alpha-0.1)+``). The result is an :class:`EquationErrorResult`,
an :class:`~aerosid.estimation.results.EstimationResult` (so ``aerosid run``, its
``--json`` view and the report treat it like output error) with

* ``cost`` = the fit error ``s`` (standard error of the equation-error fit, in the
  unit of the output; ``to_dict()['cost_name'] == 'fit_error'``), ``R = [[s²]]``;
* ``iterations`` = 1 for least squares, the number of selection steps for stepwise;
* ``std`` the conventional standard errors; the coloured-residual ones are in
  ``to_dict()['parameters'][name]['std_colored']``;
* ``to_dict()['steps']`` the stepwise selection steps (empty for least squares) and
  ``to_dict()['equation_error']`` the complete regression result.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerosid.errors import CaseFileError
from aerosid.estimation.regression import RegressionResult
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status
from aerosid.estimation.stepwise import StepwiseOptions, StepwiseResult
from aerosid.io.case import Case, read_case_data
from aerosid.models.parameters import Parameter

__all__ = ["EquationErrorResult", "run_least_squares", "run_stepwise"]

_REGRESSION_KEYS = {"least_squares": {"output", "terms", "constant", "channels"},
                    "stepwise": {"output", "pool", "channels"}}
_POOL_KEYS = {"families", "variables", "extra"}
_LS_OPTIONS = {"variant", "colored", "confidence", "exact", "error_scale"}


@dataclass(frozen=True, eq=False)
class EquationErrorResult(EstimationResult):
    """An :class:`EstimationResult` view of an equation-error fit, keeping the fit itself.

    Attributes
    ----------
    regression : RegressionResult or StepwiseResult or None
        The result of :func:`~aerosid.estimation.regression.least_squares` /
        :func:`~aerosid.estimation.stepwise.stepwise` (None after ``from_dict``).
    """

    regression: Any = None

    def to_dict(self) -> dict:
        """As :meth:`EstimationResult.to_dict`, plus ``cost_name``, ``steps``,
        coloured-residual std per parameter and the full regression result."""
        out = super().to_dict()
        out["cost_name"] = "fit_error"
        reg = self.regression
        fit = reg.fit if isinstance(reg, StepwiseResult) else reg
        if fit is not None:
            for k, name in enumerate(fit.names):
                out["parameters"][name].update(
                    std_colored=_finite(fit.std_colored[k]), t=_finite(fit.t_values[k]),
                    f_partial=_finite(fit.f_partial[k]), ci_lower=_finite(fit.ci_lower[k]),
                    ci_upper=_finite(fit.ci_upper[k]))
            out.update(r2=fit.r2, r2_adjusted=fit.r2_adjusted, pse=fit.pse,
                       fit_error=fit.fit_error, f_total=_finite(fit.f_total))
        if isinstance(reg, StepwiseResult):
            d = reg.to_dict(include_series=False)
            out["steps"] = d["steps"]
            out.update({k: d[k] for k in ("selected", "stop_reason", "used_default_model",
                                          "excluded", "pool")})
            out["equation_error"] = d
        else:
            out["steps"] = []
            out["equation_error"] = None if reg is None else reg.to_dict(include_series=False)
        return _json_ready(out)

    def summary(self) -> str:
        """The regression's own table (stepwise: selection steps first)."""
        if self.regression is None:
            return super().summary()
        return self.regression.summary()


def _json_ready(obj):
    """``obj`` with NaN/inf floats replaced by None (strict JSON), recursively."""
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    return obj


def _finite(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


# ---------------------------------------------------------------------------- case tables
def _regression_table(case: Case) -> dict:
    table = case.raw.get("regression")
    if not isinstance(table, dict):
        raise CaseFileError(f"{case.path}: method {case.method!r} needs a [regression] table "
                            "with output = \"CHANNEL\" and "
                            + ("terms = [...]" if case.method == "least_squares" else
                               "pool = { families = [...], variables = {...}, extra = [...] }"))
    unknown = sorted(set(table) - _REGRESSION_KEYS[case.method])
    if unknown:
        raise CaseFileError(f"{case.path}: [regression] has unknown keys {unknown} for method "
                            f"{case.method!r}; allowed: {sorted(_REGRESSION_KEYS[case.method])}")
    if not isinstance(table.get("output"), str):
        raise CaseFileError(f"{case.path}: [regression] needs output = \"CHANNEL\" (the "
                            "dependent variable, e.g. \"Cn\")")
    return table


def _check_unused_tables(case: Case) -> None:
    for key in ("parameters", "initial_state", "biases", "validation"):
        if case.raw.get(key):
            raise CaseFileError(f"{case.path}: [{key}] does not apply to method "
                                f"{case.method!r} (equation error has no model simulation)")


def _string_list(value, case: Case, where: str) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise CaseFileError(f"{case.path}: {where} must be a list of strings")
    return list(value)


def _case_data(case: Case, table: dict):
    """The case's maneuvers, with the [regression] channel aliases added."""
    data = read_case_data(case.data)
    aliases = table.get("channels", {})
    if not isinstance(aliases, dict) or not all(isinstance(v, str) for v in aliases.values()):
        raise CaseFileError(f"{case.path}: [regression] channels must be a table "
                            "name = \"data channel\"")
    out = []
    for spec, d in zip(case.data, data, strict=True):
        missing = sorted(c for c in aliases.values() if c not in d)
        if missing:
            raise CaseFileError(f"{case.path}: [regression] channels: {spec.path.name} has no "
                                f"channel(s) {missing}; channels: {', '.join(d.names)}")
        units = {a: d.channel(c).unit for a, c in aliases.items()}
        out.append(d.with_channels({a: d[c] for a, c in aliases.items()}, units=units)
                   if aliases else d)
    return out


def _pool(case: Case, table: dict):
    from aerosid.estimation.regressors import family_pool

    spec = table.get("pool")
    if not isinstance(spec, dict):
        raise CaseFileError(f"{case.path}: [regression] pool must be a table "
                            "{ families = [...], variables = {...}, extra = [...] }")
    unknown = sorted(set(spec) - _POOL_KEYS)
    if unknown:
        raise CaseFileError(f"{case.path}: [regression] pool has unknown keys {unknown}; "
                            f"allowed: {sorted(_POOL_KEYS)}")
    families = _string_list(spec.get("families", []), case, "[regression] pool.families")
    extra = _string_list(spec.get("extra", []), case, "[regression] pool.extra")
    variables = spec.get("variables", {})
    if not isinstance(variables, dict):
        raise CaseFileError(f"{case.path}: [regression] pool.variables must be a table")
    if not families and not extra:
        raise CaseFileError(f"{case.path}: [regression] pool holds no terms (give families "
                            "and/or extra)")
    return family_pool(families, variables=variables, extra=extra)


def _options(case: Case, accepted: set[str], overrides: Mapping[str, Any]) -> dict:
    options = {**case.method_options, **{k: v for k, v in overrides.items() if k != "progress"}}
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise CaseFileError(f"{case.path}: [method] {case.method} does not accept {unknown}; "
                            f"accepted options: {sorted(accepted)}")
    return options


# ---------------------------------------------------------------------------- result
def _maneuvers(data, fit: RegressionResult, source, terms) -> tuple[ManeuverFit, ...]:
    from aerosid.estimation.regressors import RegressorPool

    regs = (RegressorPool.from_names(terms).matrix(source) if terms
            else np.empty((fit.n_samples, 0)))
    bounds = np.cumsum([0, *fit.segments])
    z = fit.fitted + fit.residuals
    return tuple(
        ManeuverFit(d.time, z[a:b, None], fit.fitted[a:b, None], regs[a:b],
                    str(d.metadata.get("source", "")))
        for d, a, b in zip(data, bounds[:-1], bounds[1:], strict=True))


def _as_result(method: str, fit: RegressionResult | None, inner, data, source, *, output,
               status, message, iterations, cost_history, options) -> EquationErrorResult:
    if fit is None:                       # stepwise found nothing and had no default model
        from aerosid.estimation.regressors import stack_maneuvers

        src, _ = stack_maneuvers(data)
        z = np.asarray(src[output], dtype=float)
        s = float(np.std(z, ddof=1))
        fits = tuple(ManeuverFit(d.time, d[output][:, None], np.full((d.n_samples, 1), z.mean()),
                                 np.empty((d.n_samples, 0)), str(d.metadata.get("source", "")))
                     for d in data)
        return EquationErrorResult(
            method=method, model=f"{output} = const (equation error)", parameters=(),
            covariance=np.empty((0, 0)), R=np.array([[s * s]]), cost=s,
            cost_history=np.array(cost_history), parameter_history=np.empty((1, 0)),
            iterations=iterations, status=status, message=message, outputs=(output,),
            inputs=(), maneuvers=fits, options=options, regression=inner)
    terms = [n for n in fit.names if n != "const"]
    params = tuple(Parameter(n, float(v)) for n, v in zip(fit.names, fit.estimates, strict=True))
    return EquationErrorResult(
        method=method, model=f"{output} = {' + '.join(fit.names)} (equation error)",
        parameters=params, covariance=fit.covariance, R=np.array([[fit.fit_error ** 2]]),
        cost=fit.fit_error, cost_history=np.array(cost_history),
        parameter_history=fit.estimates[None, :], iterations=iterations, status=status,
        message=message, outputs=(output,), inputs=tuple(terms),
        maneuvers=_maneuvers(data, fit, source, terms), options=options, regression=inner)


# ---------------------------------------------------------------------------- runners
def run_least_squares(case: Case, **overrides) -> EquationErrorResult:
    """Run a case whose method is ``least_squares`` (equation-error OLS or TLS)."""
    from aerosid.estimation.regression import least_squares_data
    from aerosid.estimation.regressors import stack_maneuvers

    _check_unused_tables(case)
    table = _regression_table(case)
    terms = _string_list(table.get("terms"), case, "[regression] terms")
    constant = table.get("constant", True)
    if not isinstance(constant, bool):
        raise CaseFileError(f"{case.path}: [regression] constant must be true or false")
    options = _options(case, _LS_OPTIONS, overrides)
    keywords = dict(options)
    if "variant" in keywords:
        keywords["method"] = keywords.pop("variant")
    data = _case_data(case, table)
    fit = least_squares_data(data, table["output"], terms, constant=constant, **keywords)
    source, _ = stack_maneuvers(data)
    return _as_result("least_squares", fit, fit, data, source, output=table["output"],
                      status=Status.CONVERGED, message="closed-form least-squares solution",
                      iterations=1, cost_history=[fit.fit_error],
                      options={"variant": fit.method, **options})


def run_stepwise(case: Case, **overrides) -> EquationErrorResult:
    """Run a case whose method is ``stepwise`` (automatic stepwise regression)."""
    from aerosid.estimation.regressors import stack_maneuvers
    from aerosid.estimation.stepwise import stepwise_data

    _check_unused_tables(case)
    table = _regression_table(case)
    pool = _pool(case, table)
    accepted = ({"default_model", "colored"} | set(StepwiseOptions.__dataclass_fields__))
    options = _options(case, accepted, overrides)
    data = _case_data(case, table)
    res = stepwise_data(data, table["output"], pool, **options)
    source, _ = stack_maneuvers(data)
    limit = res.stop_reason.startswith("time limit")
    if res.fit is None:
        status = Status.STALLED
    else:
        status = Status.MAX_ITERATIONS if limit else Status.CONVERGED
    history = [s.fit_error for s in res.steps if s.action in ("start", "enter", "remove",
                                                                "default")]
    return _as_result("stepwise", res.fit, res, data, source, output=table["output"],
                      status=status, message=res.message, iterations=len(res.steps) - 1,
                      cost_history=history, options={"pool_size": len(pool), **options})
