r"""Data collinearity: diagnostics and the "clipping" strategy for autopilot data.

Collinearity is "any situation where regressors are correlated at a high enough
level to cause problems in the parameter estimation" (Klein & Morelli 2006,
§5.4.1). Diagnostics, on the regressors centred and scaled to unit length
(constant columns dropped), :math:`\tilde X^T\tilde X = \mathrm{corr}(X)`:

- the regressor **correlation matrix**, pairs with |ρ| > 0.9 flagged;
- the **condition number** :math:`\kappa = \sigma_{\max}/\sigma_{\min}` of
  :math:`\tilde X` (values above ~10 indicate harmful collinearity, above ~100
  severe);
- the **variance inflation factors** :math:`\mathrm{VIF}_j = [\mathrm{corr}(X)^{-1}]_{jj}
  = 1/(1-R_j^2)`, with :math:`R_j^2` the R² of regressor ``j`` on the others
  (above ~10: collinear).

**Clipping** (Kutluay et al. 2009). Under an autopilot that holds trim, most of
a record carries no dynamic information: the regressors move together and the
coefficients are noise. Because equation-error regression treats every sample
separately, only the portions with dynamic content need be kept and
concatenated ("augmented" data). The excitation measure used here is the local
variance of the chosen channels over a sliding window of ``window`` seconds,
each normalised by the channel's variance over the whole record,

.. math::  e(t) = \frac1{n_c}\sum_c \frac{\operatorname{var}_{[t-w/2,\,t+w/2]}(x_c)}
                 {\operatorname{var}(x_c)},

and the samples with :math:`e(t) \ge` ``threshold`` are kept (gaps shorter than
``min_gap`` closed, segments shorter than ``min_duration`` dropped); or the
caller gives the time windows. The *power gain* of a channel is the ratio of its
mean power (variance about the mean) in the clipped data to that in the whole
record; Welch PSD estimates before and after (:func:`coefficient_psd`) show the
same gain spectrally (the study reports ≈ 10).

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, §5.4.1.
Kutluay, Ü., Mahmutyazıcıoğlu, G. and Platin, B. E., AIAA 2009-5724, §II.
Belsley, D. A., Kuh, E. and Welsch, R. E., *Regression Diagnostics*, Wiley 1980.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from aerosid.errors import EstimationError, OptionError

__all__ = [
    "ClipResult",
    "CollinearityDiagnostics",
    "clip",
    "coefficient_psd",
    "collinearity_diagnostics",
    "condition_number",
    "excitation_energy",
    "regressor_correlation",
    "running_mean",
    "variance_inflation_factors",
]


def _scaled(X) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] < 3:
        raise EstimationError(f"collinearity: X must be 2-D with >= 3 rows, got shape {X.shape}")
    if not np.isfinite(X).all():
        raise EstimationError("collinearity: X has non-finite values")
    Xc = X - X.mean(axis=0)
    norms = np.sqrt(np.einsum("ij,ij->j", Xc, Xc))
    keep = norms > 1e-12 * max(1.0, float(np.max(np.abs(X), initial=0.0)))
    return Xc[:, keep] / norms[keep], keep


def regressor_correlation(X) -> np.ndarray:
    """Correlation matrix of the (non-constant) regressors, shape (m', m')."""
    Xs, _ = _scaled(X)
    return Xs.T @ Xs


def condition_number(X) -> float:
    """Condition number of the centred, unit-length-scaled regressors (constant dropped)."""
    Xs, _ = _scaled(X)
    if Xs.shape[1] == 0:
        return 1.0
    s = np.linalg.svd(Xs, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else np.inf


def variance_inflation_factors(X) -> np.ndarray:
    """VIF of every non-constant regressor, :math:`1/(1-R_j^2)` (inf when dependent)."""
    Xs, _ = _scaled(X)
    if Xs.shape[1] == 0:
        return np.empty(0)
    _, s, vt = np.linalg.svd(Xs, full_matrices=False)
    with np.errstate(divide="ignore"):
        inv_s2 = np.where(s > s[0] * 1e-13, 1.0 / s ** 2, np.inf)
    return np.einsum("kj,k->j", vt ** 2, inv_s2)


@dataclass(frozen=True, eq=False)
class CollinearityDiagnostics:
    """Collinearity diagnostics of a regressor set.

    Attributes
    ----------
    names : tuple of str
        Non-constant regressors analysed.
    correlation : ndarray, shape (m, m)
    condition_number : float
    vif : ndarray, shape (m,)
    high_pairs : tuple of (str, str, float)
        Pairs with |ρ| above ``limit``.
    limit : float
    """

    names: tuple[str, ...]
    correlation: np.ndarray
    condition_number: float
    vif: np.ndarray
    high_pairs: tuple[tuple[str, str, float], ...]
    limit: float = 0.9

    def summary(self) -> str:
        lines = [f"condition number {self.condition_number:.4g}", f"{'name':<18}{'VIF':>12}"]
        lines += [f"{n:<18}{v:>12.4g}" for n, v in zip(self.names, self.vif, strict=True)]
        if self.high_pairs:
            lines.append(f"|rho| > {self.limit:g}: " + ", ".join(
                f"({a}, {b}) {c:+.3f}" for a, b, c in self.high_pairs))
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"names": list(self.names), "correlation": self.correlation.tolist(),
                "condition_number": self.condition_number, "vif": self.vif.tolist(),
                "high_pairs": [list(p) for p in self.high_pairs], "limit": self.limit}


def collinearity_diagnostics(X, names: Sequence[str] | None = None, *,
                             limit: float = 0.9) -> CollinearityDiagnostics:
    """Correlation matrix, condition number, VIFs and |ρ| > ``limit`` pairs of regressors.

    Parameters
    ----------
    X : array_like, shape (N, m)
        Regressors; constant columns are ignored.
    names : sequence of str, optional
    limit : float
        Correlation magnitude flagged (Klein & Morelli's rule of thumb 0.9).
    """
    X = np.asarray(X, dtype=np.float64)
    if names is None:
        names = tuple(f"x{k + 1}" for k in range(X.shape[1] if X.ndim == 2 else 0))
    if X.ndim != 2 or len(names) != X.shape[1]:
        raise EstimationError("collinearity_diagnostics: names must match the columns of X")
    if not 0 < limit <= 1:
        raise OptionError(f"collinearity_diagnostics: limit must lie in (0, 1], got {limit!r}")
    Xs, keep = _scaled(X)
    kept = tuple(n for n, k in zip(names, keep, strict=True) if k)
    corr = Xs.T @ Xs
    i, j = np.triu_indices(len(kept), 1)
    sel = np.abs(corr[i, j]) > limit
    pairs = tuple((kept[a], kept[b], float(corr[a, b])) for a, b in
                  zip(i[sel], j[sel], strict=True))
    return CollinearityDiagnostics(kept, corr, condition_number(X[:, keep]),
                                   variance_inflation_factors(X[:, keep]), pairs, limit)


def coefficient_psd(time, values, *, segment_s: float | None = None):
    """Welch power spectral density of coefficients (or any channels).

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniform time [s].
    values : array_like, shape (n,) or (n, m)
    segment_s : float, optional
        Welch segment length [s] (default: an eighth of the record, at least 32 samples).

    Returns
    -------
    frequency : ndarray [Hz]
    psd : ndarray, shape (n_f,) or (n_f, m)
        One-sided PSD [unit²/Hz] of the mean-removed signals.
    """
    t = np.asarray(time, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.ndim != 1 or v.shape[0] != t.size or t.size < 8:
        raise EstimationError("coefficient_psd: values must have one row per time sample (>= 8)")
    dt = float(np.mean(np.diff(t)))
    if np.any(np.abs(np.diff(t) - dt) > 1e-6 * dt):
        raise EstimationError("coefficient_psd: time must be uniform (clipped data: use the "
                              "segments one by one or ClipResult.power_gain)")
    nper = min(int(round(segment_s / dt)) if segment_s else max(32, t.size // 8), t.size)
    from aerosid.preprocess.spectra import welch

    f, p = welch(v.reshape(t.size, -1), dt, nper, nper // 2, detrend="constant")
    return f, p.reshape(p.shape[:1] + v.shape[1:])


def running_mean(values: np.ndarray, size: int) -> np.ndarray:
    """Mean over ``size`` samples centred on each sample, the end samples repeated outwards.

    scipy ``ndimage.uniform_filter1d(values, size, axis=0, mode='nearest')`` to the bit
    (its running sum: the first window summed in order, then the sample entering added
    and the one leaving subtracted, each sum divided by ``size``), without importing
    ``scipy.ndimage`` (≈ 0.05 s).

    Parameters
    ----------
    values : ndarray, shape (n, m)
    size : int
        Window length [samples]; ``size // 2`` samples before the centre.

    Returns
    -------
    ndarray, shape (n, m)
    """
    before = size // 2
    line = np.concatenate([np.repeat(values[:1], before, axis=0), values,
                           np.repeat(values[-1:], size - before - 1, axis=0)])
    first = np.add.accumulate(line[:size], axis=0)[-1:]
    return np.add.accumulate(np.concatenate([first, line[size:] - line[:-size]]),
                             axis=0) / size


def excitation_energy(time, values, *, window: float) -> np.ndarray:
    """Normalised local variance e(t) of the module docstring, shape (n,)."""
    t = np.asarray(time, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    dt = float(np.mean(np.diff(t)))
    w = max(3, int(round(window / dt)))
    mean = running_mean(v, w)
    mean2 = running_mean(v * v, w)
    local = np.maximum(mean2 - mean * mean, 0.0)
    total = v.var(axis=0)
    total = np.where(total > 0, total, 1.0)
    return np.mean(local / total, axis=1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Start/stop (exclusive) index pairs of the True runs of ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


@dataclass(frozen=True, eq=False)
class ClipResult:
    """Data portions kept by :func:`clip`.

    Attributes
    ----------
    segments : tuple of FlightData
        The kept portions, in time order (pass them as a list to the estimators).
    windows : tuple of (float, float)
        Their time spans [s].
    mask : ndarray of bool, shape (n,)
        Kept samples of the original record.
    energy : ndarray, shape (n,)
        Excitation measure e(t) (NaN when user windows were given).
    power_gain : mapping str -> float
        Mean power in the kept data over mean power in the whole record, per channel.
    fraction : float
        Fraction of the samples kept.
    """

    segments: tuple
    windows: tuple[tuple[float, float], ...]
    mask: np.ndarray
    energy: np.ndarray
    power_gain: Mapping[str, float] = field(default_factory=dict)
    fraction: float = 1.0

    def summary(self) -> str:
        lines = [f"clipping: {len(self.segments)} segment(s), {100 * self.fraction:.1f} % of "
                 "the samples kept"]
        lines += [f"  {a:9.3f} .. {b:9.3f} s" for a, b in self.windows]
        lines += [f"  power gain {k}: {v:.3g}" for k, v in self.power_gain.items()]
        return "\n".join(lines)


def clip(
    data,
    *,
    channels: Sequence[str] | None = None,
    windows: Sequence[tuple[float, float]] | None = None,
    threshold: float = 1.0,
    window: float = 2.0,
    min_duration: float = 1.0,
    min_gap: float = 0.5,
    gain_channels: Sequence[str] | None = None,
) -> ClipResult:
    """Keep the portions of a record with dynamic content ("clipping").

    Parameters
    ----------
    data : FlightData
        Uniformly sampled maneuver.
    channels : sequence of str
        Channels whose excitation decides (e.g. the rates and the in-flight
        coefficients). Required unless ``windows`` is given.
    windows : sequence of (t_start, t_end), optional
        User time windows [s] instead of the energy threshold.
    threshold : float, default 1.0
        Keep samples whose normalised local variance e(t) is at least this (1 =
        as energetic as the record on average).
    window : float, default 2.0
        Sliding window for the local variance [s].
    min_duration : float, default 1.0
        Drop kept portions shorter than this [s].
    min_gap : float, default 0.5
        Close gaps shorter than this between kept portions [s].
    gain_channels : sequence of str, optional
        Channels for the power gain (default: ``channels``, or all channels).

    Returns
    -------
    ClipResult
    """
    n = data.n_samples
    t = data.time
    dt = data.dt
    if windows is not None:
        if channels is not None:
            raise OptionError("clip: give channels (energy threshold) or windows, not both")
        mask = np.zeros(n, dtype=bool)
        for k, w in enumerate(windows):
            if len(w) != 2 or not w[0] < w[1]:
                raise OptionError(f"clip: window {k} must be (t_start, t_end) with start < end")
            mask |= (t >= w[0] - 1e-9 * dt) & (t <= w[1] + 1e-9 * dt)
        energy = np.full(n, np.nan)
    else:
        if not channels:
            raise OptionError("clip: channels (for the excitation threshold) or windows needed")
        for name, v in (("threshold", threshold), ("window", window)):
            if not (np.isfinite(v) and v > 0):
                raise OptionError(f"clip: {name} must be positive, got {v!r}")
        if not data.is_uniform:
            raise EstimationError("clip: the excitation threshold needs uniform sampling")
        energy = excitation_energy(t, data.matrix(list(channels)), window=window)
        mask = energy >= threshold
        gap = int(round(min_gap / dt))
        for a, b in _runs(~mask):
            if a > 0 and b < n and b - a <= gap:
                mask[a:b] = True
        keep = int(round(min_duration / dt))
        for a, b in _runs(mask):
            if b - a < max(keep, 2):
                mask[a:b] = False
    runs = [(a, b) for a, b in _runs(mask) if b - a >= 2]
    if not runs:
        raise EstimationError("clip: no data portion kept; lower the threshold or check windows")
    segments = tuple(data.slice(t[a], t[b - 1]) for a, b in runs)
    mask = np.zeros(n, dtype=bool)
    for a, b in runs:
        mask[a:b] = True
    names = list(gain_channels or channels or data.names)
    gain = {}
    for name in names:
        x = np.asarray(data[name])
        whole = float(np.var(x))
        kept = float(np.var(x[mask]))
        gain[name] = kept / whole if whole > 0 else np.nan
    return ClipResult(segments, tuple((float(t[a]), float(t[b - 1])) for a, b in runs), mask,
                      energy, gain, float(mask.mean()))
