"""Running a case: read its data, build its model, call its method, predict validation sets.

:func:`run_case` is the one runner behind ``aerosid run``; it returns a
:class:`CaseRun` holding the method's result, the model, the data, the
predictions of the ``[validation]`` files and (for output error) the
coloured-residual Cramér–Rao bounds. :meth:`CaseRun.to_dict` is the record
written to result.json.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from aerosid.cases._check import Where
from aerosid.cases.data import read_case_data
from aerosid.cases.job import Job, estimator_keywords
from aerosid.cases.models import load_model
from aerosid.cases.registry import method_entry
from aerosid.cases.schema import Case

__all__ = ["CaseRun", "case_model", "prepare", "run_case"]

# output-error settings that define the estimation problem (for the coloured-residual bounds)
_PROBLEM_SETTINGS = ("inputs", "outputs", "fixed", "bounds", "x0", "x0_free", "per_maneuver",
                     "output_bias", "input_delay", "output_delay", "integrator", "stabilization")


@dataclass(frozen=True, eq=False)
class CaseRun:
    """The outcome of :func:`run_case`.

    Attributes
    ----------
    case : Case
    result : EstimationResult or RecursiveResult
        The method's result.
    model : Model or None
    data : tuple of FlightData
        The identification maneuvers as estimated on.
    validation : mapping
        File name -> :class:`~aerosid.estimation.results.EstimationResult` of the
        prediction of each ``[validation]`` file.
    colored_bounds : CorrectedBounds or None
        Coloured-residual bounds (output error, when asked for).
    notes : tuple of str
        Things the run could not do (for example the bounds), for the console.
    """

    case: Case
    result: Any
    model: Any = None
    data: tuple = ()
    validation: Mapping[str, Any] = field(default_factory=dict)
    colored_bounds: Any = None
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """The result.json record: the result's ``to_dict()`` plus case, validation, bounds."""
        record = self.result.to_dict()
        record["case"] = self.case.summary_dict()
        if self.validation:
            record["validation"] = {k: v.to_dict() for k, v in self.validation.items()}
        b = self.colored_bounds
        if b is not None:
            record["colored_bounds"] = {"names": list(b.names), "std": b.std.tolist(),
                                        "std_corrected": b.std_corrected.tolist(),
                                        "covariance": b.covariance.tolist()}
        return record

    def summary(self) -> str:
        """The case name and the result's table."""
        return f"case: {self.case.name}\n{self.result.summary()}"


def case_model(case: Case, *, allow_external_model: bool = False):
    """The model of ``case`` (None when it has no ``[model]`` table)."""
    if case.model is None:
        return None
    return load_model(case.model.source, base_dir=case.folder, options=case.model.options,
                      where=Where(case.path, "model"), allow_external=allow_external_model)


def prepare(case: Case, *, allow_external_model: bool = False) -> Job:
    """The :class:`~aerosid.cases.job.Job` of ``case``: model built, data read."""
    entry = method_entry(case.method.name)
    model = case_model(case, allow_external_model=allow_external_model) \
        if entry.needs_model else None
    data = read_case_data(case.data, where=Where(case.path, "data"))
    spec = case.model
    return Job(case=case, method=case.method, model=model, data=tuple(data),
               parameters=case.parameters, initial_state=case.initial_state,
               biases=case.biases, inputs=dict(spec.inputs) if spec else {},
               outputs=dict(spec.outputs) if spec else {})


def _validate(job: Job, result, model) -> dict:
    from aerosid.validation import predict

    files = job.case.validation
    data = read_case_data(files, where=Where(job.case.path, "validation"))
    return {f.path.name: predict(result, d, model=model, inputs=job.inputs or None,
                                 outputs=job.outputs or None)
            for f, d in zip(files, data, strict=True)}


def _colored_bounds(job: Job, result):
    from aerosid.errors import AerosidError
    from aerosid.validation.bounds import corrected_bounds

    settings = {k: v for k, v in estimator_keywords(job).items() if k in _PROBLEM_SETTINGS}
    try:
        return corrected_bounds(result, job.model, list(job.data), **settings), ()
    except AerosidError as exc:  # an unusual setting: the run stands, the column is left out
        return None, (f"coloured-residual bounds not computed: {exc}",)


def run_case(case: Case, *, allow_external_model: bool = False, colored_bounds: bool = True,
             **overrides) -> CaseRun:
    """Run ``case`` with its method.

    Parameters
    ----------
    case : Case
        From :func:`~aerosid.cases.schema.load_case`.
    allow_external_model : bool, default False
        Allow a ``model.py`` outside the case folder (absolute path or ``..``).
    colored_bounds : bool, default True
        Compute the coloured-residual Cramér–Rao bounds of an output-error run.
    **overrides
        Keyword arguments for the estimator (e.g. ``progress=False``).
    """
    job = prepare(case, allow_external_model=allow_external_model)
    result = method_entry(case.method.name).function()(job, **overrides)
    model = job.model
    validation = {}
    if case.validation:
        if model is None:
            model = case_model(case, allow_external_model=allow_external_model)
        validation = _validate(job, result, model)
    bounds, notes = None, ()
    if colored_bounds and case.method.name == "output_error":
        bounds, notes = _colored_bounds(job, result)
    return CaseRun(case=case, result=result, model=model, data=job.data,
                   validation=validation, colored_bounds=bounds, notes=notes)
