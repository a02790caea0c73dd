"""Spectra of flight-data channels and a sample-rate proposal.

* :func:`psd` — one-sided power spectral density by Welch's method (:func:`welch`,
  numpy alone: ``scipy.signal.welch``'s estimate to rounding, without the ≈ 1 s import
  of ``scipy.signal``): the record is cut into overlapping segments, each detrended and
  windowed, and their periodograms are averaged, trading frequency resolution
  ``1 / segment_s`` for variance. Units: ``unit² / Hz``; integrating the density
  over frequency gives the variance of the detrended signal (Parseval).
* :func:`fourier_coefficients` — the finite Fourier transform at any frequencies,

  .. math:: \\tilde x(f) = \\Delta t \\sum_{j=0}^{N-1} x_j\\, e^{-i 2\\pi f t_j},

  the Euler approximation of :math:`\\int_0^T x(t) e^{-i 2\\pi f t} dt` used by
  frequency-domain estimation (Klein & Morelli 2006, sec. 7.2).
* :func:`significant_frequency` and :func:`propose_sample_rate` — the
  gliding-vehicle study resamples over-sampled flight data at the rate whose
  Nyquist frequency covers the highest significant frequency of all the channels
  that enter the estimation, read from their PSDs. Here the significant frequency
  of a channel is the frequency below which ``energy_fraction`` (default 99 %) of
  the power of its linearly detrended signal lies, and the proposed rate is
  ``2 * margin * max(f_sig)``; ``margin`` (default 1.25) keeps the significant band
  below 0.8 of the new Nyquist frequency, where the anti-alias filters of
  :func:`aerosid.preprocess.decimate` still pass the signal.

References
----------
Welch, P. D., "The use of the fast Fourier transform for the estimation of power
spectra", *IEEE Trans. Audio Electroacoust.* 15(2), 1967. Klein, V. and Morelli,
E. A., *Aircraft System Identification*, AIAA 2006, ch. 7 and 11. Kutluay,
Mahmutyazıcıoğlu and Platin, AIAA 2009-5724 (PSD-based resampling).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import OptionError
from aerosid.preprocess._checks import as_columns, positive, shaped, uniform_dt

__all__ = [
    "PowerSpectrum",
    "RateProposal",
    "fourier_coefficients",
    "propose_sample_rate",
    "psd",
    "significant_frequency",
    "welch",
]


@dataclass(frozen=True, eq=False)
class PowerSpectrum:
    """One-sided power spectral density.

    Attributes
    ----------
    frequency : ndarray, shape (nf,)
        Frequencies [Hz], 0 … Nyquist.
    density : ndarray, shape (nf,) or (nf, m)
        PSD [unit²/Hz] per channel.
    segment_s : float
        Welch segment length [s] (frequency resolution ``1 / segment_s``).
    """

    frequency: np.ndarray
    density: np.ndarray
    segment_s: float


def _periodic_window(window: str, n: int) -> np.ndarray:
    """The periodic (DFT-even) window of ``n`` samples: Hann by numpy, any other name by
    ``scipy.signal.get_window`` (imported only then: importing ``scipy.signal`` costs ≈ 1 s)."""
    if window in ("hann", "hann_periodic"):
        return 0.5 + 0.5 * np.cos(np.linspace(-np.pi, np.pi, n + 1)[:-1])
    from scipy.signal import get_window

    try:
        return np.asarray(get_window(window, n, fftbins=True), dtype=np.float64)
    except ValueError as exc:
        raise OptionError(f"psd: unknown window {window!r} ({exc})") from None


def _segments_detrended(v: np.ndarray, nper: int, step: int, detrend: str) -> np.ndarray:
    """Segments ``v[s:s + nper]`` for ``s = 0, step, …`` (all that fit), each with its
    least-squares straight line ``a k / nper + b`` (k = 1 … nper) removed (``detrend``
    ``'linear'``) or its mean (``'constant'``); shape (n_segments, nper, m).

    One least-squares solve per segment, all channels at once, as scipy's
    ``detrend('linear')`` does inside ``welch``: solving all segments together rounds
    differently, and bins 1e-13 below a spectrum's peak keep only ≈ 9 digits.
    """
    starts = range(0, v.shape[0] - nper + 1, step)
    if detrend == "constant":
        segments = np.stack([v[s:s + nper] for s in starts])
        return segments - segments.mean(axis=1, keepdims=True)
    if detrend != "linear":
        raise OptionError(f"psd: detrend must be 'linear' or 'constant', got {detrend!r}")
    A = np.ones((nper, 2))
    A[:, 0] = np.arange(1, nper + 1) / nper
    return np.stack([v[s:s + nper] - A @ np.linalg.lstsq(A, v[s:s + nper], rcond=None)[0]
                     for s in starts])


def welch(v: np.ndarray, dt: float, nper: int, noverlap: int, window: str = "hann",
          detrend: str = "linear") -> tuple[np.ndarray, np.ndarray]:
    """Welch's one-sided PSD of the columns of ``v``, detrended per segment.

    The estimate of ``scipy.signal.welch(v, 1 / dt, window, nper, noverlap,
    detrend=detrend, axis=0)`` (mean of the segments' periodograms, density scaling),
    computed with numpy alone in the same order of operations, so that the two agree
    to rounding (≈ 1e-15 relative, also in bins 1e-13 below the peak).

    Parameters
    ----------
    v : ndarray, shape (n, m)
        Signals, one column per channel.
    dt : float
        Sample interval [s].
    nper, noverlap : int
        Samples per segment (``2 <= nper <= n``) and shared by consecutive segments
        (``0 <= noverlap < nper``).
    window : str
        ``'hann'`` (periodic) or any name ``scipy.signal.get_window`` knows.
    detrend : {'linear', 'constant'}
        Each segment's least-squares line, or its mean, removed before its periodogram.

    Returns
    -------
    frequency : ndarray, shape (nper // 2 + 1,)
        [Hz].
    density : ndarray, shape (nper // 2 + 1, m)
        [unit²/Hz].
    """
    w = _periodic_window(window, nper)
    fs = 1.0 / dt
    w = w * (1.0 / np.sqrt(sum(w ** 2) / (1.0 / fs)))  # density scaling, rounded as scipy's
    spec = np.fft.rfft(w[:, None] * _segments_detrended(v, nper, nper - noverlap, detrend),
                        axis=1)
    p = (spec * spec.conj()).real
    p[:, 1:None if nper % 2 else -1] *= 2.0       # one-sided: all but DC (and Nyquist)
    return np.fft.rfftfreq(nper, 1.0 / fs), p.mean(axis=0)


def _welch(v: np.ndarray, dt: float, segment_s, overlap: float, window: str):
    n = v.shape[0]
    if segment_s is None:
        nper = max(16, n // 4)
    else:
        nper = int(round(positive(segment_s, "psd", "segment_s") / dt))
    nper = min(nper, n)
    if nper < 2:
        raise OptionError(f"psd: segment_s = {segment_s!r} s is shorter than two samples")
    if not 0.0 <= overlap < 1.0:
        raise OptionError(f"psd: overlap must be in [0, 1), got {overlap!r}")
    f, p = welch(v, dt, nper, int(overlap * nper), window)
    return f, p, nper * dt


def psd(time, values, *, segment_s: float | None = None, overlap: float = 0.5,
        window: str = "hann") -> PowerSpectrum:
    """Welch power spectral density of uniformly sampled signals.

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniform time [s].
    values : array_like, shape (n,) or (n, m)
        Signals, one column per channel.
    segment_s : float, optional
        Segment length [s]; default a quarter of the record (at least 16 samples).
    overlap : float
        Fraction of a segment shared with the next (default 0.5).
    window : str
        Window name understood by scipy (default ``'hann'``).

    Returns
    -------
    PowerSpectrum
    """
    t, dt = uniform_dt(time, "psd", min_samples=16)
    v, one_d = as_columns(values, t.size, "psd")
    f, p, seg = _welch(v, dt, segment_s, overlap, window)
    return PowerSpectrum(frequency=f, density=shaped(p, one_d), segment_s=seg)


def fourier_coefficients(time, values, frequency) -> np.ndarray:
    """Finite Fourier transform ``dt * sum(x_j exp(-i 2 pi f t_j))`` at ``frequency`` [Hz].

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniform time [s]; ``t_j`` are measured from ``time[0]``.
    values : array_like, shape (n,) or (n, m)
        Signals.
    frequency : array_like, shape (nf,)
        Frequencies [Hz], any spacing (e.g. the band of a frequency-domain fit).

    Returns
    -------
    ndarray of complex, shape (nf,) or (nf, m)
        Fourier coefficients [unit·s].
    """
    t, dt = uniform_dt(time, "fourier_coefficients")
    v, one_d = as_columns(values, t.size, "fourier_coefficients")
    f = np.atleast_1d(np.asarray(frequency, dtype=np.float64))
    if f.ndim != 1 or not np.all(np.isfinite(f)):
        raise OptionError("fourier_coefficients: frequency must be a 1-D vector of finite Hz")
    kernel = np.exp(-2j * np.pi * np.outer(f, t - t[0]))
    return shaped(dt * (kernel @ v), one_d)


def _significant(f: np.ndarray, p: np.ndarray, fraction: float) -> np.ndarray:
    """Lowest frequency below which ``fraction`` of each column's power lies."""
    cum = np.cumsum(p, axis=0)
    total = cum[-1]
    idx = np.argmax(cum >= fraction * total, axis=0)
    return np.where(total > 0, f[idx], 0.0)


def significant_frequency(time, values, *, energy_fraction: float = 0.99,
                          segment_s: float | None = None):
    """Highest significant frequency [Hz] of each channel (see the module docstring).

    Returns a float for 1-D ``values``, an ndarray of shape (m,) otherwise.
    """
    if not 0.0 < energy_fraction < 1.0:
        raise OptionError(
            f"significant_frequency: energy_fraction must be in (0, 1), got {energy_fraction!r}"
        )
    t, dt = uniform_dt(time, "significant_frequency", min_samples=16)
    v, one_d = as_columns(values, t.size, "significant_frequency")
    f, p, _ = _welch(v, dt, segment_s, 0.5, "hann")
    fs = _significant(f, p, energy_fraction)
    return float(fs[0]) if one_d else fs


@dataclass(frozen=True)
class RateProposal:
    """A proposed sample rate for resampling before estimation.

    Attributes
    ----------
    sample_rate_hz : float
        Proposed rate ``2 * margin * max(significant_hz)`` [Hz], at most the current rate.
    current_rate_hz : float
        Rate of the data [Hz].
    decimation_factor : int
        Largest integer q with ``current / q >= sample_rate_hz`` (for :func:`decimate`).
    significant_hz : Mapping[str, float]
        Highest significant frequency of each channel [Hz].
    limiting_channel : str
        The channel with the highest significant frequency.
    """

    sample_rate_hz: float
    current_rate_hz: float
    decimation_factor: int
    significant_hz: Mapping[str, float]
    limiting_channel: str


def propose_sample_rate(
    data: FlightData,
    names: Sequence[str],
    *,
    energy_fraction: float = 0.99,
    margin: float = 1.25,
    segment_s: float | None = None,
) -> RateProposal:
    """Propose a resampling rate from the highest significant frequency of ``names``.

    Parameters
    ----------
    data : FlightData
        Uniformly sampled maneuver.
    names : sequence of str
        Channels that enter the estimation (e.g. the in-flight coefficients).
    energy_fraction : float
        Fraction of each channel's detrended power that must lie below its
        significant frequency (default 0.99).
    margin : float
        Nyquist frequency of the new rate divided by the highest significant
        frequency (default 1.25, ≥ 1).

    Returns
    -------
    RateProposal
    """
    names = [names] if isinstance(names, str) else list(names)
    if not names:
        raise OptionError("propose_sample_rate: names must list at least one channel")
    margin = positive(margin, "propose_sample_rate", "margin")
    if margin < 1.0:
        raise OptionError(f"propose_sample_rate: margin must be >= 1, got {margin!r}")
    fsig = np.atleast_1d(significant_frequency(
        data.time, data.matrix(names), energy_fraction=energy_fraction, segment_s=segment_s))
    current = 1.0 / data.dt
    j = int(np.argmax(fsig))
    rate = min(current, 2.0 * margin * float(fsig[j]))
    rate = rate if rate > 0 else current
    q = max(1, int(np.floor(current / rate * (1 + 1e-9))))
    return RateProposal(
        sample_rate_hz=rate,
        current_rate_hz=current,
        decimation_factor=q,
        significant_hz={n: float(x) for n, x in zip(names, fsig, strict=True)},
        limiting_channel=names[j],
    )
