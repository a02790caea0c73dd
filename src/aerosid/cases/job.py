"""What a method adapter receives: one run (or stage) of a case, ready to estimate.

A :class:`Job` holds the parsed case, the method table of this run, the model
and the maneuvers after the data pipeline, and the parameter, initial-state and
bias settings that apply (a stage may change them). :func:`estimator_keywords`
turns them into the keyword arguments shared by the time-domain estimators
(``output_error``, ``filter_error``, ``ekf``, ``ukf``); :func:`call_estimator`
checks the method options against the estimator's signature and calls it.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from aerosid.cases._check import Where, check_signature_options
from aerosid.cases.registry import method_entry
from aerosid.cases.schema import (
    BiasSpec,
    Case,
    InitialStateSpec,
    MethodSpec,
    ParameterSpec,
    multistart_options,
)
from aerosid.data import FlightData
from aerosid.errors import AerosidError, CaseFileError

__all__ = ["PEER_CONVENTIONS", "PROBLEM_SETTINGS", "Job", "call_estimator", "estimator_keywords",
           "run_adapter"]

#: the estimator keywords that define an output-error problem (for its sensitivities)
PROBLEM_SETTINGS = ("inputs", "outputs", "fixed", "bounds", "x0", "x0_free", "per_maneuver",
                    "output_bias", "input_delay", "output_delay", "integrator", "stabilization")

# estimator keywords that come from other tables than [method]
_FROM_TABLES = {"inputs": "[model] inputs", "outputs": "[model] outputs",
                "parameters": "[parameters]", "fixed": "[parameters] <name>.free",
                "bounds": "[parameters] <name>.lower/upper", "x0": "[initial_state] values",
                "x0_free": "[initial_state] free", "per_maneuver": "[biases] per_maneuver",
                "output_bias": "[biases] outputs"}
# method options that act on the estimate (call_estimator), not estimator keywords
_AFTER_ESTIMATE = ("prefilter_bounds", "multistart")


@dataclass(frozen=True)
class Job:
    """One estimation of a case: method, model, data and settings.

    Attributes
    ----------
    case : Case
        The parsed case file.
    method : MethodSpec
        The method and its options for this run.
    model : Model or None
        The model (None for methods that need none).
    data : tuple of FlightData
        The identification maneuvers after the data pipeline.
    parameters, initial_state, biases
        The settings of this run (the case's, or a stage's).
    where : Where
        The table errors of this run are reported in (``[method]`` or ``[stage k]``).
    labels : tuple of str
        Labels of the maneuvers in ``data``.
    validation : tuple of (label, FlightData)
        The validation maneuvers after the data pipeline.
    stage : int or None
        Index of the stage this job runs (None: the case's single method).
    """

    case: Case
    method: MethodSpec
    model: Any
    data: tuple[FlightData, ...]
    parameters: tuple[ParameterSpec, ...] = ()
    initial_state: InitialStateSpec = InitialStateSpec()
    biases: BiasSpec = BiasSpec()
    inputs: Mapping[str, str] = field(default_factory=dict)
    outputs: Mapping[str, str] = field(default_factory=dict)
    where: Where | None = None
    labels: tuple[str, ...] = ()
    validation: tuple[tuple[str, FlightData], ...] = ()
    stage: int | None = None

    @property
    def at(self) -> Where:
        """Where errors of this job's method options are reported."""
        return self.where or Where(self.case.path, "method")


def parameter_settings(parameters) -> tuple[dict, list, dict]:
    """Start values, fixed names and bounds from parameter specs."""
    values, fixed, bounds = {}, [], {}
    for p in parameters:
        if p.value is not None:
            values[p.name] = p.value
        if not p.free:
            fixed.append(p.name)
        if p.bounded:
            bounds[p.name] = (-math.inf if p.lower is None else p.lower,
                              math.inf if p.upper is None else p.upper)
    return values, fixed, bounds


def initial_state(job: Job):
    """``x0`` and ``x0_free`` of a time-domain estimator from the initial-state settings."""
    spec = job.initial_state
    x0 = "measured" if spec.values is None else spec.values
    if isinstance(x0, tuple):
        x0 = list(x0)
    if spec.from_maneuver is not None:
        k = spec.from_maneuver - 1
        if k >= len(job.data):
            raise Where(job.case.path, "initial_state").error(
                "from_maneuver", f"{k + 1} but the case has {len(job.data)} data files")
        from aerosid.estimation.problem import initial_state_values

        outs = tuple(job.outputs.get(o, o) for o in job.model.outputs)
        x0 = [initial_state_values(x0, job.model, job.data[k], outs, 0).tolist()] * len(job.data)
    return x0, False if spec.free is None else (
        spec.free if isinstance(spec.free, bool) else list(spec.free))


def _delays(job: Job, options: dict, values: dict, bounds: dict) -> None:
    """Move ``delay_<name>`` start values of [parameters] into input_delay/output_delay."""
    for key in ("input_delay", "output_delay"):
        if key not in options:
            continue
        table = dict(job.at.mapping(options[key], key))
        for name in table:
            delay = f"delay_{name}"
            table[name] = job.at.number(table[name], f"{key}.{name}")
            if delay in values:
                table[name] = values.pop(delay)
            if delay in bounds:
                raise Where(job.case.path, "parameters").error(
                    delay, "bounds of time delays are not supported")
        options[key] = table


def estimator_keywords(job: Job) -> dict:
    """Keyword arguments of the time-domain estimators, from the job's tables.

    A ``delay_<name>`` entry of ``[parameters]`` sets the start value (and, with
    ``free = false``, fixes) the delay that ``input_delay``/``output_delay`` declares.
    """
    values, fixed, bounds = parameter_settings(job.parameters)
    x0, x0_free = initial_state(job)
    options = dict(job.method.options)
    for key, table in _FROM_TABLES.items():
        if key in options:
            raise job.at.error(key, f"is set in {table}, not in the method table")
    _delays(job, options, values, bounds)
    for key in _AFTER_ESTIMATE:               # run by call_estimator after the estimate
        options.pop(key, None)
    if "stabilization" in options:
        import numpy as np

        options["stabilization"] = np.asarray(options["stabilization"], dtype=float)
    return dict(inputs=dict(job.inputs), outputs=dict(job.outputs), parameters=values,
                fixed=fixed, bounds=bounds, x0=x0, x0_free=x0_free,
                per_maneuver=job.biases.per_maneuver, output_bias=job.biases.outputs,
                **options)


#: estimator options implied by ``[method] conventions = "<peer>"`` (explicit options win):
#: FVSysID's stabilised output error and time delays, SIDPAC's RK2 integrator
PEER_CONVENTIONS: dict[str, dict[str, str]] = {
    "aerosid": {},
    "fvsysid": {"stabilization_convention": "fvsysid", "delay_convention": "fvsysid"},
    "sidpac": {"integrator": "rk2"},
}


def call_estimator(job: Job, function: Callable, keywords: Mapping[str, Any],
                   overrides: Mapping[str, Any]):
    """Check the method options against ``function``'s signature, then call it.

    ``conventions = "fvsysid" | "sidpac" | "aerosid"`` in the method table sets the
    peer's conventions (:data:`PEER_CONVENTIONS`) as defaults of the options that
    ``function`` takes; options given explicitly keep their values.
    ``multistart = { n, ... }`` repeats the estimate from scattered starts
    (:func:`_multistart`) and ``prefilter_bounds`` scales the bounds, in this order.
    """
    options = dict(job.method.options)
    peer = options.pop("conventions", None)
    prefilter = options.pop("prefilter_bounds", None)
    starts = options.pop("multistart", None)
    check_signature_options(job.at, "", function, options, skip=("model", "data"))
    keywords = {k: v for k, v in keywords.items() if k not in ("conventions", *_AFTER_ESTIMATE)}
    if peer is not None:
        peer = job.at.string(peer, "conventions", choices=tuple(PEER_CONVENTIONS))
        accepted = inspect.signature(function).parameters
        for name, value in PEER_CONVENTIONS[peer].items():
            if name in accepted:
                keywords.setdefault(name, value)
    if starts is not None:
        starts = multistart_options(starts, job.at)      # checked before the estimate
    keywords = {**keywords, **overrides}
    result = function(job.model, list(job.data), **keywords)
    if starts is not None:
        result = _multistart(job, function, keywords, result, starts)
    return result if prefilter is None else _prefilter_bounds(job, result, prefilter)


def _multistart(job: Job, function: Callable, keywords: Mapping[str, Any], result, table):
    """``multistart = { n, spread, seed, ... }``: ``result`` with the outcome of n more
    estimates from scattered start values of the free model parameters
    (:func:`aerosid.estimation.multistart.multistart`, airship study 6.5.3) in
    ``extras['multistart']``; the bounds it compares with are the estimator's own."""
    from aerosid.estimation.multistart import multistart

    keywords = dict(keywords)
    nominal = keywords.pop("parameters", None)
    outcome = multistart(function, job.model, list(job.data), parameters=nominal,
                         nominal_result=result, **table, **keywords)
    record = {**outcome.to_dict(), "spread": table["spread"], "seed": table["seed"]}
    return dataclasses.replace(result, extras={**result.extras, "multistart": record})


def _prefilter_bounds(job: Job, result, table):
    """``prefilter_bounds = { cutoff_hz = f_c }``: the result with its Cramér–Rao std scaled
    by 1/(2 f_c Δt) (:func:`aerosid.validation.transforms.prefilter_bounds`), Δt the
    maneuvers' sample interval."""
    import numpy as np

    from aerosid.validation.transforms import prefilter_bounds

    table = dict(job.at.mapping(table, "prefilter_bounds"))
    job.at.keys({f"prefilter_bounds.{k}": v for k, v in table.items()},
                ["prefilter_bounds.cutoff_hz"])
    if "cutoff_hz" not in table:
        raise job.at.error("prefilter_bounds", "needs cutoff_hz = <prefilter cut-off in Hz>")
    cutoff = job.at.number(table["cutoff_hz"], "prefilter_bounds.cutoff_hz", positive=True)
    steps = {round(float(np.median(np.diff(d.time))), 12) for d in job.data}
    if len(steps) != 1:
        raise job.at.error("prefilter_bounds", f"the maneuvers have different sample "
                                               f"intervals {sorted(steps)} s")
    return prefilter_bounds(result, cutoff_hz=cutoff, dt=steps.pop())


def run_adapter(job: Job, overrides):
    """Run the job's method adapter; a TypeError/ValueError from a bad option value
    (deep in an estimator) becomes a :class:`CaseFileError` naming the case."""
    try:
        return method_entry(job.method.name).function()(job, **overrides)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, AerosidError):
            raise
        raise CaseFileError(f"{job.at.path}: [{job.at.table}] {job.method.name}: an option "
                            f"value is not usable ({type(exc).__name__}: {exc})") from None
