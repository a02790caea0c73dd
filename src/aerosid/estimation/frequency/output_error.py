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

Gauss–Newton steps use the exact sensitivities :math:`S_k=\partial\hat y_k/\partial\theta`,
computed analytically from one batched inverse :math:`G_k=(i\omega_kI-A)^{-1}` per
evaluation (:func:`response_and_sensitivities`; the derivatives of A, B, C, D by
``jax.jacfwd`` of the matrix function, so linearised models are exact too):
:math:`M = \mathrm{Re}\sum_k S_k^H R^{-1} S_k`,
:math:`g = \mathrm{Re}\sum_k S_k^H R^{-1} v_k`, :math:`\Delta\theta = M^{-1}g`,
with step halving when the cost rises (singular values of M below ``N·eps`` of the
largest are dropped from the step, as SIDPAC does). R is relaxed as SIDPAC's ``fdoe`` does it:
held fixed while Gauss–Newton converges, then re-estimated; the iteration stops
once R's diagonal changed by at most ``r_tolerance`` (5 %) and θ has converged
again for the new R. The whole iteration (steps, halvings, relaxation) is one compiled
``lax.while_loop``, one model evaluation per pass, compiled once per model, parameter
set, iteration limit and data shape. The Cramér–Rao bounds are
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
from functools import partial

import numpy as np

from aerosid.errors import EstimationError, OptionError
from aerosid.estimation._compile import cpu_compiler_options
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
from aerosid.models._jax import StoredJit, jax, jnp, structure_digest

__all__ = ["fd_output_error", "response_and_sensitivities", "transfer_response"]

_SOLVERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
# how the compiled iteration ended
_RUNNING, _CONVERGED, _STALLED, _START_NOT_FINITE = 0, 1, 2, 3
_HALVINGS = 12


def transfer_response(matrices, theta, U, jw):
    """Model output transforms ``(N, ny)`` of input transforms ``U`` (N, nu) at ``jw`` (N,).

    The plain definition (one linear solve per frequency); the estimation uses
    :func:`response_and_sensitivities`, which gives the same numbers and their derivatives.
    """
    A, B, C, D = matrices(theta)
    n = A.shape[0]
    M = jw[:, None, None] * jnp.eye(n) - A
    X = jnp.linalg.solve(M, (U @ B.T.astype(U.dtype))[..., None])[..., 0]
    return X @ C.T.astype(U.dtype) + U @ D.T.astype(U.dtype)


def _contract(a, b, axis):
    """``Σ_axis a·b`` (broadcast): the tiny contractions as fused multiply-adds, which
    XLA runs faster on CPU than complex matrix products of a few rows."""
    return (a * b).sum(axis)


def response_and_sensitivities(matrices, theta, U, jw):
    r"""Model output transforms and their exact derivatives with respect to θ.

    With :math:`G_k = (s_kI - A)^{-1}`, :math:`x_k = G_kBu_k` and :math:`W_k = CG_k`,
    :math:`y_k = Cx_k + Du_k` and

    .. math:: \frac{\partial y_k}{\partial\theta_j}
              = W_k(\partial_jA\,x_k + \partial_jB\,u_k) + \partial_jC\,x_k + \partial_jD\,u_k,

    the matrix derivatives by ``jax.jacfwd`` of the (small) matrix function: one batched
    inverse per evaluation, exact to rounding (the numbers of ``jax.jacfwd`` of
    :func:`transfer_response`).

    Parameters
    ----------
    matrices : callable
        ``theta (np,) -> (A, B, C, D)`` in JAX.
    theta : (np,) array
    U : (N, nu) complex array
        Input transforms.
    jw : (N,) complex array
        :math:`s_k = i\omega_k` [rad/s].

    Returns
    -------
    Y : (N, ny) complex array
    S : (N, ny, np) complex array
    """
    A, B, C, D = matrices(theta)
    dA, dB, dC, dD = jax.jacfwd(matrices)(theta)                # (rows, cols, np) each
    G = jnp.linalg.inv(jw[:, None, None] * jnp.eye(A.shape[0]) - A)          # (N, n, n)
    x = _contract(G, _contract(B, U[:, None, :], 2)[:, None, :], 2)           # (N, n)
    W = _contract(C[None, :, :, None], G[:, None], 2)                         # (N, ny, n)
    Y = _contract(C, x[:, None, :], 2) + _contract(D, U[:, None, :], 2)
    xu = jnp.concatenate([x, U], 1)[:, None, :, None]                         # (N, 1, n+nu, 1)
    dx = _contract(jnp.concatenate([dA, dB], 1), xu, 2)                       # (N, n, np)
    dy = _contract(jnp.concatenate([dC, dD], 1), xu, 2)                       # (N, ny, np)
    return Y, _contract(W[..., None], dx[:, None], 2) + dy


def _real_stack(a):
    """Complex ``(N, ny, ...)`` as real ``(2 N ny, ...)`` (real parts over imaginary)."""
    a = a.reshape((-1,) + a.shape[2:])
    return jnp.concatenate([a.real, a.imag], 0)


def _normal_equations(S, V, Rinv):
    """``M = Re Σ_k S_kᴴ R⁻¹ S_k`` and ``g = Re Σ_k S_kᴴ R⁻¹ v_k`` (S: (N, ny, np))."""
    RS = _contract(Rinv[None, :, :, None], S[:, None], 2)
    RV = _contract(Rinv, V[:, None, :], 2)
    Sr = _real_stack(S)
    return Sr.T @ _real_stack(RS), Sr.T @ _real_stack(RV)


def _pseudo_inverse(M, rcond):
    """Pseudo-inverse of the symmetric ``M``: eigenvalues of magnitude up to ``rcond``
    times the largest dropped (``numpy.linalg.pinv(M, rcond, hermitian=True)``)."""
    w, v = jnp.linalg.eigh(M)
    keep = jnp.abs(w) > rcond * jnp.max(jnp.abs(w))
    return (v * jnp.where(keep, 1 / jnp.where(keep, w, 1), 0)) @ v.T


def _cost(V, Rinv):
    """``½ Σ_k v_kᴴ R⁻¹ v_k``."""
    return 0.5 * jnp.real(jnp.vdot(V, _contract(Rinv, V[:, None, :], 2)))


def _covariance(V):
    return (V.conj().T @ V) / V.shape[0]


def _iterate(response, theta0, U, Z, jw, tol, r_tolerance, *, max_iterations):
    """The whole estimation as one compiled loop, one model evaluation per pass.

    The first pass evaluates the start values and estimates R from their residuals.
    Every later pass evaluates the proposed step: accepted if the cost (for the current
    R) does not rise, else halved (12 halvings at most). After an accepted step, once
    Gauss–Newton has converged for this R, R is re-estimated; the estimation has
    converged when R's previous update changed its diagonal by at most ``r_tolerance``.
    The next step solves the normal equations with the pseudo-inverse (singular values
    below ``N·eps`` of the largest dropped).

    Returns
    -------
    tuple
        Estimate, fitted transforms, residual covariance and information matrix at the
        estimate, the cost history (``hist[:n_hist]``), Gauss–Newton iterations started
        (one more than ``max_iterations`` when the limit stopped them) and how it ended.
    """
    rcond = Z.shape[0] * np.finfo(float).eps
    ny, n_par = Z.shape[1], theta0.shape[0]
    eye = jnp.eye(ny, dtype=Z.dtype)

    def running(st):
        return (st["status"] == _RUNNING) & (st["it"] <= max_iterations)

    def step(st):
        init = st["it"] == 0
        Y, S = response(st["theta"] + st["step"], U, jw)
        V = Z - Y
        finite = jnp.all(jnp.isfinite(V))
        cost = _cost(V, st["Rinv"])
        cost0 = st["hist"][st["n_hist"] - 1]
        ok = init | (finite & (cost <= cost0 * (1 + 1e-12)))
        rel_step = jnp.abs(st["step"]) / jnp.sqrt(st["step_var"])
        converged = (ok & ~init & (jnp.abs(cost0 - cost) <= tol * cost0)
                     & jnp.all(rel_step < 1e-3))
        done = converged & st["final"]
        relax = init | (converged & ~st["final"])
        hist = st["hist"].at[st["n_hist"]].set(cost)     # entries past n_hist are unused
        n_hist = st["n_hist"] + (ok & ~init)
        new = {"theta": st["theta"] + st["step"], "Y": Y, "S": S, "V": V}
        acc = {k: jnp.where(ok, new[k], st[k]) for k in new}
        Rn = _covariance(acc["V"])
        Rn_inv = jnp.linalg.inv(Rn)
        change = jnp.max(jnp.abs(jnp.diag(Rn - st["R"]).real) / jnp.diag(st["R"]).real)
        Rinv = jnp.where(relax, Rn_inv, st["Rinv"])
        hist = hist.at[n_hist].set(_cost(acc["V"], Rinv))
        n_hist = n_hist + relax
        halvings = jnp.where(ok, 0, st["halvings"] + 1)
        status = jnp.where(init & ~finite, _START_NOT_FINITE,
                           jnp.where(done, _CONVERGED,
                                     jnp.where(halvings == _HALVINGS, _STALLED, _RUNNING)))
        it = st["it"] + (ok & ~done)
        last = (status != _RUNNING) | (it > max_iterations)
        # the last pass's information matrix is the one at the estimate, R re-estimated
        M, g = _normal_equations(acc["S"], acc["V"], jnp.where(last, Rn_inv, Rinv))
        Minv = _pseudo_inverse(M, rcond)
        return acc | {
            "it": it, "status": status, "halvings": halvings,
            "final": jnp.where(relax, ~init & (change <= r_tolerance), st["final"]),
            "R": jnp.where(relax | last, Rn, st["R"]), "Rinv": Rinv, "M": M, "hist": hist,
            "n_hist": n_hist, "step": jnp.where(ok, Minv @ g, st["step"] / 2),
            "step_var": jnp.where(ok, jnp.abs(jnp.diag(Minv)), st["step_var"])}

    zero = jnp.zeros_like(theta0)
    state = {"it": 0, "status": _RUNNING, "halvings": 0, "final": False, "theta": theta0,
             "Y": jnp.zeros_like(Z), "S": jnp.zeros(Z.shape + (n_par,), Z.dtype),
             "V": jnp.zeros_like(Z), "R": eye, "Rinv": eye, "M": jnp.eye(n_par),
             "hist": jnp.full(2 * max_iterations + 2, jnp.nan), "n_hist": 0,
             "step": zero, "step_var": jnp.ones_like(theta0)}
    st = jax.lax.while_loop(running, step, state)
    return tuple(st[k] for k in ("theta", "Y", "R", "M", "hist", "n_hist", "it", "status"))


def _solver(model, names: tuple[str, ...], x0, u0, values: dict[str, float],
            max_iterations: int):
    """The compiled estimation loop, one per model, parameter set, point and iteration limit."""
    per_model = _SOLVERS.setdefault(model, {})
    point = tuple(None if v is None else tuple(np.ravel(
        list(v.values()) if isinstance(v, Mapping) else v)) for v in (x0, u0))
    fixed = tuple(sorted((k, v) for k, v in values.items() if k not in names))
    key = (names, point, fixed, max_iterations)
    if key not in per_model:
        matrices = matrices_function(model, names, x0=x0, u0=u0, where="fd_output_error",
                                     values=values)

        def response(theta, U, jw):
            return response_and_sensitivities(matrices, theta, U, jw)

        def digest(signature, _):  # what the traced loop depends on, to keep it between runs
            return structure_digest(("fd_output_error", signature, key),
                                    traced=[(matrices, (np.zeros(len(names)),))],
                                    modules=("aerosid.estimation.frequency.output_error",))

        per_model[key] = StoredJit(partial(_iterate, response, max_iterations=max_iterations),
                                   digest, compiler_options=cpu_compiler_options())
    return per_model[key]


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
        Gauss–Newton iterations at most (all relaxation rounds together); the
        compiled loop is specialised on it (a new limit compiles once more).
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
    in_names = channel_names(model.inputs, inputs, where)
    UZ = transforms(items, in_names + channel_names(model.outputs, outputs, where), f,
                    detrend=detrend, where=where)
    U, Z = UZ[:, :len(in_names)], UZ[:, len(in_names):]
    values = start_values(model, parameters, where)
    solve = _solver(model, names, x0, u0, values, max_iterations)
    theta0 = np.array([values[n] for n in names], dtype=np.float64)
    theta, Y, R, M, hist, n_hist, it, code = jax.device_get(solve(
        theta0, U, Z, 2j * np.pi * np.tile(f, len(items)), tol, r_tolerance))
    if code == _START_NOT_FINITE:
        raise EstimationError(f"{where}: the start model's response is not finite")
    it = min(int(it), max_iterations)
    status, message = {
        _CONVERGED: (Status.CONVERGED, ""),
        _STALLED: (Status.STALLED, f"no cost decrease after {_HALVINGS} step halvings"),
    }.get(int(code), (Status.MAX_ITERATIONS,
                      f"{max_iterations} Gauss-Newton iterations without convergence"))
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
        inputs=model.inputs, cost_history=hist[:int(n_hist)], iterations=it, status=status,
        message=message, options={"detrend": detrend, "max_iterations": int(max_iterations),
                                  "tol": float(tol),
                                  "r_tolerance": float(r_tolerance), "n_maneuvers": len(items)})
