"""Dryden atmospheric turbulence (MIL-F-8785C), seeded, exactly discretised.

The gust velocities :math:`u_g, v_g, w_g` [m/s] in body axes are white noise shaped
by the Dryden filters (frozen turbulence at the airspeed V):

.. math::

    H_u(s) = \\sigma_u\\sqrt{\\frac{2L_u}{\\pi V}}\\frac{1}{1 + \\tau_u s},\\qquad
    H_{v,w}(s) = \\sigma_{v,w}\\sqrt{\\frac{L_{v,w}}{\\pi V}}
                 \\frac{1 + \\sqrt3\\,\\tau_{v,w} s}{(1 + \\tau_{v,w} s)^2},
    \\qquad \\tau = L/V.

Each filter is realised in state space and discretised exactly for continuous
white noise (Van Loan: :math:`A_d = e^{A\\Delta t}`,
:math:`Q_d = \\int_0^{\\Delta t} e^{A\\tau}BB^Te^{A^T\\tau}d\\tau`), started from its
stationary distribution and scaled so that the stationary standard deviation is
exactly σ; the samples are therefore stationary from the first one, with the
Dryden spectrum at every sample rate. Low-altitude scales (below 1000 ft):
:math:`L_w = h`, :math:`L_u = L_v = h/(0.177 + 0.000823h)^{1.2}` (h in ft),
:math:`\\sigma_u = \\sigma_v = \\sigma_w/(0.177 + 0.000823h)^{0.4}`.

References
----------
MIL-F-8785C, *Flying Qualities of Piloted Airplanes*, 1980, sect. 3.7.
Van Loan, C. F., "Computing integrals involving the matrix exponential",
IEEE Trans. Automatic Control 23(3), 1978.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from aerosid.errors import ModelError

__all__ = ["dryden", "dryden_scales"]

_FT = 0.3048


def dryden_scales(altitude: float, sigma_w: float) -> tuple[tuple[float, float, float],
                                                             tuple[float, float, float]]:
    """Low-altitude Dryden length scales [m] and intensities [m/s] (MIL-F-8785C).

    Parameters
    ----------
    altitude : float
        Height above ground [m], 3 m .. 305 m (10 .. 1000 ft).
    sigma_w : float
        Vertical gust intensity [m/s] (0.1·W20).

    Returns
    -------
    (L_u, L_v, L_w), (sigma_u, sigma_v, sigma_w)
    """
    if not 3.0 <= float(altitude) <= 305.0:
        raise ModelError(f"dryden_scales: altitude must lie in 3..305 m (low-altitude model), "
                         f"got {altitude!r}")
    if not (math.isfinite(sigma_w) and sigma_w >= 0):
        raise ModelError(f"dryden_scales: sigma_w must be a non-negative number, got {sigma_w!r}")
    h = float(altitude) / _FT
    k = 0.177 + 0.000823 * h
    L_uv = h / k**1.2 * _FT
    s_uv = sigma_w / k**0.4
    return (L_uv, L_uv, h * _FT), (s_uv, s_uv, float(sigma_w))


def _shape(kind: str, tau: float):
    if kind == "u":
        return np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[1.0]])
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    return A, np.array([[0.0], [1.0]]), np.array([[1.0 / tau**2, math.sqrt(3.0) / tau]])


def _discrete(A, B, dt):
    n = A.shape[0]
    F = np.zeros((2 * n, 2 * n))
    F[:n, :n], F[:n, n:], F[n:, n:] = -A, B @ B.T, A.T
    E = expm(F * dt)
    Ad = E[n:, n:].T
    return Ad, Ad @ E[:n, n:]


def dryden(time, *, airspeed: float, sigma, length_scales, seed=0) -> np.ndarray:
    """Dryden gust velocities in body axes on an equidistant time grid.

    Parameters
    ----------
    time : array_like, shape (N,)
        Equidistant sample times [s].
    airspeed : float
        Mean airspeed V [m/s] (frozen turbulence).
    sigma : float or sequence of 3 float
        Intensities :math:`\\sigma_u, \\sigma_v, \\sigma_w` [m/s].
    length_scales : float or sequence of 3 float
        :math:`L_u, L_v, L_w` [m] (see :func:`dryden_scales`).
    seed : int or numpy.random.Generator
        Random seed (the same seed gives the same gusts).

    Returns
    -------
    ndarray, shape (N, 3)
        :math:`u_g, v_g, w_g` [m/s].

    Examples
    --------
    >>> import numpy as np
    >>> g = dryden(np.arange(0, 600, 0.1), airspeed=10, sigma=1.0, length_scales=50, seed=1)
    >>> g.shape
    (6000, 3)
    """
    t = np.asarray(time, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise ModelError("dryden: time must be a 1-D grid of at least 2 samples [s]")
    dt = np.diff(t)
    if not (np.all(dt > 0) and np.allclose(dt, dt[0], rtol=1e-6)):
        raise ModelError("dryden: time must be equidistant and increasing")
    if not (math.isfinite(airspeed) and airspeed > 0):
        raise ModelError(f"dryden: airspeed must be positive [m/s], got {airspeed!r}")
    sig = np.broadcast_to(np.asarray(sigma, dtype=np.float64), (3,))
    L = np.broadcast_to(np.asarray(length_scales, dtype=np.float64), (3,))
    if np.any(sig < 0) or not np.all(np.isfinite(sig)):
        raise ModelError(f"dryden: sigma must be non-negative [m/s], got {sigma!r}")
    if np.any(L <= 0) or not np.all(np.isfinite(L)):
        raise ModelError(f"dryden: length_scales must be positive [m], got {length_scales!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    out = np.zeros((t.size, 3))
    for j, kind in enumerate("uvw"):
        A, B, C = _shape(kind, L[j] / airspeed)
        P = solve_continuous_lyapunov(A, -B @ B.T)
        C = C * sig[j] / math.sqrt(float((C @ P @ C.T)[0, 0]))
        Ad, Qd = _discrete(A, B, float(dt[0]))
        Lq = np.linalg.cholesky(Qd + 1e-300 * np.eye(A.shape[0]))
        x = np.linalg.cholesky(P) @ rng.standard_normal(A.shape[0])
        noise = rng.standard_normal((t.size, A.shape[0])) @ Lq.T
        for k in range(t.size):
            out[k, j] = (C @ x)[0]
            x = Ad @ x + noise[k]
    return out
