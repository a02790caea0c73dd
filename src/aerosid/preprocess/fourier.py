r"""Finite Fourier transforms of flight data for frequency-domain identification.

* :func:`fourier_transform` — the finite Fourier integral

  .. math:: \tilde x(f) = \int_{t_0}^{t_{N-1}} x(t)\, e^{-i 2\pi f (t - t_0)}\,dt

  at any frequencies, evaluated with the accuracy of a cubic interpolation of
  the samples (Filon-type quadrature): the discrete sum
  :math:`S(f)=\sum_j x_j e^{-i\omega j\Delta t}` is multiplied by an attenuation
  factor :math:`W(\theta)` and end-point corrections from the first and last four
  samples are added,

  .. math:: \tilde x(f) = \Delta t\,\Big[W(\theta) S(f)
            + \sum_{k=0}^{3}\alpha_k(\theta) x_k
            + e^{-i\omega T}\sum_{k=0}^{3}\bar\alpha_k(\theta) x_{N-1-k}\Big],
            \qquad \theta=\omega\Delta t ,

  with :math:`W` and :math:`\alpha_k` the cubic-interpolation coefficients of
  Press et al. (*Numerical Recipes*, sec. 13.9), written as power series for
  :math:`\theta<0.1` where the closed forms cancel. The sum ``S`` is a chirp-z
  transform (``scipy.signal.czt``, :math:`O(N\log N)`) when the frequencies are
  evenly spaced and a direct sum otherwise. This is what SIDPAC's ``fint``
  computes; the plain Euler sum :math:`\Delta t\,S(f)` (``method='sum'``) is
  biased at the ends of the record (its frequency-domain standard errors differ
  by about 2 % on SIDPAC's ``tfest_demo``).
* :class:`RecursiveFourier` — the same transform accumulated sample by sample
  (:math:`X_k(f) = X_{k-1}(f) + x_k e^{-i\omega t_k}\Delta t`), for real-time
  frequency-domain estimation (Morelli 2000).
* :func:`endpoint_detrend` — subtracts the straight line through the first and
  last samples so that the record starts and ends at zero (SIDPAC ``zep``):
  trim values and the end-point discontinuity, which would leak into every
  frequency, are removed before transforming perturbation data.

References
----------
Press, W. H. et al., *Numerical Recipes*, 3rd ed., Cambridge 2007, sec. 13.9.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006,
sec. 7.2 and 7.4. Morelli, E. A., "Real-time parameter estimation in the
frequency domain", *J. Guidance, Control, and Dynamics* 23(5), 2000.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from aerosid.data import frozen_array
from aerosid.errors import OptionError
from aerosid.preprocess._checks import as_columns, shaped, uniform_dt

__all__ = ["RecursiveFourier", "endpoint_detrend", "fourier_transform"]

_METHODS = ("cubic", "sum")
#: below this theta = omega * dt the series forms of the correction coefficients are used
_SERIES_LIMIT = 0.1


def _correction_series(th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``W`` and ``alpha_0..3`` (shape (nf, 4)) as power series in small theta."""
    t2 = th * th
    t4 = t2 * t2
    t6 = t4 * t2
    w = 1.0 - (11.0 / 720.0) * t4 + (23.0 / 15120.0) * t6
    re = np.column_stack([
        -2 / 3 + t2 / 45 + (103 / 15120) * t4 - (169 / 226800) * t6,
        7 / 24 - (7 / 180) * t2 + (5 / 3456) * t4 - (7 / 259200) * t6,
        -1 / 6 + t2 / 45 - (5 / 6048) * t4 + t6 / 64800,
        1 / 24 - t2 / 180 + (5 / 24192) * t4 - t6 / 259200,
    ])
    im = th[:, None] * np.column_stack([
        2 / 45 + (2 / 105) * t2 - (8 / 2835) * t4 + (86 / 467775) * t6,
        7 / 72 - t2 / 168 + (11 / 72576) * t4 - (13 / 5987520) * t6,
        -7 / 90 + t2 / 210 - (11 / 90720) * t4 + (13 / 7484400) * t6,
        7 / 360 - t2 / 840 + (11 / 362880) * t4 - (13 / 29937600) * t6,
    ])
    return w, re - 1j * im


def _correction_closed(th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``W`` and ``alpha_0..3`` from their closed forms (theta not small)."""
    t2 = th * th
    t4 = t2 * t2
    c, s = np.cos(th), np.sin(th)
    c2, s2 = np.cos(2 * th), np.sin(2 * th)
    k = 6.0 + t2
    w = k / (3 * t4) * (3 - 4 * c + c2)
    re = np.column_stack([
        ((-42 + 5 * t2) + k * (8 * c - c2)) / (6 * t4),
        (14 * (3 - t2) - 7 * k * c) / (6 * t4),
        (-4 * (3 - t2) + 2 * k * c) / (3 * t4),
        (2 * (3 - t2) - k * c) / (6 * t4),
    ])
    im = np.column_stack([
        ((-12 * th + 6 * th * t2) + k * s2) / (6 * t4),
        (30 * th - 5 * k * s) / (6 * t4),
        (-12 * th + 2 * k * s) / (3 * t4),
        (6 * th - k * s) / (6 * t4),
    ])
    return w, re - 1j * im


def _corrections(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Attenuation ``W`` (nf,) and end coefficients ``alpha`` (nf, 4) of cubic quadrature."""
    th = np.abs(theta)
    small = th < _SERIES_LIMIT
    w = np.empty(th.size)
    alpha = np.empty((th.size, 4), dtype=complex)
    for mask, rule in ((small, _correction_series), (~small, _correction_closed)):
        if mask.any():
            w[mask], alpha[mask] = rule(th[mask])
    neg = theta < 0  # negative frequencies: the coefficients are conjugated
    alpha[neg] = np.conj(alpha[neg])
    return w, alpha


def _is_even(f: np.ndarray) -> bool:
    if f.size < 3:
        return True
    d = np.diff(f)
    return bool(np.all(np.abs(d - d[0]) <= 1e-9 * max(abs(d[0]), np.abs(f).max())))


@functools.cache
def _czt():
    """``scipy.signal.czt``, loaded from its own module when it can be.

    Importing :mod:`scipy.signal` takes over a second of CPU (it loads scipy.stats,
    optimize, ndimage); the chirp-z module needs only :mod:`scipy.fft`, so it is
    executed on its own. The function is the same; where the module is not found
    (another scipy layout), it comes from :mod:`scipy.signal`.
    """
    import importlib.util
    from pathlib import Path

    import scipy

    path = Path(scipy.__file__).parent / "signal" / "_czt.py"
    try:
        spec = importlib.util.spec_from_file_location("aerosid._scipy_czt", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.czt
    except (OSError, ImportError, AttributeError):
        from scipy.signal import czt

        return czt


def _discrete_sum(v: np.ndarray, omega_dt: np.ndarray) -> np.ndarray:
    """``sum_j v_j exp(-i omega_dt j)`` for every column of ``v`` (nf, m)."""
    nf = omega_dt.size
    if nf > 1 and _is_even(omega_dt) and v.shape[0] > 64:
        step = (omega_dt[-1] - omega_dt[0]) / (nf - 1)
        out = _czt()(v, m=nf, w=np.exp(-1j * step), a=np.exp(1j * omega_dt[0]), axis=0)
        return np.asarray(out)
    j = np.arange(v.shape[0])
    return np.exp(-1j * np.outer(omega_dt, j)) @ v


def _frequency_vector(frequency, where: str) -> np.ndarray:
    f = np.atleast_1d(np.asarray(frequency, dtype=np.float64))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)):
        raise OptionError(f"{where}: frequency must be a non-empty 1-D vector of finite Hz")
    return f


def fourier_transform(time, values, frequency, *, method: str = "cubic") -> np.ndarray:
    """Finite Fourier integral of uniformly sampled signals at ``frequency`` [Hz].

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniform time [s], at least 8 samples; the integral runs over
        ``[time[0], time[-1]]`` with the phase measured from ``time[0]``.
    values : array_like, shape (n,) or (n, m)
        Signals, one column per channel.
    frequency : array_like, shape (nf,)
        Frequencies [Hz], any spacing (a chirp-z transform is used when they are
        evenly spaced), each at most the Nyquist frequency in magnitude.
    method : {'cubic', 'sum'}
        ``'cubic'`` (default): cubic-interpolation quadrature with end-point
        corrections (SIDPAC ``fint``); ``'sum'``: the Euler sum
        ``dt * sum(x_j exp(-i 2 pi f t_j))``.

    Returns
    -------
    ndarray of complex, shape (nf,) or (nf, m)
        Fourier transform [unit·s].

    Raises
    ------
    TimeVectorError, ChannelError, OptionError
        Non-uniform time, non-finite values, a bad frequency vector or method.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 501)
    >>> X = fourier_transform(t, np.exp(-t), [0.0])
    >>> round(float(X[0].real), 6)  # integral of exp(-t) on [0, 10]
    0.999955
    """
    if method not in _METHODS:
        raise OptionError(f"fourier_transform: method must be one of {_METHODS}, got {method!r}")
    t, dt = uniform_dt(time, "fourier_transform", min_samples=8)
    v, one_d = as_columns(values, t.size, "fourier_transform")
    f = _frequency_vector(frequency, "fourier_transform")
    theta = 2.0 * np.pi * f * dt
    if np.any(np.abs(theta) > np.pi * (1 + 1e-12)):
        raise OptionError(
            f"fourier_transform: frequencies must not exceed the Nyquist frequency "
            f"{0.5 / dt:g} Hz (got {np.abs(f).max():g} Hz)")
    s = _discrete_sum(v, theta)
    if method == "sum":
        return shaped(dt * s, one_d)
    w, alpha = _corrections(theta)
    span = t[-1] - t[0]
    tail = np.exp(-2j * np.pi * f * span)[:, None] * (np.conj(alpha) @ v[::-1][:4])
    return shaped(dt * (w[:, None] * s + alpha @ v[:4] + tail), one_d)


def endpoint_detrend(values) -> np.ndarray:
    """Subtract the line through the first and last sample of each column (SIDPAC ``zep``).

    Parameters
    ----------
    values : array_like, shape (n,) or (n, m)

    Returns
    -------
    ndarray, same shape
        Signals that start and end at zero.
    """
    v = np.asarray(values, dtype=np.float64)
    one_d = v.ndim == 1
    v2 = v[:, None] if one_d else v
    if v2.ndim != 2 or v2.shape[0] < 2:
        raise OptionError(f"endpoint_detrend: values must be (n,) or (n, m), n >= 2; got {v.shape}")
    ramp = np.linspace(0.0, 1.0, v2.shape[0])[:, None]
    out = v2 - v2[:1] - ramp * (v2[-1:] - v2[:1])
    return out[:, 0] if one_d else out


@dataclass(frozen=True, eq=False)
class RecursiveFourier:
    """A Fourier transform accumulated one sample at a time (immutable state).

    ``update`` returns a new object; after the samples ``x_0..x_k`` at times
    ``t_0 + j dt`` the transform is ``dt * sum_j x_j exp(-i 2 pi f j dt)``,
    the Euler sum of :func:`fourier_transform` over the record so far (a
    real-time estimator cannot apply end corrections to a record that has not
    ended).

    Attributes
    ----------
    frequency : ndarray, shape (nf,)
        Frequencies [Hz].
    dt : float
        Sample interval [s].
    transform : ndarray of complex, shape (nf, m)
        Current transform [unit·s].
    n_samples : int
        Samples added so far.
    """

    frequency: np.ndarray
    dt: float
    transform: np.ndarray
    n_samples: int = 0

    def __post_init__(self):
        object.__setattr__(self, "frequency", frozen_array(self.frequency))
        object.__setattr__(self, "transform", frozen_array(self.transform))

    @classmethod
    def start(cls, frequency, dt: float, n_channels: int = 1) -> RecursiveFourier:
        """An empty transform at ``frequency`` [Hz] for samples ``dt`` [s] apart."""
        f = _frequency_vector(frequency, "RecursiveFourier")
        if not (np.isfinite(dt) and dt > 0):
            raise OptionError(f"RecursiveFourier: dt must be positive, got {dt!r}")
        if int(n_channels) < 1:
            raise OptionError(f"RecursiveFourier: n_channels must be >= 1, got {n_channels!r}")
        return cls(f, float(dt), np.zeros((f.size, int(n_channels)), dtype=complex), 0)

    def update(self, sample) -> RecursiveFourier:
        """Add one sample (shape (m,)) taken at ``t_0 + n_samples * dt``."""
        x = np.atleast_1d(np.asarray(sample, dtype=np.float64))
        if x.shape != (self.transform.shape[1],) or not np.all(np.isfinite(x)):
            raise OptionError(
                f"RecursiveFourier.update: sample must be {self.transform.shape[1]} finite "
                f"values, got {np.shape(sample)}")
        phase = np.exp(-2j * np.pi * self.frequency * self.n_samples * self.dt)
        new = self.transform + self.dt * np.outer(phase, x)
        return RecursiveFourier(self.frequency, self.dt, new, self.n_samples + 1)
