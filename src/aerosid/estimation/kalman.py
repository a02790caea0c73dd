"""Steady-state Kalman filter kernels in JAX, with exact derivatives.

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
The continuous equation is solved by the matrix-sign-function iteration on its
Hamiltonian :math:`H = [[A^T, -S], [-Q, -A]]`, :math:`S = C^T R^{-1} C/\\Delta t`
(Newton iteration :math:`Z \\leftarrow (Z/c + c Z^{-1})/2` with determinant
scaling; Roberts 1980, Byers 1987): the stabilising solution spans the null
space of :math:`\\operatorname{sign}(H) + I`. Two Newton–Kleinman steps on the
residual polish it. The discrete equation is solved by Newton's method on its
residual starting from the continuous solution (its :math:`\\Delta t \\to 0`
limit). Both are fixed-length iterations written in ``jax.numpy``, so they run
inside ``jit``/``vmap``.

Derivatives
-----------
The solution is not differentiated through the iterations. Instead
``jax.custom_jvp`` applies the implicit-function theorem to the residual
:math:`G(P, \\theta) = 0`: :math:`\\partial_P G\\, \\dot P = -\\partial_\\theta G\\,
\\dot\\theta`, a linear (Lyapunov/Stein-type) equation of size :math:`n_x^2`
solved directly. This is exact to rounding (checked against central
differences and :func:`scipy.linalg.solve_continuous_are` in the tests).

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 5.
Maine, R. E. and Iliff, K. W., *Identification of Dynamic Systems*, NASA RP-1138, 1985.
Byers, R., Solving the algebraic Riccati equation with the matrix sign function,
*Linear Algebra Appl.* 85, 1987.
"""

from __future__ import annotations

from aerosid.models._jax import jax, jnp

__all__ = ["FORMS", "discrete_noise", "riccati", "steady_state_gain"]

FORMS = ("continuous", "discrete")

_SIGN_ITERATIONS = 40
_NEWTON_ITERATIONS = 3


def _sym(X):
    return 0.5 * (X + X.T)


def _residual_continuous(P, A, C, Rinv, Q, dt):
    S = C.T @ Rinv @ C / dt
    return A @ P + P @ A.T - P @ S @ P + Q


def _residual_discrete(P, Phi, C, Rinv, Qd):
    return Phi @ (P - P @ C.T @ Rinv @ C @ P) @ Phi.T + Qd - P


def _newton(residual, P, args, steps):
    """Newton's method on ``residual(P, *args) = 0`` with the exact n²×n² Jacobian."""
    n = P.shape[0]

    def body(_, X):
        G = residual(X, *args)
        J = jax.jacfwd(lambda Y: residual(Y, *args).reshape(-1))(X).reshape(n * n, n * n)
        dX = jnp.linalg.solve(J, G.reshape(-1)).reshape(n, n)
        return _sym(X - dX)

    return jax.lax.fori_loop(0, steps, body, P)


def _sign_care(A, S, Q):
    """Stabilising solution of A P + P Aᵀ − P S P + Q = 0 by the matrix sign function."""
    n = A.shape[0]
    H = jnp.block([[A.T, -S], [-Q, -A]])

    def body(_, Z):
        _, logdet = jnp.linalg.slogdet(Z)
        c = jnp.exp(logdet / (2 * n))
        return 0.5 * (Z / c + c * jnp.linalg.inv(Z))

    W = jax.lax.fori_loop(0, _SIGN_ITERATIONS, body, H)
    eye = jnp.eye(n)
    lhs = jnp.concatenate([W[:n, n:], W[n:, n:] + eye], axis=0)
    rhs = -jnp.concatenate([W[:n, :n] + eye, W[n:, :n]], axis=0)
    X = jnp.linalg.solve(lhs.T @ lhs, lhs.T @ rhs)
    return _sym(X)


def _implicit_solve(residual, primal):
    """Wrap ``primal(*args) -> P`` with the implicit-function JVP of ``residual(P, *args)``."""

    @jax.custom_jvp
    def solve(*args):
        return primal(*args)

    @solve.defjvp
    def solve_jvp(primals, tangents):
        P = solve(*primals)
        n = P.shape[0]
        _, rhs = jax.jvp(lambda *a: residual(P, *a), primals, tangents)
        J = jax.jacfwd(lambda Y: residual(Y, *primals).reshape(-1))(P).reshape(n * n, n * n)
        dP = -jnp.linalg.solve(J, rhs.reshape(-1)).reshape(n, n)
        return P, _sym(dP)

    return solve


def _care_primal(A, C, Rinv, Q, dt):
    P = _sign_care(A, C.T @ Rinv @ C / dt, Q)
    return _newton(_residual_continuous, P, (A, C, Rinv, Q, dt), _NEWTON_ITERATIONS)


def _dare_primal(Phi, C, Rinv, Qd, A, Q, dt):
    P = _care_primal(A, C, Rinv, Q, dt)
    return _newton(_residual_discrete, P, (Phi, C, Rinv, Qd), 2 * _NEWTON_ITERATIONS)


_care = _implicit_solve(_residual_continuous, _care_primal)
_dare = _implicit_solve(
    lambda P, Phi, C, Rinv, Qd, A, Q, dt: _residual_discrete(P, Phi, C, Rinv, Qd), _dare_primal)


def discrete_noise(A, Q, dt):
    """Transition matrix Φ = e^{AΔt} and discrete process-noise covariance Q_d (Van Loan).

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
    n = A.shape[0]
    big = jnp.block([[-A, Q], [jnp.zeros((n, n)), A.T]]) * dt
    E = jax.scipy.linalg.expm(big)
    Phi = E[n:, n:].T
    return Phi, _sym(Phi @ E[:n, n:])


def riccati(A, C, R, Q, dt, *, form: str = "continuous"):
    """Steady-state a-priori covariance P of the innovation-form Kalman filter.

    Parameters
    ----------
    A : array, shape (n, n)
        System matrix of the (linearised) model [1/s].
    C : array, shape (m, n)
        Observation matrix.
    R : array, shape (m, m)
        Innovation covariance (held fixed in the relaxation step).
    Q : array, shape (n, n)
        Process-noise intensity F Fᵀ.
    dt : float
        Sample interval [s].
    form : {'continuous', 'discrete'}
        Which Riccati equation (see the module docstring).

    Returns
    -------
    P : array, shape (n, n)
        Differentiable (exactly, by implicit differentiation) in A, C, R, Q.
    """
    Rinv = jnp.linalg.inv(R)
    dt = jnp.asarray(dt, dtype=jnp.float64)
    if form == "continuous":
        return _care(A, C, Rinv, Q, dt)
    if form == "discrete":
        Phi, Qd = discrete_noise(A, Q, dt)
        return _dare(Phi, C, Rinv, Qd, A, Q, dt)
    raise ValueError(f"form must be one of {FORMS}, got {form!r}")


def steady_state_gain(A, C, R, Q, dt, *, form: str = "continuous"):
    """Steady-state Kalman gain K = P Cᵀ R⁻¹ (Jategaonkar 2015, eq. 5.48) and P."""
    P = riccati(A, C, R, Q, dt, form=form)
    return P @ C.T @ jnp.linalg.inv(R), P
