"""Residual analysis: autocorrelation, Ljung–Box whiteness test and residual spectra.

For a model that captures the dynamics the output-error residuals
:math:`e_k = z_k - y_k` are white measurement noise; structure left in them
(coloured residuals) points at modelling errors and makes the Cramér–Rao bounds
optimistic (see :mod:`aerosid.validation.bounds`).

* :func:`autocorrelation` — the normalised sample autocorrelation
  :math:`\\hat\\rho_k = \\sum_{t=1}^{N-k} (e_t - \\bar e)(e_{t+k} - \\bar e) /
  \\sum_{t=1}^{N} (e_t - \\bar e)^2` (biased estimator, Box & Jenkins);
  for white noise :math:`\\hat\\rho_k` lies within :math:`\\pm 1.96/\\sqrt N` with
  95 % probability.
* :func:`ljung_box` — the portmanteau statistic
  :math:`Q = N (N + 2) \\sum_{k=1}^{h} \\hat\\rho_k^2 / (N - k)`, asymptotically
  :math:`\\chi^2_{h - n_p}` under the white-noise hypothesis (Ljung & Box 1978);
  the p-value is :math:`P(\\chi^2 > Q)` (:func:`chi2_sf`: the value
  ``scipy.special.chdtrc`` returns, to 1e-12 relative, without importing SciPy).
* :func:`residual_psd` — Welch power spectral density of the residuals
  (:func:`aerosid.preprocess.psd`); a flat spectrum is white.

References
----------
Ljung, G. M. and Box, G. E. P., "On a measure of lack of fit in time series
models", *Biometrika* 65(2), 1978. Klein, V. and Morelli, E. A., *Aircraft
System Identification*, AIAA 2006, sec. 5.5 and 6.3.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

import numpy as np

from aerosid.errors import EstimationError
from aerosid.preprocess.spectra import PowerSpectrum, psd

__all__ = ["LjungBox", "autocorrelation", "chi2_sf", "ljung_box", "residual_psd",
           "whiteness_band"]


def _columns(e, where: str) -> tuple[np.ndarray, bool]:
    a = np.asarray(e, dtype=np.float64)
    one_d = a.ndim == 1
    a = a[:, None] if one_d else a
    if a.ndim != 2 or a.shape[0] < 3:
        raise EstimationError(f"{where}: residuals must have shape (N,) or (N, m) with N >= 3, "
                              f"got {np.shape(e)}")
    if not np.all(np.isfinite(a)):
        raise EstimationError(f"{where}: residuals contain NaN or inf")
    return a, one_d


def _lags(max_lag, n: int, where: str) -> int:
    if max_lag is None:
        return min(n - 1, max(1, min(20, n // 5)))
    if isinstance(max_lag, bool) or not isinstance(max_lag, int | np.integer) \
            or not 1 <= max_lag < n:
        raise EstimationError(f"{where}: max_lag must be an integer in [1, {n - 1}], "
                              f"got {max_lag!r}")
    return int(max_lag)


def autocorrelation(residuals, max_lag: int | None = None) -> np.ndarray:
    """Normalised sample autocorrelation of each column at lags 0 … ``max_lag``.

    Parameters
    ----------
    residuals : array_like, shape (N,) or (N, m)
    max_lag : int, optional
        Largest lag [samples]; default ``min(20, N // 5)``.

    Returns
    -------
    ndarray, shape (max_lag + 1,) or (max_lag + 1, m)
        :math:`\\hat\\rho_0 = 1, \\hat\\rho_1, …` (NaN for a constant column).
    """
    e, one_d = _columns(residuals, "autocorrelation")
    n = e.shape[0]
    h = _lags(max_lag, n, "autocorrelation")
    d = e - e.mean(axis=0)
    nfft = 1 << int(np.ceil(np.log2(2 * n - 1)))
    spec = np.fft.rfft(d, nfft, axis=0)
    acov = np.fft.irfft(spec * np.conj(spec), nfft, axis=0)[: h + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = acov / acov[0]
    rho[:, acov[0] <= 0] = np.nan
    return rho[:, 0] if one_d else rho


def whiteness_band(n_samples: int, confidence: float = 0.95) -> float:
    """Half-width ``z_{(1+c)/2} / sqrt(N)`` of the white-noise band of :func:`autocorrelation`."""
    if not (isinstance(n_samples, int | np.integer) and n_samples > 0):
        raise EstimationError(f"whiteness_band: n_samples must be a positive integer, "
                              f"got {n_samples!r}")
    if not 0.0 < confidence < 1.0:
        raise EstimationError(f"whiteness_band: confidence must be in (0, 1), got {confidence!r}")
    z = statistics.NormalDist().inv_cdf(0.5 + confidence / 2.0)
    return float(z / np.sqrt(n_samples))


def chi2_sf(dof: int, q) -> np.ndarray:
    """Survival function :math:`P(\\chi^2_\\nu > q)` of the χ² distribution, integer ν.

    The finite sums of the regularised upper incomplete gamma function of
    half-integer order (Abramowitz & Stegun 26.4.4-5): with x = q/2,
    :math:`Q = e^{-x} \\sum_{k<\\nu/2} x^k / k!` for even ν and
    :math:`Q = \\mathrm{erfc}\\sqrt{x} + e^{-x} \\sum_{k<\\nu/2} x^{k+1/2} / \\Gamma(k + 3/2)`
    (k from 0) for odd ν; every term is formed in logarithms, so that it neither
    overflows nor underflows before the sum. Agrees with ``scipy.special.chdtrc``
    to 1e-12 relative above 1e-300; values below the smallest normal double are 0.
    (Here so that the whiteness tests need no SciPy import, ≈ 0.3 s.)

    Parameters
    ----------
    dof : int
        Degrees of freedom ν ≥ 1.
    q : array_like
        Statistic values (q = 0 gives 1; NaN or q < 0 gives NaN, as SciPy).

    Returns
    -------
    ndarray, shape of ``q``
    """
    if isinstance(dof, bool) or not (isinstance(dof, int | np.integer) and dof >= 1):
        raise EstimationError(f"chi2_sf: dof must be a positive integer, got {dof!r}")
    x = 0.5 * np.asarray(q, dtype=np.float64)
    a = np.arange(0.5 * (dof % 2), 0.5 * dof)              # exponents k (+ 1/2 for odd ν)
    log_gamma = np.array([math.lgamma(v + 1.0) for v in a])
    inside = np.isfinite(x) & (x > 0)
    xi = np.where(inside, x, 1.0)
    p = np.exp(-xi[..., None] + a * np.log(xi)[..., None] - log_gamma).sum(axis=-1)
    if dof % 2:
        p = p + np.vectorize(lambda v: math.erfc(math.sqrt(v)), otypes=[float])(xi)
    p = np.where(p < np.finfo(np.float64).tiny, 0.0, p)
    return np.where(inside, p, np.where(x > 0, 0.0, np.where(x == 0, 1.0, np.nan)))


@dataclass(frozen=True)
class LjungBox:
    """Result of the Ljung–Box test for one residual sequence.

    Attributes
    ----------
    statistic : float
        Q.
    dof : int
        Degrees of freedom h − n_params of the χ² reference distribution.
    pvalue : float
        P(χ²_dof > Q); small values reject whiteness.
    lags : int
        h, the number of autocorrelation lags summed.
    white : bool
        ``pvalue >= alpha``.
    """

    statistic: float
    dof: int
    pvalue: float
    lags: int
    white: bool


def ljung_box(residuals, lags: int | None = None, *, n_params: int = 0,
              alpha: float = 0.05) -> LjungBox | list[LjungBox]:
    """Ljung–Box whiteness test of each residual column.

    Parameters
    ----------
    residuals : array_like, shape (N,) or (N, m)
    lags : int, optional
        Number h of autocorrelation lags (default ``min(20, N // 5)``).
    n_params : int
        Parameters fitted to the residual sequence itself (ARMA orders); the
        degrees of freedom are ``h - n_params``. Leave 0 for output-error residuals.
    alpha : float
        Significance level of the ``white`` flag.

    Returns
    -------
    LjungBox, or a list of them (one per column) for 2-D input.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ljung_box(rng.standard_normal(2000), 10).white
    True
    """
    e, one_d = _columns(residuals, "ljung_box")
    n = e.shape[0]
    h = _lags(lags, n, "ljung_box")
    if not (isinstance(n_params, int | np.integer) and 0 <= n_params < h):
        raise EstimationError(f"ljung_box: n_params must be an integer in [0, {h - 1}], "
                              f"got {n_params!r}")
    if not 0.0 < alpha < 1.0:
        raise EstimationError(f"ljung_box: alpha must be in (0, 1), got {alpha!r}")
    rho = autocorrelation(e, h)
    k = np.arange(1, h + 1)[:, None]
    q = n * (n + 2) * np.sum(rho[1:] ** 2 / (n - k), axis=0)
    dof = int(h - n_params)
    p = chi2_sf(dof, q)
    out = [LjungBox(float(qi), dof, float(pi), h, bool(pi >= alpha)) for qi, pi in zip(q, p,
                                                                                     strict=True)]
    return out[0] if one_d else out


def residual_psd(time, residuals, *, segment_s: float | None = None) -> PowerSpectrum:
    """Welch PSD of the residuals [unit²/Hz] (see :func:`aerosid.preprocess.psd`)."""
    e, one_d = _columns(residuals, "residual_psd")
    return psd(time, e[:, 0] if one_d else e, segment_s=segment_s)
