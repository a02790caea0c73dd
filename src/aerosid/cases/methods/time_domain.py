"""Adapters of the time-domain methods: output error, filter error, EKF, UKF, RLS.

``output_error``, ``filter_error``, ``ekf`` and ``ukf`` take the common tables
(``[model]`` inputs/outputs, ``[parameters]``, ``[initial_state]``, ``[biases]``)
plus their own keyword options from the method table (``filter_error``:
``process_noise = { V = 0.02, ... }``, ``form``, ``gain``, ``update_from``, ...).
``rls`` needs no model: ``output = "qdot"``, ``regressors = ["alpha", "q", "de"]``,
``constant = true``, ``forgetting = 0.99``, ``P0``, ``noise_variance``.
"""

from __future__ import annotations

import numpy as np

from aerosid.cases.job import Job, call_estimator, estimator_keywords

__all__ = ["run_ekf", "run_filter_error", "run_output_error", "run_rls", "run_ukf"]

_RLS_KEYS = ("output", "regressors", "constant", "forgetting", "P0", "noise_variance")


def run_output_error(job: Job, **overrides):
    """``[method] name = "output_error"``: :func:`aerosid.output_error`."""
    from aerosid.estimation.output_error import output_error

    return call_estimator(job, output_error, estimator_keywords(job), overrides)


def run_filter_error(job: Job, **overrides):
    """``[method] name = "filter_error"``: :func:`aerosid.filter_error`."""
    from aerosid.estimation.filter_error import filter_error

    return call_estimator(job, filter_error, estimator_keywords(job), overrides)


def _augmented(job: Job, function, overrides):
    keywords = estimator_keywords(job)
    if not keywords.get("x0_free"):
        keywords.pop("x0_free", None)
    if not keywords.get("per_maneuver"):
        keywords.pop("per_maneuver", None)
    return call_estimator(job, function, keywords, overrides)


def run_ekf(job: Job, **overrides):
    """``[method] name = "ekf"``: :func:`aerosid.ekf` (parameters as augmented states)."""
    from aerosid.estimation.recursive import ekf

    return _augmented(job, ekf, overrides)


def run_ukf(job: Job, **overrides):
    """``[method] name = "ukf"``: :func:`aerosid.ukf`."""
    from aerosid.estimation.recursive import ukf

    return _augmented(job, ukf, overrides)


def run_rls(job: Job, **overrides):
    """``[method] name = "rls"``: :func:`aerosid.rls` on channels of the data."""
    from aerosid.estimation.recursive import rls

    w = job.at
    opts = dict(job.method.options)
    w.keys(opts, _RLS_KEYS)
    for key in ("output", "regressors"):
        if key not in opts:
            raise w.error(key, "missing: rls needs output = \"CHANNEL\" and regressors = [...]")
    output = w.string(opts["output"], "output")
    names = list(w.strings(opts["regressors"], "regressors", allow_empty=False))
    constant = w.boolean(opts.get("constant", False), "constant")
    forgetting = w.number(opts.get("forgetting", 1.0), "forgetting", positive=True)
    X, z, t = [], [], []
    for d in job.data:
        missing = [c for c in [*names, output] if c not in d]
        if missing:
            raise w.error("regressors", f"channel(s) {missing} not in "
                                        f"{d.metadata.get('source', 'the data')}; channels: "
                                        f"{', '.join(d.names)}")
        cols = [d[c] for c in names]
        if constant:
            cols.append(np.ones(d.n_samples))
        X.append(np.column_stack(cols))
        z.append(d[output])
        t.append(d.time)
    if constant:
        names.append("constant")
    return rls(np.concatenate(X), np.concatenate(z), forgetting=forgetting,
               P0=opts.get("P0"), noise_variance=opts.get("noise_variance"), names=names,
               time=np.concatenate(t), model=f"{output} regression")
