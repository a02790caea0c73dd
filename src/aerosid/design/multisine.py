"""Morelli's orthogonal optimised multisines for several inputs at once.

Each of the :math:`m` inputs is a sum of sinusoids on harmonics of the base
frequency :math:`\\omega_0 = 2\\pi/T` of the maneuver length :math:`T`:

.. math:: u_j(t) = \\sum_{k \\in K_j} a_k \\sin(k\\omega_0 t + \\phi_k),
          \\qquad K_i \\cap K_j = \\emptyset \\ (i \\ne j).

The harmonic sets are interleaved (input :math:`j` takes every :math:`m`-th
harmonic of the band, starting at the :math:`j`-th), so each input covers the
whole band and the inputs are mutually orthogonal in the time *and* frequency
domains over :math:`[0, T)`; on a uniform grid of :math:`N` samples spanning one
period the discrete inner products vanish to rounding, which lets all inputs
move at once and still be told apart. The phases start at Schroeder's values and
are then optimised to minimise the relative peak factor
:math:`\\mathrm{RPF} = (\\max u - \\min u)/(2\\sqrt2\\,\\mathrm{rms}\\,u)`, which for
fixed amplitudes (fixed rms) maximises the energy put in at a given amplitude
limit. The peak is minimised through a smooth :math:`p`-norm surrogate,
:math:`\\|u\\|_p \\to \\|u\\|_\\infty`, with increasing :math:`p` and exact
gradients (L-BFGS). Finally each input may be shifted in time (a phase shift
:math:`\\phi_k \\leftarrow \\phi_k + k\\omega_0\\tau_0`, which keeps spectrum and
orthogonality) so that it starts at zero.

References
----------
Morelli, E. A., "Multiple input design for real-time parameter estimation in the
frequency domain", 13th IFAC Symposium on System Identification, 2003.
Klein, V., Morelli, E. A., *Aircraft System Identification*, AIAA 2006, sect. 9.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerosid.design.signals import (
    Multisine,
    SignalError,
    relative_peak_factor,
    schroeder_phases,
)

__all__ = ["MultisineDesign", "assign_harmonics", "orthogonal_multisines"]


def assign_harmonics(n_inputs: int, harmonics) -> tuple[tuple[int, ...], ...]:
    """Interleave ``harmonics`` over ``n_inputs`` inputs: input j gets entries j, j+m, j+2m, ...

    Parameters
    ----------
    n_inputs : int
        Number of inputs :math:`m \\ge 1`.
    harmonics : sequence of int
        Available harmonic indices, increasing.

    Returns
    -------
    tuple of tuple of int
        Disjoint harmonic sets, one per input.
    """
    m = int(n_inputs)
    k = [int(x) for x in harmonics]
    if m < 1:
        raise SignalError(f"n_inputs must be at least 1, got {n_inputs!r}")
    if len(k) < m:
        raise SignalError(
            f"{len(k)} harmonics cannot be shared among n_inputs={m} inputs; "
            "lengthen the maneuver or widen the frequency band")
    return tuple(tuple(k[j::m]) for j in range(m))


def _grid(length: float, k_max: int, points: int | None) -> np.ndarray:
    n = points if points is not None else max(512, 32 * k_max)
    return np.arange(n) * (length / n)


def _pnorm_and_grad(phi, a, wt, p):
    arg = wt + phi
    u = np.sin(arg) @ a
    scale = np.sqrt(np.mean(u**2))
    x = np.abs(u) / scale
    m = np.mean(x**p)
    J = m ** (1.0 / p)
    # dJ/dphi_k = J^(1-p) mean(x^(p-1) sign(u) a_k cos(arg_k)) / scale  (rms is phase-invariant
    # over whole periods on the uniform grid, so it is held fixed)
    w = x ** (p - 1) * np.sign(u)
    grad = J ** (1.0 - p) * (np.cos(arg) * a).T @ w / (u.size * scale)
    return J, grad


def _minimise_peak(phi0, a, omegas, tau, p_schedule):
    from scipy.optimize import minimize  # here: importing scipy.optimize takes ~0.7 s

    wt = np.multiply.outer(tau, omegas)
    phi = np.asarray(phi0, dtype=float)
    for p in p_schedule:
        res = minimize(_pnorm_and_grad, phi, args=(a, wt, p), jac=True, method="L-BFGS-B",
                       options={"maxiter": 500})
        phi = res.x
    return phi


def _start_at_zero(phi, a, omegas, length):
    """Phases shifted by omega_k * tau0 so that u(0) = 0 with positive slope."""
    n = max(2048, int(16 * max(omegas) * length / (2 * math.pi)))
    tau = np.linspace(0.0, length, n + 1)
    u = np.sin(np.multiply.outer(tau, omegas) + phi) @ a
    up = np.flatnonzero((u[:-1] <= 0) & (u[1:] > 0))
    if up.size == 0:
        return phi
    from scipy.optimize import brentq

    i = up[0]
    f = lambda t: float(np.sin(omegas * t + phi) @ a)
    t0 = brentq(f, tau[i], tau[i + 1]) if u[i] != 0 else tau[i]
    return (phi + omegas * t0 + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class MultisineDesign:
    """Result of :func:`orthogonal_multisines`.

    Attributes
    ----------
    signals : tuple of Multisine
        One signal per input (unit amplitude scale unless ``peak`` was given).
    harmonics : tuple of tuple of int
        Harmonic indices of each input (multiples of :math:`2\\pi/T`).
    length : float
        Period :math:`T` [s].
    peak_factors : tuple of float
        Relative peak factor of each optimised input.
    schroeder_peak_factors : tuple of float
        Relative peak factor with Schroeder phases on the same harmonics (the start).
    """

    signals: tuple[Multisine, ...]
    harmonics: tuple[tuple[int, ...], ...]
    length: float
    peak_factors: tuple[float, ...]
    schroeder_peak_factors: tuple[float, ...]

    @property
    def n_inputs(self) -> int:
        return len(self.signals)

    def sample(self, time) -> np.ndarray:
        """Inputs on ``time`` [s], shape (n, n_inputs)."""
        return np.column_stack([s.sample(time) for s in self.signals])

    def period_grid(self, n_samples: int) -> np.ndarray:
        """Uniform grid of ``n_samples`` points spanning exactly one period (end excluded)."""
        t0 = self.signals[0].t_start
        return t0 + np.arange(int(n_samples)) * (self.length / int(n_samples))

    def cross_correlation(self, time) -> np.ndarray:
        """Normalised inner products :math:`u_i^T u_j / (\\|u_i\\| \\|u_j\\|)` (bias removed)."""
        u = np.column_stack([s.sample(time) - s.bias for s in self.signals])
        n = np.linalg.norm(u, axis=0)
        return (u.T @ u) / np.outer(n, n)

    def summary(self) -> str:
        """Table of inputs, harmonics and peak factors."""
        lines = [f"orthogonal multisines, T = {self.length:g} s, base frequency "
                 f"{2 * math.pi / self.length:.4g} rad/s",
                 f"{'input':>5}  {'harmonics':<28} {'RPF':>7} {'Schroeder':>9}"]
        for j, (k, pf, ps) in enumerate(
                zip(self.harmonics, self.peak_factors, self.schroeder_peak_factors, strict=True)):
            ks = ",".join(map(str, k))
            lines.append(f"{j:>5}  {ks[:28]:<28} {pf:7.4f} {ps:9.4f}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {
            "length": self.length,
            "harmonics": [list(k) for k in self.harmonics],
            "peak_factors": list(self.peak_factors),
            "schroeder_peak_factors": list(self.schroeder_peak_factors),
            "signals": [
                {"omegas": list(s.omegas), "component_amplitudes": list(s.component_amplitudes),
                 "phases": list(s.phases), "amplitude": s.amplitude, "bias": s.bias,
                 "t_start": s.t_start} for s in self.signals
            ],
        }


def orthogonal_multisines(
    n_inputs: int,
    length: float,
    *,
    omega_max: float,
    omega_min: float | None = None,
    power=None,
    peak: float | None = None,
    biases=None,
    t_start: float = 0.0,
    start_at_zero: bool = True,
    grid_points: int | None = None,
    p_schedule=(4, 16, 64, 256),
) -> MultisineDesign:
    """Mutually orthogonal, minimum-peak-factor multisines for ``n_inputs`` inputs.

    Parameters
    ----------
    n_inputs : int
        Number of inputs :math:`m`.
    length : float
        Maneuver length :math:`T` [s]; the base frequency is :math:`2\\pi/T`.
    omega_max : float
        Highest frequency to excite [rad/s].
    omega_min : float, optional
        Lowest frequency [rad/s] (default: the base frequency).
    power : callable or None
        Relative power as a function of frequency [rad/s] (default: flat).
    peak : float, optional
        Scale each input to this largest excursion (e.g. the amplitude limit [rad]).
    biases : sequence of float, optional
        Trim values of the inputs.
    t_start : float
        Start time [s].
    start_at_zero : bool
        Shift each input in time so that it starts at zero (Morelli 2003).
    grid_points : int, optional
        Points per period on which the peak is minimised (default ``max(512, 32 k_max)``).
    p_schedule : sequence of float
        Exponents of the :math:`p`-norm surrogate, increasing.

    Returns
    -------
    MultisineDesign

    Examples
    --------
    >>> d = orthogonal_multisines(2, 20.0, omega_max=2 * 3.1416 * 1.0)
    >>> d.n_inputs
    2
    """
    T = float(length)
    if not math.isfinite(T) or T <= 0:
        raise SignalError(f"length must be positive and finite [s], got {length!r}")
    w0 = 2 * math.pi / T
    if not (math.isfinite(omega_max) and omega_max > 0):
        raise SignalError(f"omega_max must be positive [rad/s], got {omega_max!r}")
    lo = w0 if omega_min is None else float(omega_min)
    if not (math.isfinite(lo) and 0 < lo <= omega_max):
        raise SignalError(f"omega_min must lie in (0, omega_max], got {omega_min!r}")
    k_lo, k_hi = max(1, math.ceil(lo / w0 - 1e-9)), math.floor(omega_max / w0 + 1e-9)
    sets = assign_harmonics(n_inputs, range(k_lo, k_hi + 1))
    if biases is None:
        biases = [0.0] * len(sets)
    if len(biases) != len(sets):
        raise SignalError(f"biases has {len(biases)} entries for n_inputs={len(sets)}")
    if peak is not None and not (math.isfinite(peak) and peak > 0):
        raise SignalError(f"peak must be positive, got {peak!r}")
    tau = _grid(T, k_hi, grid_points)
    signals, pfs, pfs0 = [], [], []
    for k, b in zip(sets, biases, strict=True):
        k = np.asarray(k)
        omegas = k * w0
        pw = np.ones(k.size) if power is None else np.asarray([power(w) for w in omegas], float)
        if np.any(~np.isfinite(pw)) or np.any(pw < 0) or pw.sum() <= 0:
            raise SignalError("power must return non-negative finite values, not all zero")
        a = np.sqrt(pw / pw.sum())
        phi0 = schroeder_phases(pw)
        wt = np.multiply.outer(tau, omegas)
        pfs0.append(relative_peak_factor(np.sin(wt + phi0) @ a))
        phi = _minimise_peak(phi0, a, omegas, tau, p_schedule)
        if start_at_zero:
            phi = _start_at_zero(phi, a, omegas, T)
        pfs.append(relative_peak_factor(np.sin(wt + phi) @ a))
        sig = Multisine(omegas=tuple(omegas), component_amplitudes=tuple(a), phases=tuple(phi),
                        length=T, bias=float(b), t_start=float(t_start))
        signals.append(sig.with_peak(peak) if peak is not None else sig)
    return MultisineDesign(tuple(signals), sets, T, tuple(pfs), tuple(pfs0))
