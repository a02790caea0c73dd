"""Identification input signals as small immutable objects.

Each signal is a frozen dataclass that knows its normalised shape
:math:`s(\\tau)` on the local time :math:`\\tau = t - t_0` and is sampled onto
any time grid as

.. math:: u(t) = b + A\\, s(t - t_0),

with amplitude :math:`A`, bias :math:`b` and start time :math:`t_0`; outside its
duration a finite signal is zero (``u = b``). Signal families are classes, not
``if kind == ...`` branches: piecewise-constant multisteps (step, pulse, doublet,
3-2-1-1, 2-1-1, any sequence), frequency sweeps (linear, logarithmic) and
multisines (Schroeder-phased; Morelli's orthogonal optimised multisines live in
:mod:`aerosid.design.multisine`). Every signal also returns its exact or
numerical Fourier transform (used by :mod:`aerosid.design.spectra`).

Frequencies are angular frequencies in rad/s throughout.

Design rules (Jategaonkar 2015, sect. 2.4; airship study eq. 5.1): a doublet
whose half-period is :math:`\\Delta t \\approx 2.3/\\omega_n` and a 3-2-1-1
whose unit step is :math:`\\Delta t \\approx 1.6/\\omega_n` put the input energy
around the natural frequency :math:`\\omega_n` of the mode to be excited; for
the airship's longitudinal pendulum, :math:`\\omega_n = 0.23` rad/s gives the
study's 7 s step.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015, ch. 2.
Klein, V., Morelli, E. A., *Aircraft System Identification*, AIAA 2006, ch. 9.
Schroeder, M. R., "Synthesis of low-peak-factor signals and binary sequences with
low autocorrelation", IEEE Trans. Inf. Theory 16 (1970) 85-89.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import AerosidError, TimeVectorError

__all__ = [
    "DOUBLET_RULE",
    "MULTISTEP_3211_RULE",
    "InputSignal",
    "LinearSweep",
    "LogSweep",
    "Multisine",
    "Multistep",
    "Pulse",
    "SignalError",
    "Step",
    "design_3211",
    "design_doublet",
    "doublet",
    "doublet_step_time",
    "relative_peak_factor",
    "schroeder_multisine",
    "schroeder_phases",
    "three_two_one_one",
    "three_two_one_one_step_time",
    "two_one_one",
]

DOUBLET_RULE = 2.3
"""Doublet design constant: step time Δt = 2.3/ωn [s] (Jategaonkar 2015)."""

MULTISTEP_3211_RULE = 1.6
"""3-2-1-1 design constant: unit step time Δt = 1.6/ωn [s] (airship study eq. 5.1)."""


class SignalError(AerosidError, ValueError):
    """An input-signal definition is inconsistent (negative duration, bad frequencies)."""


# ---------------------------------------------------------------------------- validation
def _positive(value, name: str, *, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SignalError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise SignalError(f"{name} must be {kind} and finite, got {value!r}")
    return v


def _finite(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SignalError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise SignalError(f"{name} must be finite, got {value!r}")
    return v


def _time_grid(time) -> np.ndarray:
    t = np.asarray(time, dtype=np.float64)
    if t.ndim != 1 or t.size < 1:
        raise TimeVectorError(f"time must be a 1-D vector of samples [s], got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise TimeVectorError("time must be finite")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise TimeVectorError(f"time must be strictly increasing (sample {k + 1})")
    return t


def _omega_grid(omega) -> np.ndarray:
    w = np.asarray(omega, dtype=np.float64)
    if w.ndim != 1 or w.size < 1 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise SignalError("omega must be a 1-D vector of finite, non-negative frequencies [rad/s]")
    return w


# ---------------------------------------------------------------------------- base class
@dataclass(frozen=True, kw_only=True)
class InputSignal(ABC):
    """Base class of identification inputs: ``u(t) = bias + amplitude * shape(t - t_start)``.

    Parameters
    ----------
    amplitude : float, default 1
        Scale :math:`A` of the normalised shape (in the input's SI unit, e.g. rad).
    bias : float, default 0
        Trim value :math:`b` added everywhere (before, during and after the signal).
    t_start : float, default 0
        Start time :math:`t_0` [s] on the time axis the signal is sampled onto.
    """

    amplitude: float = 1.0
    bias: float = 0.0
    t_start: float = 0.0

    def __post_init__(self):
        _finite(self.amplitude, "amplitude")
        _finite(self.bias, "bias")
        _finite(self.t_start, "t_start")

    # -- what each family defines
    @property
    @abstractmethod
    def duration(self) -> float:
        """Length of the signal [s] (``inf`` for a step held to the end)."""

    @abstractmethod
    def shape(self, tau: np.ndarray) -> np.ndarray:
        """Normalised shape :math:`s(\\tau)` on local time ``tau`` [s] (zero outside)."""

    # -- shared behaviour
    @property
    def t_end(self) -> float:
        """End time :math:`t_0 + T` [s]."""
        return self.t_start + self.duration

    def sample(self, time) -> np.ndarray:
        """Values :math:`u(t_k)` on the time grid ``time`` [s], shape (n,)."""
        t = _time_grid(time)
        return self.bias + self.amplitude * self.shape(t - self.t_start)

    def __call__(self, time) -> np.ndarray:
        return self.sample(time)

    def to_flight_data(self, time, *, name: str = "u", unit: str = "rad") -> FlightData:
        """The sampled signal as a one-channel :class:`~aerosid.data.FlightData`."""
        u = self.sample(time)
        return FlightData.from_arrays(
            time, {name: u}, units={name: unit},
            metadata={"source": f"aerosid.design.{type(self).__name__}", "signal": repr(self)},
        )

    def with_amplitude(self, amplitude: float) -> InputSignal:
        """Copy with another amplitude."""
        return replace(self, amplitude=amplitude)

    def fourier_transform(self, omega) -> np.ndarray:
        """Fourier transform :math:`S(\\omega) = \\int s(\\tau)\\, e^{-i\\omega\\tau} d\\tau`.

        Computed by trapezoidal quadrature on a grid fine enough for ``omega`` and
        the signal's own content (families with a closed form override this).

        Parameters
        ----------
        omega : array_like, shape (m,)
            Angular frequencies [rad/s], non-negative.

        Returns
        -------
        ndarray of complex, shape (m,)
            Transform of the normalised shape [s] (multiply by ``amplitude``).
        """
        w = _omega_grid(omega)
        T = self.duration
        if not math.isfinite(T):
            raise SignalError(
                f"{type(self).__name__}: infinite duration has no numerical transform")
        w_max = max(float(w.max()), self._max_frequency())
        n = int(min(max(2000, 40 * w_max * T / (2 * math.pi)), 200_000))
        tau = np.linspace(0.0, T, n + 1)
        s = self.shape(np.minimum(tau, np.nextafter(T, 0.0)))
        weights = np.full(tau.size, T / n)
        weights[[0, -1]] *= 0.5
        return np.exp(-1j * np.outer(w, tau)) @ (weights * s)

    def _max_frequency(self) -> float:
        return 0.0


# ---------------------------------------------------------------------------- multisteps
@dataclass(frozen=True, kw_only=True)
class Multistep(InputSignal):
    """Piecewise-constant sequence of steps: widths :math:`n_j \\Delta t`, levels :math:`a_j`.

    .. math:: s(\\tau) = a_j \\quad\\text{for}\\quad
              \\Delta t \\sum_{i<j} n_i \\le \\tau < \\Delta t \\sum_{i\\le j} n_i

    Parameters
    ----------
    widths : sequence of float
        Relative step widths :math:`n_j` (3, 2, 1, 1 for a 3-2-1-1), positive.
    levels : sequence of float
        Normalised levels :math:`a_j` (+1, −1, +1, −1), one per width.
    step_time : float
        Unit step :math:`\\Delta t` [s].

    Notes
    -----
    The exact transform is
    :math:`S(\\omega) = \\sum_j a_j (e^{-i\\omega\\tau_j} - e^{-i\\omega\\tau_{j+1}})/(i\\omega)`.
    """

    widths: tuple[float, ...] = (1.0, 1.0)
    levels: tuple[float, ...] = (1.0, -1.0)
    step_time: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        widths = tuple(float(w) for w in np.atleast_1d(np.asarray(self.widths, dtype=float)))
        levels = tuple(float(a) for a in np.atleast_1d(np.asarray(self.levels, dtype=float)))
        if not widths:
            raise SignalError("widths must hold at least one step width")
        if len(widths) != len(levels):
            raise SignalError(f"widths ({len(widths)}) and levels ({len(levels)}) differ in length")
        for k, w in enumerate(widths):
            _positive(w, f"widths[{k}]")
        for k, a in enumerate(levels):
            _finite(a, f"levels[{k}]")
        _positive(self.step_time, "step_time")
        object.__setattr__(self, "widths", widths)
        object.__setattr__(self, "levels", levels)

    @property
    def edges(self) -> np.ndarray:
        """Switching times on local time, shape (n_steps + 1,) [s]."""
        return self.step_time * np.concatenate([[0.0], np.cumsum(self.widths)])

    @property
    def duration(self) -> float:
        return float(self.edges[-1])

    def shape(self, tau):
        tau = np.asarray(tau, dtype=np.float64)
        edges = self.edges
        idx = np.searchsorted(edges, tau, side="right") - 1
        inside = (idx >= 0) & (idx < len(self.levels))
        levels = np.asarray(self.levels)
        return np.where(inside, levels[np.clip(idx, 0, len(levels) - 1)], 0.0)

    def fourier_transform(self, omega):
        w = _omega_grid(omega)
        edges = self.edges
        levels = np.asarray(self.levels)
        out = np.empty(w.size, dtype=complex)
        small = w * edges[-1] < 1e-8
        # omega -> 0: integral of the shape
        out[small] = np.sum(levels * np.diff(edges))
        ws = w[~small][:, None]
        e = np.exp(-1j * ws * edges[None, :])
        out[~small] = ((e[:, :-1] - e[:, 1:]) @ levels) / (1j * ws[:, 0])
        return out


@dataclass(frozen=True, kw_only=True)
class Step(InputSignal):
    """Step of height ``amplitude`` at ``t_start``, held for ``hold`` seconds (default: forever).

    Parameters
    ----------
    hold : float, default inf
        How long the step is held [s]; ``inf`` keeps it to the end of the record.
    """

    hold: float = math.inf

    def __post_init__(self):
        super().__post_init__()
        if not (isinstance(self.hold, int | float) and self.hold > 0):
            raise SignalError(f"hold must be positive (or inf), got {self.hold!r}")

    @property
    def duration(self) -> float:
        return float(self.hold)

    def shape(self, tau):
        tau = np.asarray(tau, dtype=np.float64)
        return np.where((tau >= 0) & (tau < self.hold), 1.0, 0.0)

    def fourier_transform(self, omega):
        w = _omega_grid(omega)
        if math.isfinite(self.hold):
            return Multistep(widths=(1.0,), levels=(1.0,), step_time=self.hold).fourier_transform(w)
        raise SignalError(
            "Step: a step held forever has no finite energy spectrum; give hold= (e.g. the "
            "record length after t_start) [s]")


@dataclass(frozen=True, kw_only=True)
class Pulse(Multistep):
    """Rectangular pulse of width ``step_time`` [s] (a one-step :class:`Multistep`)."""

    widths: tuple[float, ...] = (1.0,)
    levels: tuple[float, ...] = (1.0,)


def doublet(step_time: float, *, amplitude: float = 1.0, bias: float = 0.0,
            t_start: float = 0.0) -> Multistep:
    """Doublet: +1 for ``step_time``, then −1 for ``step_time`` (total ``2 Δt``)."""
    return Multistep(widths=(1, 1), levels=(1, -1), step_time=step_time,
                     amplitude=amplitude, bias=bias, t_start=t_start)


def three_two_one_one(step_time: float, *, amplitude: float = 1.0, bias: float = 0.0,
                      t_start: float = 0.0) -> Multistep:
    """3-2-1-1 multistep: +1, −1, +1, −1 over 3, 2, 1, 1 unit steps (total ``7 Δt``)."""
    return Multistep(widths=(3, 2, 1, 1), levels=(1, -1, 1, -1), step_time=step_time,
                     amplitude=amplitude, bias=bias, t_start=t_start)


def two_one_one(step_time: float, *, amplitude: float = 1.0, bias: float = 0.0,
                t_start: float = 0.0) -> Multistep:
    """2-1-1 multistep: +1, −1, +1 over 2, 1, 1 unit steps (total ``4 Δt``)."""
    return Multistep(widths=(2, 1, 1), levels=(1, -1, 1), step_time=step_time,
                     amplitude=amplitude, bias=bias, t_start=t_start)


def doublet_step_time(omega_n: float) -> float:
    """Doublet half-period :math:`\\Delta t = 2.3/\\omega_n` [s] for natural frequency ``omega_n``.

    The doublet's energy spectrum peaks at :math:`\\omega\\Delta t \\approx 2.33`.
    """
    return DOUBLET_RULE / _positive(omega_n, "omega_n")


def three_two_one_one_step_time(omega_n: float) -> float:
    """3-2-1-1 unit step :math:`\\Delta t = 1.6/\\omega_n` [s] (airship study eq. 5.1).

    Examples
    --------
    >>> round(three_two_one_one_step_time(0.23))
    7
    """
    return MULTISTEP_3211_RULE / _positive(omega_n, "omega_n")


def design_doublet(omega_n: float, **kwargs) -> Multistep:
    """Doublet designed for ``omega_n`` [rad/s]; keywords as in :func:`doublet`."""
    return doublet(doublet_step_time(omega_n), **kwargs)


def design_3211(omega_n: float, **kwargs) -> Multistep:
    """3-2-1-1 designed for ``omega_n`` [rad/s]; keywords as in :func:`three_two_one_one`."""
    return three_two_one_one(three_two_one_one_step_time(omega_n), **kwargs)


# ---------------------------------------------------------------------------- sweeps
@dataclass(frozen=True, kw_only=True)
class _Sweep(InputSignal):
    omega_start: float = 0.1
    omega_end: float = 1.0
    length: float = 10.0

    def __post_init__(self):
        super().__post_init__()
        _positive(self.omega_start, "omega_start")
        _positive(self.omega_end, "omega_end")
        _positive(self.length, "length")

    @property
    def duration(self) -> float:
        return float(self.length)

    @abstractmethod
    def phase(self, tau: np.ndarray) -> np.ndarray:
        """Instantaneous phase :math:`\\phi(\\tau)` [rad] with :math:`\\phi(0) = 0`."""

    def shape(self, tau):
        tau = np.asarray(tau, dtype=np.float64)
        inside = (tau >= 0) & (tau < self.length)
        return np.where(inside, np.sin(self.phase(np.clip(tau, 0.0, self.length))), 0.0)

    def _max_frequency(self) -> float:
        return max(self.omega_start, self.omega_end)


@dataclass(frozen=True, kw_only=True)
class LinearSweep(_Sweep):
    """Linear frequency sweep :math:`s = \\sin\\phi(\\tau)` from ``omega_start`` to ``omega_end``.

    .. math:: \\phi(\\tau) = \\omega_0\\tau + (\\omega_1 - \\omega_0)\\,\\tau^2/(2T)

    Parameters
    ----------
    omega_start, omega_end : float
        Instantaneous frequency at start and end [rad/s].
    length : float
        Sweep duration :math:`T` [s].
    """

    def phase(self, tau):
        w0, w1, T = self.omega_start, self.omega_end, self.length
        return w0 * tau + (w1 - w0) * tau**2 / (2.0 * T)


@dataclass(frozen=True, kw_only=True)
class LogSweep(_Sweep):
    """Logarithmic (exponential) sweep: frequency :math:`\\omega_0 (\\omega_1/\\omega_0)^{\\tau/T}`.

    .. math:: \\phi(\\tau) = \\frac{\\omega_0 T}{\\ln k}\\,(k^{\\tau/T} - 1),
              \\quad k = \\omega_1/\\omega_0
    """

    def phase(self, tau):
        w0, w1, T = self.omega_start, self.omega_end, self.length
        k = w1 / w0
        if abs(k - 1.0) < 1e-12:
            return w0 * tau
        return w0 * T / math.log(k) * (k ** (tau / T) - 1.0)


# ---------------------------------------------------------------------------- multisines
@dataclass(frozen=True, kw_only=True)
class Multisine(InputSignal):
    """Sum of harmonics :math:`s(\\tau) = \\sum_k a_k \\sin(\\omega_k \\tau + \\phi_k)` on [0, T).

    Parameters
    ----------
    omegas : sequence of float
        Component frequencies :math:`\\omega_k` [rad/s]; harmonics of :math:`2\\pi/T`
        make the components orthogonal over the period.
    component_amplitudes : sequence of float
        Relative amplitudes :math:`a_k` (power fraction :math:`p_k \\propto a_k^2`).
    phases : sequence of float
        Phase angles :math:`\\phi_k` [rad].
    length : float
        Duration :math:`T` [s].
    """

    omegas: tuple[float, ...] = ()
    component_amplitudes: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()
    length: float = 10.0

    def __post_init__(self):
        super().__post_init__()
        w = tuple(float(x) for x in np.atleast_1d(np.asarray(self.omegas, dtype=float)))
        a = tuple(float(x) for x in
                  np.atleast_1d(np.asarray(self.component_amplitudes, dtype=float)))
        p = tuple(float(x) for x in np.atleast_1d(np.asarray(self.phases, dtype=float)))
        if not w:
            raise SignalError("omegas must hold at least one frequency [rad/s]")
        if not (len(w) == len(a) == len(p)):
            raise SignalError(
                f"omegas ({len(w)}), component_amplitudes ({len(a)}) and phases ({len(p)}) "
                "must have equal length")
        for k, x in enumerate(w):
            _positive(x, f"omegas[{k}]")
        for k, x in enumerate(a):
            _finite(x, f"component_amplitudes[{k}]")
        for k, x in enumerate(p):
            _finite(x, f"phases[{k}]")
        _positive(self.length, "length")
        object.__setattr__(self, "omegas", w)
        object.__setattr__(self, "component_amplitudes", a)
        object.__setattr__(self, "phases", p)

    @property
    def duration(self) -> float:
        return float(self.length)

    def shape(self, tau):
        tau = np.asarray(tau, dtype=np.float64)
        inside = (tau >= 0) & (tau < self.length)
        w = np.asarray(self.omegas)
        s = np.sin(np.multiply.outer(tau, w) + np.asarray(self.phases)) @ np.asarray(
            self.component_amplitudes)
        return np.where(inside, s, 0.0)

    def _max_frequency(self) -> float:
        return max(self.omegas)

    def fourier_transform(self, omega):
        w = _omega_grid(omega)[:, None]
        wk = np.asarray(self.omegas)[None, :]
        T = self.length

        def integral(nu):  # int_0^T e^{i nu tau} d tau, safe at nu = 0
            small = np.abs(nu) * T < 1e-9
            safe = np.where(small, 1.0, nu)
            return np.where(small, T + 0j, (np.exp(1j * safe * T) - 1.0) / (1j * safe))

        ph = np.asarray(self.phases)[None, :]
        # sin(x) = (e^{ix} - e^{-ix}) / 2i
        terms = (np.exp(1j * ph) * integral(wk - w) - np.exp(-1j * ph) * integral(-wk - w)) / 2j
        return terms @ np.asarray(self.component_amplitudes)

    def peak(self, *, points_per_period: int = 64) -> float:
        """Largest :math:`|s(\\tau)|` on a dense grid over the duration (unit amplitude)."""
        n = int(max(256, points_per_period * max(self.omegas) * self.length / (2 * math.pi)))
        tau = np.linspace(0.0, self.length, n, endpoint=False)
        return float(np.max(np.abs(self.shape(tau))))

    def with_peak(self, peak: float) -> Multisine:
        """Copy whose amplitude makes the largest excursion from the bias equal ``peak``."""
        return replace(self, amplitude=_positive(peak, "peak") / self.peak())


def schroeder_phases(power) -> np.ndarray:
    """Schroeder phases for power fractions :math:`p_k` (sum normalised to one).

    .. math:: \\phi_k = -2\\pi \\sum_{i=1}^{k-1} (k - i)\\, p_i \\quad (\\phi_1 = 0),

    which for equal powers reduces to :math:`\\phi_k = -\\pi k^2 / M` up to a
    linear phase (Schroeder 1970; Klein & Morelli 2006 eq. 9.36).

    Parameters
    ----------
    power : array_like, shape (M,)
        Relative power of each component (non-negative, not all zero).

    Returns
    -------
    ndarray, shape (M,)
        Phase angles [rad] wrapped to [−π, π).
    """
    p = np.asarray(power, dtype=np.float64)
    if p.ndim != 1 or p.size < 1 or np.any(~np.isfinite(p)) or np.any(p < 0) or p.sum() <= 0:
        raise SignalError(
            "power must be a 1-D vector of non-negative relative powers, not all zero")
    p = p / p.sum()
    k = np.arange(1, p.size + 1)
    phi = np.array([-2.0 * np.pi * np.sum((kk - k[: kk - 1]) * p[: kk - 1]) for kk in k])
    return (phi + np.pi) % (2.0 * np.pi) - np.pi


def schroeder_multisine(harmonics: Sequence[int], length: float, *, power=None,
                        amplitude: float = 1.0, bias: float = 0.0,
                        t_start: float = 0.0) -> Multisine:
    """Schroeder-phased multisine on harmonics ``k`` of the base frequency :math:`2\\pi/T`.

    Parameters
    ----------
    harmonics : sequence of int
        Harmonic indices (positive integers, increasing).
    length : float
        Period and duration :math:`T` [s].
    power : array_like, optional
        Relative power per harmonic (default: flat).
    amplitude, bias, t_start
        As in :class:`InputSignal`.
    """
    k = np.asarray(harmonics)
    if k.ndim != 1 or k.size < 1 or np.any(k != np.round(k)) or np.any(k < 1):
        raise SignalError("harmonics must be a 1-D sequence of positive integers")
    if np.any(np.diff(k) <= 0):
        raise SignalError("harmonics must be strictly increasing")
    T = _positive(length, "length")
    p = np.ones(k.size) if power is None else np.asarray(power, dtype=float)
    if p.shape != k.shape:
        raise SignalError(f"power has {p.size} entries for {k.size} harmonics")
    phi = schroeder_phases(p)
    return Multisine(omegas=tuple(2 * np.pi * k / T),
                     component_amplitudes=tuple(np.sqrt(p / p.sum())), phases=tuple(phi), length=T,
                     amplitude=amplitude, bias=bias, t_start=t_start)


def relative_peak_factor(u) -> float:
    """Relative peak factor :math:`(\\max u - \\min u)/(2\\sqrt{2}\\,\\mathrm{rms}(u))`.

    Equal to one for a single sinusoid (Klein & Morelli 2006 eq. 9.32).

    Parameters
    ----------
    u : array_like, shape (n,)
        Samples of one input (bias removed), uniformly spaced over whole periods.
    """
    x = np.asarray(u, dtype=np.float64)
    if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)):
        raise SignalError("u must be a finite 1-D vector of at least two samples")
    rms = float(np.sqrt(np.mean(x**2)))
    if rms == 0:
        raise SignalError("u is identically zero; the peak factor is undefined")
    return float((x.max() - x.min()) / (2.0 * math.sqrt(2.0) * rms))
