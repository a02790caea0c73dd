"""Run a :class:`~aerosid.io.case.Case`: read its data, build its model, call its method.

:data:`METHODS` maps each case-file ``[method] name`` to the function that runs
it, ``function(case) -> result``; each lives next to its estimator and turns
the case tables into keyword arguments, so the estimator's own front-door
validation reports unknown or bad options.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections.abc import Mapping

import numpy as np

from aerosid.errors import CaseFileError
from aerosid.io.case import Case, load_model, read_case_data

__all__ = ["METHODS", "case_keywords", "run_case"]

# method name -> "module:function" taking a Case and returning a result object
METHODS: dict[str, str] = {
    "output_error": "aerosid.estimation.runner:run_output_error",
    "least_squares": "aerosid.estimation.case_methods:run_least_squares",
    "stepwise": "aerosid.estimation.case_methods:run_stepwise",
    "filter_error": "aerosid.estimation.filter_error:run_filter_error",
    "ekf": "aerosid.estimation.recursive:run_ekf",
    "ukf": "aerosid.estimation.recursive:run_ukf",
    "rls": "aerosid.estimation.recursive:run_rls",
    "compatibility": "aerosid.estimation.compatibility:run_compatibility",
}


def run_case(case: Case, **overrides):
    """Run ``case`` with its method; ``overrides`` (e.g. ``progress=False``) go to the estimator."""
    target = METHODS.get(case.method)
    if target is None:
        raise CaseFileError(f"{case.path}: unknown method {case.method!r}; "
                            f"available: {sorted(METHODS)}")
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)(case, **overrides)


def _parameter_settings(case: Case):
    """Start values, fixed names and bounds from the [parameters] table."""
    values, fixed, bounds = {}, [], {}
    for name, spec in case.parameters.items():
        if isinstance(spec, int | float) and not isinstance(spec, bool):
            values[name] = float(spec)
            continue
        if not isinstance(spec, Mapping):
            raise CaseFileError(f"{case.path}: [parameters] {name} must be a number or a table "
                                "{value, free, lower, upper}")
        unknown = set(spec) - {"value", "free", "lower", "upper"}
        if unknown:
            raise CaseFileError(f"{case.path}: [parameters] {name} has unknown keys "
                                f"{sorted(unknown)}")
        if "value" in spec:
            values[name] = float(spec["value"])
        if not spec.get("free", True):
            fixed.append(name)
        if "lower" in spec or "upper" in spec:
            bounds[name] = (spec.get("lower", -math.inf), spec.get("upper", math.inf))
    return values, fixed, bounds


def _initial_state(case: Case, model, data):
    """x0 and x0_free from the [initial_state] table."""
    table = dict(case.initial_state)
    unknown = set(table) - {"values", "free", "from_maneuver"}
    if unknown:
        raise CaseFileError(f"{case.path}: [initial_state] has unknown keys {sorted(unknown)}")
    x0 = table.get("values", "measured")
    if "from_maneuver" in table:
        k = int(table["from_maneuver"]) - 1
        if not 0 <= k < len(data):
            raise CaseFileError(f"{case.path}: [initial_state] from_maneuver = {k + 1} but the "
                                f"case has {len(data)} data files")
        from aerosid.estimation.problem import initial_state_values

        outs = tuple(case.outputs.get(o, o) for o in model.outputs)
        x0 = [initial_state_values(x0, model, data[k], outs, 0).tolist()] * len(data)
    return x0, table.get("free", False)


def case_keywords(case: Case, model, data) -> dict:
    """Keyword arguments shared by the time-domain estimators, from the case tables."""
    values, fixed, bounds = _parameter_settings(case)
    x0, x0_free = _initial_state(case, model, data)
    biases = dict(case.biases)
    unknown = set(biases) - {"per_maneuver", "outputs"}
    if unknown:
        raise CaseFileError(f"{case.path}: [biases] has unknown keys {sorted(unknown)}")
    options = dict(case.method_options)
    if "stabilization" in options:
        options["stabilization"] = np.asarray(options["stabilization"], dtype=float)
    return dict(inputs=case.inputs, outputs=case.outputs, parameters=values, fixed=fixed,
                bounds=bounds, x0=x0, x0_free=x0_free,
                per_maneuver=biases.get("per_maneuver", ()),
                output_bias=biases.get("outputs", ()), **options)


def _check_keywords(case: Case, function, keywords: dict) -> None:
    accepted = set(inspect.signature(function).parameters)
    unknown = sorted(set(keywords) - accepted)
    if unknown:
        raise CaseFileError(f"{case.path}: [method] {case.method} does not accept "
                            f"{unknown}; accepted options: {sorted(accepted - {'model', 'data'})}")


def run_output_error(case: Case, **overrides):
    """Run a case whose method is ``output_error``."""
    from aerosid.estimation.output_error import output_error

    model = load_model(case.model, base_dir=case.path.parent, options=case.model_options)
    data = read_case_data(case.data)
    keywords = {**case_keywords(case, model, data), **overrides}
    _check_keywords(case, output_error, keywords)
    return output_error(model, data, **keywords)
