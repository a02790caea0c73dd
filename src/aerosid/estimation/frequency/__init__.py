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

from aerosid._lazy import lazy_exports

# public name -> module that defines it (imported on first use: the regressions need
# neither JAX nor scipy.signal)
_LAZY = {
    **dict.fromkeys(("fd_equation_error", "fd_regression"), f"{__name__}.equation_error"),
    "fd_output_error": f"{__name__}.output_error",
    **dict.fromkeys(("RealTimeResult", "realtime_fd_regression"), f"{__name__}.realtime"),
    **dict.fromkeys(("FrequencyResponse", "frequency_response", "log_frequencies"),
                    f"{__name__}.response"),
    "FrequencyDomainResult": f"{__name__}.results",
    **dict.fromkeys(("TransferFunctionResult", "loest", "tfest"), f"{__name__}.transfer"),
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
