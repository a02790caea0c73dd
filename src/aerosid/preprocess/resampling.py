r"""Resampling and decimation with anti-alias filtering, returning new FlightData.

Dropping samples without filtering folds everything above the new Nyquist
frequency ``f_N = rate / 2`` back into the band of interest. Both functions here
low-pass first, with zero phase, so the resampled channels are not delayed:

* :func:`decimate` keeps every q-th sample after an anti-alias low-pass, the
  filters of scipy's ``decimate`` but with explicit end handling (table
  :data:`ANTI_ALIAS`): ``'fir'`` (default) is a centred (20q + 1)-tap Hamming-window
  FIR with gain 1/2 at ``f_N``, applied by ``resample_poly`` to the record
  extended past its ends by point reflection (``2 z_0 - z_k``, which keeps the end
  value and slope; scipy's own ``decimate`` pads with zeros there); ``'iir'`` is an
  order-8 Chebyshev I (0.05 dB ripple up to ``0.8·f_N``) run forwards and
  backwards (``sosfiltfilt``, the same odd extension over its settling time).
  The new time vector is ``time[::q]``, exactly on the old grid.
* :func:`resample` changes the rate by a rational factor ``up/down``
  (up-sample, Kaiser-window FIR low-pass, down-sample: scipy ``resample_poly``'s
  filter and arithmetic, :func:`kaiser_lowpass` and :func:`polyphase`, computed with
  numpy so that a resampling case does not import ``scipy.signal``, ≈ 0.5 s) on the
  same odd extension. The new grid starts at ``time[0]`` and stops inside the record.

The polyphase filter evaluates only the output samples kept: with the filter
``h`` of ``2L + 1`` taps centred on tap ``L``, output sample ``m`` (at input
position ``m·down/up``) is

.. math:: y_m = \sum_n x_n\, h_{m\,\mathrm{down} - n\,\mathrm{up} + L},

each sum taken in increasing ``n`` as scipy's ``upfirdn`` does.

A component that is still oscillating at a record end (a vibration, say) leaves
a short transient there whatever the extension; signals that start and end in
steady flight come through unchanged.

Both keep the record's start time and never extend past its end, and record what
they did in ``metadata['preprocessing']``. Use :func:`propose_sample_rate` for
the rate.

References
----------
Crochiere, R. E. and Rabiner, L. R., *Multirate Digital Signal Processing*,
Prentice-Hall 1983. Klein, V. and Morelli, E. A., *Aircraft System
Identification*, AIAA 2006, sec. 9.4 (data sampling and anti-alias filtering).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import OptionError
from aerosid.preprocess._checks import choice, positive, uniform_dt

__all__ = ["ANTI_ALIAS", "decimate", "kaiser_lowpass", "polyphase", "resample"]

def _odd_extend(v: np.ndarray, p: int) -> np.ndarray:
    """Point-reflect ``p`` samples about each end value (keeps value and slope)."""
    return np.pad(v, ((p, p), (0, 0)), mode="reflect", reflect_type="odd")


def kaiser_lowpass(up: int, down: int, beta: float = 5.0) -> np.ndarray:
    """Anti-alias FIR of a rate change ``up/down``: scipy ``resample_poly``'s default design.

    A windowed sinc of ``20 max(up, down) + 1`` taps with cut-off ``1/max(up, down)``
    of the Nyquist frequency, a Kaiser window of shape ``beta``, unit gain at zero
    frequency, multiplied by ``up`` (the gain lost to the zero stuffing).

    Parameters
    ----------
    up, down : int
        The rate change, a reduced fraction.
    beta : float
        Kaiser window shape (5: side lobes ≈ −37 dB).

    Returns
    -------
    ndarray, shape (20 max(up, down) + 1,)
        Taps, centred on the middle one.
    """
    from scipy.special import i0  # the Kaiser window's Bessel function (scipy.signal: ~0.5 s)

    max_rate = max(up, down)
    half = 10 * max_rate
    cutoff = 1.0 / max_rate
    k = np.arange(2 * half + 1, dtype=np.float64)
    h = cutoff * np.sinc(cutoff * (k - half))
    h *= i0(beta * np.sqrt(1 - ((k - half) / half) ** 2.0)) / i0(np.float64(beta))
    return h / np.sum(h) * up


def polyphase(values: np.ndarray, taps: np.ndarray, up: int, down: int,
              first: int, count: int) -> np.ndarray:
    """Up-sample by ``up``, filter with ``taps``, down-sample by ``down``: outputs ``first..``.

    Parameters
    ----------
    values : ndarray, shape (n, m)
        Input samples (zero outside the record).
    taps : ndarray, shape (2L + 1,)
        FIR at the up-sampled rate, centred on tap ``L`` (zero phase).
    up, down : int
        The rate change.
    first, count : int
        The output samples wanted, ``first .. first + count - 1`` (sample ``j`` at input
        position ``j·down/up``).

    Returns
    -------
    ndarray, shape (count, m)
        The equation of the module docstring.
    """
    half = (taps.size - 1) // 2
    per_phase = -(-taps.size // up)                      # taps per polyphase branch
    h = np.concatenate([taps, np.zeros(per_phase * up - taps.size)])
    top = np.arange(first, first + count) * down + half  # tap index of input sample 0
    last = top // up                                      # the last input sample reached
    phase = top - last * up
    out = np.zeros((count, values.shape[1]))
    for j in range(per_phase - 1, -1, -1):               # increasing input sample
        n = last - j
        inside = (n >= 0) & (n < values.shape[0])
        out += np.where(inside, h[phase + j * up], 0.0)[:, None] * values[
            np.clip(n, 0, values.shape[0] - 1)]
    return out


def _polyphase_extended(v: np.ndarray, up: int, down: int, taps: np.ndarray) -> np.ndarray:
    """:func:`polyphase` on the odd-extended record; output sample m is at input m·down/up.

    The extension is a multiple of ``down`` input samples and longer than the filter's
    half-length, so the filter never reaches past it.
    """
    p = down * int(np.ceil(((taps.size - 1) // 2 // up + 1) / down))
    return polyphase(_odd_extend(v, p), taps, up, down, p * up // down,
                     int(np.ceil(v.shape[0] * up / down)))


def _fir_decimate(v: np.ndarray, q: int) -> np.ndarray:
    from scipy.signal import firwin  # on use: scipy.signal takes ~0.5 s to import

    return _polyphase_extended(v, 1, q, firwin(20 * q + 1, 1.0 / q, window="hamming"))


def _iir_decimate(v: np.ndarray, q: int) -> np.ndarray:
    from scipy import signal  # on use: scipy.signal takes ~0.5 s to import

    sos = signal.cheby1(8, 0.05, 0.8 / q, output="sos")
    padlen = 3 * (2 * sos.shape[0] + 1)
    if v.shape[0] <= padlen:
        raise OptionError(
            f"decimate: ftype='iir' needs more than {padlen} samples, the record has "
            f"{v.shape[0]}; use ftype='fir'"
        )
    # pad by the filter's settling time (about 20 q samples), within the record
    padlen = min(v.shape[0] - 1, padlen + 20 * q)
    return signal.sosfiltfilt(sos, v, axis=0, padlen=padlen)[::q]


#: decimate ``ftype`` -> anti-alias kernel f(values (n, m), q) -> values at time[::q]
ANTI_ALIAS = {"fir": _fir_decimate, "iir": _iir_decimate}


def _new_data(data: FlightData, time, values, note: str) -> FlightData:
    md = dict(data.metadata)
    md["preprocessing"] = (*md.get("preprocessing", ()), note)
    return FlightData(time, values, data.channels, md, data.allow_nonfinite)


def decimate(data: FlightData, factor: int, *, ftype: str = "fir") -> FlightData:
    """Keep every ``factor``-th sample after a zero-phase anti-alias low-pass.

    Parameters
    ----------
    data : FlightData
        Uniformly sampled maneuver; all channels are decimated.
    factor : int
        Decimation factor q ≥ 1 (new sample interval ``q * dt``).
    ftype : {'fir', 'iir'}
        Anti-alias filter of scipy ``decimate`` (:data:`ANTI_ALIAS`).

    Returns
    -------
    FlightData
        ``time[::q]`` and the filtered channels at those samples.
    """
    if int(factor) != factor or factor < 1:
        raise OptionError(f"decimate: factor must be a positive integer, got {factor!r}")
    factor = int(factor)
    kernel = choice(ftype, ANTI_ALIAS, "decimate", "ftype")
    uniform_dt(data.time, "decimate")
    if factor == 1:
        return data
    y = kernel(np.asarray(data.values), factor)
    return _new_data(data, data.time[::factor], y,
                     f"decimated by {factor} ({ftype} anti-alias filter)")


def resample(data: FlightData, rate_hz: float, *, max_denominator: int = 1000) -> FlightData:
    """Resample all channels to ``rate_hz`` with a polyphase anti-alias filter.

    Parameters
    ----------
    data : FlightData
        Uniformly sampled maneuver.
    rate_hz : float
        New sample rate [Hz]; realised as ``current * up / down`` with the
        fraction limited to ``max_denominator`` (the actual rate is in the note).

    Returns
    -------
    FlightData
        Time ``t0 + k / rate`` for every k inside the record.
    """
    rate_hz = positive(rate_hz, "resample", "rate_hz")
    t, dt = uniform_dt(data.time, "resample")
    ratio = Fraction(rate_hz * dt).limit_denominator(max_denominator)
    if ratio == 0:
        raise OptionError(f"resample: rate_hz = {rate_hz:g} Hz is too low for dt = {dt:g} s")
    up, down = ratio.numerator, ratio.denominator
    if up == down:
        return data
    y = _polyphase_extended(np.asarray(data.values), up, down, kaiser_lowpass(up, down))
    new_dt = dt * down / up
    k = np.arange(y.shape[0])
    keep = k * new_dt <= (t[-1] - t[0]) * (1 + 1e-12) + 1e-12
    t_new = t[0] + new_dt * k[keep]
    if t_new.size < 2:
        raise OptionError(
            f"resample: rate_hz = {rate_hz:g} Hz leaves fewer than 2 samples in the record"
        )
    return _new_data(data, t_new, y[keep],
                     f"resampled to {1.0 / new_dt:.6g} Hz (polyphase {up}/{down})")
