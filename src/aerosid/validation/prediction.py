"""Validation on data not used for the estimation: prediction, cross-validation, split records.

* :func:`predict` — the identified model predicts other maneuvers with its
  derivatives frozen; only the initial states and the bias parameters are
  re-estimated (by :func:`aerosid.output_error` with everything else fixed),
  so that a different trim condition does not count against the model. This is
  the cross-validation of the airship study (sec. 6.4.1): "the main stability
  and control derivatives were held at the estimated values, whereas the bias
  parameters were freely adjustable".
* :func:`split_record` — estimate on the first part of one record and predict
  the rest with everything frozen (airship study sec. 6.4.2): the model is
  simulated over the whole record from the identified initial state and judged
  on the samples after the split.
* :func:`metrics_table` / :func:`format_metrics_table` — fit metrics per output
  side by side for identification and validation data (the UAV study's fit %
  tables).

Bias parameters of a :class:`~aerosid.models.LinearModel` are found from its
state- and output-bias vectors (:func:`bias_parameters`); for other models name
them with ``biases=``. Output biases estimated with ``output_bias=`` are
re-estimated as well.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from aerosid.data import FlightData, check_uniform_time
from aerosid.errors import EstimationError
from aerosid.validation.metrics import METRIC_NAMES, result_metrics

__all__ = [
    "REESTIMABLE",
    "SplitValidation",
    "bias_parameters",
    "format_metrics_table",
    "metrics_table",
    "predict",
    "split_record",
]

#: what :func:`predict` may re-estimate
REESTIMABLE = ("x0", "biases")


def bias_parameters(model) -> tuple[str, ...]:
    """Names of the parameters in the state/output bias vectors of a LinearModel (else ``()``)."""
    spec = getattr(model, "spec", None)
    if not isinstance(spec, Mapping):
        return ()
    names: set[str] = set()
    for key in ("state_bias", "output_bias"):
        for e in spec.get(key) or ():
            names |= set(e.names)
    return tuple(n for n in model.parameter_names if n in names)


def _as_list(data) -> list[FlightData]:
    items = [data] if isinstance(data, FlightData) else list(data)
    if not items or not all(isinstance(d, FlightData) for d in items):
        raise EstimationError("data must be a FlightData or a non-empty list of FlightData")
    return items


def _base(name: str) -> str:
    return name.split("@m")[0]


def _identified_values(result, model) -> dict[str, float]:
    """Model-parameter values of ``result``; per-maneuver estimates are averaged."""
    vals: dict[str, list[float]] = {}
    for p in result.parameters:
        if p.role == "system":
            vals.setdefault(_base(p.name), []).append(p.value)
    return {n: float(np.mean(vals[n])) for n in model.parameter_names if n in vals}


def _output_biases(result) -> dict[str, float]:
    vals: dict[str, list[float]] = {}
    for p in result.parameters:
        if p.role == "output_bias":
            vals.setdefault(_base(p.name)[len("bias_"):], []).append(p.value)
    return {o: float(np.mean(v)) for o, v in vals.items()}


def _fixed_outputs(result, model, t, u, z, system, x0, integrator: str) -> np.ndarray:
    """Outputs (N, n_outputs) of one maneuver with every parameter fixed (no output bias).

    Where the estimate of ``result`` compiled the moments pass of the small free sets on
    one record of this length (:func:`_estimated_by_small_moments`), from that pass with no
    free entry (:meth:`~aerosid.models.simulate.Simulator.output_moments_batch`), so that
    the prediction compiles (or loads) no plain simulation of its own: the tail-sitter's
    validation flight, 2183 samples, one kernel compiled instead of two (the plain
    simulation: 2.8 s CPU), for about 40 ms more a maneuver once compiled, the same outputs
    to rounding. Otherwise by the plain simulation
    (:func:`~aerosid.models.simulate.simulate_outputs`), which compiles faster than a
    moments pass and runs faster.
    """
    from aerosid.models.simulate import Layout, get_simulator, simulate_outputs

    if not _estimated_by_small_moments(result, t.size):
        return simulate_outputs(model, t, u, parameters=system, x0=x0, integrator=integrator)
    check_uniform_time(t, f"{model.name}: predict")
    layout = Layout(model.parameter_names, model.states, model.outputs)
    sim = get_simulator(model, layout, integrator=integrator)
    full = np.concatenate([[system[n] for n in layout.parameters], x0,
                           np.zeros(model.n_outputs)])
    y, _, _ = sim.output_moments_batch(np.zeros(0), np.zeros((1, 0), np.int32), full[None],
                                       t[None], u[None], z[None], ())
    return y[0]


def _estimated_by_small_moments(result, n: int) -> bool:
    """True when the estimate of ``result`` ran the moments pass of the small free sets
    (:data:`~aerosid.models.simulate.FREE_BUCKET` free entries at most) on one record of
    ``n`` samples: Gauss–Newton-family output error with exact sensitivities and a diagonal
    R (each of its iterations is that pass), one identification maneuver of this length."""
    from aerosid.models.simulate import FREE_BUCKET

    options = result.options
    return (result.method == "output_error" and options.get("optimizer") != "nelder-mead"
            and options.get("sensitivities") == "exact" and options.get("noise") == "diagonal"
            and len(result.free_names) <= FREE_BUCKET
            and sum(m.time.size == n for m in result.maneuvers) == 1)


def _fixed_prediction(result, model, items, system, x0, inputs, outputs, integrator,
                      out_bias):
    """Simulate every maneuver with all parameters fixed; an EstimationResult of 0 free params."""
    from aerosid.estimation.problem import _channel_map, _columns, initial_state_values
    from aerosid.estimation.results import EstimationResult, ManeuverFit, Status
    from aerosid.models.parameters import Parameter
    in_ch = _channel_map(model.inputs, inputs, "inputs")
    out_ch = _channel_map(model.outputs, outputs, "outputs")
    fits, params = [], [Parameter(n, v, False) for n, v in system.items()]
    bias = np.array([out_bias.get(o, 0.0) for o in model.outputs])
    for k, d in enumerate(items):
        xk = initial_state_values(x0, model, d, out_ch, k)
        u = _columns(d, in_ch, "inputs", k)
        z = _columns(d, out_ch, "outputs", k)
        y = _fixed_outputs(result, model, d.time, u, z, system, xk, integrator)
        fits.append(ManeuverFit(d.time, z, y + bias, u,
                                str(d.metadata.get("source", f"maneuver {k + 1}"))))
        sfx = f"@m{k + 1}" if len(items) > 1 else ""
        params += [Parameter(f"x0_{s}{sfx}", float(v), False, role="initial_state",
                             maneuver=k) for s, v in zip(model.states, xk, strict=True)]
    E = np.concatenate([f.residuals for f in fits])
    R = np.diag(np.mean(E**2, axis=0))
    return EstimationResult(
        method="prediction", model=model.name, parameters=tuple(params),
        covariance=np.zeros((0, 0)), R=R, cost=float(np.linalg.det(R)),
        cost_history=np.array([np.linalg.det(R)]), parameter_history=np.zeros((1, 0)),
        iterations=0, status=Status.CONVERGED, message="simulation with all parameters fixed",
        outputs=tuple(model.outputs), inputs=tuple(model.inputs), maneuvers=tuple(fits),
        options={"reestimated": [], "identified_model": result.model,
                 "integrator": integrator})


def predict(result, data, *, model, reestimate: Sequence[str] = REESTIMABLE,
            biases: Sequence[str] | None = None, inputs=None, outputs=None, x0="measured",
            integrator: str | None = None, max_iter: int = 50):
    """Predict maneuvers with the derivatives of ``result`` frozen.

    Parameters
    ----------
    result : EstimationResult
        The identification.
    data : FlightData or list of FlightData
        Validation maneuvers (each gets its own initial state and biases).
    model : Model
        The model that was identified (``result`` holds only its name).
    reestimate : sequence of {'x0', 'biases'}
        What is estimated again on the new data; ``()`` simulates with
        everything fixed (initial state from ``x0``, output biases of ``result``).
    biases : sequence of str, optional
        Model parameters treated as biases (default :func:`bias_parameters`).
    inputs, outputs : mapping, optional
        Model name -> data channel maps, as for :func:`aerosid.output_error`.
    x0 : 'measured', array, dict or list of those
        Initial states (start values when re-estimated).
    integrator : {'rk4', 'exact'}, optional
        Default: the one used for ``result``.
    max_iter : int
        Iteration limit of the re-estimation.

    Returns
    -------
    EstimationResult
        With ``method == 'prediction'``; ``options['reestimated']`` lists the
        re-estimated parameters, whose values and bounds it holds; ``fit`` and
        :func:`~aerosid.validation.result_metrics` give the prediction quality.

    Examples
    --------
    >>> # r = output_error(short_period(), elv1); predict(r, elv2, model=short_period())
    """
    from aerosid.estimation.output_error import output_error

    reest = tuple(reestimate)
    bad = sorted(set(reest) - set(REESTIMABLE))
    if bad:
        raise EstimationError(f"predict: reestimate names {bad}; choose from {REESTIMABLE}")
    unknown_out = sorted(set(result.outputs) - set(model.outputs))
    if unknown_out:
        raise EstimationError(f"predict: result outputs {unknown_out} are not outputs of model "
                              f"{model.name!r}; pass the model that was identified")
    items = _as_list(data)
    integrator = integrator or result.options.get("integrator", "rk4")
    system = dict(model.parameters)
    system.update(_identified_values(result, model))
    bias_names = tuple(bias_parameters(model) if biases is None else biases)
    unknown = sorted(set(bias_names) - set(model.parameter_names))
    if unknown:
        raise EstimationError(f"predict: biases {unknown} are not parameters of model "
                              f"{model.name!r} ({list(model.parameter_names)})")
    out_bias = _output_biases(result)
    free_bias = bias_names if "biases" in reest else ()
    free_out_bias = tuple(out_bias) if "biases" in reest else ()
    if "x0" not in reest and not free_bias and not free_out_bias:
        return _fixed_prediction(result, model, items, system, x0, inputs, outputs, integrator,
                                 out_bias)
    fixed = [n for n in model.parameter_names if n not in free_bias]
    r = output_error(
        model, items, inputs=inputs, outputs=outputs, parameters=system, fixed=fixed, x0=x0,
        x0_free="x0" in reest, per_maneuver=free_bias if len(items) > 1 else (),
        output_bias=free_out_bias, integrator=integrator, max_iter=max_iter, progress=False)
    options = dict(r.options, reestimated=list(r.free_names), identified_model=result.model)
    return replace(r, method="prediction", options=options)


@dataclass(frozen=True, eq=False)
class SplitValidation:
    """Identification on the first part of a record and prediction of the rest.

    Attributes
    ----------
    identification : EstimationResult
        Estimate from the samples with ``t <= split_time``.
    prediction : EstimationResult
        The frozen model over the samples with ``t >= split_time`` (simulated over
        the whole record from the identified initial state).
    split_time : float
        [s]
    """

    identification: object
    prediction: object
    split_time: float

    def metrics(self) -> dict:
        """:func:`metrics_table` of identification vs prediction."""
        return metrics_table({"identification": self.identification,
                              "prediction": self.prediction})


def split_record(model, data: FlightData, *, split_time: float | None = None,
                 **estimation) -> SplitValidation:
    """Estimate on the first part of ``data`` and predict the rest (airship study 6.4.2).

    Parameters
    ----------
    model : Model
    data : FlightData
        One maneuver.
    split_time : float, optional
        Time [s] where the record is split (default: its middle).
    **estimation
        Keyword arguments of :func:`aerosid.output_error` for the identification
        (``x0`` must not be a per-maneuver list).

    Returns
    -------
    SplitValidation
    """
    from aerosid.estimation.output_error import output_error

    if not isinstance(data, FlightData):
        raise EstimationError("split_record: data must be one FlightData (one maneuver)")
    t = data.time
    split = 0.5 * (t[0] + t[-1]) if split_time is None else float(split_time)
    if not (math.isfinite(split) and t[1] < split < t[-2]):
        raise EstimationError(f"split_record: split_time must lie inside the record "
                              f"({t[1]:.3f} … {t[-2]:.3f} s), got {split_time!r}")
    first = data.slice(None, split)
    ident = output_error(model, first, **estimation)
    x0 = [ident.values[f"x0_{s}"] for s in model.states]
    whole = _fixed_prediction(ident, model, [data], {**dict(model.parameters),
                                                     **_identified_values(ident, model)},
                              x0, estimation.get("inputs"), estimation.get("outputs"),
                              estimation.get("integrator", "rk4"), _output_biases(ident))
    fit = whole.maneuvers[0]
    keep = fit.time >= split
    part = replace(fit, time=fit.time[keep], measured=fit.measured[keep],
                   simulated=fit.simulated[keep], inputs=fit.inputs[keep])
    E = part.residuals
    R = np.diag(np.mean(E**2, axis=0))
    pred = replace(whole, maneuvers=(part,), R=R, cost=float(np.linalg.det(R)),
                   cost_history=np.array([np.linalg.det(R)]),
                   options=dict(whole.options, split_time=split))
    return SplitValidation(ident, pred, split)


def metrics_table(results: Mapping[str, object]) -> dict[str, dict[str, dict[str, float]]]:
    """Metrics per output for several results side by side.

    Parameters
    ----------
    results : mapping label -> EstimationResult
        E.g. ``{'identification': r, 'validation': p}``; all must have the same outputs.

    Returns
    -------
    dict
        ``table[output][label] = {'tic', 'fit_percent', 'r_squared', 'rms', 'bias'}``.
    """
    if not results:
        raise EstimationError("metrics_table: give at least one result")
    outs = None
    table: dict[str, dict[str, dict[str, float]]] = {}
    for label, r in results.items():
        if outs is None:
            outs = tuple(r.outputs)
        elif tuple(r.outputs) != outs:
            raise EstimationError(f"metrics_table: result {label!r} has outputs "
                                  f"{list(r.outputs)}, expected {list(outs)}")
        for o, m in result_metrics(r).items():
            table.setdefault(o, {})[label] = m
    return table


_HEAD = {"tic": "TIC", "fit_percent": "fit %", "r_squared": "R²", "rms": "RMS", "bias": "bias"}


def format_metrics_table(table, metrics: Sequence[str] = ("fit_percent", "tic", "r_squared"),
                         ) -> str:
    """A Markdown table of :func:`metrics_table`: one row per output, metric × label columns."""
    bad = sorted(set(metrics) - set(METRIC_NAMES))
    if bad:
        raise EstimationError(f"format_metrics_table: unknown metrics {bad}; "
                              f"choose from {METRIC_NAMES}")
    labels = list(next(iter(table.values())))
    head = ["output"] + [f"{_HEAD[m]} {lab}" for m in metrics for lab in labels]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for o, per in table.items():
        cells = [o]
        for m in metrics:
            for lab in labels:
                v = per[lab][m]
                cells.append(f"{v:.1f}" if m == "fit_percent" else f"{v:.3f}"
                             if m in ("tic", "r_squared") else f"{v:.3g}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
