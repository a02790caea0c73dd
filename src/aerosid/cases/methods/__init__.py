"""Method adapters: each turns a case's tables into one call of a pure estimator.

The adapters are registered in :mod:`aerosid.cases.registry`; each takes a
:class:`~aerosid.cases.job.Job` and keyword overrides and returns the
estimator's result object.
"""
