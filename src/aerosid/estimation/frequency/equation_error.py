r"""Frequency-domain equation error: complex least squares on Fourier transforms.

Transforming a linear equation error model :math:`z(t) = X(t)\theta + \nu(t)`
at the analysis frequencies gives :math:`\tilde z(\omega) = \tilde X(\omega)\theta
+ \tilde\nu(\omega)`, solved by complex least squares with real parameters
(:func:`aerosid.estimation.regression.least_squares`). Signals are perturbations
(the line through the end points removed), so trim values and biases drop out;
SIDPAC keeps a constant regressor in the frequency domain (a column of ones,
absorbing what is left at low frequency), which ``constant=True`` reproduces.

For a state-space model :math:`\dot x = A(\theta)x + B(\theta)u` with measured
states, each state equation is a regression in the frequency domain,

.. math:: i\omega\tilde x_i(\omega) - [A_0\tilde x + B_0\tilde u]_i
          = \sum_k \Big[\frac{\partial A}{\partial\theta_k}\tilde x
          + \frac{\partial B}{\partial\theta_k}\tilde u\Big]_i\theta_k + \tilde\nu_i ,

with :math:`A_0, B_0` the parameter-free parts; the derivatives come from
``jax.jacfwd`` of the model's matrices and the model must be affine in the free
parameters. All state equations are solved together, each weighted by the inverse
of its residual standard deviation from a first unweighted pass.

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, sec. 7.4
(example 7.1). Morelli, E. A., "Real-time parameter estimation in the frequency
domain", *JGCD* 23(5), 2000.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerosid.errors import ChannelError, EstimationError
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
from aerosid.estimation.regression import RegressionResult, least_squares

__all__ = ["fd_equation_error", "fd_regression"]


def fd_regression(
    data,
    output: str,
    terms,
    *,
    frequency=None,
    band=None,
    spacing=None,
    constant: bool = True,
    detrend: str = "endpoints",
    derived=None,
    confidence: float = 0.95,
) -> RegressionResult:
    """Equation-error regression in the frequency domain (SIDPAC example 7.1).

    Parameters
    ----------
    data : FlightData or sequence of FlightData
        Uniformly sampled maneuvers (their frequencies are stacked).
    output : str
        Channel of the dependent variable (e.g. ``'Cn'``).
    terms : sequence of str or RegressorPool
        Regressor expressions (pool grammar, see :mod:`aerosid.estimation.regressors`),
        evaluated in the time domain and then transformed.
    frequency : array_like, optional
        Analysis frequencies [Hz], all > 0.
    band, spacing : (float, float), float, optional
        Instead of ``frequency``: ``lo, lo + spacing, ... <= hi`` [Hz].
    constant : bool, default True
        Append a constant regressor ``'const'`` in the frequency domain (SIDPAC's
        bias term, last).
    detrend : {'endpoints', 'none'}
        Remove the line through the end points of every signal first (default).
    derived : mapping, optional
        Derived variables for the expressions.
    confidence : float
        Level of the confidence intervals.

    Returns
    -------
    RegressionResult
        Complex fitted values and residuals (one per frequency and maneuver);
        std with ``N - p`` degrees of freedom, ``N`` the number of frequencies.
    """
    from aerosid.estimation.regressors import RegressorPool

    where = "fd_regression"
    f = frequency_grid(where, frequency, band, spacing)
    items = maneuvers(data, where)
    pool = terms if isinstance(terms, RegressorPool) else RegressorPool.from_names(
        terms, derived=derived)
    if pool.has_constant:
        raise EstimationError(f"{where}: a time-domain constant vanishes after the detrend; "
                              "use constant=True for the frequency-domain bias term")
    if not pool.names:
        raise EstimationError(f"{where}: no regressors")
    X = transforms(items, pool.names, f, detrend=detrend, where=where,
                   columns=pool.matrix)
    z = transforms(items, [output], f, detrend=detrend, where=where)[:, 0]
    names = pool.names
    if constant:
        X = np.column_stack([X, np.ones(X.shape[0])])
        names = (*names, "const")
    return least_squares(X, z, names, colored=False, confidence=confidence, output=output,
                         segments=(f.size,) * len(items))


def _affine_check(fn, theta0: np.ndarray, jac: np.ndarray, names, where: str) -> None:
    """Raise unless ``fn`` (theta -> flat A, B entries) is affine: one step off theta0."""
    from aerosid.models._jax import jnp

    step = 1.0 + np.abs(theta0)
    base = np.asarray(fn(jnp.asarray(theta0)))
    moved = np.asarray(fn(jnp.asarray(theta0 + step)))
    pred = base + jac @ step
    if not np.allclose(moved, pred, rtol=1e-8, atol=1e-10 * (1 + np.abs(base).max())):
        raise EstimationError(
            f"{where}: the model's A and B are not affine in the free parameters "
            f"({', '.join(names)}); equation error needs a linear-in-parameters model, "
            "use fd_output_error")


def fd_equation_error(
    model,
    data,
    *,
    frequency=None,
    band=None,
    spacing=None,
    free: Sequence[str] | None = None,
    parameters=None,
    states=None,
    inputs=None,
    x0=None,
    u0=None,
    detrend: str = "endpoints",
    confidence: float = 0.95,
) -> RegressionResult:
    """Equation error of a state-space model's state equations in the frequency domain.

    Parameters
    ----------
    model : LinearModel or Model
        A nonlinear model is linearised exactly about ``(x0, u0)``; its A and B
        must be affine in the free parameters.
    data : FlightData or sequence of FlightData
        Maneuvers with every state and input measured (channels of the same
        names, or as mapped by ``states``/``inputs``).
    frequency, band, spacing : see :func:`fd_regression`
    free : sequence of str, optional
        Parameters to estimate (default all).
    parameters : mapping, optional
        Values of the fixed parameters overriding the model's.
    states, inputs : mapping, optional
        Model state/input name -> data channel, where they differ.
    x0, u0 : mapping or array_like, optional
        Operating point of a nonlinear model (default zeros).
    detrend : {'endpoints', 'none'}
    confidence : float

    Returns
    -------
    RegressionResult
        Residuals are those of the weighted, stacked state equations (frequency
        fastest, then equation, then maneuver).

    Raises
    ------
    EstimationError
        Model not affine in the free parameters, a free parameter in no state
        equation, unknown parameters.
    ChannelError
        A state or input is not a channel of the data.
    """
    from aerosid.models._jax import jax, jnp  # JAX: not for the regressions

    where = "fd_equation_error"
    f = frequency_grid(where, frequency, band, spacing)
    items = maneuvers(data, where)
    names = free_names(model, free, where)
    values = start_values(model, parameters, where)
    fn = matrices_function(model, names, x0=x0, u0=u0, where=where, values=values)
    theta0 = np.array([values[n] for n in names])
    n, m = model.n_states, model.n_inputs
    if n == 0:
        raise ChannelError(f"{where}: the model has no states")

    def ab(theta):
        A, B, _, _ = fn(theta)
        return jnp.concatenate([A.ravel(), B.ravel()])

    jac = np.asarray(jax.jacfwd(ab)(jnp.asarray(theta0)))          # (n*n + n*m, np)
    _affine_check(ab, theta0, jac, names, where)
    dA = jac[:n * n].reshape(n, n, -1)
    dB = jac[n * n:].reshape(n, m, -1)
    const = np.asarray(ab(jnp.zeros(theta0.size)))
    A0, B0 = const[:n * n].reshape(n, n), const[n * n:].reshape(n, m)
    rows = [i for i in range(n) if np.any(dA[i]) or np.any(dB[i])]
    unused = [nm for k, nm in enumerate(names) if not (np.any(dA[:, :, k]) or np.any(dB[:, :, k]))]
    if unused:
        raise EstimationError(f"{where}: parameter(s) {unused} appear in no state equation")
    Xs = transforms(items, channel_names(model.states, states, where), f, detrend=detrend,
                    where=where)
    Us = transforms(items, channel_names(model.inputs, inputs, where), f, detrend=detrend,
                    where=where)
    jw = 2j * np.pi * np.tile(f, len(items))
    eqs = []
    for i in rows:
        z = jw * Xs[:, i] - Xs @ A0[i] - Us @ B0[i]
        X = Xs @ dA[i] + Us @ dB[i]
        eqs.append((z, X))
    weights = np.ones(len(rows))
    for _ in range(2):
        z = np.concatenate([w * e[0] for w, e in zip(weights, eqs, strict=True)])
        X = np.concatenate([w * e[1] for w, e in zip(weights, eqs, strict=True)])
        res = least_squares(X, z, names, colored=False, confidence=confidence,
                            output="state equations (" + ", ".join(
                                model.states[i] for i in rows) + ")")
        v = res.residuals.reshape(len(rows), -1) / weights[:, None]
        s = np.sqrt(np.mean(np.abs(v) ** 2, axis=1))
        weights = 1.0 / np.where(s > 0, s, 1.0)
    return res
