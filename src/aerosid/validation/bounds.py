"""Cramér–Rao bounds corrected for coloured residuals.

The Cramér–Rao bounds :math:`\\sigma_i = \\sqrt{(M^{-1})_{ii}}` of output error
assume white residuals. Flight-data residuals are coloured by modelling errors,
and the bounds are then too optimistic. Two corrections are provided.

**Bandwidth factor (airship study, eq. 4.38).** When the data were low-pass
filtered with cut-off :math:`f_c` before the estimation, only about
:math:`2 f_c T` of the :math:`N = T / \\Delta t` samples are independent; the
bounds are scaled by

.. math:: k = \\frac{1}{2 f_c \\Delta t},

the ratio of the Nyquist frequency to the cut-off (a deterministic "fudge
factor", typically 5–10 in practice). :func:`bandwidth_factor` returns k as the
study defines it; the study multiplies the standard deviations by it. (Read as
a variance ratio N / N_eff the factor on the standard deviations would be
:math:`\\sqrt k`; apply ``np.sqrt`` yourself if that is the reading you want.)

**Residual autocorrelation (Morelli & Klein 1997; Klein & Morelli 2006,
sec. 6.3).** With the output sensitivities :math:`S_i = \\partial y_i /
\\partial\\theta`, the residual covariance :math:`R` and the information matrix
:math:`M = \\sum_i S_i^T R^{-1} S_i`, the covariance of the estimate for residuals
with autocorrelation :math:`\\mathcal R_{vv}(k) = E[v_{i+k} v_i^T]` is

.. math::

    \\operatorname{Cov}(\\hat\\theta) = M^{-1}\\Big[\\sum_{i=1}^{N}\\sum_{j=1}^{N}
        S_i^T R^{-1} \\mathcal R_{vv}(i - j) R^{-1} S_j\\Big] M^{-1},

with :math:`\\mathcal R_{vv}` estimated from the residuals themselves (unbiased
estimator, all lags by default). It reduces to :math:`M^{-1}` for white residuals.
SIDPAC's ``m_colores.m`` uses :math:`\\mathcal R_{vv}(|i-j|)` for both signs of
the lag, which ignores that :math:`\\mathcal R_{vv}(-k) = \\mathcal R_{vv}(k)^T`
for the cross-correlations between outputs; ``lag_symmetry='sidpac'``
reproduces it, the default ``'transpose'`` is the exact expression. Both agree
for a single output. Several maneuvers are independent records: their
double sums are added (no correlation across maneuvers).

References
----------
Morelli, E. A. and Klein, V., "Accuracy of aerodynamic model parameters
estimated from flight test data", *J. Guidance, Control, and Dynamics* 20(1),
1997. Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA
2006, sec. 6.3. Jategaonkar, R. V., *Flight Vehicle System Identification*,
AIAA 2015, sec. 11.2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerosid.errors import EstimationError

__all__ = [
    "CorrectedBounds",
    "bandwidth_factor",
    "bounds_from_sensitivities",
    "colored_residual_covariance",
    "corrected_bounds",
    "cross_correlation",
    "estimate_problem",
    "information_and_sensitivities",
    "information_matrix",
    "sensitivities",
]

_SYMMETRY = ("transpose", "sidpac")


def bandwidth_factor(cutoff_hz: float, dt: float) -> float:
    """Correction factor ``k = 1 / (2 f_c Δt)`` of the airship study, eq. 4.38.

    Parameters
    ----------
    cutoff_hz : float
        Cut-off frequency of the pre-filter applied to the data [Hz].
    dt : float
        Sample interval [s].

    Returns
    -------
    float
        k (≥ 1 when the cut-off lies below the Nyquist frequency).

    Examples
    --------
    >>> bandwidth_factor(2.5, 0.02)
    10.0
    """
    for name, v in (("cutoff_hz", cutoff_hz), ("dt", dt)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v)
                                                                         and v > 0):
            raise EstimationError(f"bandwidth_factor: {name} must be a positive number, "
                                  f"got {v!r}")
    return 1.0 / (2.0 * cutoff_hz * dt)


def cross_correlation(residuals, *, unbiased: bool = True) -> np.ndarray:
    """Sample cross-correlations ``r[k, a, b] = Σ_n v_a(n + k) v_b(n) / (N − k)`` for k ≥ 0.

    Parameters
    ----------
    residuals : array_like, shape (N, m)
    unbiased : bool
        Divide by ``N − k`` (default, as SIDPAC's ``xcorrs(v, 'unbiased')``) or by N.

    Returns
    -------
    ndarray, shape (N, m, m)
        Lags 0 … N − 1 (no mean removed).
    """
    v = np.asarray(residuals, dtype=np.float64)
    v = v[:, None] if v.ndim == 1 else v
    n = v.shape[0]
    nfft = 1 << int(np.ceil(np.log2(2 * n - 1)))
    f = np.fft.rfft(v, nfft, axis=0)
    r = np.fft.irfft(f[:, :, None] * np.conj(f[:, None, :]), nfft, axis=0)[:n]
    return r / ((n - np.arange(n)) if unbiased else n)[:, None, None]


def _double_sum(G: np.ndarray, r: np.ndarray, max_lag: int, symmetry: str) -> np.ndarray:
    """Σ_i Σ_j G_iᵀ R_vv(i − j) G_j for one maneuver; G (N, m, p), r (N, m, m)."""
    # NumPy alone (estimation.regression would import SciPy's linear algebra, ≈ 0.2 s)
    from aerosid.estimation._convolution import convolve_columns

    n, m, p = G.shape
    out = np.zeros((p, p))
    L = min(max_lag, n - 1)
    for a in range(m):
        for b in range(m):
            pos = r[: L + 1, a, b]
            neg = r[1: L + 1, a, b] if symmetry == "sidpac" else r[1: L + 1, b, a]
            c = np.zeros(2 * n - 1)
            c[n - 1: n + L] = pos
            c[n - 1 - L: n - 1] = neg[::-1]
            if not np.any(c):
                continue
            Tg = convolve_columns(c, G[:, b, :])[n - 1: 2 * n - 1]
            out += G[:, a, :].T @ Tg
    return out


def colored_residual_covariance(sensitivities: Sequence, residuals: Sequence, R, *,
                                max_lag: int | None = None, lag_symmetry: str = "transpose"):
    """Parameter covariance corrected for coloured residuals (Morelli & Klein).

    Parameters
    ----------
    sensitivities : sequence of array_like, each shape (N_k, n_outputs, n_params)
        Output sensitivities ∂y/∂θ of each maneuver at the estimate.
    residuals : sequence of array_like, each shape (N_k, n_outputs)
        Residuals z − y of each maneuver.
    R : array_like, shape (n_outputs, n_outputs)
        Residual covariance used as the weight (the estimator's R).
    max_lag : int, optional
        Largest lag of the residual autocorrelation kept (default all, N_k − 1).
    lag_symmetry : {'transpose', 'sidpac'}
        How negative lags are formed (see the module docstring).

    Returns
    -------
    corrected : ndarray, shape (n_params, n_params)
        :math:`M^{-1} [\\sum\\sum S_i^T R^{-1} \\mathcal R_{vv}(i-j) R^{-1} S_j] M^{-1}`.
    conventional : ndarray, shape (n_params, n_params)
        :math:`M^{-1}`.
    """
    if lag_symmetry not in _SYMMETRY:
        raise EstimationError(f"lag_symmetry must be one of {_SYMMETRY}, got {lag_symmetry!r}")
    S = [np.asarray(s, dtype=np.float64) for s in sensitivities]
    V = [np.asarray(v, dtype=np.float64) for v in residuals]
    if not S or len(S) != len(V):
        raise EstimationError("colored_residual_covariance: give one sensitivity array and one "
                              "residual array per maneuver (non-empty, equal counts)")
    R = np.atleast_2d(np.asarray(R, dtype=np.float64))
    m, p = R.shape[0], S[0].shape[-1] if S[0].ndim == 3 else -1
    for k, (s, v) in enumerate(zip(S, V, strict=True)):
        if s.ndim != 3 or v.ndim != 2 or s.shape[:2] != v.shape or s.shape[1:] != (m, p):
            raise EstimationError(
                f"colored_residual_covariance: maneuver {k + 1}: sensitivities {s.shape} must be "
                f"(N, {m}, n_params) and residuals {v.shape} (N, {m}) with R {R.shape}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
            raise EstimationError(f"colored_residual_covariance: maneuver {k + 1}: NaN or inf")
    if max_lag is not None and not (isinstance(max_lag, int) and max_lag >= 0):
        raise EstimationError(f"max_lag must be a non-negative integer, got {max_lag!r}")
    W = np.linalg.inv(R)
    M = np.zeros((p, p))
    middle = np.zeros((p, p))
    for s, v in zip(S, V, strict=True):
        G = np.einsum("ij,njp->nip", W, s)
        M += np.einsum("nip,niq->pq", s, G)
        L = v.shape[0] - 1 if max_lag is None else max_lag
        middle += _double_sum(G, cross_correlation(v), L, lag_symmetry)
    Minv = np.linalg.pinv(M, hermitian=True)
    cov = Minv @ middle @ Minv
    return 0.5 * (cov + cov.T), Minv


@dataclass(frozen=True, eq=False)
class CorrectedBounds:
    """Conventional and coloured-residual Cramér–Rao bounds of the free parameters.

    Attributes
    ----------
    names : tuple of str
    std : ndarray, shape (n,)
        Conventional bounds sqrt(diag M⁻¹).
    std_corrected : ndarray, shape (n,)
        Bounds corrected for coloured residuals.
    covariance : ndarray, shape (n, n)
        Corrected covariance.
    whiteness : mapping output -> float
        Ljung–Box p-value of each output's residuals (all maneuvers in sequence).
    alpha : float
        Significance level of the whiteness test.
    """

    names: tuple[str, ...]
    std: np.ndarray
    std_corrected: np.ndarray
    covariance: np.ndarray
    whiteness: Any = field(default_factory=dict)
    alpha: float = 0.05

    @property
    def coloured_outputs(self) -> tuple[str, ...]:
        """Outputs whose residuals fail the Ljung–Box whiteness test (p < alpha)."""
        return tuple(o for o, p in dict(self.whiteness).items() if p < self.alpha)

    @property
    def factor(self) -> np.ndarray:
        """std_corrected / std per parameter."""
        return self.std_corrected / self.std

    def to_dict(self) -> dict:
        """JSON-ready record (``from_dict`` restores it)."""
        return {"names": list(self.names), "std": self.std.tolist(),
                "std_corrected": self.std_corrected.tolist(),
                "covariance": self.covariance.tolist(), "whiteness": dict(self.whiteness),
                "alpha": self.alpha}

    @classmethod
    def from_dict(cls, d: dict) -> CorrectedBounds:
        """Rebuild from :meth:`to_dict` (records without ``whiteness`` give no verdict)."""
        return cls(tuple(d["names"]), np.asarray(d["std"]), np.asarray(d["std_corrected"]),
                   np.asarray(d["covariance"]), dict(d.get("whiteness") or {}),
                   float(d.get("alpha", 0.05)))

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {n: {"std": float(a), "std_corrected": float(b)}
                for n, a, b in zip(self.names, self.std, self.std_corrected, strict=True)}


def sensitivities(result, model, data, *, method: str = "exact", **settings):
    """Outputs, sensitivities and residuals of every maneuver at the estimate of ``result``.

    ``settings`` are the keyword arguments the estimation was run with (those of
    :func:`aerosid.output_error` that define the problem: ``inputs``, ``outputs``,
    ``fixed``, ``x0``, ``x0_free``, ``per_maneuver``, ``output_bias``, ...).
    ``method='fd'``: central finite differences through the compiled simulation
    (no new compilation for another set of parameters; ``'exact'``: forward mode).

    Returns
    -------
    names : tuple of str
        Free parameters, in the order of the last axis of the sensitivities.
    S : list of ndarray, each (N_k, n_outputs, n_free)
    V : list of ndarray, each (N_k, n_outputs)
    """
    problem, names, theta = estimate_problem(result, model, data, **settings)
    if method == "exact":  # the estimate's own compiled moments pass hands them out
        pairs = problem.sensitivities(theta)
    else:
        pairs = [_fd_sensitivities(problem, m, theta, method) for m in problem.maneuvers]
    return (names, [S for _, S in pairs],
            [m.measured - y for m, (y, _) in zip(problem.maneuvers, pairs, strict=True)])


def estimate_problem(result, model, data, **settings):
    """The estimation problem of ``result`` rebuilt from its settings (see
    :func:`sensitivities`), with the free parameters and their values at the estimate.

    Returns
    -------
    problem : aerosid.estimation.problem.Problem
    names : tuple of str
        Its free parameters, in the problem's order.
    theta : ndarray
        Their values in ``result.values``.
    """
    from aerosid.estimation.problem import build_problem

    problem_keys = {"inputs", "outputs", "fixed", "bounds", "x0", "x0_free", "per_maneuver",
                    "output_bias", "input_delay", "output_delay", "integrator",
                    "stabilization", "stabilization_convention", "delay_convention"}
    unknown = sorted(set(settings) - problem_keys - {"parameters"})
    if unknown:
        raise EstimationError(f"sensitivities: unknown settings {unknown}; accepted: "
                              f"{sorted(problem_keys)}")
    settings = {k: v for k, v in settings.items() if k in problem_keys}
    values = result.values
    start = {n: values[n] for n in model.parameter_names if n in values}
    problem = build_problem(model, data, parameters=start, **settings)
    names = tuple(p.name for p in problem.free)
    missing = sorted(set(names) - set(values))
    if missing or set(names) != set(result.free_names):
        raise EstimationError(
            "sensitivities: the settings do not give the estimation's free parameters "
            f"(result: {list(result.free_names)}, settings: {list(names)}); pass the same "
            "settings the estimation was run with")
    return problem, names, np.array([values[n] for n in names])


def information_matrix(problem, theta, R) -> np.ndarray:
    """Exact information matrix :math:`M = \\sum_k J_k^T R^{-1} J_k` of ``problem`` at ``theta``.

    With a diagonal R it comes from the estimate's own compiled moments pass
    (:meth:`~aerosid.estimation.problem.Problem.output_moments`, per-output moments
    weighted by 1/R_ii: no compilation for a free set the pass serves already); a full R
    takes the weighted information pass (:meth:`~aerosid.estimation.problem.Problem.information`).

    Parameters
    ----------
    problem : aerosid.estimation.problem.Problem
    theta : array_like, shape (n_free,)
        Free-parameter values, in the problem's order.
    R : array_like, shape (n_outputs, n_outputs)
        Residual covariance (the outputs' units squared).

    Returns
    -------
    ndarray, shape (n_free, n_free)
    """
    R = np.asarray(R, dtype=float)
    if _diagonal(R):
        _, JtJ, _ = problem.output_moments(theta)
        return _weighted(JtJ, R)
    _, M, _ = problem.information(theta, np.linalg.inv(R))
    return M


def information_and_sensitivities(problem, theta, R):
    """:func:`information_matrix` and the outputs and sensitivities of every maneuver
    (:meth:`~aerosid.estimation.problem.Problem.sensitivities`) at ``theta``.

    With a diagonal R one compiled pass gives both (the moments pass hands out the
    sensitivities it formed: :meth:`~aerosid.estimation.problem.Problem.moments_and_sensitivities`);
    a full R takes the weighted information pass and the moments pass. The numbers are
    those of the two called apart.

    Returns
    -------
    M : ndarray, shape (n_free, n_free)
    pairs : list of (ndarray (N_k, n_outputs), ndarray (N_k, n_outputs, n_free))
        Outputs and sensitivities of each maneuver, the free parameters in the problem's order.
    """
    R = np.asarray(R, dtype=float)
    if _diagonal(R):
        ys, JtJ, _, S = problem.moments_and_sensitivities(theta)
        return _weighted(JtJ, R), list(zip(ys, S, strict=True))
    return information_matrix(problem, theta, R), problem.sensitivities(theta)


def _diagonal(R: np.ndarray) -> bool:
    return bool(np.array_equal(R, np.diag(np.diag(R))))


def _weighted(JtJ: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``M = Σ_i (JᵀJ)_i / R_ii`` from the per-output moments (diagonal R)."""
    return np.einsum("i,iab->ab", 1.0 / np.diag(R), JtJ)


def _fd_sensitivities(problem, m, theta, method: str):
    """(y, dy/dθ) of maneuver ``m`` by ``Simulator.jacobian(method=...)``, in θ's order."""
    y, J = problem.simulator.jacobian(theta[m.theta_index], problem.full_vector(m, theta),
                                      m.time, m.inputs, m.measured, m.positions, method=method)
    J = np.asarray(J)
    S = np.zeros((m.time.size, J.shape[1], theta.size))
    np.add.at(S, (slice(None), slice(None), m.theta_index), J)
    return np.asarray(y), S


def corrected_bounds(result, model, data, *, max_lag: int | None = None,
                     lag_symmetry: str = "transpose", **settings) -> CorrectedBounds:
    """Coloured-residual Cramér–Rao bounds of an output-error result.

    Parameters
    ----------
    result : EstimationResult
        The estimate (its free parameters and R are used).
    model : Model
        The model that was estimated.
    data : FlightData or list of FlightData
        The identification data.
    max_lag, lag_symmetry
        See :func:`colored_residual_covariance`.
    **settings
        The problem settings of the estimation (see :func:`sensitivities`).

    Returns
    -------
    CorrectedBounds
        In the order of ``result.free_names``.
    """
    names, S, V = sensitivities(result, model, data, **settings)
    return bounds_from_sensitivities(result, names, S, V, max_lag=max_lag,
                                     lag_symmetry=lag_symmetry)


def bounds_from_sensitivities(result, names: Sequence[str], sensitivities: Sequence,
                              residuals: Sequence, *, max_lag: int | None = None,
                              lag_symmetry: str = "transpose") -> CorrectedBounds:
    """:func:`corrected_bounds` from the sensitivities and residuals at the estimate that a
    caller formed already (those :func:`sensitivities` returns, e.g. from a pass it ran at
    the estimate anyway: :func:`aerosid.validation.staged.staged_bounds`).

    Parameters
    ----------
    result : EstimationResult
        The estimate (its free parameters, R and residuals are used).
    names : sequence of str
        The free parameters in the order of the sensitivities' last axis.
    sensitivities, residuals : sequence of ndarray
        Of each maneuver, (N_k, n_outputs, n_free) and (N_k, n_outputs).
    max_lag, lag_symmetry
        See :func:`colored_residual_covariance`.

    Returns
    -------
    CorrectedBounds
        In the order of ``result.free_names``.
    """
    names = tuple(names)
    cov, conv = colored_residual_covariance(sensitivities, residuals, result.R,
                                            max_lag=max_lag, lag_symmetry=lag_symmetry)
    order = [names.index(n) for n in result.free_names]
    cov = cov[np.ix_(order, order)]
    conv = conv[np.ix_(order, order)]
    from aerosid.validation.residuals import ljung_box

    tests = ljung_box(np.concatenate([m.residuals for m in result.maneuvers]))
    tests = tests if isinstance(tests, list) else [tests]
    whiteness = {o: t.pvalue for o, t in zip(result.outputs, tests, strict=True)}
    return CorrectedBounds(tuple(result.free_names), np.sqrt(np.diag(conv)),
                           np.sqrt(np.clip(np.diag(cov), 0.0, None)), cov, whiteness)
