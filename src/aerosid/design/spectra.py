"""Energy spectra of identification inputs and their useful bandwidth.

The energy spectrum of an input of finite duration is

.. math:: E(\\omega) = |U(\\omega)|^2, \\qquad
          U(\\omega) = \\int_0^T u(t)\\, e^{-i\\omega t}\\, dt,

and its power spectral density over the duration :math:`T` is
:math:`\\Phi(\\omega) = E(\\omega)/T`. Comparing input shapes (step, doublet,
3-2-1-1, sweep; airship study fig. 5.4 after Jategaonkar/Plaetschke) uses the
spectrum normalised to its maximum, and on a frequency axis in multiples of
:math:`1/\\Delta t`. The *useful bandwidth* is the frequency band around the
spectral peak in which the normalised energy stays above a level (one half,
i.e. −3 dB, by default); its ratio :math:`\\omega_{high}/\\omega_{low}` is about
1:3 for a doublet and about 1:10 for a 3-2-1-1 (airship study sect. 5.2.2), which
is why the 3-2-1-1 is more robust to errors in the a-priori frequency.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015, sect. 2.4.
Plaetschke, E., Schulz, G., "Practical input signal design", AGARD LS-104, 1979.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerosid.design.signals import InputSignal, SignalError

__all__ = ["Band", "Spectrum", "energy_spectrum", "sample_energy_spectrum"]


@dataclass(frozen=True)
class Band:
    """A frequency band [rad/s] with its ratio ``high / low`` (inf when ``low`` is 0)."""

    low: float
    high: float
    level: float

    @property
    def ratio(self) -> float:
        return math.inf if self.low <= 0 else self.high / self.low

    @property
    def width(self) -> float:
        return self.high - self.low


@dataclass(frozen=True, eq=False)
class Spectrum:
    """Energy spectrum of an input.

    Attributes
    ----------
    omega : ndarray, shape (m,)
        Angular frequencies [rad/s], increasing.
    energy : ndarray, shape (m,)
        :math:`|U(\\omega)|^2` [unit²·s²].
    duration : float
        Duration of the input [s] (for the PSD).
    """

    omega: np.ndarray
    energy: np.ndarray
    duration: float

    @property
    def psd(self) -> np.ndarray:
        """Power spectral density :math:`E/T` [unit²·s]."""
        return self.energy / self.duration

    @property
    def normalised(self) -> np.ndarray:
        """Energy divided by its maximum on the grid (peak = 1)."""
        return self.energy / np.max(self.energy)

    @property
    def peak_frequency(self) -> float:
        """Frequency of the spectral maximum [rad/s]."""
        return float(self.omega[int(np.argmax(self.energy))])

    def bandwidth(self, level: float = 0.5) -> Band:
        """Contiguous band around the peak where the normalised energy is ≥ ``level``.

        Band edges are interpolated linearly between grid points; a band that
        reaches the lowest grid frequency has ``low = omega[0]`` (0 for a grid that
        starts at zero, so the ratio of a step is infinite).

        Parameters
        ----------
        level : float, default 0.5
            Fraction of the peak energy, in (0, 1).
        """
        if not (0 < level < 1):
            raise SignalError(f"level must lie in (0, 1), got {level!r}")
        e = self.normalised
        w = self.omega
        k = int(np.argmax(e))
        lo = k
        while lo > 0 and e[lo - 1] >= level:
            lo -= 1
        hi = k
        while hi < e.size - 1 and e[hi + 1] >= level:
            hi += 1
        w_lo = w[lo] if lo == 0 else float(np.interp(level, [e[lo - 1], e[lo]], [w[lo - 1], w[lo]]))
        w_hi = w[hi] if hi == e.size - 1 else float(
            np.interp(level, [e[hi + 1], e[hi]], [w[hi + 1], w[hi]]))
        return Band(float(w_lo), float(w_hi), float(level))

    def to_dict(self) -> dict:
        return {"omega": self.omega.tolist(), "energy": self.energy.tolist(),
                "duration": self.duration}


def _check_omega(omega) -> np.ndarray:
    w = np.asarray(omega, dtype=np.float64)
    if w.ndim != 1 or w.size < 2 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise SignalError("omega must be a 1-D grid of non-negative frequencies [rad/s]")
    if np.any(np.diff(w) <= 0):
        raise SignalError("omega must be strictly increasing")
    return w


def energy_spectrum(signal: InputSignal, omega) -> Spectrum:
    """Energy spectrum of a signal object (exact for multisteps, quadrature otherwise).

    Parameters
    ----------
    signal : InputSignal
        The input (its amplitude scales the energy by ``amplitude**2``; the bias
        is not part of the perturbation and is ignored).
    omega : array_like, shape (m,)
        Frequency grid [rad/s], increasing, non-negative.

    Examples
    --------
    >>> import numpy as np
    >>> from aerosid.design.signals import doublet
    >>> s = energy_spectrum(doublet(1.0), np.linspace(0.01, 10, 1000))
    >>> round(s.peak_frequency, 1)
    2.3
    """
    if not isinstance(signal, InputSignal):
        raise SignalError(f"signal must be an InputSignal, got {type(signal).__name__}")
    w = _check_omega(omega)
    U = signal.amplitude * signal.fourier_transform(w)
    return Spectrum(w, np.abs(U) ** 2, float(signal.duration))


def sample_energy_spectrum(time, u, omega) -> Spectrum:
    """Energy spectrum of a sampled input (zero-order hold between samples).

    .. math:: U(\\omega) = \\sum_k u_k \\int_{t_k}^{t_{k+1}} e^{-i\\omega t} dt

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times [s], strictly increasing.
    u : array_like, shape (n,)
        Input samples (remove the trim value first).
    omega : array_like, shape (m,)
        Frequency grid [rad/s].
    """
    t = np.asarray(time, dtype=np.float64)
    x = np.asarray(u, dtype=np.float64)
    if t.ndim != 1 or t.size < 2 or x.shape != t.shape:
        raise SignalError(f"time and u must be 1-D of equal length, got {t.shape} and {x.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))) or np.any(np.diff(t) <= 0):
        raise SignalError("time must be finite and strictly increasing and u finite")
    w = _check_omega(omega)
    edges = np.concatenate([t, [t[-1] + (t[-1] - t[-2])]]) - t[0]
    small = w * edges[-1] < 1e-8
    U = np.empty(w.size, dtype=complex)
    U[small] = np.sum(x * np.diff(edges))
    ws = w[~small][:, None]
    e = np.exp(-1j * ws * edges[None, :])
    U[~small] = ((e[:, :-1] - e[:, 1:]) @ x) / (1j * ws[:, 0])
    return Spectrum(w, np.abs(U) ** 2, float(edges[-1]))
