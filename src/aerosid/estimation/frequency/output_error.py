r"""Output error in the frequency domain with exact JAX sensitivities.

The model is linear (a :class:`~aerosid.models.LinearModel`, or a
:class:`~aerosid.models.Model` linearised exactly about an operating point); its
transfer matrix maps the input transforms to the model output transforms,

.. math:: \hat y(\omega_k;\theta) = \big[C(i\omega_k I - A)^{-1}B + D\big]\,\tilde u(\omega_k),

and the estimate minimises the maximum-likelihood cost of the complex residuals
:math:`v_k = \tilde z(\omega_k) - \hat y(\omega_k)` with the residual covariance
estimated,

.. math:: J(\theta) = \tfrac12\sum_k v_k^H R^{-1} v_k,\qquad
          R = \frac1N\sum_k v_k v_k^H .

Gauss–Newton steps use the exact sensitivities :math:`S_k=\partial\hat y_k/\partial\theta`
(``jax.jacfwd`` of the complex transfer matrix, compiled once per model and data
shape): :math:`M = \mathrm{Re}\sum_k S_k^H R^{-1} S_k`,
:math:`g = \mathrm{Re}\sum_k S_k^H R^{-1} v_k`, :math:`\Delta\theta = M^{-1}g`,
with step halving when the cost rises (singular values of M below ``N·eps`` of the
largest are dropped from the step, as SIDPAC does). R is relaxed as SIDPAC's ``fdoe`` does it:
held fixed while Gauss–Newton converges, then re-estimated; the iteration stops
once R's diagonal changed by at most ``r_tolerance`` (5 %) and θ has converged
again for the new R. The Cramér–Rao bounds are
:math:`\sqrt{\mathrm{diag}\,M^{-1}}` at the estimate, SIDPAC's normalisation (for
circular residuals :math:`\sqrt2` above the scatter of the estimates, see
:mod:`aerosid.estimation.regression`), with R re-estimated at the estimate.

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, sec. 7.5
(example 7.1). Morelli, E. A. and Klein, V., "Application of system identification
to aircraft at NASA Langley", *J. Aircraft* 42(1), 2005.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence

import numpy as np

from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.frequency._spectra import (
    channel_names,
    frequency_grid,
    maneuvers,
    transforms,
)
from aerosid.estimation.frequency._statespace import (
    free_names,
    matrices_function,
    start_values,
)
from aerosid.estimation.frequency.results import FrequencyDomainResult
from aerosid.estimation.results import Status
from aerosid.models._jax import jax, jnp

__all__ = ["fd_output_error", "transfer_response"]

_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def transfer_response(matrices, theta, U, jw):
    """Model output transforms ``(N, ny)`` of input transforms ``U`` (N, nu) at ``jw`` (N,)."""
    A, B, C, D = matrices(theta)
    n = A.shape[0]
    M = jw[:, None, None] * jnp.eye(n) - A
    X = jnp.linalg.solve(M, (U @ B.T.astype(U.dtype))[..., None])[..., 0]
    return X @ C.T.astype(U.dtype) + U @ D.T.astype(U.dtype)


def _kernel(model, names: tuple[str, ...], x0, u0, values: dict[str, float]):
    """One compiled ``(theta, U, jw) -> (Y, dY/dtheta)`` per model, parameter set and point."""
    per_model = _KERNELS.setdefault(model, {})
    point = tuple(None if v is None else tuple(np.ravel(
        list(v.values()) if isinstance(v, Mapping) else v)) for v in (x0, u0))
    fixed = tuple(sorted((k, v) for k, v in values.items() if k not in names))
    key = (names, point, fixed)
    if key not in per_model:
        matrices = matrices_function(model, names, x0=x0, u0=u0, where="fd_output_error",
                                     values=values)

        def response(theta, U, jw):
            return transfer_response(matrices, theta, U, jw)

        def both(theta, U, jw):
            return response(theta, U, jw), jax.jacfwd(response)(theta, U, jw)

        per_model[key] = jax.jit(both)
    return per_model[key]


def _normal_equations(S, V, Rinv):
    """``M = Re Σ_k S_kᴴ R⁻¹ S_k`` and ``g = Re Σ_k S_kᴴ R⁻¹ v_k`` (S: (N, ny, np))."""
    n = S.shape[-1]
    Sh = S.conj().reshape(-1, n).T                       # (np, N·ny)
    M = np.real(Sh @ (Rinv @ S).reshape(-1, n))
    g = np.real(Sh @ (V @ Rinv.T).reshape(-1))
    return M, g


def _cost(V, Rinv) -> float:
    """``½ Σ_k v_kᴴ R⁻¹ v_k``."""
    return 0.5 * float(np.real(np.vdot(V, V @ Rinv.T)))


def _covariance(V) -> np.ndarray:
    return (V.conj().T @ V) / V.shape[0]


def fd_output_error(
    model,
    data,
    *,
    frequency=None,
    band=None,
    spacing=None,
    free: Sequence[str] | None = None,
    parameters: Mapping[str, float] | None = None,
    inputs: Mapping[str, str] | None = None,
    outputs: Mapping[str, str] | None = None,
    x0=None,
    u0=None,
    detrend: str = "endpoints",
    max_iterations: int = 200,
    tol: float = 1e-8,
    r_tolerance: float = 0.05,
) -> FrequencyDomainResult:
    """Frequency-domain output error of a linear(ised) state-space model.

    Parameters
    ----------
    model : LinearModel or Model
        Its inputs and outputs are read from the data channels of the same name
        (or as mapped by ``inputs``/``outputs``); states need not be measured.
    data : FlightData or sequence of FlightData
        Uniformly sampled maneuvers; their frequencies are stacked.
    frequency : array_like, optional
        Analysis frequencies [Hz], all > 0.
    band, spacing : (float, float), float, optional
        Instead of ``frequency``: ``lo, lo + spacing, ... <= hi`` [Hz].
    free : sequence of str, optional
        Parameters to estimate (default all).
    parameters : mapping, optional
        Start values (free parameters) and values (fixed ones) overriding the model's.
    inputs, outputs : mapping, optional
        Model input/output name -> data channel, where they differ.
    x0, u0 : mapping or array_like, optional
        Operating point of a nonlinear model (linearised exactly at every step).
    detrend : {'endpoints', 'none'}
        Perturbation signals (default): the line through the end points removed.
    max_iterations : int
        Gauss–Newton iterations at most (all relaxation rounds together).
    tol : float
        Relative cost change below which Gauss–Newton has converged for one R
        (together with every step below 1e-3 of its std).
    r_tolerance : float
        Relaxation stops when R's diagonal changed by at most this fraction at
        its last update and θ has converged again for the updated R (SIDPAC's 5 %).

    Returns
    -------
    FrequencyDomainResult

    Raises
    ------
    OptionError, EstimationError, ChannelError
        Bad options, unknown parameters, missing channels, a singular information
        matrix at the start.

    Examples
    --------
    See ``examples/frequency/`` and ``tests/test_frequency_output_error.py``
    (SIDPAC example 7.1).
    """
    where = "fd_output_error"
    max_iterations = int(max_iterations)
    if not 0 < r_tolerance < 1:
        raise OptionError(f"{where}: r_tolerance must be in (0, 1), got {r_tolerance!r}")
    if max_iterations < 1:
        raise OptionError(f"{where}: max_iterations must be >= 1, got {max_iterations!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise OptionError(f"{where}: tol must be positive, got {tol!r}")
    f = frequency_grid(where, frequency, band, spacing)
    items = maneuvers(data, where)
    names = free_names(model, free, where)
    if model.n_states == 0:
        raise EstimationError(f"{where}: the model has no states")
    U = transforms(items, channel_names(model.inputs, inputs, where), f, detrend=detrend,
                   where=where)
    Z = transforms(items, channel_names(model.outputs, outputs, where), f, detrend=detrend,
                   where=where)
    jw = jnp.asarray(2j * np.pi * np.tile(f, len(items)))
    values = start_values(model, parameters, where)
    kernel = _kernel(model, names, x0, u0, values)
    Uj = jnp.asarray(U)

    def evaluate(theta):
        Y, S = kernel(jnp.asarray(theta), Uj, jw)
        return np.asarray(Y), np.asarray(S)

    theta = np.array([values[n] for n in names], dtype=np.float64)
    Y, S = evaluate(theta)
    V = Z - Y
    if not np.all(np.isfinite(V)):
        raise EstimationError(f"{where}: the start model's response is not finite")
    R = _covariance(V)
    history = [_cost(V, np.linalg.inv(R))]
    status, message, it, final = Status.MAX_ITERATIONS, "", 0, False
    while status is Status.MAX_ITERATIONS and it < max_iterations:
        Rinv = np.linalg.inv(R)
        inner_done = False
        while it < max_iterations:                       # Gauss-Newton with R fixed
            it += 1
            M, g = _normal_equations(S, V, Rinv)
            # directions without information (e.g. every derivative zero at the start)
            # are not moved: singular values below N * eps of the largest are dropped
            Minv = np.linalg.pinv(M, rcond=Z.shape[0] * np.finfo(float).eps, hermitian=True)
            step = Minv @ g
            cost0 = history[-1]
            for _ in range(12):
                Yn, Sn = evaluate(theta + step)
                Vn = Z - Yn
                if np.all(np.isfinite(Vn)) and _cost(Vn, Rinv) <= cost0 * (1 + 1e-12):
                    break
                step = step / 2
            else:
                status, message = Status.STALLED, "no cost decrease after 12 step halvings"
                break
            theta, Y, S, V = theta + step, Yn, Sn, Vn
            history.append(_cost(V, Rinv))
            with np.errstate(divide="ignore", invalid="ignore"):
                rel_step = np.abs(step) / np.sqrt(np.abs(np.diag(Minv)))
            if abs(cost0 - history[-1]) <= tol * cost0 and np.all(rel_step < 1e-3):
                inner_done = True
                break
        if not inner_done or status is not Status.MAX_ITERATIONS:
            break
        if final:
            status = Status.CONVERGED
            break
        Rn = _covariance(V)
        change = np.max(np.abs(np.diag(Rn - R).real) / np.diag(R).real)
        R, final = Rn, change <= r_tolerance
        history.append(_cost(V, np.linalg.inv(R)))
    if status is Status.MAX_ITERATIONS:
        message = f"{max_iterations} Gauss-Newton iterations without convergence"
    R = _covariance(V)
    M, _ = _normal_equations(S, V, np.linalg.inv(R))
    try:
        cov = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        cov = np.full((len(names),) * 2, np.nan)
        status, message = Status.SINGULAR, "information matrix singular at the estimate"
    std = np.sqrt(np.abs(np.diag(cov)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    return FrequencyDomainResult(
        names=names, estimates=theta, std=std, covariance=cov, correlation=corr,
        residual_covariance=R, frequency=f, measured=Z, fitted=Y, outputs=model.outputs,
        inputs=model.inputs, cost_history=np.array(history), iterations=it, status=status,
        message=message, options={"detrend": detrend, "max_iterations": int(max_iterations),
                                  "tol": float(tol),
                                  "r_tolerance": float(r_tolerance), "n_maneuvers": len(items)})
