r"""Multivariate orthogonal function modelling (Morelli 1995; SIDPAC ``offit``).

A global polynomial model of a dependent variable ``z`` (an aerodynamic
coefficient) in a few independent variables ``x`` (α, Mach, ...) is identified
in three steps.

**1. Generation.** Multivariate monomials :math:`m_e(x) = \prod_j x_j^{e_j}` are
generated level by level in total order ``d = 0, 1, ..., max_total_order``: every
monomial of level ``d - 1`` (in the order it was generated) is multiplied by
``x_1, x_2, ...`` in turn, skipping repeats and powers above ``max_orders[j]``.
The monomials are made mutually orthogonal over the data in that order,

.. math:: \psi_1 = 1,\qquad \psi_k = m_k - \sum_{i<k}
          \frac{\psi_i^T m_k}{\psi_i^T\psi_i}\,\psi_i ,

so :math:`\psi_k` is :math:`m_k` less its projection on every earlier function.
(Morelli generates :math:`\psi_k` from :math:`x_j\psi` and orthogonalises it
against the two previous levels only, which gives the same functions in exact
arithmetic; here the whole set is one Householder QR factorisation
:math:`M = QR` of the monomials evaluated on the scaled variables
:math:`x_j/\max|x_j|`, with :math:`\psi_k \propto q_k`.)

**2. Selection.** Orthogonal functions reduce the squared fit error
independently: function ``k`` alone removes :math:`(q_k^Tz)^2`. The functions are
ranked by that reduction and the model keeps the first ``j`` that minimise the
predicted squared error

.. math:: \mathrm{PSE}(j) = \frac{\mathrm{SSE}_j}{N} + 2\sigma^2_{\max}\frac{p_j}{N},
          \qquad \sigma^2_{\max} = \frac{1}{2N}\sum_i (z_i-\bar z)^2 ,

where :math:`p_j` counts the ordinary polynomial functions the retained
orthogonal functions are built from, i.e. the largest generation index among
them (a retained :math:`\psi_k` brings in :math:`m_1 \ldots m_k`). This is the
count with which SIDPAC's stored ``offit`` answer is reproduced (counting the
retained orthogonal functions instead gives a PSE lower by
:math:`2\sigma^2_{\max}/N` per skipped monomial). With an independent estimate of
the noise variance :math:`\sigma^2`, :math:`\sigma^2_{\max} = 25\sigma^2` (five
standard deviations, as in SIDPAC).

**3. Back to ordinary polynomials.** Since :math:`Q = M R^{-1}`, the model
:math:`\hat z = Q_S a_S` (``S`` the retained functions, :math:`a = Q^Tz`) equals
:math:`M c` with :math:`c = R^{-1}_{:,S} a_S`; the scaling of the variables is
undone term by term. The orthogonal coefficients are uncorrelated with variance
:math:`s^2 = \mathrm{SSE}/(N - j)`, so
:math:`\operatorname{Cov} c = s^2 R^{-1}_{:,S}(R^{-1}_{:,S})^T`. Terms with
:math:`|c| \le 10^{-8}` or contributing less than 0.1 % of the RMS of ``z`` are
dropped (the remaining coefficients are not refitted, as in SIDPAC).

On the SIDPAC demonstration table (``offit_demo_data.mat``: 240 points in α and
Mach, orders [4, 4], total order 6) this selects 7 orthogonal functions and the
terms ``const, α, α², M, αM, M², α²M`` with SIDPAC's coefficients, variances
and PSE = 0.014505.

References
----------
Morelli, E. A., "Global nonlinear aerodynamic modeling using multivariate
orthogonal functions", *Journal of Aircraft* 32(2), 1995, pp. 270–277.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, §5.4.3.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import linalg

from aerosid.data import frozen_array
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.results import jsonable

__all__ = [
    "OrthogonalFitResult",
    "monomial_exponents",
    "orthogonal_fit",
    "orthogonal_fit_data",
]

#: coefficients at or below this magnitude are dropped from the polynomial model
COEFFICIENT_TOLERANCE = 1e-8
#: terms whose RMS contribution is at or below this fraction of RMS(z) are dropped
CONTRIBUTION_TOLERANCE = 1e-3


def monomial_exponents(max_orders: Sequence[int],
                       max_total_order: int) -> tuple[tuple[int, ...], ...]:
    """Exponent tuples of the monomials in generation order (level by level).

    Parameters
    ----------
    max_orders : sequence of int, length n_var
        Largest power of each variable.
    max_total_order : int
        Largest total degree of a term.

    Returns
    -------
    tuple of tuple of int
        ``(0, ..., 0)`` first; level ``d`` lists products of the level ``d - 1``
        monomials with ``x_1, x_2, ...`` in that order, repeats skipped.

    Examples
    --------
    >>> monomial_exponents([2, 1], 2)
    ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1))
    """
    nvar = len(max_orders)
    out: list[tuple[int, ...]] = [(0,) * nvar]
    seen = set(out)
    level = list(out)
    for _ in range(min(max_total_order, sum(max_orders))):
        new = []
        for base in level:
            for j in range(nvar):
                e = base[:j] + (base[j] + 1,) + base[j + 1:]
                if e[j] <= max_orders[j] and e not in seen:
                    seen.add(e)
                    new.append(e)
        out.extend(new)
        level = new
    return tuple(out)


def _term_name(exponents: Sequence[int], variables: Sequence[str]) -> str:
    parts = [v if e == 1 else f"{v}^{e}" for v, e in zip(variables, exponents, strict=True)
             if e > 0]
    return "*".join(parts) if parts else "const"


def _monomials(x: np.ndarray, exps: Sequence[Sequence[int]]) -> np.ndarray:
    return np.column_stack([np.prod(x ** np.asarray(e, dtype=float), axis=1) for e in exps])


@dataclass(frozen=True, eq=False)
class OrthogonalFitResult:
    """Result of :func:`orthogonal_fit` (immutable).

    Attributes
    ----------
    names : tuple of str
        Ordinary polynomial terms of the model (``'alpha^2*mach'``, ``'const'``).
    exponents : tuple of tuple of int
        Power of every variable in each term.
    estimates, std : ndarray, shape (p,)
        Polynomial coefficients (units of z over the variables' units) and their
        standard errors.
    variances : ndarray, shape (p,)
        ``std**2`` (SIDPAC's ``s2ap``).
    variables : tuple of str
        Independent variables, in column order of ``x``.
    pse : float
        Predicted squared error of the selected model.
    pse_history : ndarray, shape (n_functions,)
        PSE after each ranked orthogonal function.
    n_functions : int
        Orthogonal functions retained.
    function_terms : tuple of str
        The monomial each ranked orthogonal function was generated from, best first.
    noise_bound : float
        :math:`\\sigma^2_{\\max}` of the PSE penalty.
    r2, fit_error : float
        Coefficient of determination (fraction) and ``sqrt(SSE/(N - p))`` of the
        polynomial model.
    fitted, residuals : ndarray, shape (N,)
    x : ndarray, shape (N, n_var) or None
        The independent variables of the fit (for figures of the model over its data).
    max_orders : tuple of int
    max_total_order : int
    output : str
    """

    names: tuple[str, ...]
    exponents: tuple[tuple[int, ...], ...]
    estimates: np.ndarray
    std: np.ndarray
    variables: tuple[str, ...]
    pse: float
    pse_history: np.ndarray
    n_functions: int
    function_terms: tuple[str, ...]
    noise_bound: float
    r2: float
    fit_error: float
    fitted: np.ndarray
    residuals: np.ndarray
    max_orders: tuple[int, ...]
    max_total_order: int
    output: str = "z"
    options: Mapping[str, Any] = field(default_factory=dict)
    x: np.ndarray | None = None

    _ARRAYS = ("estimates", "std", "pse_history", "fitted", "residuals")

    def __post_init__(self):
        for name in self._ARRAYS:
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        if self.x is not None:
            object.__setattr__(self, "x", frozen_array(np.asarray(self.x, dtype=np.float64)))
        object.__setattr__(self, "exponents", tuple(tuple(int(v) for v in e)
                                                    for e in self.exponents))
        for name in ("names", "variables", "function_terms"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "max_orders", tuple(int(v) for v in self.max_orders))
        object.__setattr__(self, "options", dict(self.options))

    @property
    def variances(self) -> np.ndarray:
        return self.std ** 2

    @property
    def codes(self) -> tuple[int, ...]:
        """SIDPAC's term codes: digit ``j`` (units = 0) is the power of variable ``j``."""
        return tuple(int(sum(e * 10 ** j for j, e in enumerate(ex))) for ex in self.exponents)

    def __getitem__(self, name: str) -> float:
        try:
            return float(self.estimates[self.names.index(name)])
        except ValueError:
            raise EstimationError(
                f"no term {name!r}; terms are {', '.join(self.names)}") from None

    def predict(self, x) -> np.ndarray:
        """Model values at ``x`` (shape (n, n_var)), same variables as the fit."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if x.shape[1] != len(self.variables):
            raise EstimationError(
                f"predict: x needs {len(self.variables)} columns ({', '.join(self.variables)})")
        return _monomials(x, self.exponents) @ self.estimates

    def summary(self) -> str:
        """Term table (value, std, std %), then the selection statistics."""
        head = f"{'term':<20}{'value':>14}{'std':>12}{'std %':>9}"
        lines = [f"orthogonal functions for {self.output}: variables {list(self.variables)}, "
                 f"orders {list(self.max_orders)}, total order {self.max_total_order}",
                 head, "-" * len(head)]
        for name, val, sd in zip(self.names, self.estimates, self.std, strict=True):
            pct = 100.0 * sd / abs(val) if val != 0 else np.inf
            lines.append(f"{name:<20}{val:>14.6g}{sd:>12.4g}{pct:>9.2f}")
        lines.append("-" * len(head))
        lines.append(f"{self.n_functions} orthogonal functions retained (minimum PSE = "
                     f"{self.pse:.6g}); R^2 = {100 * self.r2:.3f} %   s = {self.fit_error:.6g}")
        return "\n".join(lines)

    def to_dict(self, *, include_series: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary (``include_series=False`` drops fitted/residuals)."""
        out: dict[str, Any] = {"kind": "OrthogonalFitResult"}
        for name in self._ARRAYS:
            if name in ("fitted", "residuals") and not include_series:
                continue
            out[name] = getattr(self, name).tolist()
        if include_series and self.x is not None:
            out["x"] = self.x.tolist()
        out.update(names=list(self.names), exponents=[list(e) for e in self.exponents],
                   codes=list(self.codes), variables=list(self.variables), pse=self.pse,
                   n_functions=self.n_functions, function_terms=list(self.function_terms),
                   noise_bound=self.noise_bound, r2=self.r2, fit_error=self.fit_error,
                   max_orders=list(self.max_orders), max_total_order=self.max_total_order,
                   output=self.output, options=jsonable(self.options))
        return out

    def to_json(self, **kwargs) -> str:
        return json.dumps(self.to_dict(**kwargs))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> OrthogonalFitResult:
        """Rebuild from :meth:`to_dict` output (series NaN when they were dropped)."""
        if d.get("kind") != "OrthogonalFitResult":
            raise EstimationError("from_dict: not an OrthogonalFitResult dictionary (kind field)")
        n = len(d.get("fitted", ())) or 1
        kw = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        for name in ("fitted", "residuals"):
            kw.setdefault(name, np.full(n, np.nan))
        return cls(**kw)


def _check(x, z, max_orders, max_total_order, variables):
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    z = np.asarray(z, dtype=np.float64)
    if x.ndim != 2 or z.ndim != 1 or z.size != x.shape[0]:
        raise EstimationError(
            f"orthogonal_fit: x must be (N, n_var) and z (N,), got {x.shape} and {z.shape}")
    nvar = x.shape[1]
    if variables is None:
        variables = tuple(f"x{j + 1}" for j in range(nvar))
    variables = tuple(str(v) for v in variables)
    if len(variables) != nvar:
        raise EstimationError(f"orthogonal_fit: {len(variables)} variable names for {nvar} "
                              "columns of x")
    orders = tuple(int(o) for o in np.atleast_1d(max_orders))
    if len(orders) != nvar or min(orders) < 0:
        raise OptionError(f"orthogonal_fit: max_orders needs {nvar} non-negative integers, "
                          f"got {max_orders!r}")
    if int(max_total_order) < 1:
        raise OptionError("orthogonal_fit: max_total_order must be >= 1")
    bad = np.flatnonzero(~np.isfinite(x).all(axis=0))
    if bad.size:
        raise EstimationError(f"orthogonal_fit: variable {variables[bad[0]]!r} has non-finite "
                              "values")
    if not np.isfinite(z).all():
        raise EstimationError("orthogonal_fit: z has non-finite values")
    scale = np.max(np.abs(x), axis=0)
    if np.any(scale == 0):
        raise EstimationError(f"orthogonal_fit: variable "
                              f"{variables[int(np.flatnonzero(scale == 0)[0])]!r} is zero")
    return x, z, variables, orders, scale


def orthogonal_fit(
    x,
    z,
    *,
    max_orders: Sequence[int],
    max_total_order: int,
    variables: Sequence[str] | None = None,
    noise_variance: float | None = None,
    output: str = "z",
) -> OrthogonalFitResult:
    """Polynomial model of ``z`` in ``x`` by multivariate orthogonal functions.

    Parameters
    ----------
    x : array_like, shape (N, n_var)
        Independent variables (SI units, radians), one column each.
    z : array_like, shape (N,)
        Dependent variable.
    max_orders : sequence of int, length n_var
        Largest power of each variable (SIDPAC ``nord``).
    max_total_order : int
        Largest total degree of a term (SIDPAC ``maxord``).
    variables : sequence of str, optional
        Names of the columns of ``x`` (default ``x1, x2, ...``); they name the terms.
    noise_variance : float, optional
        Independent estimate of the noise variance of ``z``; the PSE bound is then
        :math:`25\\sigma^2`. Default: :math:`\\sum(z-\\bar z)^2/(2N)`.
    output : str
        Name of ``z``.

    Returns
    -------
    OrthogonalFitResult

    Raises
    ------
    EstimationError
        Shapes, non-finite values, a variable that is identically zero, or fewer
        samples than candidate functions.
    OptionError
        Bad orders or noise variance.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.repeat(np.linspace(-0.1, 0.3, 20), 5)
    >>> m = np.tile(np.linspace(0.3, 0.9, 5), 20)
    >>> z = 0.1 + 5.0 * a - 2.0 * a * m + 0.001 * np.random.default_rng(0).normal(size=100)
    >>> r = orthogonal_fit(np.column_stack([a, m]), z, max_orders=[2, 2], max_total_order=2,
    ...                    variables=["alpha", "mach"])
    >>> r.names
    ('const', 'alpha', 'alpha*mach')
    """
    x, z, variables, orders, scale = _check(x, z, max_orders, max_total_order, variables)
    n = z.size
    exps = monomial_exponents(orders, int(max_total_order))
    if len(exps) >= n:
        raise EstimationError(f"orthogonal_fit: {len(exps)} candidate functions need more than "
                              f"N = {n} samples")
    if noise_variance is None:
        bound = float(np.sum((z - z.mean()) ** 2) / (2.0 * n))
    else:
        if not (np.isfinite(noise_variance) and noise_variance > 0):
            raise OptionError("orthogonal_fit: noise_variance must be positive")
        bound = 25.0 * float(noise_variance)
    M = _monomials(x / scale, exps)
    Q, R = linalg.qr(M, mode="economic", check_finite=False)
    d = np.abs(np.diag(R))
    keep = d > max(M.shape) * np.finfo(float).eps * d.max()    # drop dependent monomials
    a = Q.T @ z
    gain = np.where(keep, a * a, -np.inf)
    rank = np.argsort(-gain, kind="stable")[: int(keep.sum())]
    sse = float(z @ z) - np.cumsum(gain[rank])
    built_from = np.maximum.accumulate(rank + 1)
    pse = sse / n + 2.0 * bound * built_from / n
    j = int(np.argmin(pse)) + 1
    sel = rank[:j]                                     # retained functions, best first
    Rinv = linalg.solve_triangular(R[np.ix_(keep, keep)], np.eye(int(keep.sum())),
                                   check_finite=False)
    cols = np.flatnonzero(keep)
    T = np.zeros((len(exps), j))                       # d c / d a_S on the scaled monomials
    T[cols] = Rinv[:, np.searchsorted(cols, sel)]
    fitted_orth = Q[:, sel] @ a[sel]
    s2 = float(np.sum((z - fitted_orth) ** 2) / (n - j))
    unscale = np.array([np.prod(scale ** -np.asarray(e, dtype=float)) for e in exps])
    parts = T * a[sel] * unscale[:, None]              # term k of retained function f
    c = parts.sum(axis=1)
    var = s2 * np.einsum("ij,ij->i", T, T) * unscale ** 2
    Mx = _monomials(x, exps)
    z_rms = float(np.sqrt(np.mean(z * z)))
    contribution = np.sqrt(np.mean((Mx * c) ** 2, axis=0)) / z_rms
    use = (np.abs(c) > COEFFICIENT_TOLERANCE) & (contribution > CONTRIBUTION_TOLERANCE)
    # terms in the order they appear when the ranked functions are expanded (SIDPAC's)
    order: list[int] = []
    for f in range(j):
        order.extend(k for k in np.flatnonzero(use & (np.abs(parts[:, f]) > COEFFICIENT_TOLERANCE))
                     if k not in order)
    fitted = Mx[:, order] @ c[order]
    res = z - fitted
    zc = z - z.mean()
    p = len(order)
    return OrthogonalFitResult(
        names=tuple(_term_name(exps[k], variables) for k in order),
        exponents=tuple(exps[k] for k in order), estimates=c[order], std=np.sqrt(var[order]),
        variables=variables, pse=float(pse[j - 1]), pse_history=pse, n_functions=j,
        function_terms=tuple(_term_name(exps[k], variables) for k in rank),
        noise_bound=bound, r2=float(1.0 - (res @ res) / (zc @ zc)),
        fit_error=float(np.sqrt(res @ res / max(n - p, 1))), fitted=fitted, residuals=res,
        max_orders=orders, max_total_order=int(max_total_order), output=output,
        options={"noise_variance": noise_variance}, x=x,
    )


def orthogonal_fit_data(data, output: str, variables: Sequence[str], **options
                        ) -> OrthogonalFitResult:
    """:func:`orthogonal_fit` on channels of one or several maneuvers (concatenated).

    Parameters
    ----------
    data : FlightData, sequence of FlightData, or mapping of arrays
    output : str
        Channel of the dependent variable.
    variables : sequence of str
        Channels of the independent variables.
    **options
        ``max_orders``, ``max_total_order``, ``noise_variance`` of :func:`orthogonal_fit`.
    """
    from aerosid.estimation.regressors import stack_maneuvers

    source, _ = stack_maneuvers(data)
    missing = [c for c in (output, *variables) if c not in source]
    if missing:
        raise EstimationError(f"orthogonal_fit_data: no channel(s) {missing} in the data")
    x = np.column_stack([np.asarray(source[v], dtype=np.float64) for v in variables])
    return orthogonal_fit(x, np.asarray(source[output], dtype=np.float64),
                          variables=variables, output=output, **options)
