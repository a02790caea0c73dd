"""Estimation layer: output error, equation error, filter error, recursive estimators.

Time domain in the modules of this package; frequency domain (Fourier-transform
equation and output error, transfer functions and LOES, frequency responses,
real-time estimation) in :mod:`aerosid.estimation.frequency`, re-exported here
lazily (importing it loads JAX). Every estimator validates its options at the
front door and returns a frozen result object with ``summary()`` and ``to_dict()``.
"""

from __future__ import annotations

from aerosid._lazy import lazy_exports
from aerosid.estimation.output_error import output_error
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status

_FREQUENCY = "aerosid.estimation.frequency"
_LAZY = dict.fromkeys(
    ("FrequencyDomainResult", "FrequencyResponse", "RealTimeResult", "TransferFunctionResult",
     "fd_equation_error", "fd_output_error", "fd_regression", "frequency_response", "loest",
     "realtime_fd_regression", "tfest"), _FREQUENCY)

__all__ = ["EstimationResult", "ManeuverFit", "Status", "output_error", *_LAZY]

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
