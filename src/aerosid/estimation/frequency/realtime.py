r"""Real-time frequency-domain equation error (SIDPAC ``rtpid``; Morelli 2000).

Every new sample updates the Fourier transforms of the regressors and of the
dependent variable at the analysis frequencies recursively
(:class:`aerosid.preprocess.RecursiveFourier`: one complex multiply-add per
frequency and channel), using perturbations from the first sample; at every
estimation instant (each ``update_s`` seconds from ``start_s`` on) the complex
least-squares problem on the current transforms is solved,

.. math:: \tilde z_k(\omega) = \tilde X_k(\omega)\theta + \tilde\nu ,\qquad
          \hat\theta_k = [\mathrm{Re}\,\tilde X_k^H\tilde X_k]^{-1}
                         \mathrm{Re}\,\tilde X_k^H\tilde z_k,

with std from :math:`s^2[\mathrm{Re}\,\tilde X^H\tilde X]^{-1}`, ``N - p`` degrees of
freedom. The cost per estimate does not grow with the record length (the
problem has as many equations as frequencies), which makes it a real-time
method; ``derivative=True`` regresses :math:`i\omega\tilde z` instead of
:math:`\tilde z` (state equations such as :math:`\dot p = L_p p + L_{\delta_a}\delta_a`
from measured p, without differentiating the signal).

References
----------
Morelli, E. A., "Real-time parameter estimation in the frequency domain",
*J. Guidance, Control, and Dynamics* 23(5), 2000. Klein, V. and Morelli, E. A.,
*Aircraft System Identification*, AIAA 2006, sec. 9.4.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerosid.data import FlightData, frozen_array
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.frequency._spectra import frequency_grid
from aerosid.estimation.regression import RegressionResult, least_squares
from aerosid.estimation.results import jsonable
from aerosid.preprocess.fourier import RecursiveFourier

__all__ = ["RealTimeResult", "realtime_fd_regression"]


@dataclass(frozen=True, eq=False)
class RealTimeResult:
    """History of real-time frequency-domain estimates.

    Attributes
    ----------
    names : tuple of str
    time : ndarray, shape (nt,)
        Estimation instants [s].
    estimates, std : ndarray, shape (nt, p)
        Estimate and std at every instant.
    fit_variance : ndarray, shape (nt,)
    final : RegressionResult
        The fit at the last instant.
    output : str
    options : mapping
    """

    names: tuple[str, ...]
    time: np.ndarray
    estimates: np.ndarray
    std: np.ndarray
    fit_variance: np.ndarray
    final: RegressionResult
    output: str = "z"
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        for name in ("time", "estimates", "std", "fit_variance"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "names", tuple(self.names))

    def summary(self) -> str:
        return (f"real-time frequency-domain estimation of {self.output}: "
                f"{self.time.size} estimates {self.time[0]:g}-{self.time[-1]:g} s\n"
                + self.final.summary())

    def to_dict(self) -> dict[str, Any]:
        return jsonable({"kind": "RealTimeResult", "names": list(self.names),
                         "time": self.time, "estimates": self.estimates, "std": self.std,
                         "fit_variance": self.fit_variance, "output": self.output,
                         "final": self.final.to_dict(include_series=False),
                         "options": self.options})


def realtime_fd_regression(
    data: FlightData,
    output: str,
    terms,
    *,
    frequency=None,
    band=None,
    spacing=None,
    start_s: float = 2.0,
    update_s: float = 1.0,
    derivative: bool = False,
    derived=None,
) -> RealTimeResult:
    """Sequential frequency-domain least squares on recursive Fourier transforms (``rtpid``).

    Parameters
    ----------
    data : FlightData
        The record, processed sample by sample as it would arrive in flight.
    output : str
        Dependent variable channel (e.g. ``'Cl'``, or ``'p'`` with ``derivative=True``).
    terms : sequence of str or RegressorPool
        Regressor expressions (no constant: perturbations have none).
    frequency, band, spacing :
        Analysis frequencies [Hz] (see :func:`~aerosid.estimation.frequency.fd_regression`).
    start_s : float
        First estimate this long after the start [s] (default 2 s, SIDPAC's).
    update_s : float
        Interval between estimates [s] (default 1 s).
    derivative : bool
        Regress :math:`i\\omega\\tilde z` (a state derivative) instead of :math:`\\tilde z`.
    derived : mapping, optional
        Derived variables for the expressions.

    Returns
    -------
    RealTimeResult
    """
    from aerosid.estimation.regressors import RegressorPool

    where = "realtime_fd_regression"
    if not isinstance(data, FlightData):
        raise OptionError(f"{where}: data must be one FlightData")
    for name, value in (("start_s", start_s), ("update_s", update_s)):
        if not (np.isfinite(value) and value > 0):
            raise OptionError(f"{where}: {name} must be positive, got {value!r}")
    f = frequency_grid(where, frequency, band, spacing)
    if f.max() > 0.5 / data.dt:
        raise OptionError(f"{where}: {f.max():g} Hz is above the Nyquist frequency")
    pool = terms if isinstance(terms, RegressorPool) else RegressorPool.from_names(
        terms, derived=derived)
    if pool.has_constant or not pool.names:
        raise EstimationError(f"{where}: give regressors without a constant term")
    X = pool.matrix(data)
    if output not in data:
        raise EstimationError(f"{where}: no output channel {output!r} in the data")
    signals = np.column_stack([X, data[output]])
    signals = signals - signals[0]                       # perturbations from the first sample
    every = max(1, int(round(update_s / data.dt)))
    first = int(round(start_s / data.dt))
    if first >= data.n_samples:
        raise OptionError(f"{where}: start_s = {start_s} s is beyond the record")
    jw = 2j * np.pi * f
    rf = RecursiveFourier.start(f, data.dt, signals.shape[1])
    times, est, std, s2, fit = [], [], [], [], None
    for k in range(data.n_samples):
        rf = rf.update(signals[k])
        if k >= first and (k - first) % every == 0:
            T = rf.transform
            z = jw * T[:, -1] if derivative else T[:, -1]
            fit = least_squares(T[:, :-1], z, pool.names, output=output)
            times.append(data.time[k])
            est.append(fit.estimates)
            std.append(fit.std)
            s2.append(fit.fit_error ** 2)
    return RealTimeResult(names=pool.names, time=np.array(times), estimates=np.array(est),
                          std=np.array(std), fit_variance=np.array(s2), final=fit,
                          output=output, options={"start_s": start_s, "update_s": update_s,
                                                  "derivative": derivative})
