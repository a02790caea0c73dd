"""Frequency-domain identification (Klein & Morelli ch. 7).

- :mod:`~aerosid.estimation.frequency.equation_error` — complex least squares on
  Fourier transforms: regressions (:func:`fd_regression`) and the state equations of
  a state-space model (:func:`fd_equation_error`).
- :mod:`~aerosid.estimation.frequency.output_error` — output error on the transfer
  matrix with exact JAX sensitivities (:func:`fd_output_error`).
- :mod:`~aerosid.estimation.frequency.transfer` — transfer functions and low-order
  equivalent systems with time delay (:func:`tfest`, :func:`loest`).
- :mod:`~aerosid.estimation.frequency.response` — SISO/MISO frequency responses,
  coherence, random error, composite windows (:func:`frequency_response`).
- :mod:`~aerosid.estimation.frequency.realtime` — sequential least squares on the
  recursive Fourier transform (:func:`realtime_fd_regression`, SIDPAC ``rtpid``).
"""

from __future__ import annotations

from aerosid.estimation.frequency.equation_error import fd_equation_error, fd_regression
from aerosid.estimation.frequency.output_error import fd_output_error
from aerosid.estimation.frequency.realtime import RealTimeResult, realtime_fd_regression
from aerosid.estimation.frequency.response import (
    FrequencyResponse,
    frequency_response,
    log_frequencies,
)
from aerosid.estimation.frequency.results import FrequencyDomainResult
from aerosid.estimation.frequency.transfer import TransferFunctionResult, loest, tfest

__all__ = ["FrequencyDomainResult", "FrequencyResponse", "RealTimeResult",
           "TransferFunctionResult", "fd_equation_error", "fd_output_error", "fd_regression",
           "frequency_response", "loest", "log_frequencies", "realtime_fd_regression", "tfest"]
