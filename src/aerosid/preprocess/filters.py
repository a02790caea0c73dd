"""Zero-phase low-pass filters that keep the record length.

A filter applied before system identification must not shift the signal in time:
a delay between, say, the measured pitch rate and the elevator biases every
derivative estimated from them. Two constructions give exactly zero phase:

* a **symmetric FIR kernel** ``h[-K..K]`` with ``h[-k] = h[k]`` applied as a
  centred convolution,

  .. math:: y_i = \\sum_{k=-K}^{K} h_k\\, u_{i+k}, \\qquad
            H(f) = h_0 + 2 \\sum_{k=1}^{K} h_k \\cos(2 \\pi f k \\Delta t),

  whose frequency response is real (the phase is 0 or π, never a slope);
* **forward–backward IIR filtering** (scipy ``sosfiltfilt``): running a
  Butterworth filter forwards and then backwards cancels its phase and squares
  its magnitude, :math:`|H_{fb}(f)| = |H(f)|^2`.

Both need samples beyond the record ends. They are supplied by padding the record
with one of three explicit end rules (a table, :data:`END_RULES`):

``"odd"``
    point reflection about the end value, :math:`u_{-k} = 2u_0 - u_k`; keeps the
    value and the slope at the end (default, as scipy's ``filtfilt``);
``"even"``
    mirror reflection, :math:`u_{-k} = u_k`; keeps the value, forces zero slope;
``"constant"``
    the end value repeated.

Kernels in the table :data:`KERNELS`:

* the research airship "Lotte" prefilter (11 taps, a0…a5 = 74, 67, 46, 21, 3, −5).
  These are the central 11 weights of Spencer's 15-point formula. The thesis prints
  the divisor b = 216, but the 11 taps sum to 338, so dividing by 216 would give a
  DC gain of 338/216 = 1.565; the kernel here is normalised by its tap sum (DC gain
  1). At the airship's 20 Hz sample rate its gain is 0.895 (−0.97 dB) at 1 Hz, the
  design cut-off f_c = 1 Hz of the thesis; −3 dB falls at 1.70 Hz and the first
  zero near 4 Hz, which suppresses the ≈3 Hz propeller vibration by 12.6 dB;
* Spencer's 15-point moving average (weights /320), which passes cubics unchanged;
* the plain moving average of any odd length (:func:`moving_average`).

References
----------
Dissertation on the identification of the research airship "Lotte" from flight
data (University of Stuttgart), sec. 5.3.2 (sample rate 20 Hz) and appendix C.2.1,
eq. (C.1) (the 11-tap prefilter, f_c = 1 Hz). Kendall, Stuart & Ord, *The Advanced
Theory of Statistics* vol. 3 (Spencer's formula). Klein, V. and Morelli, E. A.,
*Aircraft System Identification*, AIAA 2006, ch. 11 (data smoothing and zero-lag
filtering).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import OptionError
from aerosid.preprocess._checks import (
    as_columns,
    choice,
    positive,
    replace_columns,
    shaped,
    uniform_dt,
)

__all__ = [
    "AIRSHIP_FIR",
    "END_RULES",
    "KERNELS",
    "SPENCER_15",
    "Butterworth",
    "SymmetricFIR",
    "filter_channels",
    "moving_average",
    "zero_phase_filter",
]


def _signal():
    """:mod:`scipy.signal`, imported on first use (it takes about a second to import)."""
    from scipy import signal

    return signal


#: end rule -> numpy ``pad`` arguments (for FIR kernels) and scipy ``padtype`` (for filtfilt)
END_RULES = {
    "odd": ({"mode": "reflect", "reflect_type": "odd"}, "odd"),
    "even": ({"mode": "reflect", "reflect_type": "even"}, "even"),
    "constant": ({"mode": "edge"}, "constant"),
}


def _pad_rows(v: np.ndarray, k: int, ends: str) -> np.ndarray:
    kwargs = choice(ends, END_RULES, "zero-phase filter", "ends")[0]
    return np.pad(v, ((k, k), (0, 0)), **kwargs)


@dataclass(frozen=True)
class SymmetricFIR:
    """A symmetric (zero-phase) FIR low-pass kernel.

    Parameters
    ----------
    name : str
        Label used in messages and reports.
    half : sequence of float
        One-sided weights ``a0, a1, ..., aK`` (centre first, any scale); the
        kernel is ``aK ... a1 a0 a1 ... aK`` divided by its sum, so the DC gain is 1.
    ends : {'odd', 'even', 'constant'}
        End rule of :data:`END_RULES` used to pad the record by K samples at each end.
    """

    name: str
    half: tuple[float, ...]
    ends: str = "odd"
    taps: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        a = np.asarray(self.half, dtype=np.float64)
        if a.ndim != 1 or a.size < 1 or not np.all(np.isfinite(a)):
            raise OptionError(f"{self.name}: half must be a non-empty vector of finite weights")
        full = np.concatenate([a[:0:-1], a])
        total = full.sum()
        if abs(total) <= 1e-12 * np.abs(full).sum():
            raise OptionError(f"{self.name}: the weights sum to zero; no low-pass normalisation")
        choice(self.ends, END_RULES, self.name, "ends")
        taps = full / total
        taps.flags.writeable = False
        object.__setattr__(self, "half", tuple(float(x) for x in a))
        object.__setattr__(self, "taps", taps)

    @property
    def half_width(self) -> int:
        """K: samples used on each side of the centre."""
        return len(self.half) - 1

    def frequency_response(self, frequency, dt: float) -> np.ndarray:
        """Real (zero-phase) gain ``H(f)`` at ``frequency`` [Hz] for sample interval ``dt`` [s]."""
        f = np.asarray(frequency, dtype=np.float64)
        k = np.arange(-self.half_width, self.half_width + 1)
        return np.cos(2.0 * np.pi * dt * f[..., None] * k) @ self.taps

    def apply(self, values: np.ndarray, dt: float) -> np.ndarray:
        """Filter the columns of ``values`` (n, m); returns the same shape."""
        k = self.half_width
        if values.shape[0] < k + 1:
            raise OptionError(
                f"{self.name}: needs at least {k + 1} samples, the record has {values.shape[0]}"
            )
        padded = _pad_rows(values, k, self.ends)
        n = values.shape[0]
        # the direct convolution summed tap by tap in order (as scipy.signal.convolve's
        # direct method sums it: the same numbers) without importing scipy.signal
        return sum(w * padded[j:j + n] for j, w in enumerate(self.taps))


@dataclass(frozen=True)
class Butterworth:
    """Zero-phase Butterworth low-pass (forward–backward, scipy ``sosfiltfilt``).

    Parameters
    ----------
    cutoff_hz : float
        −3 dB frequency of the one-way filter [Hz]; the forward–backward filter has
        gain 1/2 (−6 dB) there.
    order : int
        Order of the one-way filter (the effective order is doubled).
    ends : {'odd', 'even', 'constant'}
        End rule of :data:`END_RULES`; the record is padded by
        ``3 * (2 * n_sections + 1)`` samples (scipy's default length), capped at n − 1.
    """

    cutoff_hz: float
    order: int = 4
    ends: str = "odd"

    def __post_init__(self):
        positive(self.cutoff_hz, "Butterworth", "cutoff_hz")
        if int(self.order) != self.order or self.order < 1:
            raise OptionError(f"Butterworth: order must be a positive integer, got {self.order!r}")
        choice(self.ends, END_RULES, "Butterworth", "ends")

    @property
    def name(self) -> str:
        return f"Butterworth order {self.order}, {self.cutoff_hz:g} Hz"

    def _sos(self, dt: float) -> np.ndarray:
        nyquist = 0.5 / dt
        if self.cutoff_hz >= nyquist:
            raise OptionError(
                f"Butterworth: cutoff_hz = {self.cutoff_hz:g} Hz must be below the Nyquist "
                f"frequency {nyquist:g} Hz of dt = {dt:g} s"
            )
        return _signal().butter(self.order, self.cutoff_hz, fs=1.0 / dt, output="sos")

    def frequency_response(self, frequency, dt: float) -> np.ndarray:
        """Gain of the forward–backward filter, ``|H(f)|^2``, at ``frequency`` [Hz]."""
        _, h = _signal().sosfreqz(self._sos(dt), worN=np.asarray(frequency, float), fs=1.0 / dt)
        return np.abs(h) ** 2

    def apply(self, values: np.ndarray, dt: float) -> np.ndarray:
        """Filter the columns of ``values`` (n, m); returns the same shape."""
        sos = self._sos(dt)
        padlen = min(3 * (2 * sos.shape[0] + 1), values.shape[0] - 1)
        padtype = choice(self.ends, END_RULES, self.name, "ends")[1]
        return _signal().sosfiltfilt(sos, values, axis=0, padtype=padtype, padlen=padlen)


def moving_average(n_points: int, *, ends: str = "odd") -> SymmetricFIR:
    """Centred moving average over an odd number of samples ``n_points``."""
    if int(n_points) != n_points or n_points < 1 or n_points % 2 == 0:
        raise OptionError(f"moving_average: n_points must be an odd integer, got {n_points!r}")
    return SymmetricFIR(f"{n_points}-point moving average", (1.0,) * ((n_points + 1) // 2), ends)


#: The airship "Lotte" prefilter, eq. (C.1) of the dissertation (normalised to DC gain 1).
AIRSHIP_FIR = SymmetricFIR("airship 11-tap FIR", (74, 67, 46, 21, 3, -5))
#: Spencer's 15-point moving average, weights (…, −3, −6, −5, 3, 21, 46, 67, 74, …)/320.
SPENCER_15 = SymmetricFIR("Spencer 15-point", (74, 67, 46, 21, 3, -5, -6, -3))
#: named kernels, for case files and the CLI
KERNELS = {"airship": AIRSHIP_FIR, "spencer15": SPENCER_15}


def zero_phase_filter(time, values, filt, *, ends: str | None = None) -> np.ndarray:
    """Low-pass ``values`` without delay, keeping the record length.

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniform time vector [s].
    values : array_like, shape (n,) or (n, m)
        Signals, one column per channel (any unit; the result has the same unit).
    filt : SymmetricFIR or Butterworth or str
        The filter object, or a name in :data:`KERNELS` (``'airship'``, ``'spencer15'``).
    ends : {'odd', 'even', 'constant'}, optional
        Override the filter's end rule (:data:`END_RULES`).

    Returns
    -------
    ndarray, same shape as ``values``

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(200) * 0.05
    >>> y = zero_phase_filter(t, np.sin(0.5 * t), "airship")
    >>> bool(np.max(np.abs(y - np.sin(0.5 * t))) < 1e-3)
    True
    """
    t, dt = uniform_dt(time, "zero_phase_filter")
    v, one_d = as_columns(values, t.size, "zero_phase_filter")
    if isinstance(filt, str):
        filt = choice(filt, KERNELS, "zero_phase_filter", "filt")
    if not hasattr(filt, "apply"):
        raise OptionError(
            f"zero_phase_filter: filt must be a SymmetricFIR, Butterworth or one of "
            f"{sorted(KERNELS)}, got {filt!r}"
        )
    if ends is not None:
        filt = replace(filt, ends=ends)
    return shaped(filt.apply(v, dt), one_d)


def filter_channels(
    data: FlightData, names: Sequence[str], filt, *, ends: str | None = None
) -> FlightData:
    """Return ``data`` with channels ``names`` replaced by their zero-phase filtered values."""
    names = [names] if isinstance(names, str) else list(names)
    y = zero_phase_filter(data.time, data.matrix(names), filt, ends=ends)
    label = filt if isinstance(filt, str) else getattr(filt, "name", type(filt).__name__)
    return replace_columns(data, names, y, f"zero-phase filter {label} on {', '.join(names)}")
