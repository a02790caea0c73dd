"""Adapter of ``[method] name = "compatibility"``: the data compatibility check.

The model is ``"aerosid.models.kinematics:flight_path_reconstruction"`` or a
user's kinematic model (a ``model.py`` factory whose signals carry the standard
names; then ``[method] estimate = [...]`` names its free instrument errors);
``[model] inputs``/``outputs`` and ``[method] channels`` map the standard names
(ax, q, V, alpha, ...) to data channels; ``[parameters]`` gives fixed values of
instrument errors; ``[initial_state] values`` ("smoothed" by default) and
``free`` (default true). The other method options are those of
:func:`~aerosid.estimation.compatibility.compatibility_check`.
"""

from __future__ import annotations

from aerosid.cases._check import Where, check_signature_options
from aerosid.cases.job import Job

__all__ = ["check", "run_compatibility"]

# compatibility_check keywords a case sets through other tables
_FROM_TABLES = ("data", "model", "parameters", "x0_free", "longitudinal", "lateral_inputs",
                "altitude", "wind", "positions", "g")


def check(job: Job, **overrides):
    """Run the check of ``job``; returns ``(CompatibilityResult, channel map)``."""
    from aerosid.estimation.compatibility import compatibility_check

    model = job.model
    options = dict(job.method.options)
    if model.metadata.get("kind") != "flight_path_reconstruction" and "estimate" not in options:
        raise Where(job.case.path, "model").error(
            "source", "[method] compatibility needs the library kinematic model source = "
                      "\"aerosid.models.kinematics:flight_path_reconstruction\", or a user's "
                      "kinematic model (standard signal names) with [method] estimate = [...] "
                      "naming its instrument errors")
    check_signature_options(job.at, "", compatibility_check, options, skip=_FROM_TABLES)
    channels = {**dict(job.inputs), **dict(job.outputs)}
    if "channels" in options:
        channels.update(job.at.string_table(options.pop("channels"), "channels"))
    values = {p.name: 0.0 if p.value is None else p.value for p in job.parameters}
    spec = job.initial_state
    if spec.from_maneuver is not None:
        raise Where(job.case.path, "initial_state").error(
            "from_maneuver", "does not apply to method 'compatibility'")
    x0 = spec.values
    if isinstance(x0, tuple):
        if len(x0) != model.n_states:
            raise Where(job.case.path, "initial_state").error(
                "values", f"{len(x0)} values, the model has {model.n_states} states "
                          f"({', '.join(model.states)})")
        x0 = dict(zip(model.states, x0, strict=True))
    if x0 is None:
        x0 = options.pop("x0", "smoothed")
    else:
        options.pop("x0", None)
    result = compatibility_check(
        list(job.data), model=model, channels=channels, parameters=values, x0=x0,
        x0_free=True if spec.free is None else (
            spec.free if isinstance(spec.free, bool) else list(spec.free)),
        **{**options, **overrides})
    return result, channels


def run_compatibility(job: Job, **overrides):
    """The estimation result of the check (R², fit and the verdict in its ``extras``)."""
    result, _ = check(job, **overrides)
    return result.estimation
