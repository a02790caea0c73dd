"""Equation-error fits as :class:`~aerosid.estimation.results.EstimationResult` objects.

:func:`as_estimation_result` wraps a least-squares or stepwise fit
(:func:`~aerosid.estimation.regression.least_squares_data`,
:func:`~aerosid.estimation.stepwise.stepwise_data`) as an
:class:`EquationErrorResult`, so ``aerosid run``, its ``--json`` view and the
report treat it like output error. The case-file adapters of the methods
``least_squares`` and ``stepwise`` are in :mod:`aerosid.cases.methods.equation_error`.
The result has

* ``cost`` = the fit error ``s`` (standard error of the equation-error fit, in the
  unit of the output; ``to_dict()['cost_name'] == 'fit_error'``), ``R = [[s²]]``;
* ``iterations`` = 1 for least squares, the number of selection steps for stepwise;
* ``std`` the conventional standard errors; the coloured-residual ones are in
  ``to_dict()['parameters'][name]['std_colored']``;
* ``to_dict()['steps']`` the stepwise selection steps (empty for least squares) and
  ``to_dict()['equation_error']`` the complete regression result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from aerosid.estimation.regression import RegressionResult
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status, jsonable
from aerosid.estimation.stepwise import StepwiseResult
from aerosid.models.parameters import Parameter

__all__ = ["EquationErrorResult", "as_estimation_result"]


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
        return jsonable(out)

    def summary(self) -> str:
        """The regression's own table (stepwise: selection steps first)."""
        if self.regression is None:
            return super().summary()
        return self.regression.summary()


def _finite(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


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


def as_estimation_result(method: str, fit: RegressionResult | None, inner, data, source, *,
                         output: str, status: Status, message: str, iterations: int,
                         cost_history, options) -> EquationErrorResult:
    """The :class:`EquationErrorResult` of an equation-error fit.

    Parameters
    ----------
    method : str
        ``"least_squares"`` or ``"stepwise"``.
    fit : RegressionResult or None
        The final least-squares fit (None: stepwise found no model and has no default).
    inner : RegressionResult or StepwiseResult
        Kept as ``regression`` of the result.
    data : list of FlightData
        The maneuvers of the fit (for the per-maneuver time histories).
    source : mapping
        The stacked channels of ``data`` (:func:`~aerosid.estimation.regressors.stack_maneuvers`).
    output : str
        Dependent channel.
    status, message, iterations, cost_history, options
        As in :class:`~aerosid.estimation.results.EstimationResult`.
    """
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
