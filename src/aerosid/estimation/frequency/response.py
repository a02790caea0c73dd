r"""Frequency responses from flight data: SISO and MISO, coherence, composite windows.

**Spectral estimates** (Welch; Bendat & Piersol 2010, ch. 9): the record is cut into
segments of ``window_s`` seconds overlapping by ``overlap``; each is linearly
detrended, Hann-windowed and Fourier transformed at the analysis frequencies (any
frequencies, e.g. log-spaced; the windowed sum is evaluated directly), and the
cross-spectral matrix of inputs and outputs is averaged over the segments,
:math:`G = \frac{2}{n_d}\sum_s \tilde w_s^H\tilde w_s` (one-sided, scaled by the
window energy).

**MISO responses** (conditioned responses): with inputs :math:`x` (q of them, maybe
correlated) and an output :math:`y`, :math:`H = G_{xx}^{-1}G_{xy}` gives each
input's response with the others' contribution removed; the **multiple coherence**
is :math:`\gamma^2_{y:x} = G_{xy}^H G_{xx}^{-1} G_{xy}/G_{yy}` and the **partial
coherence** of input i, conditioned on the other inputs, is
:math:`|P_{iy}|^2/(P_{ii}P_{yy})` with :math:`P` the inverse of the augmented
spectral matrix of :math:`[x, y]`. For one input both reduce to the ordinary
coherence :math:`|G_{xy}|^2/(G_{xx}G_{yy})`.

**Random error**: the residual spectrum :math:`G_{nn} = (1-\gamma^2_{y:x})G_{yy}`
gives the standard deviation of each response component,
:math:`\sigma_{|H_i|} = \sqrt{G_{nn}[G_{xx}^{-1}]_{ii}/(2 n_e)}`, with
:math:`n_e = n_d - q + 1` and :math:`n_d` the equivalent number of independent
averages of overlapped Hann segments (Welch 1967). The normalised random error
:math:`\varepsilon = \sigma_{|H|}/|H|` is, for one input,
:math:`\sqrt{1-\gamma^2}/(|\gamma|\sqrt{2n_d})` (Bendat & Piersol); it is also
the phase standard deviation in radians.

**Composite window** (the idea of CIFER's composite windowing, Tischler & Remple
2012, ch. 7): long windows resolve low frequencies, short windows average more and
are less noisy at high frequencies. Responses from several window lengths are
combined at every frequency with weights :math:`1/\sigma^2` (inverse variance),
each window used only above :math:`2/T_w` and, going from the longest window to
the shortest, only where its response agrees with the composite of the longer
ones within :math:`3\sigma` (a short window's resolution bias at a sharp
resonance is not averaged in). The windows see the same data, so their errors are
correlated: the composite error is the weighted mean of the windows' errors
(the bound for fully correlated errors, never below the best window's), and
the composite coherence the weighted mean of theirs.

References
----------
Bendat, J. S. and Piersol, A. G., *Random Data*, 4th ed., Wiley 2010, ch. 7 and 9.
Tischler, M. B. and Remple, R. K., *Aircraft and Rotorcraft System Identification*,
2nd ed., AIAA 2012, ch. 7-9. Welch, P. D., *IEEE Trans. Audio Electroacoust.* 15(2), 1967.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import signal

from aerosid.data import FlightData, frozen_array
from aerosid.errors import ChannelError, OptionError
from aerosid.estimation.frequency._spectra import frequency_grid
from aerosid.estimation.frequency.results import complex_json
from aerosid.estimation.results import jsonable

__all__ = ["FrequencyResponse", "frequency_response", "log_frequencies"]


def log_frequencies(lo: float, hi: float, n: int = 100) -> np.ndarray:
    """``n`` logarithmically spaced frequencies from ``lo`` to ``hi`` [Hz]."""
    if not (0 < lo < hi) or int(n) < 2:
        raise OptionError(f"log_frequencies: need 0 < lo < hi and n >= 2, got {lo}, {hi}, {n}")
    return np.geomspace(lo, hi, int(n))


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """Frequency responses of outputs to inputs, with coherence and random error.

    Attributes
    ----------
    frequency : ndarray, shape (nf,)
        [Hz].
    inputs, outputs : tuple of str
    response : ndarray of complex, shape (nf, ny, nu)
        :math:`H_{yu}(f)` [output unit / input unit] (NaN where no window is valid).
    coherence : ndarray, shape (nf, ny)
        Multiple coherence of every output with all inputs (ordinary for one input).
    partial_coherence : ndarray, shape (nf, ny, nu)
        Partial coherence of each input with each output (ordinary for one input).
    random_error : ndarray, shape (nf, ny, nu)
        Normalised random error :math:`\\sigma_{|H|}/|H|` (also the phase std [rad]).
    window_s : tuple of float
        Window lengths combined [s].
    averages : tuple of float
        Equivalent number of independent averages of every window.
    options : mapping
    """

    frequency: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    response: np.ndarray
    coherence: np.ndarray
    partial_coherence: np.ndarray
    random_error: np.ndarray
    window_s: tuple[float, ...]
    averages: tuple[float, ...]
    options: dict[str, Any] = field(default_factory=dict)

    _ARRAYS = ("frequency", "response", "coherence", "partial_coherence", "random_error")

    def __post_init__(self):
        for name in self._ARRAYS:
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        for name in ("inputs", "outputs", "window_s", "averages"):
            object.__setattr__(self, name, tuple(getattr(self, name)))

    @property
    def magnitude_db(self) -> np.ndarray:
        """:math:`20\\log_{10}|H|` [dB], shape (nf, ny, nu)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase [deg], unwrapped along frequency, shape (nf, ny, nu)."""
        ph = np.angle(self.response)
        ok = np.isfinite(ph)
        out = np.full(ph.shape, np.nan)
        for idx in np.ndindex(ph.shape[1:]):
            col = ok[(slice(None), *idx)]
            out[(col, *idx)] = np.unwrap(ph[(col, *idx)])
        return np.degrees(out)

    def pair(self, output: str, input: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(H, coherence, random_error)`` of one output/input pair, each shape (nf,)."""
        try:
            i, j = self.outputs.index(output), self.inputs.index(input)
        except ValueError:
            raise ChannelError(f"no response {output}/{input}; outputs {self.outputs}, "
                               f"inputs {self.inputs}") from None
        coh = self.coherence[:, i] if len(self.inputs) == 1 else self.partial_coherence[:, i, j]
        return self.response[:, i, j], coh, self.random_error[:, i, j]

    def summary(self) -> str:
        lines = [f"frequency response: {', '.join(self.outputs)} / {', '.join(self.inputs)}, "
                 f"{self.frequency.size} frequencies {self.frequency[0]:.4g}-"
                 f"{self.frequency[-1]:.4g} Hz, windows "
                 + ", ".join(f"{w:g} s ({n:.1f} avg.)" for w, n in
                             zip(self.window_s, self.averages, strict=True))]
        for i, o in enumerate(self.outputs):
            good = np.nanmean(self.coherence[:, i] >= 0.6)
            lines.append(f"{o}: multiple coherence >= 0.6 at {100 * good:.0f} % of frequencies")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": "FrequencyResponse", "inputs": list(self.inputs),
                               "outputs": list(self.outputs), "window_s": list(self.window_s),
                               "averages": list(self.averages),
                               "options": jsonable(self.options)}
        for name in self._ARRAYS:
            a = getattr(self, name)
            out[name] = complex_json(np.where(np.isfinite(a), a, np.nan))
        return jsonable(out)

    def table(self) -> tuple[list[str], np.ndarray]:
        """Columns and rows for a CSV: frequency, then per pair |H| dB, phase, coherence, ε."""
        cols, data = ["frequency_hz"], [self.frequency]
        mag, ph = self.magnitude_db, self.phase_deg
        for i, o in enumerate(self.outputs):
            for j, u in enumerate(self.inputs):
                _, coh, err = self.pair(o, u)
                cols += [f"{o}/{u} magnitude_db", f"{o}/{u} phase_deg",
                         f"{o}/{u} coherence", f"{o}/{u} random_error"]
                data += [mag[:, i, j], ph[:, i, j], coh, err]
            if len(self.inputs) > 1:
                cols.append(f"{o} multiple_coherence")
                data.append(self.coherence[:, i])
        return cols, np.column_stack(data)


def _equivalent_averages(window: np.ndarray, n_seg: int, step: int) -> float:
    """Welch's equivalent number of independent averages of overlapped segments."""
    w2 = float(window @ window)
    total = 1.0
    for lag in range(1, n_seg):
        shift = lag * step
        if shift >= window.size:
            break
        rho = float(window[:-shift] @ window[shift:]) / w2
        total += 2.0 * (1.0 - lag / n_seg) * rho * rho
    return n_seg / total


def _spectral_matrix(v: np.ndarray, dt: float, f: np.ndarray, n_win: int, overlap: float):
    """Averaged one-sided cross-spectral matrix (nf, m, m) and the equivalent averages."""
    step = max(1, int(round(n_win * (1.0 - overlap))))
    starts = range(0, v.shape[0] - n_win + 1, step)
    window = signal.windows.hann(n_win, sym=False)
    kernel = np.exp(-2j * np.pi * np.outer(f, np.arange(n_win) * dt))   # (nf, n_win)
    G = np.zeros((f.size, v.shape[1], v.shape[1]), dtype=complex)
    n_seg = 0
    for s in starts:
        seg = signal.detrend(v[s:s + n_win], axis=0, type="linear") * window[:, None]
        X = kernel @ seg                                                  # (nf, m)
        G += X[:, :, None].conj() * X[:, None, :]
        n_seg += 1
    scale = 2.0 * dt / (float(window @ window) * n_seg)
    return G * scale, _equivalent_averages(window, n_seg, step)


def _miso(G: np.ndarray, q: int, n_avg: float):
    """Responses, multiple/partial coherence and random error from G of [x (q), y (ny)]."""
    Gxx, Gxy = G[:, :q, :q], G[:, :q, q:]
    gyy = np.real(np.einsum("kii->ki", G[:, q:, q:]))
    Gxx_inv = np.linalg.inv(Gxx)
    H = np.einsum("kij,kjy->kyi", Gxx_inv, Gxy)                         # (nf, ny, q)
    explained = np.real(np.einsum("kiy,kij,kjy->ky", Gxy.conj(), Gxx_inv, Gxy))
    coh = np.clip(explained / gyy, 0.0, 1.0)
    ny = G.shape[1] - q
    partial = np.empty((G.shape[0], ny, q))
    for j in range(ny):
        idx = [*range(q), q + j]
        P = np.linalg.inv(G[:, idx][:, :, idx])
        pii = np.real(np.einsum("kii->ki", P[:, :q, :q]))
        partial[:, j] = np.abs(P[:, :q, q]) ** 2 / (pii * np.real(P[:, q, q])[:, None])
    n_eff = max(n_avg - q + 1, 1.0)
    gnn = (1.0 - coh) * gyy                                              # (nf, ny)
    diag = np.real(np.einsum("kii->ki", Gxx_inv))                        # (nf, q)
    sigma = np.sqrt(gnn[:, :, None] * diag[:, None, :] / (2.0 * n_eff))
    with np.errstate(divide="ignore", invalid="ignore"):
        err = sigma / np.abs(H)
    return H, coh, np.clip(partial, 0.0, 1.0), err, sigma


def frequency_response(
    data: FlightData,
    inputs: Sequence[str],
    outputs: Sequence[str],
    *,
    frequency=None,
    band=None,
    points: int = 100,
    window_s: float | Sequence[float] | None = None,
    overlap: float = 0.5,
) -> FrequencyResponse:
    """Frequency responses of ``outputs`` to ``inputs`` with coherence and random error.

    Parameters
    ----------
    data : FlightData
        One uniformly sampled record (frequency sweeps, multisines, ...).
    inputs, outputs : sequence of str
        Channel names; several inputs give conditioned (MISO) responses.
    frequency : array_like, optional
        Analysis frequencies [Hz] (> 0).
    band : (float, float), optional
        Instead: ``points`` log-spaced frequencies over ``band`` [Hz]; default from
        ``2 / max(window_s)`` to a fifth of the sample rate.
    points : int
        Number of frequencies for ``band`` (default 100).
    window_s : float or sequence of float, optional
        Window length(s) [s]; several are combined (composite window). Default:
        a quarter and an eighth of the record.
    overlap : float
        Fraction of a window shared with the next, in [0, 0.9] (default 0.5).

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    OptionError, ChannelError
    """
    where = "frequency_response"
    if not isinstance(data, FlightData):
        raise OptionError(f"{where}: data must be one FlightData")
    inputs = [inputs] if isinstance(inputs, str) else list(inputs)
    outputs = [outputs] if isinstance(outputs, str) else list(outputs)
    if not inputs or not outputs:
        raise OptionError(f"{where}: give at least one input and one output")
    missing = [c for c in inputs + outputs if c not in data]
    if missing:
        raise ChannelError(f"{where}: no channel(s) {missing}; channels: {', '.join(data.names)}")
    if not 0.0 <= overlap <= 0.9:
        raise OptionError(f"{where}: overlap must be in [0, 0.9], got {overlap!r}")
    dt, span = data.dt, data.time[-1] - data.time[0]
    windows = (span / 4.0, span / 8.0) if window_s is None else tuple(
        np.atleast_1d(np.asarray(window_s, dtype=float)))
    if any(not (8 * dt <= w <= span) for w in windows):
        raise OptionError(f"{where}: window lengths must be between 8 samples and the record "
                          f"length {span:g} s, got {windows}")
    if frequency is None:
        lo, hi = band if band is not None else (2.0 / max(windows), 0.2 / dt)
        f = frequency_grid(where, log_frequencies(lo, hi, points))
    else:
        if band is not None:
            raise OptionError(f"{where}: give frequency= or band=, not both")
        f = frequency_grid(where, frequency)
    if f.max() > 0.5 / dt:
        raise OptionError(f"{where}: {f.max():g} Hz is above the Nyquist frequency")
    v = data.matrix(inputs + outputs)
    q = len(inputs)
    num = np.zeros((f.size, len(outputs), q), dtype=complex)
    wsum = np.zeros((f.size, len(outputs), q))
    sig_num = np.zeros((f.size, len(outputs), q))
    coh_num = np.zeros((f.size, len(outputs)))
    part_num = np.zeros((f.size, len(outputs), q))
    averages = []
    for w in sorted(windows, reverse=True):
        G, n_avg = _spectral_matrix(v, dt, f, int(round(w / dt)), overlap)
        averages.append(n_avg)
        H, coh, partial, _, sigma = _miso(G, q, n_avg)
        valid = (f >= 2.0 / w)[:, None, None] & np.isfinite(sigma) & (sigma > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            so_far = np.where(wsum > 0, num / wsum, np.nan)
            agree = np.abs(H - so_far) <= 3.0 * np.hypot(sigma, sig_num / wsum)
        valid &= (wsum == 0) | agree               # no resolution bias against longer windows
        weight = np.where(valid, 1.0 / np.where(valid, sigma, 1.0) ** 2, 0.0)
        num += weight * np.where(valid, H, 0)
        sig_num += weight * np.where(valid, sigma, 0)
        wsum += weight
        wy = weight.mean(axis=2)
        coh_num += wy * coh
        part_num += weight * partial
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(wsum > 0, num / wsum, np.nan)
        sigma = np.where(wsum > 0, sig_num / wsum, np.nan)
        coh = coh_num / wsum.mean(axis=2)
        partial = part_num / wsum
        err = sigma / np.abs(H)
    return FrequencyResponse(
        frequency=f, inputs=tuple(inputs), outputs=tuple(outputs), response=H,
        coherence=coh, partial_coherence=partial, random_error=err,
        window_s=tuple(sorted(windows, reverse=True)),
        averages=tuple(averages), options={"overlap": overlap})
