"""Stages of a case: methods run in order, each on the current parameter values.

Each ``[[stage]]`` estimates its ``free`` parameters (default: the ``[parameters]``
free flags) with every other parameter fixed at its current value, on the
model or on a sub-model (``pseudo_inputs``: measured signals in place of
states; ``outputs``: the outputs fitted), with its own method and options.
Its estimates — by equal names, or through ``assign`` (model parameter = name
in the stage's result, for a regression's terms) — become the current values
of the next stage. :func:`run_stages` returns the finished stages and, when one
fails, the message naming it, so that what finished can still be written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from aerosid.cases._check import Where
from aerosid.cases.job import PROBLEM_SETTINGS, Job, estimator_keywords, run_adapter
from aerosid.cases.schema import Case, MethodSpec, ParameterSpec
from aerosid.errors import AerosidError

__all__ = ["StageResult", "delay_names", "run_stages", "stage_job"]


@dataclass(frozen=True, eq=False)
class StageResult:
    """One finished stage: its name, method, free parameters and result.

    ``covariance`` is the joint covariance of the estimates so far and ``bounds`` the
    stage's coloured-residual bounds (:class:`~aerosid.validation.bounds.CorrectedBounds`)
    that it was propagated from (None for stages other than output error, or when the run
    was told to propagate the Cramér–Rao ones).
    """

    name: str
    method: str
    free: tuple[str, ...]
    result: Any
    assigned: Mapping[str, float] = field(default_factory=dict)
    covariance: Any = None
    bounds: Any = None

    @property
    def propagated_std(self) -> dict[str, float]:
        """Std of this stage's estimates (coloured-residual bounds unless the run was told
        otherwise) with the held values' uncertainty propagated
        (:mod:`aerosid.validation.staged`; empty for stages other than output error)."""
        if self.covariance is None:
            return {}
        std = self.covariance.std()
        return {n: std[n] for n in self.free if n in std}

    def to_dict(self) -> dict:
        return {"name": self.name, "method": self.method, "free": list(self.free),
                "assigned": dict(self.assigned), "propagated_std": self.propagated_std,
                "result": self.result.to_dict()}


def delay_names(case: Case) -> set[str]:
    """``delay_<name>`` of every input/output delay the case's methods declare."""
    methods = [s.method for s in case.stages] or [case.method]
    names = set()
    for m in methods:
        for key in ("input_delay", "output_delay"):
            if isinstance(m.options.get(key), Mapping):
                names |= {f"delay_{n}" for n in m.options[key]}
    return names


def _stage_model(job: Job, stage, where: Where):
    """The stage's (sub-)model, input/output maps and x0 values."""
    from aerosid.models.transform import select_outputs, substitute_states

    model, inputs, outputs = job.model, dict(job.inputs), dict(job.outputs)
    x0 = job.initial_state
    if model is None or not (stage.pseudo_inputs or stage.outputs):
        return model, inputs, outputs, x0
    try:
        if stage.pseudo_inputs:
            model = substitute_states(model, list(stage.pseudo_inputs))
            inputs.update(stage.pseudo_inputs)
            kept = model.states
            if isinstance(x0.values, tuple):
                full = job.model.states
                x0 = replace(x0, values=tuple(v for s, v in zip(full, x0.values, strict=True)
                                              if s in kept))
            elif isinstance(x0.values, Mapping):
                x0 = replace(x0, values={s: v for s, v in x0.values.items() if s in kept})
            if isinstance(x0.free, tuple):
                x0 = replace(x0, free=tuple(s for s in x0.free if s in kept))
        if stage.outputs:
            model = select_outputs(model, stage.outputs)
            outputs = {o: c for o, c in outputs.items() if o in model.outputs}
    except AerosidError as exc:
        raise where.error("pseudo_inputs" if stage.pseudo_inputs else "outputs",
                          str(exc)) from None
    return model, inputs, outputs, x0


def stage_job(job: Job, k: int, current: Mapping[str, float]) -> Job:
    """The :class:`Job` of stage ``k`` (0-based) at the parameter values ``current``."""
    case = job.case
    stage = case.stages[k]
    specs = {p.name: p for p in case.parameters}
    names = list(dict.fromkeys([*job.model.parameter_names, *specs])) if job.model \
        else list(specs)
    free = set(stage.free) if stage.free is not None else {
        n for n in names if specs.get(n, ParameterSpec(n)).free}
    parameters = tuple(
        ParameterSpec(n, current.get(n, specs[n].value if n in specs else None), n in free,
                      specs[n].lower if n in specs else None,
                      specs[n].upper if n in specs else None) for n in names)
    options = dict(stage.method.options)
    where = Where(case.path, f"stage {k + 1}")
    model, inputs, outputs, x0 = _stage_model(job, stage, where)
    if stage.weights:
        if options.get("optimizer") != "nelder-mead":
            raise where.error("weights", "apply to options.optimizer = \"nelder-mead\"")
        options["weights"] = [float(stage.weights.get(o, 0.0)) for o in model.outputs]
    tables = {"regression": stage.regression} if stage.regression is not None else {}
    return replace(job, case=replace(case, tables=tables), model=model,
                   method=MethodSpec(stage.method.name, options), parameters=parameters,
                   inputs=inputs, outputs=outputs, initial_state=x0, where=where, stage=k)


def _assigned(stage, result, known) -> dict[str, float]:
    """Model parameter values a stage's result gives (by ``assign`` or by equal names)."""
    values = result.values if hasattr(result, "values") else {}
    if stage.assign:
        missing = sorted(v for v in stage.assign.values() if v not in values)
        if missing:
            raise AerosidError(f"assign names {missing} that the stage's result does not have "
                               f"(its parameters: {', '.join(values)})")
        return {m: float(values[r]) for m, r in stage.assign.items()}
    free = set(getattr(result, "free_names", values))
    return {n: float(v) for n, v in values.items() if n in known and n in free}


def _propagated(sjob: Job, result, covariance, colored: bool):
    """(joint covariance, coloured-residual bounds) after an output-error stage
    (:mod:`aerosid.validation.staged`): the covariance propagated from the stage's
    coloured-residual bounds (``colored``; both from the same passes at the estimate,
    :func:`~aerosid.validation.staged.staged_bounds`) or from its Cramér–Rao ones (bounds
    None)."""
    from aerosid.validation.staged import held_sensitivity, staged_bounds

    if sjob.method.name != "output_error" or sjob.model is None:
        return covariance, None
    free = tuple(result.free_names)
    held = [n for n in covariance.names if n not in free and n in sjob.model.parameter_names]
    keywords = estimator_keywords(sjob)
    values = keywords.pop("parameters")
    settings = {k: v for k, v in keywords.items() if k in PROBLEM_SETTINGS}
    data = list(sjob.data)
    if not colored:
        S = held_sensitivity(result, sjob.model, data, held, values=values, **settings)
        return covariance.update(free, result.covariance, held, S), None
    S, bounds = staged_bounds(result, sjob.model, data, held, values=values, **settings)
    return covariance.update(free, bounds.covariance, held, S), bounds


def run_stages(job: Job, overrides, *,
               colored: bool = True) -> tuple[Any, tuple[StageResult, ...], str]:
    """Run the case's stages in order from its start values (``stage_passes`` times).

    After each output-error stage the joint covariance of the estimates so far
    is propagated with the sensitivity of the stage's estimates to the values it
    held (:class:`aerosid.validation.staged.StagedCovariance`, in
    :attr:`StageResult.covariance`), from each stage's coloured-residual bounds
    (``colored``) or its Cramér–Rao ones.

    Returns
    -------
    result
        The last finished stage's result (None when the first stage failed).
    stages : tuple of StageResult
        The finished stages.
    failed : str
        The message naming the stage that failed ("" when all finished).
    """
    from aerosid.validation.staged import StagedCovariance

    case = job.case
    current = {p.name: p.value for p in case.parameters if p.value is not None}
    known = {*(job.model.parameter_names if job.model is not None else ()), *delay_names(case)}
    done: list[StageResult] = []
    covariance = StagedCovariance()
    passes = case.stage_passes
    for p in range(passes):
        for k, stage in enumerate(case.stages):
            label = stage.name if passes == 1 else f"{stage.name} (pass {p + 1})"
            try:
                sjob = stage_job(job, k, current)
                result = run_adapter(sjob, overrides)
                assigned = _assigned(stage, result, known)
                bounds = None
                if hasattr(result, "covariance") and hasattr(result, "R"):
                    covariance, bounds = _propagated(sjob, result, covariance, colored)
            except AerosidError as exc:
                text = str(exc).removeprefix(f"{case.path}: ")
                message = f"{case.path}: [[stage]] {k + 1} ({label!r}, {stage.method.name}) " \
                          f"failed: {text}"
                return (done[-1].result if done else None), tuple(done), message
            current.update(assigned)
            free = tuple(result.free_names) if hasattr(result, "free_names") else ()
            done.append(StageResult(label, stage.method.name, free, result, assigned,
                                    covariance if covariance.names else None, bounds))
    return done[-1].result, tuple(done), ""
