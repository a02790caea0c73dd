"""Steady-state Kalman gain of a linearised model, with exact parameter derivatives.

Filter-error estimation needs the steady-state gain of the model linearised
about its trajectory and, for Gauss–Newton, the *exact* derivative of that gain
with respect to the parameters. This module solves the two Riccati forms used
in flight-vehicle identification (Jategaonkar 2015, sec. 5.2; the airship
study, eqs. 4.15–4.18) for the a-priori (predicted) state-error covariance P,
with R the covariance of the *innovations* (the MMLE3 formulation, in which R
rather than the measurement-noise covariance is estimated):

continuous form (FVSysID's ``gainmat``; airship study eq. 4.17)

.. math::

    A P + P A^T - \\frac{1}{\\Delta t} P C^T R^{-1} C P + F F^T = 0,

discrete form (airship study eq. 4.15 with :math:`R = C P C^T + G G^T`)

.. math::

    \\Phi \\left(P - P C^T R^{-1} C P\\right) \\Phi^T + Q_d - P = 0, \\qquad
    \\Phi = e^{A\\Delta t}, \\quad
    Q_d = \\int_0^{\\Delta t} e^{A\\tau} F F^T e^{A^T\\tau} d\\tau,

and in both cases :math:`K = P C^T R^{-1}`.

Primal solution
---------------
The matrices are small (n states ≲ 12), so the equations are solved on the host
in NumPy/SciPy rather than inside the compiled filter (where the solver would
cost more compilation than the rest of the filter). The continuous equation is
solved by the matrix-sign-function iteration on its Hamiltonian
:math:`H = [[A^T, -S], [-Q, -A]]`, :math:`S = C^T R^{-1} C/\\Delta t` (Newton
iteration :math:`Z \\leftarrow (Z/c + c Z^{-1})/2` with determinant scaling;
Roberts 1980, Byers 1987): the stabilising solution spans the null space of
:math:`\\operatorname{sign}(H) + I`. Two Newton steps on the residual polish it.
The discrete equation is solved by Newton's method on its residual from the
continuous solution (its :math:`\\Delta t \\to 0` limit).
Newton's method uses the exact :math:`n^2 \\times n^2` Jacobian of the residual
(Kronecker form).

Derivatives
-----------
The derivatives follow from the implicit-function theorem on the residual
:math:`G(P, \\theta) = 0`: :math:`\\partial_P G\\, \\dot P = -\\partial_\\theta G\\,
\\dot\\theta`, one linear (Lyapunov/Stein-type) system of size :math:`n^2` with
a right-hand side per parameter, solved directly with the same Jacobian as the
last Newton step. This is exact to rounding (checked against central
differences in the tests). The tangents of A, C, Q (and Φ, Q_d) come from the
model's JAX Jacobians (:mod:`aerosid.estimation.filter_error`).
:func:`discrete_noise` is written in ``jax.numpy`` for the compiled filters.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 5.
Maine, R. E. and Iliff, K. W., *Identification of Dynamic Systems*, NASA RP-1138, 1985.
Byers, R., Solving the algebraic Riccati equation with the matrix sign function,
*Linear Algebra Appl.* 85, 1987.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FORMS", "discrete_noise", "gain_tangents", "riccati", "steady_state_gain"]

FORMS = ("continuous", "discrete")

_SIGN_ITERATIONS = 50
_SIGN_TOL = 1e-8
_POLISH_CONTINUOUS = 2
_NEWTON_DISCRETE = 6


def _sym(X):
    return 0.5 * (X + np.swapaxes(X, -1, -2))


def _vec_jacobian(left, right):
    """Matrix of ``X -> left X rightᵀ`` on row-major vec(X): ``kron(left, right)``."""
    (n, k), (m, j) = left.shape, right.shape
    return (left[:, None, :, None] * right[None, :, None, :]).reshape(n * m, k * j)


def _jacobian_continuous(P, A, S):
    """∂G/∂P of G = A P + P Aᵀ − P S P + Q: ``X -> Acl X + X Aclᵀ``, Acl = A − P S."""
    n = P.shape[0]
    Acl, eye = A - P @ S, np.eye(n)
    return _vec_jacobian(Acl, eye) + _vec_jacobian(eye, Acl)


def _jacobian_discrete(P, Phi, S):
    """∂G/∂P of G = Φ (P − P S P) Φᵀ + Q_d − P."""
    n = P.shape[0]
    eye = np.eye(n)
    inner = np.eye(n * n) - _vec_jacobian(eye, P @ S) - _vec_jacobian(P @ S, eye)
    return _vec_jacobian(Phi, Phi) @ inner - np.eye(n * n)


def _newton(residual, jacobian, P, steps):
    for _ in range(steps):
        dP = np.linalg.solve(jacobian(P), residual(P).reshape(-1)).reshape(P.shape)
        P = _sym(P - dP)
    return P


def _sign_care(A, S, Q):
    """Stabilising solution of A P + P Aᵀ − P S P + Q = 0 by the matrix sign function.

    Newton's iteration Z ← (Z/c + c Z⁻¹)/2 on the Hamiltonian [[Aᵀ, −S], [−Q, −A]]
    with determinant scaling c (Byers 1987), until the relative change is below
    ``_SIGN_TOL`` (the iteration converges quadratically, so the error is then far
    smaller; Newton's method on the residual polishes the rest) or after
    ``_SIGN_ITERATIONS``; the solution spans the null space of sign(H) + I.
    """
    n = A.shape[0]
    Z = np.block([[A.T, -S], [-Q, -A]])
    for _ in range(_SIGN_ITERATIONS):
        c = np.exp(np.linalg.slogdet(Z)[1] / (2 * n))
        Z_new = 0.5 * (Z / c + c * np.linalg.inv(Z))
        done = np.abs(Z_new - Z).max() <= _SIGN_TOL * np.abs(Z_new).max()
        Z = Z_new
        if done or not np.all(np.isfinite(Z)):
            break
    eye = np.eye(n)
    lhs = np.concatenate([Z[:n, n:], Z[n:, n:] + eye], axis=0)
    rhs = -np.concatenate([Z[:n, :n] + eye, Z[n:, :n]], axis=0)
    return _sym(np.linalg.solve(lhs.T @ lhs, lhs.T @ rhs))


def discrete_noise(A, Q, dt):
    """Transition matrix Φ = e^{AΔt} and discrete process-noise covariance Q_d (Van Loan).

    Written in ``jax.numpy`` (traceable and differentiable); NumPy arrays are accepted.

    Parameters
    ----------
    A : array, shape (n, n)
        Continuous system matrix [1/s].
    Q : array, shape (n, n)
        Continuous process-noise intensity F Fᵀ.
    dt : float
        Sample interval [s].

    Returns
    -------
    Phi, Qd : arrays, shape (n, n)
    """
    from aerosid.models._jax import jax, jnp

    n = A.shape[0]
    big = jnp.block([[-A, Q], [jnp.zeros((n, n)), A.T]]) * dt
    E = jax.scipy.linalg.expm(big)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def riccati(A, C, R, Q, dt, *, form: str = "continuous", Phi=None, Qd=None):
    """Steady-state a-priori covariance P of the innovation-form Kalman filter.

    Parameters
    ----------
    A : array_like, shape (n, n)
        System matrix of the (linearised) model [1/s].
    C : array_like, shape (m, n)
        Observation matrix.
    R : array_like, shape (m, m)
        Innovation covariance (held fixed in the relaxation step).
    Q : array_like, shape (n, n)
        Process-noise intensity F Fᵀ.
    dt : float
        Sample interval [s].
    form : {'continuous', 'discrete'}
        Which Riccati equation (see the module docstring).
    Phi, Qd : array_like, shape (n, n), optional
        The discrete form's Φ and Q_d when the caller has them (default:
        :func:`discrete_noise`).

    Returns
    -------
    P : ndarray, shape (n, n)
        Not finite where the equation has no stabilising solution.
    """
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    A, C, R, Q = (np.asarray(x, dtype=np.float64) for x in (A, C, R, Q))
    Rinv = np.linalg.inv(R)
    S = C.T @ Rinv @ C
    with np.errstate(all="ignore"):  # no stabilising solution (a trial step): P not finite
        P = _sign_care(A, S / dt, Q)
    if not np.all(np.isfinite(P)):
        return np.full_like(A, np.nan)
    P = _newton(lambda X: A @ X + X @ A.T - X @ S @ X / dt + Q,
                lambda X: _jacobian_continuous(X, A, S / dt), _sym(P), _POLISH_CONTINUOUS)
    if form == "discrete":
        if Phi is None:
            Phi, Qd = (np.asarray(x) for x in discrete_noise(A, Q, dt))
        Phi, Qd = np.asarray(Phi, np.float64), np.asarray(Qd, np.float64)
        P = _newton(lambda X: Phi @ (X - X @ S @ X) @ Phi.T + Qd - X,
                    lambda X: _jacobian_discrete(X, Phi, S), P, _NEWTON_DISCRETE)
    return P


def steady_state_gain(A, C, R, Q, dt, *, form: str = "continuous", Phi=None, Qd=None):
    """Steady-state Kalman gain K = P Cᵀ R⁻¹ (Jategaonkar 2015, eq. 5.48) and P.

    Arguments as in :func:`riccati`.
    """
    P = riccati(A, C, R, Q, dt, form=form, Phi=Phi, Qd=Qd)
    return P @ np.asarray(C, np.float64).T @ np.linalg.inv(np.asarray(R, np.float64)), P


def gain_tangents(P, A, C, R, Q, dt, dA, dC, dQ, *, form: str = "continuous", Phi=None,
                  dPhi=None, Qd=None, dQd=None):
    """Exact derivatives of P and K = P Cᵀ R⁻¹ along given tangents of A, C, Q (R held fixed).

    Parameters
    ----------
    P : ndarray, shape (n, n)
        The solution of :func:`riccati` for ``A, C, R, Q, dt`` (and ``form``).
    A, C, R, Q, dt
        As in :func:`riccati`.
    dA : ndarray, shape (k, n, n)
        Tangents of A, one per parameter (k of them).
    dC : ndarray, shape (k, m, n)
    dQ : ndarray, shape (k, n, n)
    form : {'continuous', 'discrete'}
    Phi, dPhi, Qd, dQd : ndarray, shapes (n, n) and (k, n, n)
        The discrete form's Φ, Q_d and their tangents (``form='discrete'`` only).

    Returns
    -------
    dP : ndarray, shape (k, n, n)
    dK : ndarray, shape (k, n, m)

    Notes
    -----
    Implicit-function theorem on the residual G(P, θ) = 0 of the chosen form:
    :math:`\\partial_P G\\,\\dot P = -\\partial_\\theta G`, with
    :math:`\\partial_\\theta G = \\dot A P + P \\dot A^T - P \\dot S P / \\Delta t + \\dot Q`
    (continuous) or
    :math:`\\dot\\Phi N \\Phi^T + \\Phi N \\dot\\Phi^T - \\Phi P \\dot S P \\Phi^T + \\dot Q_d`,
    :math:`N = P - P S P` (discrete), where :math:`S = C^T R^{-1} C`.
    """
    A, C, R, Q, P = (np.asarray(x, dtype=np.float64) for x in (A, C, R, Q, P))
    dA, dC, dQ = (np.asarray(x, dtype=np.float64) for x in (dA, dC, dQ))
    n, k = P.shape[0], dA.shape[0]
    Rinv = np.linalg.inv(R)
    S = C.T @ Rinv @ C
    RC = Rinv @ C
    dS = np.swapaxes(dC, 1, 2) @ RC
    dS = dS + np.swapaxes(dS, 1, 2)
    if form == "continuous":
        AP = dA @ P
        rhs = AP + np.swapaxes(AP, 1, 2) - P @ dS @ P / dt + dQ
        J = _jacobian_continuous(P, A, S / dt)
    else:
        Phi, dPhi, dQd = (np.asarray(x, dtype=np.float64) for x in (Phi, dPhi, dQd))
        N = P - P @ S @ P
        PN = dPhi @ N @ Phi.T
        rhs = PN + np.swapaxes(PN, 1, 2) - Phi @ P @ dS @ P @ Phi.T + dQd
        J = _jacobian_discrete(P, Phi, S)
    if k == 0:
        return np.zeros((0, n, n)), np.zeros((0, n, C.shape[0]))
    dP = -np.linalg.solve(J, rhs.reshape(k, n * n).T).T.reshape(k, n, n)
    dP = _sym(dP)
    dK = dP @ C.T @ Rinv + P @ np.swapaxes(dC, 1, 2) @ Rinv
    return dP, dK
