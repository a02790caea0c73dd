"""Smoothed numerical differentiation of flight-data channels.

Equation-error estimation needs time derivatives that are rarely measured well
(α̇, β̇, ṗ, q̇, ṙ, V̇). Differencing raw samples amplifies noise by up to
``2 / dt`` at the Nyquist frequency, so every method here low-passes first.
The methods are small strategy objects in a table (:data:`METHODS`):

``"savgol"`` — :class:`SavitzkyGolay`
    The derivative of a local least-squares polynomial of degree ``polyorder``
    over ``window`` samples (Savitzky & Golay 1964), a zero-phase FIR
    differentiator; at the ends the polynomial fitted to the first/last window is
    differentiated (scipy ``mode='interp'``), so the record length is kept. scipy's
    ``savgol_filter`` to the bit, computed with numpy and ``scipy.linalg.lstsq`` so that
    a case differentiating this way does not import ``scipy.signal`` (≈ 0.5 s).
``"fourier"`` — :class:`FourierDerivative`
    The derivative of the global Fourier smoother's series
    (:mod:`aerosid.preprocess.smoothing`):

    .. math:: \\dot{\\hat z}(t_j) = \\frac{z_{N-1} - z_0}{T} +
              \\sum_{k} W_k b_k \\frac{k\\pi}{T} \\cos\\frac{k\\pi j}{N-1},

    evaluated with a type-I discrete cosine transform; the Wiener weights
    :math:`W_k` fall as :math:`k^{-6}` so the :math:`k` factor cannot amplify
    the noise floor (Morelli 1998; Klein & Morelli 2006, sec. 11.3).
``"central"`` — :class:`CentralDifference`
    Second-order central differences :math:`(z_{j+1} - z_{j-1}) / (2\\Delta t)`
    (second-order one-sided at the two ends, numpy ``gradient``) of the signal
    after a zero-phase smoother (any filter object with ``apply(values, dt)``;
    default: the automatic global Fourier smoother).

The front door :func:`differentiate` validates the time vector (uniform sampling
is required) and the values, and rejects unknown options.

References
----------
Savitzky, A. and Golay, M. J. E., "Smoothing and Differentiation of Data by
Simplified Least Squares Procedures", *Analytical Chemistry* 36(8), 1964.
Morelli, E. A., AIAA 1998 (optimal Fourier smoothing and differentiation).
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, ch. 11.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np
import scipy.fft

from aerosid.data import FlightData
from aerosid.errors import OptionError
from aerosid.preprocess._checks import as_columns, choice, shaped, uniform_dt
from aerosid.preprocess.smoothing import FourierSmoother, _fourier_smooth_2d

__all__ = [
    "METHODS",
    "CentralDifference",
    "FourierDerivative",
    "SavitzkyGolay",
    "differentiate",
    "differentiate_channels",
]


@dataclass(frozen=True)
class SavitzkyGolay:
    """Savitzky–Golay differentiator.

    Parameters
    ----------
    window : int
        Odd number of samples of the local fit (> ``polyorder``). Default 11.
    window_s : float, optional
        Window length in seconds instead of samples (rounded to the nearest odd count).
    polyorder : int
        Degree of the local polynomial (default 3).
    """

    window: int = 11
    window_s: float | None = None
    polyorder: int = 3

    def _window(self, dt: float, n: int) -> int:
        w = self.window if self.window_s is None else int(round(self.window_s / dt))
        w = w + 1 if w % 2 == 0 else w
        if w <= self.polyorder or w < 3:
            raise OptionError(
                f"savgol: window ({w} samples) must be odd and larger than polyorder "
                f"({self.polyorder})"
            )
        if w > n:
            raise OptionError(f"savgol: window ({w} samples) is longer than the record ({n})")
        return w

    def derivative(self, values: np.ndarray, dt: float) -> np.ndarray:
        w = self._window(dt, values.shape[0])
        n, half = values.shape[0], w // 2
        out = _correlate_zero_padded(values, _savgol_weights(w, self.polyorder, dt))
        out[:half] = _edge_derivative(values[:w], np.arange(half), self.polyorder, dt)
        out[n - half:] = _edge_derivative(values[n - w:], np.arange(w - half, w),
                                          self.polyorder, dt)
        return out


def _savgol_weights(window: int, polyorder: int, dt: float) -> np.ndarray:
    """Correlation weights of the local-polynomial derivative at the window's centre [1/s].

    The minimum-norm solution of ``A c = e_1 / dt`` with ``A[k, j] = x_j^k`` on the
    window's offsets ``x`` taken backwards (scipy ``savgol_coeffs(..., deriv=1)``),
    reversed into correlation order.
    """
    from scipy import linalg  # ~0.03 s, where scipy.signal would take ~0.5 s

    x = np.arange(-(window // 2), window - window // 2, dtype=np.float64)[::-1]
    vandermonde = x ** np.arange(polyorder + 1, dtype=np.float64).reshape(-1, 1)
    rhs = np.zeros(polyorder + 1)
    rhs[1] = 1.0 / dt
    eps = np.finfo(np.float64).eps
    return linalg.lstsq(vandermonde, rhs, cond=eps * max(vandermonde.shape))[0][::-1]


def _correlate_zero_padded(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``sum_j weights[c + j] * values[i + j]`` over the odd window, zero outside the record.

    The sums of scipy ``ndimage.correlate1d(mode='constant')``, term by term in its order:
    paired about the centre when the weights are (anti)symmetric to ``eps``, else from the
    last weight on.
    """
    n, c = values.shape[0], weights.size // 2
    pad = np.zeros((c, *values.shape[1:]))
    line = np.concatenate([pad, values, pad])

    def shifted(j):
        return line[c + j:c + j + n]

    eps = np.finfo(np.float64).eps
    mirror = weights[c - 1::-1][:c]
    for sign in (1.0, -1.0):
        if np.all(np.abs(weights[c + 1:] - sign * mirror) <= eps):
            out = shifted(0) * weights[c]
            for j in range(c, 0, -1):
                out += (shifted(-j) + sign * shifted(j)) * weights[c - j]
            return out
    out = shifted(c) * weights[-1]
    for j in range(-c, c):
        out += shifted(j) * weights[c + j]
    return out


def _edge_derivative(window_values: np.ndarray, at: np.ndarray, polyorder: int,
                     dt: float) -> np.ndarray:
    """Derivative [1/s] at sample offsets ``at`` of the polynomial fitted to one window.

    The fit of scipy ``savgol_filter(mode='interp')`` at the record ends: least squares on
    the column-scaled Vandermonde matrix (numpy ``polyfit``'s), differentiated and
    evaluated by Horner's rule.
    """
    from scipy import linalg

    x = np.arange(window_values.shape[0], dtype=np.float64)
    lhs = x[:, None] ** np.arange(polyorder + 1, dtype=np.float64)[::-1][None, :]
    scale = np.sqrt(np.sum(lhs * lhs, axis=0))
    lhs /= scale
    eps = np.finfo(np.float64).eps
    coef = linalg.lstsq(lhs, window_values, cond=x.size * eps)[0]
    coef = (coef.T / scale).T
    slope = coef[:-1] * np.arange(polyorder, 0, -1, dtype=np.float64)[:, None]
    t = at.astype(np.float64).reshape(-1, 1)
    out = np.zeros_like(t)
    for c in slope:
        out = out * t + c
    return out / dt


@dataclass(frozen=True)
class FourierDerivative:
    """Derivative of the global Fourier smoother's sine series.

    Parameters
    ----------
    cutoff_hz : float, optional
        Manual cut-off [Hz]; None chooses it automatically per channel.
    endpoint_cutoff_hz, noise_floor, weight_floor
        As in :func:`aerosid.preprocess.fourier_smooth`. The default smooths the
        end points as SIDPAC does, which assumes the record starts and ends in
        steady flight; for a record cut mid-manoeuvre pass
        ``endpoint_cutoff_hz=None`` (otherwise the end slopes are biased).
    """

    cutoff_hz: float | None = None
    endpoint_cutoff_hz: float | None = 1.0
    noise_floor: str = "peaks"
    weight_floor: float = 1e-4

    def derivative(self, values: np.ndarray, dt: float) -> np.ndarray:
        n = values.shape[0]
        zs, _, _, b, w, _, _ = _fourier_smooth_2d(
            values, dt, self.cutoff_hz, self.endpoint_cutoff_hz, self.noise_floor,
            self.weight_floor,
        )
        duration = (n - 1) * dt
        k = np.arange(1, n - 1)[:, None]
        c = np.where(w >= self.weight_floor, w, 0.0) * b * (k * np.pi / duration)
        padded = np.concatenate([np.zeros((1, c.shape[1])), c, np.zeros((1, c.shape[1]))])
        series = scipy.fft.dct(padded, type=1, axis=0) / 2.0
        return (zs[-1] - zs[0]) / duration + series


@dataclass(frozen=True)
class CentralDifference:
    """Central differences of the smoothed signal.

    Parameters
    ----------
    smoother : filter object or None
        Anything with ``apply(values, dt) -> values`` (``SymmetricFIR``,
        ``Butterworth``, ``FourierSmoother``); None differentiates the raw samples.
        Default: automatic global Fourier smoothing.
    """

    smoother: object | None = field(default_factory=FourierSmoother)

    def derivative(self, values: np.ndarray, dt: float) -> np.ndarray:
        z = values if self.smoother is None else self.smoother.apply(values, dt)
        return np.gradient(z, dt, axis=0, edge_order=2)


#: method name -> strategy class
METHODS = {"savgol": SavitzkyGolay, "fourier": FourierDerivative, "central": CentralDifference}


def _strategy(method: str, options: Mapping):
    cls = choice(method, METHODS, "differentiate", "method")
    allowed = [f.name for f in fields(cls)]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise OptionError(
            f"differentiate: option(s) {unknown} do not apply to method={method!r}; "
            f"allowed: {allowed}"
        )
    return cls(**options)


def differentiate(time, values, *, method: str = "savgol", **options) -> np.ndarray:
    """Time derivative of uniformly sampled signals, smoothed.

    Parameters
    ----------
    time : array_like, shape (n,)
        Time [s], finite, strictly increasing and uniform (to 1e-6 relative);
        otherwise :class:`~aerosid.errors.TimeVectorError`.
    values : array_like, shape (n,) or (n, m)
        Signals, one column per channel (e.g. p, q, r [rad/s]).
    method : {'savgol', 'fourier', 'central'}
        Strategy in :data:`METHODS`.
    **options
        Fields of the strategy: ``window``, ``window_s``, ``polyorder`` (savgol);
        ``cutoff_hz``, ``endpoint_cutoff_hz``, ``noise_floor``, ``weight_floor``
        (fourier); ``smoother`` (central). Unknown options raise
        :class:`~aerosid.errors.OptionError`.

    Returns
    -------
    ndarray, same shape as ``values``
        Derivative [unit of values / s] (e.g. rad/s²).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(401) * 0.02
    >>> d = differentiate(t, np.sin(t), method="savgol")
    >>> bool(np.max(np.abs(d - np.cos(t))) < 1e-4)
    True
    """
    strategy = _strategy(method, options)
    t, dt = uniform_dt(time, "differentiate", min_samples=5)
    v, one_d = as_columns(values, t.size, "differentiate")
    return shaped(strategy.derivative(v, dt), one_d)


def differentiate_channels(
    data: FlightData,
    names: Sequence[str],
    *,
    method: str = "savgol",
    suffix: str = "_dot",
    **options,
) -> FlightData:
    """Return ``data`` with the derivatives of channels ``names`` added as ``name + suffix``.

    Units become ``unit/s`` (``'rad/s'`` -> ``'rad/s/s'``).
    """
    names = [names] if isinstance(names, str) else list(names)
    d = differentiate(data.time, data.matrix(names), method=method, **options)
    new = {n + suffix: d[:, j] for j, n in enumerate(names)}
    units = {n + suffix: (data.channel(n).unit + "/s") if data.channel(n).unit else "1/s"
             for n in names}
    out = data.with_channels(new, units=units)
    md = dict(out.metadata)
    md["preprocessing"] = (*md.get("preprocessing", ()),
                           f"derivative ({method}) of {', '.join(names)}")
    return FlightData(out.time, out.values, out.channels, md, out.allow_nonfinite)
