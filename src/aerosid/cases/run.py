"""Running a case: read and prepare its data, build its model, run its method or stages.

:func:`run_case` is the one runner behind ``aerosid run``. It

1. builds the model (:mod:`.models`), reads the identification and validation
   maneuvers and applies the data pipeline to both (:mod:`.pipeline`), and
   checks every parameter, input, output and channel name of the case against
   the model and the data — all before any estimation;
2. runs the ``[method]``, or the ``[[stage]]`` tables in order: each stage
   estimates its ``free`` parameters with all others fixed at the current
   values, and its estimates carry forward to the next stage;
3. predicts every validation maneuver with the final model (re-estimating what
   ``[validation] reestimate`` names, by default x0 and biases) and, for output
   error, computes the coloured-residual bounds.

It returns a :class:`CaseRun`; :meth:`CaseRun.to_dict` is the result.json record
(the final result, one record per stage, the final parameter table with the
stage that estimated each parameter, the fit % / TIC of every data set, the
reference comparison). When a stage or the validation fails after an earlier
stage finished, :class:`StageFailed` carries the finished part (``partial``) so
that it can still be written.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from aerosid.cases._check import Where, did_you_mean
from aerosid.cases.data import read_maneuvers
from aerosid.cases.job import (
    PROBLEM_SETTINGS,
    Job,
    estimator_keywords,
    initial_state,
    run_adapter,
)
from aerosid.cases.models import check_source, load_model
from aerosid.cases.pipeline import apply_pipeline
from aerosid.cases.registry import method_entry
from aerosid.cases.schema import Case
from aerosid.cases.stages import StageResult, delay_names, run_stages, stage_job
from aerosid.errors import AerosidError, TimeVectorError

__all__ = ["CaseRun", "StageFailed", "StageResult", "case_model", "prepare", "run_case"]

# output-error settings that define the estimation problem (for the coloured-residual bounds)
_IDENTIFICATION = "identification"


@dataclass(frozen=True, eq=False)
class CaseRun:
    """The outcome of :func:`run_case`.

    Attributes
    ----------
    case : Case
    result : EstimationResult or RecursiveResult or None
        The result of the method (of the last stage); None when no stage finished.
    model : Model or None
    data : tuple of FlightData
        The identification maneuvers as estimated on (after the pipeline).
    labels : tuple of str
        Their labels.
    stages : tuple of StageResult
        The finished stages (empty for a single ``[method]``).
    validation : mapping
        Label -> :class:`~aerosid.estimation.results.EstimationResult` of the
        prediction of each validation maneuver.
    stage_validation : tuple of mapping
        Label -> prediction of each validation maneuver by each stage's model of the
        last pass (staged cases whose stages fit different outputs), for the fit table.
    colored_bounds : CorrectedBounds or None
        Coloured-residual bounds (output error, when asked for).
    notes : tuple of str
        Things the run could not do (for example the bounds), for the console.
    failed : str
        Why the run stopped early ("" when it finished).
    """

    case: Case
    result: Any
    model: Any = None
    data: tuple = ()
    labels: tuple[str, ...] = ()
    stages: tuple[StageResult, ...] = ()
    validation: Mapping[str, Any] = field(default_factory=dict)
    stage_validation: tuple[Mapping[str, Any], ...] = ()
    colored_bounds: Any = None
    notes: tuple[str, ...] = ()
    failed: str = ""

    # ------------------------------------------------------------------ tables
    def estimates(self) -> dict[str, dict]:
        """Final parameter table: name -> {value, std, free, stage} (stage that estimated it)."""
        out: dict[str, dict] = {}
        for st in self.stages:
            std = st.result.std if hasattr(st.result, "std") else {}
            for name, value in st.assigned.items():
                out[name] = {"value": value, "std": _finite(std.get(name)), "stage": st.name}
        if not self.stages and hasattr(self.result, "parameters"):
            std = self.result.std
            for p in self.result.parameters:
                if p.role == "system":
                    out[p.name] = {"value": p.value, "std": _finite(std.get(p.name)),
                                   "stage": "" if p.free else "fixed"}
        return out

    def fit_table(self) -> dict[str, dict[str, dict[str, float]]]:
        """Fit % and TIC per data set and output: ``table[set][output] = {fit_percent, tic}``.

        With stages that fit different outputs, each output's row comes from the last
        stage that fitted it (its sub-model at its estimate; the UAV study's Table 3).
        """
        from aerosid.estimation.results import EstimationResult
        from aerosid.validation.metrics import result_metrics

        sets = {_IDENTIFICATION: [self.result], **{k: [v] for k, v in self.validation.items()}}
        if _fit_different_outputs(self.case, self.stages):
            sets = {_IDENTIFICATION: [s.result for s in self.stages]}
            for per in self.stage_validation:
                for label, r in per.items():
                    sets.setdefault(label, []).append(r)
        table = {}
        for label, results in sets.items():
            for r in results:
                if isinstance(r, EstimationResult) and r.maneuvers:
                    table.setdefault(label, {}).update(
                        {o: {"fit_percent": m["fit_percent"], "tic": m["tic"]}
                         for o, m in result_metrics(r).items()})
        return table

    def reference_table(self) -> dict[str, dict]:
        """name -> {estimate, reference, abs_error, rel_error} for every ``[reference]`` entry."""
        final = {n: e["value"] for n, e in self.estimates().items()}
        if self.result is not None and hasattr(self.result, "values"):
            final = {**self.result.values, **final}
        out = {}
        for name, ref in self.case.reference.items():
            est = final.get(name)
            err = None if est is None else est - ref
            out[name] = {"estimate": est, "reference": ref, "abs_error": err,
                         "rel_error": None if err is None or ref == 0 else err / abs(ref)}
        return out

    def to_dict(self) -> dict:
        """The result.json record: the final result's ``to_dict()`` plus case, stages,
        estimates, validation, fit table, reference comparison and bounds."""
        record = self.result.to_dict() if self.result is not None else {}
        record["case"] = self.case.summary_dict()
        record["data_labels"] = list(self.labels)
        if self.stages:
            record["stages"] = [s.to_dict() for s in self.stages]
            record["estimates"] = self.estimates()
        if self.validation:
            record["validation"] = {k: v.to_dict() for k, v in self.validation.items()}
        fits = self.fit_table()
        if fits:
            record["fit_table"] = fits
        if self.case.reference:
            record["reference"] = dict(self.case.reference)
            record["reference_comparison"] = self.reference_table()
        if self.colored_bounds is not None:   # with the whiteness verdict per output
            record["colored_bounds"] = self.colored_bounds.to_dict()
        if self.failed:
            record["failed"] = self.failed
        from aerosid.estimation.results import jsonable

        return jsonable(record)           # strict JSON: non-finite values as null

    def summary(self, *, angles: str = "rad", system: str = "si") -> str:
        """The case name, each stage's table, the fit table and the reference comparison.

        ``angles="deg"`` shows angles, rates and derivatives per angle in degrees,
        ``system="us"`` lengths, masses and forces in ft, slug, lbf (where the
        result's table supports it); the coloured-residual std stand next
        to the Cramér–Rao std (with the whiteness verdict) when the bounds were computed.
        """
        lines = [f"case: {self.case.name}"]
        for k, st in enumerate(self.stages):
            lines += ["", f"stage {k + 1}: {st.name} ({st.method})",
                      _table(st.result, angles=angles, system=system), *_multistart(st.result)]
        if not self.stages and self.result is not None:
            lines.append(_table(self.result, angles=angles, system=system,
                                corrected=self.colored_bounds))
            lines += _multistart(self.result)
        if self.stages:
            lines += ["", "final parameters (stage that estimated each):"]
            lines += [f"  {n:<16} {e['value']:>14.6g}  {_std(e['std'])}  {e['stage']}"
                      for n, e in self.estimates().items()]
        fits = self.fit_table()
        if len(fits) > 1 or self.validation:
            lines += ["", _fit_text(fits)]
        if self.case.reference:
            lines += ["", "reference comparison:",
                      f"  {'parameter':<16} {'estimate':>12} {'reference':>12} {'abs error':>12} "
                      f"{'rel error %':>12}"]
            for n, r in self.reference_table().items():
                rel = "" if r["rel_error"] is None else f"{100 * r['rel_error']:.2f}"
                est = "" if r["estimate"] is None else f"{r['estimate']:.6g}"
                err = "" if r["abs_error"] is None else f"{r['abs_error']:.4g}"
                lines.append(f"  {n:<16} {est:>12} {r['reference']:>12.6g} {err:>12} {rel:>12}")
        return "\n".join(lines)


def _multistart(result) -> list[str]:
    """The ``[method] multistart`` outcome of ``result`` (none when it was not asked for)."""
    ms = getattr(result, "extras", {}).get("multistart")
    if not ms:
        return []
    worst = max(ms["deviation_std"], key=ms["deviation_std"].get, default=None)
    verdict = "same optimum" if ms["same_optimum"] else "DIFFERENT optima"
    return ["", f"multi-start: {ms['n_runs']} runs (the estimate and {ms['n_runs'] - 1} from "
                f"starts scattered by {ms['spread']:g}, seed {ms['seed']}): "
                f"{ms['n_converged']} converged, {ms['n_reached']} at the best optimum: "
                f"{verdict}",
            f"  cost spread {ms['cost_spread']:.3g} (tolerance {ms['rtol_cost']:g}), largest "
            f"parameter deviation {ms['max_deviation_std']:.3g} std"
            + (f" ({worst})" if worst else "") + f" (tolerance {ms['tol_std']:g})"]


def _std(s) -> str:
    return f"± {s:<10.4g}" if s is not None else " " * 12


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def _fit_text(fits: Mapping) -> str:
    """One table: a row per output, fit % and TIC per data set (UAV study, tables 3 and 5)."""
    sets = list(fits)
    outputs = list(dict.fromkeys(o for per in fits.values() for o in per))
    heads = [f"fit % {s}" for s in sets] + [f"TIC {s}" for s in sets]
    widths = [max(len(h), 8) for h in heads]
    lines = ["fit on the identification and validation sets:",
             f"  {'output':<10}" + "".join(f"  {h:>{w}}" for h, w in zip(heads, widths,
                                                                       strict=True))]
    for o in outputs:
        cells = [f"{fits[s][o]['fit_percent']:.1f}" if o in fits[s] else "" for s in sets]
        cells += [f"{fits[s][o]['tic']:.3f}" if o in fits[s] else "" for s in sets]
        lines.append(f"  {o:<10}" + "".join(f"  {c:>{w}}" for c, w in zip(cells, widths,
                                                                         strict=True)))
    return "\n".join(lines)


class StageFailed(AerosidError):
    """A stage (or the validation) failed after earlier work finished.

    ``partial`` is the :class:`CaseRun` of what finished (its ``failed`` says what
    did not), so that it can still be written.
    """

    def __init__(self, message: str, partial: CaseRun):
        super().__init__(message)
        self.partial = partial


# ----------------------------------------------------------------------------- preparing
def _table(result, **options) -> str:
    """``result.summary(**options)`` with the options its summary takes (None ones dropped)."""
    accepted = inspect.signature(result.summary).parameters
    return result.summary(**{k: v for k, v in options.items()
                             if k in accepted and v is not None})


def case_model(case: Case, *, allow_external_model: bool = False):
    """The model of ``case`` (None when it has no ``[model]`` table)."""
    if case.model is None:
        return None
    return load_model(case.model.source, base_dir=case.folder, options=case.model.options,
                      where=Where(case.path, "model"), allow_external=allow_external_model)


def _needs_model(case: Case) -> bool:
    methods = [s.method.name for s in case.stages] or [case.method.name]
    return any(method_entry(m).needs_model for m in methods)


def _check_names(case: Case, model, data) -> None:
    """Every parameter, input, output and channel name of the case exists (did-you-mean)."""
    if model is None:
        return
    known = [*model.parameter_names, *sorted(delay_names(case))]
    checks = [("parameters", p.name) for p in case.parameters]
    checks += [("reference", n) for n in case.reference]
    for k, st in enumerate(case.stages):
        checks += [(f"stage {k + 1}", n) for n in (st.free or ())]
        checks += [(f"stage {k + 1}", n) for n in st.assign]
    for table, name in checks:
        if name not in known:
            raise Where(case.path, table).error(
                name, f"not a parameter of model {model.name}{did_you_mean(name, known)}")
    for k, st in enumerate(case.stages):
        w = Where(case.path, f"stage {k + 1}")
        for key, names, pool in (("weights", st.weights, model.outputs),
                                 ("outputs", st.outputs or (), model.outputs),
                                 ("pseudo_inputs", st.pseudo_inputs, model.states)):
            kind = "a state" if key == "pseudo_inputs" else "an output"
            for n in names:
                if n not in pool:
                    raise w.error(f"{key}.{n}", f"not {kind} of model {model.name}"
                                                f"{did_you_mean(n, pool)}")
        for state, channel in st.pseudo_inputs.items():
            for label, d in data:
                if channel not in d:
                    raise w.error(f"pseudo_inputs.{state}", f"{label} has no channel {channel!r}"
                                                            f"{did_you_mean(channel, d.names)}")
    spec = case.model
    w = Where(case.path, "model")
    for key, names in (("inputs", model.inputs), ("outputs", model.outputs)):
        for name in getattr(spec, key):
            if name not in names:
                raise w.error(f"{key}.{name}", f"not an {key[:-1]} of model {model.name}"
                                               f"{did_you_mean(name, names)}")
    entry = method_entry(case.method.name)
    if not entry.needs_model or entry.own_channels:
        return
    for label, d in data:
        for key, names in (("inputs", model.inputs), ("outputs", model.outputs)):
            for name in names:
                channel = getattr(spec, key).get(name, name)
                if channel not in d:
                    where = f"{key}.{name}" if name in getattr(spec, key) else key
                    raise w.error(where, f"model {key[:-1]} {name!r}: {label} has no channel "
                                         f"{channel!r}{did_you_mean(channel, d.names)}; map it "
                                         f"with {key} = {{ {name} = \"CHANNEL\" }}")


def prepare(case: Case, *, allow_external_model: bool = False) -> Job:
    """The :class:`~aerosid.cases.job.Job` of ``case``: model built, data read and
    prepared (identification and validation), names checked; nothing estimated.

    The model source is checked first (:func:`~aerosid.cases.models.check_source`), then
    the data are read, then the model is built: a source a case may not name and a missing
    or unreadable data file are reported before the numerical stack (JAX) loads."""
    needs_model = case.model is not None and (_needs_model(case) or bool(case.validation))
    if needs_model:
        check_source(case.model.source, base_dir=case.folder, where=Where(case.path, "model"),
                     allow_external=allow_external_model)
    maneuvers = apply_pipeline(read_maneuvers(case.data, where=Where(case.path, "data")),
                               case.pipeline, path=case.path, constants=case.constants)
    validation = ()
    if case.validation:
        validation = tuple(apply_pipeline(
            read_maneuvers(case.validation, where=Where(case.path, "validation")),
            case.pipeline, path=case.path, constants=case.constants))
    _check_time(case, [*maneuvers, *validation])
    model = case_model(case, allow_external_model=allow_external_model) if needs_model else None
    _check_names(case, model, [*maneuvers, *validation])
    spec = case.model
    return Job(case=case, method=case.method, model=model,
               data=tuple(d for _, d in maneuvers), labels=tuple(lab for lab, _ in maneuvers),
               parameters=case.parameters, initial_state=case.initial_state,
               biases=case.biases, inputs=dict(spec.inputs) if spec else {},
               outputs=dict(spec.outputs) if spec else {}, validation=validation)


def _check_time(case: Case, data) -> None:
    """Time-less data (a MAT table) only for methods that need no time vector."""
    methods = [s.method.name for s in case.stages] or [case.method.name]
    timed = [m for m in methods if method_entry(m).needs_time]
    untimed = [label for label, d in data if d.metadata.get("time_less")]
    if timed and untimed:
        raise TimeVectorError(f"{case.path}: method {timed[0]!r} needs a time vector, but "
                              f"{untimed[0]} has none (a time-less table); use a regression "
                              "method (least_squares, stepwise, coefficients, orthogonal) or "
                              "data with time")


# ----------------------------------------------------------------------------- running
def _naming_the_case(exc: AerosidError, prefix: str) -> AerosidError:
    """``exc`` with the case file and method in front of its message (same type)."""
    text = str(exc)
    if text.startswith(prefix.split(": ")[0]):
        return exc
    try:
        return type(exc)(prefix + text)
    except TypeError:  # an error class with another signature
        return AerosidError(prefix + text)



def _validate(job: Job, result, model) -> dict:
    """Predictions of the validation maneuvers, re-estimating what ``[validation]
    reestimate`` names; an [initial_state] table (state = value or channel) gives their
    start x0 (held or the start of its re-estimation) as it does for the identification
    maneuvers."""
    from aerosid.validation import predict

    x0 = initial_state(job)[0]
    given = isinstance(x0, Mapping) or (isinstance(x0, list) and x0 != []
                                        and not isinstance(x0[0], list))
    x0 = x0 if given else "measured"        # (per-maneuver lists belong to the fitted data)
    return {label: predict(result, d, model=model, reestimate=job.case.validation_reestimate,
                           inputs=job.inputs or None, outputs=job.outputs or None, x0=x0)
            for label, d in job.validation}


def _fit_different_outputs(case: Case, stages) -> bool:
    """True when the stages of the last pass fit different sets of outputs."""
    last = stages[-len(case.stages):] if stages else ()
    return len({tuple(s.result.outputs) for s in last if hasattr(s.result, "outputs")}) > 1


def _stage_validation(job: Job, stages, final: Mapping) -> tuple[dict, ...]:
    """Validation predictions by every model stage of the last pass, when the stages fit
    different outputs (else the final stage's prediction has every row); the last stage's
    is ``final``, the final model's prediction (the same model, result and data)."""
    if not _fit_different_outputs(job.case, stages):
        return ()
    out = []
    last = stages[-len(job.case.stages):]
    for k, st in enumerate(last):
        if not (method_entry(st.method).needs_model and hasattr(st.result, "outputs")):
            continue
        if k == len(last) - 1:
            out.append(final)
        else:
            sjob = stage_job(job, k, {})  # built only for the stages it predicts
            out.append(_validate(sjob, st.result, sjob.model))
    return tuple(out)


def _colored_bounds(job: Job, result):
    from aerosid.validation.bounds import corrected_bounds

    settings = {k: v for k, v in estimator_keywords(job).items() if k in PROBLEM_SETTINGS}
    try:
        return corrected_bounds(result, job.model, list(job.data), **settings), ()
    except AerosidError as exc:  # an unusual setting: the run stands, the column is left out
        return None, (f"coloured-residual bounds not computed: {exc}",)


def run_case(case: Case, *, allow_external_model: bool = False, colored_bounds: bool = True,
             **overrides) -> CaseRun:
    """Run ``case``: its ``[method]`` or its ``[[stage]]`` tables, then its validation.

    Parameters
    ----------
    case : Case
        From :func:`~aerosid.cases.schema.load_case`.
    allow_external_model : bool, default False
        Allow a ``model.py`` outside the case folder (absolute path or ``..``).
    colored_bounds : bool, default True
        Compute the coloured-residual Cramér–Rao bounds of an output-error result.
    **overrides
        Keyword arguments for every estimator call (e.g. ``progress=False``).

    Raises
    ------
    StageFailed
        A stage or the validation failed after an earlier stage finished; its
        ``partial`` holds what finished.
    """
    job = prepare(case, allow_external_model=allow_external_model)
    stages, failed = (), ""
    if case.stages:
        result, stages, failed = run_stages(job, overrides, colored=colored_bounds)
        if not stages:
            raise StageFailed(failed, CaseRun(case=case, result=None, model=job.model,
                                              data=job.data, labels=job.labels, failed=failed))
        final_job = stage_job(job, (len(stages) - 1) % len(case.stages), {})
        method = case.stages[(len(stages) - 1) % len(case.stages)].method.name
    else:
        try:
            result = run_adapter(job, overrides)
        except AerosidError as exc:
            raise _naming_the_case(exc, f"{case.path}: [method] {case.method.name}: ") from None
        final_job, method = job, case.method.name
    run = CaseRun(case=case, result=result, model=job.model, data=job.data, labels=job.labels,
                  stages=stages, failed=failed)
    if failed:
        raise StageFailed(failed, run)
    validation, notes, per_stage = {}, (), ()
    if job.validation:
        if not method_entry(method).needs_model:
            notes = (f"validation files not predicted: the final method {method!r} has no "
                     "model simulation",)
        else:
            try:
                validation = _validate(final_job, result, final_job.model)
                per_stage = _stage_validation(job, stages, validation) if case.stages \
                    else ()
            except AerosidError as exc:
                message = f"{case.path}: [validation] prediction failed: {exc}"
                raise StageFailed(message, replace(run, failed=message)) from None
    # a staged run's last stage computed them with its propagation (the same estimate,
    # model, data and settings, from the passes of its held-value sensitivities)
    bounds = stages[-1].bounds if stages else None
    if colored_bounds and method == "output_error" and bounds is None:
        bounds, more = _colored_bounds(final_job, result)
        notes = (*notes, *more)
    return replace(run, model=final_job.model, validation=validation, colored_bounds=bounds,
                   stage_validation=per_stage,
                   notes=notes)
