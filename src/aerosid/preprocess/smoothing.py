"""Global Fourier smoothing with an optimal (Wiener) filter.

The method of Morelli (1998), used by SIDPAC's ``smoo`` and by the gliding-vehicle
study ("global Fourier smoother"), smooths a whole record at once, without delay
and without the end transients of recursive filters.

Derivation
----------
Let :math:`z_j`, :math:`j = 0 \\ldots N-1`, be a record sampled at
:math:`t_j = j\\Delta t`, :math:`T = (N-1)\\Delta t`.

1. **End points.** The end values carry measurement noise that step 2 would turn
   into a trend error over the whole record, so they are replaced first: the three
   samples next to each end are low-pass filtered one-sidedly (a symmetric kernel
   folded onto the inward side, see :func:`endpoint_kernel`; default cut-off 1 Hz),
   a least-squares straight line through them is extrapolated to the end sample,
   and only the end samples change. The one-sided average is unbiased only where
   the signal is locally flat, as at the trimmed start and end of a manoeuvre; a
   slope :math:`\\dot z` at an end biases that end point by about
   :math:`\\dot z \\sum_k 2 h_k k \\Delta t` (0.09 s at 1 Hz), so pass
   ``endpoint_cutoff_hz=None`` to keep the measured end points of records that end
   mid-manoeuvre.
2. **Detrend.** The line through the two (smoothed) end points is removed,
   :math:`g_j = z_j - z_0 - \\frac{j}{N-1}(z_{N-1} - z_0)`, so :math:`g_0 = g_{N-1} = 0`.
3. **Reflect.** Extending :math:`g` as an odd function of time,
   :math:`g(-t) = -g(t)`, gives a :math:`2T`-periodic signal whose value *and* slope
   are continuous everywhere; its Fourier series has only sine terms,

   .. math:: g_j = \\sum_{k=1}^{N-2} b_k \\sin\\frac{k\\pi j}{N-1}, \\qquad
             b_k = \\frac{2}{N-1} \\sum_{j=1}^{N-2} g_j \\sin\\frac{k\\pi j}{N-1},

   at frequencies :math:`f_k = k / (2T)` (a type-I discrete sine transform). Because
   the extension has a continuous first derivative, the coefficients of the
   deterministic part fall off at least as :math:`k^{-3}`, while white measurement
   noise gives coefficients of constant expected magnitude: on a plot of
   :math:`|b_k|` against :math:`f_k` the signal decays into a flat noise floor.
4. **Wiener filter.** With the signal model :math:`|S_k| = C k^{-3}` and the noise
   model :math:`|N_k| = \\sigma_b`, the optimal filter is

   .. math:: W_k = \\frac{S_k^2}{S_k^2 + N_k^2} = \\frac{1}{1 + (k/k_c)^6},
             \\qquad k_c = (C/\\sigma_b)^{1/3},

   which is 1/2 at the cut-off :math:`f_c = k_c/(2T)` (where signal and noise
   models cross). A manual cut-off :math:`f_c` [Hz] fixes :math:`k_c` directly.
5. **Restore.** :math:`\\hat z_j = z_0 + \\frac{j}{N-1}(z_{N-1}-z_0) +
   \\sum_k W_k b_k \\sin(k\\pi j/(N-1))`, where terms with :math:`W_k` below
   ``weight_floor`` (default 1e-4, as in SIDPAC) are dropped. The derivative follows
   from the same series (:func:`aerosid.preprocess.differentiate`,
   ``method="fourier"``).

Automatic cut-off
-----------------
``cutoff_hz=None`` chooses :math:`k_c` where the :math:`C k^{-3}` signal model meets
the noise floor :math:`\\sigma_b`. Two rules are offered (:data:`CUTOFF_RULES`):

``"sidpac"``, the rule of SIDPAC's Wiener filter (``smoo``/``wnfilt``). The local maxima of
:math:`|b_k|` are scanned in order of ``k`` into a non-increasing *staircase
envelope* (starting with :math:`|b_1|`): a new peak replaces the first entry that is
not larger than it and drops the entries after that one. The trapezoid areas between
successive envelope entries measure how much each adds; the *knee* is the first entry
at which two successive areas are each at most 10 % of the total, and the envelope
ends one entry after the knee (at 15 entries when there is no knee). ``C`` is the
least-squares fit of :math:`C k^{-3}` to the last four envelope entries, and
:math:`\\sigma_b` the RMS of the strict local maxima among the :math:`N/10`
coefficients that follow the last entry.

``"fixed-point"`` (default): the noise floor is taken in the band of :math:`\\max(10, N/10)`
coefficients above the current :math:`k_c`, ``C`` is fitted to all local maxima
between :math:`k_p` (which maximises :math:`|b_k|\\sqrt{k}`) and :math:`k_c`, and
:math:`k_c \\leftarrow (C/\\sigma_b)^{1/3}` until it repeats, starting at the index
holding 99 % of the coefficient energy.

The two agree where the spectrum falls steeply into its floor (Twin Otter Cn: 1.125 Hz
printed by SIDPAC, the last coefficient with :math:`W_k \\ge 1/2` being ``k = 45``)
and differ where it falls in steps: the fixed point fits ``C`` to every peak below the
cut-off, which the slow part of the spectrum dominates, and puts the noise band right
above a high first guess, so on the Twin Otter's β, r and φ it gives 4.67, 3.12 and
2.71 Hz; SIDPAC's envelope fits ``C`` at the knee only and gives 1.75, 1.725 and
1.225 Hz, as ``smoo`` does. The fixed point stays the default because it recovers
a known truth better: on seeded manoeuvres from trim to trim (0.3 and 0.7 Hz, white
noise) its RMS error is 0.24–0.28 σ against 0.27–0.35 σ for SIDPAC's rule (whose knee
lies above the manoeuvre band there, keeping more noise; the best manual cut-off gives
0.23–0.26 σ). Pass ``cutoff_rule="sidpac"`` to get SIDPAC's cut-offs.

The noise-floor statistic is a table (:data:`NOISE_FLOORS`): ``"peaks"`` (default)
takes the RMS over the local maxima of :math:`|b_k|` in the band, as SIDPAC does;
``"rms"`` takes the RMS over all coefficients in the band, the unbiased estimate of
:math:`\\sigma_b` for white noise, which puts :math:`k_c` higher.

With the manual 2 Hz cut-off the smoothed Cn equals SIDPAC's stored
``fds.smoo.Cns`` to 3e-15 of its RMS.

References
----------
Morelli, E. A., "Automatic Data Smoothing and Differentiation Using Optimal
Fourier Smoothing" (global Fourier smoothing), AIAA Atmospheric Flight Mechanics
Conference, 1998; Klein, V. and Morelli, E. A., *Aircraft System Identification:
Theory and Practice*, AIAA 2006, sec. 11.2 (smoothing) and 11.3 (differentiation);
Kutluay, Mahmutyazıcıoğlu and Platin, AIAA 2009-5724 (the gliding-vehicle study).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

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
    "CUTOFF_RULES",
    "NOISE_FLOORS",
    "FourierSmoothResult",
    "FourierSmoother",
    "automatic_cutoff",
    "endpoint_kernel",
    "fourier_smooth",
    "sine_coefficients",
    "smooth_channels",
    "smooth_endpoints",
    "wiener_weights",
]

#: number of samples next to each end whose smoothed values fix the end point
N_EXTRAPOLATE = 3


# ----------------------------------------------------------------------------- kernels
def endpoint_kernel(n: int, dt: float, cutoff_hz: float) -> tuple[float, np.ndarray]:
    """Symmetric low-pass kernel used to smooth the samples next to the ends.

    The frequency response is 1 up to ``f1 = cutoff_hz``, falls as a raised cosine
    to 0 at ``f2 = f1 + pi / (K dt)`` and is 0 beyond, with ``K = round(n/2 - 0.1)``
    one-sided weights (SIDPAC's choice of length and transition width). Its
    impulse response is

    .. math:: h(t) = \\frac{\\sin 2\\pi f_2 t + \\sin 2\\pi f_1 t}{2 \\pi t}\\,
              \\frac{1}{1 - \\left(2 (f_2 - f_1) t\\right)^2}, \\qquad h(0) = f_1 + f_2,

    sampled at ``t = k dt`` and scaled so that ``h0 + 2 sum(h) = 1``.

    Returns
    -------
    h0 : float
        Centre weight.
    h : ndarray, shape (K,)
        Weights of the samples 1 … K away from the centre (each side).
    """
    n_half = int(np.floor(n / 2.0 - 0.1 + 0.5))
    f1 = cutoff_hz
    f2 = f1 + np.pi / (n_half * dt)
    tk = dt * np.arange(1, n_half + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = (np.sin(2 * np.pi * f2 * tk) + np.sin(2 * np.pi * f1 * tk)) / (2 * np.pi * tk)
        h = h / (1.0 - (2.0 * (f2 - f1) * tk) ** 2)
    # removable singularity where 2 (f2 - f1) t = 1: the limit of the expression
    sing = ~np.isfinite(h)
    if sing.any():
        # l'Hôpital: d/dt of numerator over d/dt of denominator
        t = tk[sing]
        num = 2 * np.pi * f2 * np.cos(2 * np.pi * f2 * t) + 2 * np.pi * f1 * np.cos(
            2 * np.pi * f1 * t
        )
        h[sing] = num / (2 * np.pi) / (-8.0 * (f2 - f1) ** 2 * t) / t
    h0 = f1 + f2
    norm = h0 + 2.0 * h.sum()
    return h0 / norm, h / norm


def smooth_endpoints(values: np.ndarray, dt: float, cutoff_hz: float = 1.0) -> np.ndarray:
    """Replace the first and last samples of each column by smoothed estimates.

    Samples 1…3 (and n−4…n−2) are filtered one-sidedly with
    :func:`endpoint_kernel` (weights ``h0`` on the sample, ``2 h_k`` on the sample
    ``k`` steps inwards), a least-squares line through the three filtered values is
    extrapolated one step outwards to the end, and only the two end samples of the
    returned copy differ from ``values``.
    """
    n = values.shape[0]
    h0, h = endpoint_kernel(n, dt, cutoff_hz)
    w = np.concatenate([[h0], 2.0 * h])  # weights on z[i], z[i+1], ..., z[i+K]
    rows = np.arange(1, N_EXTRAPOLATE + 1)[:, None] + np.arange(w.size)  # (3, K+1)
    head = np.einsum("k,ikm->im", w, values[rows])
    tail = np.einsum("k,ikm->im", w, values[n - 1 - rows])
    # least-squares line through x = 1, 2, 3 evaluated at x = 0
    x = np.column_stack([np.ones(N_EXTRAPOLATE), np.arange(1.0, N_EXTRAPOLATE + 1)])
    extrapolate = np.linalg.pinv(x)[0]
    out = np.array(values)
    out[0] = extrapolate @ head
    out[-1] = extrapolate @ tail
    return out


def _trend(ends_first: np.ndarray, ends_last: np.ndarray, n: int) -> np.ndarray:
    frac = np.linspace(0.0, 1.0, n)[:, None]
    return ends_first + frac * (ends_last - ends_first)


def sine_coefficients(values: np.ndarray) -> np.ndarray:
    """Sine-series coefficients ``b_k``, k = 1…n−2, of each column after detrending.

    ``values`` (n, m) is detrended by the line through its first and last samples;
    returns shape (n − 2, m) (type-I discrete sine transform scaled by 1/(n−1)).
    """
    n = values.shape[0]
    g = values - _trend(values[:1], values[-1:], n)
    import scipy.fft  # here: importing it costs about 0.1 s, which smooth_endpoints does not need

    return scipy.fft.dst(g[1:-1], type=1, axis=0) / (n - 1)


def _sine_synthesis(c: np.ndarray) -> np.ndarray:
    """Inverse of :func:`sine_coefficients` without the trend: (n−2, m) -> (n, m)."""
    import scipy.fft

    inner = scipy.fft.dst(c, type=1, axis=0) / 2.0
    zero = np.zeros((1, c.shape[1]))
    return np.concatenate([zero, inner, zero])


def wiener_weights(frequency: np.ndarray, cutoff_hz) -> np.ndarray:
    """Wiener filter ``1 / (1 + (f / f_c)^6)`` for the ``k^-3`` signal / flat noise models."""
    return 1.0 / (1.0 + (np.asarray(frequency)[:, None] / np.asarray(cutoff_hz)) ** 6)


def _peak_mask(ab: np.ndarray) -> np.ndarray:
    """Local maxima of ``|b_k|`` (interior coefficients not below either neighbour)."""
    peaks = np.zeros(ab.size, dtype=bool)
    peaks[1:-1] = (ab[1:-1] >= ab[:-2]) & (ab[1:-1] >= ab[2:])
    return peaks


def _floor_peaks(band: np.ndarray, peaks: np.ndarray) -> float:
    sel = band[peaks] if peaks.any() else band
    return float(np.sqrt(np.mean(sel**2)))


def _floor_rms(band: np.ndarray, peaks: np.ndarray) -> float:
    return float(np.sqrt(np.mean(band**2)))


#: noise-floor statistic of the automatic cut-off: name -> f(band coefficients, peak mask)
NOISE_FLOORS = {"peaks": _floor_peaks, "rms": _floor_rms}


def _envelope(ab: np.ndarray, capacity: int, area_limit: float, n_small: int):
    """Staircase envelope of the prominent peaks of ``ab`` and its knee (see module doc).

    Returns the 1-based indices and values of the envelope entries that count (at most
    ``capacity``, fewer where the knee closes it earlier) and whether the scan ran out of
    coefficients before the envelope filled.
    """
    ks, vals = [1], [float(ab[0])]
    knee = None
    m = ab.size
    for i in range(2, m):            # 1-based index i, neighbours i - 1 and i + 1
        a = ab[i - 1]
        if not (a >= ab[i - 2] and ab[i] < a):
            continue
        pos = next((q for q, e in enumerate(vals) if e <= a), len(vals))
        del ks[pos:], vals[pos:]
        ks.append(i)
        vals.append(float(a))
        if knee is None and len(vals) > 1:
            steps = np.diff(ks) * (np.asarray(vals[1:]) + np.asarray(vals[:-1])) / 2.0
            small = steps / steps.sum() <= area_limit
            run = 0
            for q, s in enumerate(small, start=2):   # q: 1-based envelope entry
                run = run + 1 if s else 0
                if run >= n_small:
                    knee = q
                    capacity = q + 1
                    break
        if len(vals) >= capacity:
            return np.asarray(ks[:capacity], float), np.asarray(vals[:capacity]), False
    return np.asarray(ks, float), np.asarray(vals), True


def _cutoff_sidpac(b: np.ndarray, statistic, max_iter: int):
    """SIDPAC's rule: C from the last four envelope peaks, noise from the band after them."""
    m = b.size
    ab = np.abs(b)
    ks, vals, _ = _envelope(ab, capacity=15, area_limit=0.10, n_small=2)
    x = ks[-4:] ** -3.0
    c = float(x @ vals[-4:] / (x @ x))
    start = int(ks[-1])                       # band: the round(N/10) coefficients after it
    band = slice(start, min(start + round((m + 2) / 10), m - 1))
    peaks = np.zeros(m, dtype=bool)
    peaks[1:-1] = (ab[1:-1] > ab[:-2]) & (ab[1:-1] > ab[2:])   # strict local maxima
    sel = b[band]
    if sel.size == 0:
        return float(m), c, 0.0
    sigma = statistic(sel, peaks[band])
    if sigma <= 0.0 or c <= 0.0:
        return float(m), c, sigma
    return float(min((c / sigma) ** (1.0 / 3.0), m)), c, sigma


def _cutoff_fixed_point(b: np.ndarray, statistic, max_iter: int):
    """Fixed point: C from all peaks up to k_c, noise from the band above k_c."""
    m = b.size
    ab = np.abs(b)
    k = np.arange(1, m + 1, dtype=np.float64)
    peaks = _peak_mask(ab)
    # dominant peak: |b_k| sqrt(k) favours the manoeuvre band over the residual trend in
    # the first few coefficients, and still stays below white noise unless SNR < ~1
    k_peak = int(np.argmax(ab * np.sqrt(k))) + 1
    n_band = max(10, round((m + 2) / 10))
    energy = np.cumsum(b**2)
    kc_int = int(np.clip(np.searchsorted(energy, 0.99 * energy[-1]) + 1, k_peak, m - 1))
    seen = []
    kc, c, sigma = float(m), 0.0, 0.0
    for _ in range(max_iter):
        lo = min(kc_int, m - n_band)
        sl = slice(max(lo, 0), lo + n_band)
        sigma = statistic(b[sl], peaks[sl])
        sel = peaks & (k >= k_peak) & (k <= kc_int)
        if not sel.any():
            sel = k == k_peak
        x = k[sel] ** -3.0
        c = float(x @ ab[sel] / (x @ x))
        if sigma <= 0.0 or c <= 0.0:
            return float(m), c, sigma
        kc = (c / sigma) ** (1.0 / 3.0)
        new = int(np.clip(np.rint(kc), k_peak, m - 1))
        if new == kc_int or new in seen:
            break
        seen.append(kc_int)
        kc_int = new
    return float(min(kc, m)), c, sigma


#: automatic cut-off rule: name -> f(b, noise statistic, max_iter) -> (k_c, C, sigma)
CUTOFF_RULES = {"sidpac": _cutoff_sidpac, "fixed-point": _cutoff_fixed_point}


def automatic_cutoff(b: np.ndarray, *, rule: str = "fixed-point", noise_floor: str = "peaks",
                     max_iter: int = 50):
    """Cut-off index where the ``C k^-3`` signal model meets the noise floor.

    Parameters
    ----------
    b : ndarray, shape (M,)
        Sine coefficients of one channel, k = 1…M.
    rule : {'fixed-point', 'sidpac'}
        How ``C`` and the noise band are chosen (:data:`CUTOFF_RULES`, module docstring).
    noise_floor : {'peaks', 'rms'}
        Statistic of :data:`NOISE_FLOORS` for the noise level of the band.
    max_iter : int
        Iteration limit of the ``'fixed-point'`` rule.

    Returns
    -------
    k_c : float
        Cut-off index (``f_c = k_c / (2T)``); M when the record has no noise floor.
    c : float
        Signal-model constant ``C`` (``|S_k| = C / k^3``).
    sigma : float
        Noise-floor level of ``|b_k|``.
    """
    statistic = choice(noise_floor, NOISE_FLOORS, "fourier_smooth", "noise_floor")
    kernel = choice(rule, CUTOFF_RULES, "fourier_smooth", "cutoff_rule")
    return kernel(np.asarray(b, dtype=np.float64), statistic, max_iter)


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class FourierSmoothResult:
    """Result of :func:`fourier_smooth`.

    Attributes
    ----------
    smoothed : ndarray, shape (n,) or (n, m)
        Smoothed signal(s), same unit as the input.
    cutoff_hz : float or ndarray, shape (m,)
        Cut-off frequency f_c [Hz] (Wiener filter = 1/2), per channel.
    frequencies : ndarray, shape (n − 2,)
        Frequencies f_k = k / (2T) of the sine coefficients [Hz].
    coefficients : ndarray, shape (n − 2,) or (n − 2, m)
        Sine-series coefficients b_k of the detrended, reflected signal (for a plot of
        ``abs(coefficients)`` against ``frequencies``).
    weights : ndarray, like ``coefficients``
        Wiener filter W_k applied to the coefficients (before ``weight_floor``).
    noise_floor : float or ndarray, shape (m,)
        Noise-floor level of ``|b_k|`` in the band above the cut-off (see
        :data:`NOISE_FLOORS`).
    noise_variance : float or ndarray, shape (m,)
        ``sum((z - smoothed)^2) / (n - 1)`` per channel (SIDPAC's ``rr``).
    dt : float
        Sample interval [s].
    automatic : bool
        True when the cut-off was chosen automatically.
    """

    smoothed: np.ndarray
    cutoff_hz: float | np.ndarray
    frequencies: np.ndarray
    coefficients: np.ndarray
    weights: np.ndarray
    noise_floor: float | np.ndarray
    noise_variance: float | np.ndarray
    dt: float
    automatic: bool


def _fourier_smooth_2d(v, dt, cutoff_hz, endpoint_cutoff_hz, noise_floor, weight_floor,
                       cutoff_rule="fixed-point"):
    """Kernel: (n, m) array -> dict of 2-D results (see :func:`fourier_smooth`)."""
    n, m = v.shape
    keep = endpoint_cutoff_hz is None or endpoint_cutoff_hz is False   # False: TOML's None
    ze = v if keep else smooth_endpoints(v, dt, endpoint_cutoff_hz)
    b = sine_coefficients(ze)
    freq = np.arange(1, n - 1) / (2.0 * (n - 1) * dt)
    df = freq[0]
    if cutoff_hz is None:
        fits = [automatic_cutoff(b[:, j], rule=cutoff_rule, noise_floor=noise_floor)
                for j in range(m)]
        fc = np.array([f[0] for f in fits]) * df
        floor = np.array([f[2] for f in fits])
    else:
        fc = np.full(m, float(cutoff_hz))
        statistic = NOISE_FLOORS[noise_floor]
        floor = np.empty(m)
        for j in range(m):
            kc = int(min(max(np.floor(fc[j] / df), 1), n - 3))
            band = slice(kc, kc + max(10, round(n / 10)))
            pk = _peak_mask(np.abs(b[:, j]))
            floor[j] = statistic(b[band, j], pk[band]) if b[band, j].size else 0.0
    w = wiener_weights(freq, fc)
    used = np.where(w >= weight_floor, w, 0.0)
    zs = _trend(ze[:1], ze[-1:], n) + _sine_synthesis(used * b)
    rr = np.sum((v - zs) ** 2, axis=0) / (n - 1)
    return zs, fc, freq, b, w, floor, rr


def fourier_smooth(
    time,
    values,
    *,
    cutoff_hz: float | None = None,
    endpoint_cutoff_hz: float | None = 1.0,
    noise_floor: str = "peaks",
    weight_floor: float = 1e-4,
    cutoff_rule: str = "fixed-point",
) -> FourierSmoothResult:
    """Global Fourier smoothing with a Wiener filter (Morelli 1998).

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniform time vector [s], n ≥ 16.
    values : array_like, shape (n,) or (n, m)
        Signal(s) to smooth, one column per channel.
    cutoff_hz : float, optional
        Manual cut-off [Hz] (Wiener filter 1/(1 + (f/f_c)^6)); None chooses it
        automatically per channel (see the module docstring).
    endpoint_cutoff_hz : float, None or False
        Cut-off of the low-pass filter that smooths the end points [Hz]; None keeps
        the measured end points (for records that do not end in steady flight);
        False means the same (a case file's way to say None: TOML has no null).
    noise_floor : {'peaks', 'rms'}
        Noise-floor statistic for the automatic cut-off (:data:`NOISE_FLOORS`).
    weight_floor : float
        Fourier terms whose filter weight is below this are dropped (SIDPAC: 1e-4).
    cutoff_rule : {'fixed-point', 'sidpac'}
        Rule of the automatic cut-off (:data:`CUTOFF_RULES`, module docstring): the
        fixed-point iteration (default) or SIDPAC's peak envelope (``smoo``'s cut-offs).

    Returns
    -------
    FourierSmoothResult

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(501) * 0.02
    >>> truth = np.sin(np.pi * t / 10) ** 2  # a pulse from trim to trim
    >>> z = truth + 0.05 * np.random.default_rng(0).standard_normal(501)
    >>> r = fourier_smooth(t, z)
    >>> bool(np.std(r.smoothed - truth) < 0.01)
    True
    """
    where = "fourier_smooth"
    t, dt = uniform_dt(time, where, min_samples=16)
    v, one_d = as_columns(values, t.size, where)
    if cutoff_hz is not None:
        cutoff_hz = positive(cutoff_hz, where, "cutoff_hz")
    if endpoint_cutoff_hz is not None and endpoint_cutoff_hz is not False:
        endpoint_cutoff_hz = positive(endpoint_cutoff_hz, where, "endpoint_cutoff_hz")
    choice(noise_floor, NOISE_FLOORS, where, "noise_floor")
    choice(cutoff_rule, CUTOFF_RULES, where, "cutoff_rule")
    if not 0.0 <= weight_floor < 0.5:
        raise OptionError(f"{where}: weight_floor must be in [0, 0.5), got {weight_floor!r}")
    zs, fc, freq, b, w, floor, rr = _fourier_smooth_2d(
        v, dt, cutoff_hz, endpoint_cutoff_hz, noise_floor, weight_floor, cutoff_rule
    )

    def scalar(x):
        return float(x[0]) if one_d else x

    return FourierSmoothResult(
        smoothed=shaped(zs, one_d),
        cutoff_hz=scalar(fc),
        frequencies=freq,
        coefficients=shaped(b, one_d),
        weights=shaped(w, one_d),
        noise_floor=scalar(floor),
        noise_variance=scalar(rr),
        dt=dt,
        automatic=cutoff_hz is None,
    )


@dataclass(frozen=True)
class FourierSmoother:
    """Global Fourier smoothing as a filter object (``apply(values, dt)``).

    Same options as :func:`fourier_smooth`; usable wherever a zero-phase filter is
    accepted (for example as the smoother of central differences).
    """

    cutoff_hz: float | None = None
    endpoint_cutoff_hz: float | None = 1.0
    noise_floor: str = "peaks"
    weight_floor: float = 1e-4
    cutoff_rule: str = "fixed-point"

    @property
    def name(self) -> str:
        fc = "automatic" if self.cutoff_hz is None else f"{self.cutoff_hz:g} Hz"
        return f"global Fourier smoother ({fc})"

    def apply(self, values: np.ndarray, dt: float) -> np.ndarray:
        return _fourier_smooth_2d(
            values, dt, self.cutoff_hz, self.endpoint_cutoff_hz, self.noise_floor,
            self.weight_floor, self.cutoff_rule,
        )[0]


def smooth_channels(
    data: FlightData,
    names: Sequence[str],
    *,
    cutoff_hz: float | None = None,
    **options,
) -> FlightData:
    """Return ``data`` with channels ``names`` replaced by their Fourier-smoothed values.

    ``options`` are those of :func:`fourier_smooth`. The chosen cut-offs are
    recorded in ``metadata['preprocessing']``.
    """
    names = [names] if isinstance(names, str) else list(names)
    res = fourier_smooth(data.time, data.matrix(names), cutoff_hz=cutoff_hz, **options)
    fc = ", ".join(f"{n} {f:.4g} Hz" for n, f in zip(names, np.atleast_1d(res.cutoff_hz),
                                                      strict=True))
    return replace_columns(data, names, res.smoothed, f"Fourier smoothing: {fc}")
