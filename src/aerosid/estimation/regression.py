r"""Equation-error least squares with honest error bounds.

The equation-error model is linear in the parameters,

.. math::  z = X\theta + \nu ,

with ``z`` (N,) the measured dependent variable (e.g. an in-flight aerodynamic
coefficient), ``X`` (N, p) the regressors and ``nu`` the equation error. The
ordinary least-squares estimate minimises :math:`\tfrac12\nu^T\nu`:

.. math::  \hat\theta = (X^TX)^{-1}X^Tz ,\qquad
           \operatorname{Cov}\hat\theta = s^2 (X^TX)^{-1},\qquad
           s^2 = \frac{\hat\nu^T\hat\nu}{N-p}.

It is computed from a thin QR factorisation ``X = QR`` (never by forming
``X^T X``): :math:`\hat\theta = R^{-1}Q^Tz`, :math:`(X^TX)^{-1}=R^{-1}R^{-T}`.

**Coloured residuals.** The conventional covariance assumes white residuals.
Flight-data residuals are coloured (modelling error, turbulence), and the
conventional standard errors are then too small by factors of 2–5. Morelli &
Klein's residual-autocorrelation method estimates the residual autocorrelation

.. math::  \hat R_{\nu\nu}(k) = \frac1N\sum_{i=1}^{N-k}\hat\nu(i)\hat\nu(i+k)

and uses the sandwich covariance

.. math::  \operatorname{Cov}\hat\theta = (X^TX)^{-1}
           \Big[\sum_{i=1}^N\sum_{j=1}^N x(i)\hat R_{\nu\nu}(i-j)x^T(j)\Big](X^TX)^{-1}.

The double sum is :math:`X^T T X` with ``T`` the symmetric Toeplitz matrix of
:math:`\hat R_{\nu\nu}`; ``T X`` is a convolution of every column of ``X`` with the
two-sided autocorrelation, evaluated here by FFT in :math:`O(pN\log N)`. With
several maneuvers concatenated ("data partitioning") the autocorrelation is
estimated and applied per segment: no correlation is assumed across segments.

**Fit statistics** (constant term in the model): :math:`R^2 = 1-\mathrm{SSE}/\mathrm{SST}`,
adjusted :math:`\bar R^2 = 1-(1-R^2)(N-1)/(N-p)`, fit error ``s``, the partial
F-ratio of each term :math:`F_j=\hat\theta_j^2/\hat\sigma_j^2` (= t²: the F for
removing that single term), the overall F for the regression, and Morelli's
predicted squared error

.. math::  \mathrm{PSE} = \frac{\hat\nu^T\hat\nu}{N} + \sigma^2_{\max}\frac{p}{N},
           \qquad \sigma^2_{\max} = \frac1N\sum_{i=1}^N (z(i)-\bar z)^2 .

**Complex data** (frequency-domain equation error, Klein & Morelli sec. 7.4): with
complex regressors and dependent variable (Fourier transforms at ``N`` frequencies)
and real parameters the cost :math:`\tfrac12\nu^H\nu` gives

.. math::  \hat\theta = [\mathrm{Re}(X^HX)]^{-1}\mathrm{Re}(X^Hz),\qquad
           \operatorname{Cov}\hat\theta = s^2[\mathrm{Re}(X^HX)]^{-1},\qquad
           s^2 = \frac{\hat\nu^H\hat\nu}{N-p},

computed by QR of the real and imaginary parts stacked; the degrees of freedom
are ``N - p`` with ``N`` the number of complex equations, as SIDPAC's ``lesq``
counts them. For circular complex noise (each Fourier coefficient's real and
imaginary parts independent with equal variance, as for white noise away from 0
and Nyquist) this :math:`s^2` is twice the per-component variance, so the
standard errors are :math:`\sqrt2` times the scatter of the estimates: the
peers' convention, kept so that results compare with theirs, and a cushion for
frequencies spaced closer than :math:`1/T` (correlated coefficients). The
coloured-residual correction (a time-domain autocorrelation)
and total least squares have no complex variant here and raise
:class:`~aerosid.errors.OptionError`.

**Total least squares** (errors in the regressors as well as in ``z``): the
estimate minimises the Frobenius norm of the corrections to ``[X z]``. Columns
named in ``exact`` (by default every constant column) are free of error, which
gives the mixed LS–TLS problem of Golub, Hoffman & Stewart: QR-factorise
``[X_exact X_noisy z]``, solve the TLS problem on the trailing block by SVD (the
right singular vector of the smallest singular value), and back-substitute for
the exact columns. The covariance reported is the first-order asymptotic one,
:math:`\hat\sigma^2(1+\|\theta_n\|^2)(X^TX-N\hat\sigma^2 D)^{-1}` with ``D``
selecting the noisy columns and :math:`\hat\sigma^2=\sigma_{\min}^2/(N-p)`
(Gleser 1981; Van Huffel & Vandewalle 1991). TLS assumes equal error variance in
every noisy column: scale the columns first (``error_scale``).

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification: Theory and
Practice*, AIAA 2006, ch. 5 (least squares, fit statistics, coloured residuals).
Morelli, E. A. and Klein, V., "Determining the accuracy of maximum likelihood
parameter estimates with colored residuals", NASA CR-194893, 1994.
Morelli, E. A., "Global nonlinear parametric modeling with application to F-16
aerodynamics", ACC 1998 (predicted squared error).
Golub, G. H., Hoffman, A. and Stewart, G. W., "A generalization of the
Eckart-Young-Mirsky matrix approximation theorem", Lin. Alg. Appl. 88, 1987.
Van Huffel, S. and Vandewalle, J., *The Total Least Squares Problem*, SIAM 1991.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import linalg, special

from aerosid.data import frozen_array
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation._convolution import convolve_columns
from aerosid.estimation.results import jsonable

__all__ = [
    "RegressionResult",
    "colored_residual_covariance",
    "convolve_columns",
    "least_squares",
    "tls_kernel",
    "total_least_squares",
    "least_squares_data",
    "ols_kernel",
]

_METHODS = ("ols", "tls")


# ---------------------------------------------------------------------------- kernels
@dataclass(frozen=True)
class _Fit:
    theta: np.ndarray
    xtx_inv: np.ndarray   # (X^T X)^-1, or the TLS-corrected inverse
    residuals: np.ndarray
    cov_scale: float      # s^2 (OLS) or sigma^2 (1 + |theta_n|^2) (TLS)
    note: str = ""        # why the covariance is undefined (NaN), if it is


def ols_kernel(X: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Least-squares estimate by thin QR.

    Parameters
    ----------
    X : ndarray, shape (N, p)
        Regressors, full column rank (real, or complex with ``z`` complex).
    z : ndarray, shape (N,)
        Dependent variable.

    Returns
    -------
    theta : ndarray, shape (p,)
        Real estimate (for complex data the minimiser of :math:`\nu^H\nu`).
    xtx_inv : ndarray, shape (p, p)
        :math:`(X^TX)^{-1} = R^{-1}R^{-T}` (:math:`[\mathrm{Re}\,X^HX]^{-1}` for complex data).
    residuals : ndarray, shape (N,)
    """
    A, b = (_stack_complex(X), _stack_complex(z)) if np.iscomplexobj(X) else (X, z)
    Q, R = linalg.qr(A, mode="economic", check_finite=False)
    theta = linalg.solve_triangular(R, Q.T @ b, check_finite=False)
    Rinv = linalg.solve_triangular(R, np.eye(R.shape[0]), check_finite=False)
    return theta, Rinv @ Rinv.T, z - X @ theta


def _stack_complex(a: np.ndarray) -> np.ndarray:
    """Real and imaginary parts stacked along the first axis (real parameters)."""
    return np.concatenate([a.real, a.imag], axis=0)


def _sumsq(v: np.ndarray) -> float:
    """:math:`v^Hv` (real)."""
    return float(np.vdot(v, v).real)


def _ols(X, z) -> _Fit:
    theta, xtx_inv, v = ols_kernel(X, z)
    dof = X.shape[0] - X.shape[1]
    return _Fit(theta, xtx_inv, v, _sumsq(v) / dof)


def tls_kernel(X: np.ndarray, Z: np.ndarray, exact: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """Mixed LS–TLS estimate for one or several outputs from one SVD.

    Parameters
    ----------
    X : ndarray, shape (N, p)
        Regressors.
    Z : ndarray, shape (N, d)
        Dependent variables, all explained by the same regressors.
    exact : ndarray of bool, shape (p,)
        Columns of ``X`` free of error.

    Returns
    -------
    theta : ndarray, shape (p, d)
        :math:`\\Theta_n = -V_{12}V_{22}^{-1}` from the right singular vectors of the
        ``d`` smallest singular values of the noisy block, the exact rows by
        back-substitution.
    noisy : ndarray of bool, shape (p,)
        ``~exact``.
    sigma2 : float
        Error variance per noisy column, sum of the ``d`` smallest squared singular
        values over ``d (N - p)``.
    """
    n, p = X.shape
    d = Z.shape[1]
    order = np.concatenate([np.flatnonzero(exact), np.flatnonzero(~exact)])
    n1 = int(exact.sum())
    A = np.column_stack([X[:, order], Z])
    _, R = linalg.qr(A, mode="economic", check_finite=False)
    _, sv, vt = linalg.svd(R[n1:, n1:], check_finite=False)
    V = vt[-d:].T                                   # (p - n1 + d, d)
    v22 = V[p - n1:]
    if abs(np.linalg.det(v22)) < 1e-14 * max(1.0, np.linalg.norm(V) ** d):
        raise EstimationError(
            "least_squares(method='tls'): the TLS problem is non-generic (the smallest "
            "singular vectors have no z component); use method='ols'"
        )
    theta_n = -linalg.solve(v22.T, V[:p - n1].T, check_finite=False).T
    if n1:
        rhs = R[:n1, p:] - R[:n1, n1:p] @ theta_n
        theta_e = linalg.solve_triangular(R[:n1, :n1], rhs, check_finite=False)
    else:
        theta_e = np.empty((0, d))
    theta = np.empty((p, d))
    theta[order] = np.vstack([theta_e, theta_n])
    sigma2 = float(np.sum(sv[-d:] ** 2)) / (d * (n - p))
    return theta, ~exact, sigma2


def _tls(X, Z, exact: np.ndarray, std: str) -> list[_Fit]:
    """One fit per column of ``Z`` (N, d), covariance by the ``std`` definition."""
    n, p = X.shape
    theta, noisy, sigma2 = tls_kernel(X, Z, exact)
    xtx = X.T @ X
    fits = []
    for j in range(Z.shape[1]):
        v = Z[:, j] - X @ theta[:, j]
        if std == "fvsysid":      # the OLS formula at the TLS estimate (FVSysID's LS_Stat)
            fits.append(_Fit(theta[:, j], _inv(xtx), v, float(v @ v) / (n - p)))
            continue
        tn = theta[noisy, j]
        corrected = xtx - n * sigma2 * np.diag(noisy.astype(float))
        try:
            linalg.cholesky(corrected, check_finite=False)
        except linalg.LinAlgError:   # the error variance swamps a regressor: no covariance
            fits.append(_Fit(theta[:, j], np.full((p, p), np.nan), v,
                             sigma2 * (1.0 + float(tn @ tn)), _UNDEFINED))
            continue
        fits.append(_Fit(theta[:, j], _inv(corrected), v, sigma2 * (1.0 + float(tn @ tn))))
    return fits


_UNDEFINED = ("asymptotic TLS covariance undefined (std NaN): X'X - N sigma^2 D is not positive "
              "definite, the common error variance sigma^2 exceeds the spread of a noisy "
              "regressor (the columns' errors differ in scale: give error_scale, mark the "
              "column exact, or use tls_std='fvsysid')")


def _inv(a: np.ndarray) -> np.ndarray:
    try:
        return linalg.inv(a, check_finite=False)
    except linalg.LinAlgError:  # pragma: no cover - degenerate
        return np.full(a.shape, np.nan)


def colored_residual_covariance(
    X: np.ndarray, residuals: np.ndarray, xtx_inv: np.ndarray, segments: Sequence[int] | None = None
) -> np.ndarray:
    r"""Parameter covariance corrected for coloured residuals (Morelli & Klein).

    Parameters
    ----------
    X : ndarray, shape (N, p)
        Regressors.
    residuals : ndarray, shape (N,)
        Equation-error residuals :math:`\hat\nu`.
    xtx_inv : ndarray, shape (p, p)
        :math:`(X^TX)^{-1}`.
    segments : sequence of int, optional
        Lengths of concatenated maneuvers (summing to N); the residual
        autocorrelation is estimated within each one and not across them.

    Returns
    -------
    ndarray, shape (p, p)
        :math:`(X^TX)^{-1}\,X^T T X\,(X^TX)^{-1}` with ``T`` the Toeplitz matrix of
        the biased residual autocorrelation estimate.
    """
    n, p = X.shape
    bounds = np.cumsum([0, *(segments if segments is not None else [n])])
    middle = np.zeros((p, p))
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        v = residuals[a:b]
        m = b - a
        nfft = 1 << int(np.ceil(np.log2(2 * m)))
        fv = np.fft.rfft(v, nfft)
        rvv = np.fft.irfft(fv * np.conj(fv), nfft)[:m] / m         # R(0..m-1)
        kernel = np.concatenate([rvv[:0:-1], rvv])                  # R(-(m-1)..m-1)
        tx = convolve_columns(kernel, X[a:b])[m - 1:2 * m - 1]
        middle += X[a:b].T @ tx
    return xtx_inv @ middle @ xtx_inv


# ---------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class RegressionResult:
    """Result of an equation-error least-squares fit (immutable).

    Attributes
    ----------
    names : tuple of str
        Parameter (regressor) names, in column order.
    estimates : ndarray, shape (p,)
    std : ndarray, shape (p,)
        Conventional standard errors :math:`\\sqrt{s^2\\,\\mathrm{diag}(X^TX)^{-1}}`.
    std_colored : ndarray, shape (p,)
        Standard errors corrected for coloured residuals (NaN when not computed).
    covariance, covariance_colored, correlation : ndarray, shape (p, p)
        Conventional and coloured-residual covariance; parameter correlation
        (from the conventional covariance).
    r2, r2_adjusted : float
        Coefficient of determination and its adjusted value (fractions, not %).
    fit_error : float
        ``s``, the standard error of the fit (same unit as ``z``).
    f_partial : ndarray, shape (p,)
        Partial F-ratio of every term (:math:`\\hat\\theta_j^2/\\hat\\sigma_j^2`).
    f_total : float
        Overall F-ratio of the regression (NaN without a constant term).
    pse : float
        Predicted squared error (Morelli).
    t_values : ndarray, shape (p,)
        :math:`\\hat\\theta_j/\\hat\\sigma_j` (conventional std).
    confidence : float
        Level of ``ci_lower``/``ci_upper``.
    ci_lower, ci_upper : ndarray, shape (p,)
        Two-sided confidence interval, Student t with N − p degrees of freedom,
        built on ``std_colored`` where computed, else on ``std``.
    n_samples, dof : int
        N and N − p.
    fitted, residuals : ndarray, shape (N,)
        Complex for complex (frequency-domain) data.
    method : str
        ``'ols'`` or ``'tls'``.
    has_constant : bool
    segments : tuple of int
        Lengths of the concatenated maneuvers.
    output : str
        Name of the dependent variable.
    units : mapping name -> str
        SI unit of each parameter where known ([output] / [regressor]; filled in by
        :func:`least_squares_data` from the data's channel units).
    press : float
        Prediction sum of squares :math:`\\sum_i |\\hat\\nu_i / (1 - h_i)|^2`, the
        leave-one-out prediction error (same unit as ``z`` squared).
    leverage : ndarray, shape (N,)
        :math:`h_i = x_i^H(X^TX)^{-1}x_i`; see :meth:`prediction_interval`.
    """

    names: tuple[str, ...]
    estimates: np.ndarray
    std: np.ndarray
    std_colored: np.ndarray
    covariance: np.ndarray
    covariance_colored: np.ndarray
    correlation: np.ndarray
    r2: float
    r2_adjusted: float
    fit_error: float
    f_partial: np.ndarray
    f_total: float
    pse: float
    t_values: np.ndarray
    confidence: float
    ci_lower: np.ndarray
    ci_upper: np.ndarray
    n_samples: int
    dof: int
    fitted: np.ndarray
    residuals: np.ndarray
    method: str = "ols"
    has_constant: bool = True
    segments: tuple[int, ...] = ()
    output: str = "z"
    options: Mapping[str, Any] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    press: float = float("nan")
    leverage: np.ndarray | None = None

    _ARRAYS = ("estimates", "std", "std_colored", "covariance", "covariance_colored",
               "correlation", "f_partial", "t_values", "ci_lower", "ci_upper", "fitted",
               "residuals", "leverage")
    _SERIES = ("fitted", "residuals", "leverage")

    def __post_init__(self):
        if self.leverage is None:
            object.__setattr__(self, "leverage", np.full(int(self.n_samples), np.nan))
        for name in self._ARRAYS:
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "segments", tuple(int(s) for s in self.segments))
        object.__setattr__(self, "options", dict(self.options))
        object.__setattr__(self, "units", dict(self.units))

    @property
    def n_parameters(self) -> int:
        return len(self.names)

    def __getitem__(self, name: str) -> float:
        """Estimate of parameter ``name``."""
        try:
            return float(self.estimates[self.names.index(name)])
        except ValueError:
            raise EstimationError(
                f"no parameter {name!r}; parameters are {', '.join(self.names)}"
            ) from None

    def prediction_interval(self, confidence: float | None = None
                            ) -> tuple[np.ndarray, np.ndarray]:
        """Prediction interval of a new measurement at every fitted sample.

        :math:`\\hat z_i \\pm t_{N-p}\\, s\\sqrt{1 + h_i}` (Student t at ``confidence``,
        default the result's level), for the conventional (white-residual) error.

        Returns
        -------
        lower, upper : ndarray, shape (N,)
        """
        level = self.confidence if confidence is None else float(confidence)
        if not 0.0 < level < 1.0:
            raise OptionError(f"prediction_interval: confidence must lie in (0, 1), got {level}")
        half = (special.stdtrit(self.dof, 0.5 + level / 2.0) * self.fit_error
                * np.sqrt(1.0 + self.leverage))
        return self.fitted - half, self.fitted + half

    def high_correlations(self, limit: float = 0.9) -> list[tuple[str, str, float]]:
        """Parameter pairs with |correlation| above ``limit``."""
        c = self.correlation
        i, j = np.triu_indices(len(self.names), 1)
        sel = np.abs(c[i, j]) > limit
        return [(self.names[a], self.names[b], float(c[a, b])) for a, b in
                zip(i[sel], j[sel], strict=True)]

    def summary(self, *, angles: str = "rad") -> str:
        """Table: name, value, std, std %, coloured std, t, partial F, unit; then fit statistics.

        ``angles='deg'`` shows values, std and units per degree where the unit has radians.
        """
        from aerosid.units import angle_display

        units = self.units
        head = (f"{'name':<18}{'value':>14}{'std':>12}{'std %':>9}{'std col.':>12}"
                f"{'t':>10}{'F':>12}" + ("  unit" if units else ""))
        lines = [f"least squares ({self.method}) for {self.output}: N = {self.n_samples}, "
                 f"p = {self.n_parameters}", head, "-" * len(head)]
        for k, name in enumerate(self.names):
            scale, unit = angle_display(1.0, units.get(name) or "", angles)
            val, sd = self.estimates[k] * scale, self.std[k] * scale
            pct = 100.0 * sd / abs(val) if val != 0 else np.inf
            shown = ("  " + ((unit or "-") if name in units else "?")) if units else ""
            lines.append(f"{name:<18}{val:>14.6g}{sd:>12.4g}{pct:>9.2f}"
                         f"{self.std_colored[k] * scale:>12.4g}{self.t_values[k]:>10.3g}"
                         f"{self.f_partial[k]:>12.4g}{shown}")
        lines.append("-" * len(head))
        lines.append(f"R^2 = {100 * self.r2:.3f} %   adj. R^2 = {100 * self.r2_adjusted:.3f} %   "
                     f"s = {self.fit_error:.6g}   F = {self.f_total:.5g}   PSE = {self.pse:.6g}"
                     f"   PRESS = {self.press:.6g}")
        high = self.high_correlations()
        if high:
            lines.append("|correlation| > 0.9: " + ", ".join(
                f"({a}, {b}) {c:+.3f}" for a, b, c in high))
        return "\n".join(lines)

    def to_dict(self, *, include_series: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary (``include_series=False`` drops fitted/residuals)."""
        out: dict[str, Any] = {"kind": "RegressionResult", "names": list(self.names)}
        for name in self._ARRAYS:
            if name in self._SERIES and not include_series:
                continue
            a = np.where(np.isfinite(a := getattr(self, name)), a, np.nan)
            out[name] = ({"real": a.real.tolist(), "imag": a.imag.tolist()}
                         if np.iscomplexobj(a) else a.tolist())
        for name in ("r2", "r2_adjusted", "fit_error", "f_total", "pse", "confidence", "press"):
            out[name] = float(getattr(self, name))
        out.update(n_samples=self.n_samples, dof=self.dof, method=self.method,
                   has_constant=self.has_constant, segments=list(self.segments),
                   output=self.output, options=jsonable(self.options), units=dict(self.units))
        return out

    def to_json(self, **kwargs) -> str:
        """JSON text of :meth:`to_dict` (NaN written as ``NaN``)."""
        return json.dumps(self.to_dict(**kwargs))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RegressionResult:
        """Rebuild from :meth:`to_dict` output."""
        if d.get("kind") != "RegressionResult":
            raise EstimationError("from_dict: not a RegressionResult dictionary (kind field)")
        kw = {k: (np.asarray(v["real"]) + 1j * np.asarray(v["imag"])
                  if isinstance(v, Mapping) and set(v) == {"real", "imag"} else v)
              for k, v in d.items() if k != "kind"}
        n = int(d["n_samples"])
        for name in ("fitted", "residuals"):
            kw.setdefault(name, np.full(n, np.nan))
        return cls(**kw)

    @classmethod
    def from_json(cls, text: str) -> RegressionResult:
        """Rebuild from :meth:`to_json` output."""
        return cls.from_dict(json.loads(text))



# ---------------------------------------------------------------------------- front door
def _check_inputs(X, z, names):
    dtype = np.complex128 if np.iscomplexobj(X) or np.iscomplexobj(z) else np.float64
    X = np.asarray(X, dtype=dtype)
    z = np.asarray(z, dtype=dtype)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2:
        raise EstimationError(f"least_squares: X must be 2-D (N, p), got shape {X.shape}")
    if z.ndim != 1 or z.size != X.shape[0]:
        raise EstimationError(
            f"least_squares: z must be 1-D with N = {X.shape[0]} samples (rows of X), "
            f"got shape {z.shape}"
        )
    n, p = X.shape
    if names is None:
        names = tuple(f"x{k + 1}" for k in range(p))
    names = tuple(str(s) for s in names)
    if len(names) != p:
        raise EstimationError(f"least_squares: {len(names)} names for {p} columns of X")
    dup = sorted({s for s in names if names.count(s) > 1})
    if dup:
        raise EstimationError(f"least_squares: duplicate regressor name(s) {dup}")
    if n <= p:
        raise EstimationError(f"least_squares: N = {n} samples must exceed p = {p} parameters")
    bad = np.flatnonzero(~np.isfinite(X).all(axis=0))
    if bad.size:
        raise EstimationError(f"least_squares: regressor {names[bad[0]]!r} has non-finite values")
    if not np.isfinite(z).all():
        k = int(np.flatnonzero(~np.isfinite(z))[0])
        raise EstimationError(f"least_squares: z has a non-finite value at sample {k}")
    _check_rank(X, names)
    return X, z, names


def _check_rank(X, names):
    A = _stack_complex(X) if np.iscomplexobj(X) else X
    _, R, piv = linalg.qr(A, mode="economic", pivoting=True, check_finite=False)
    d = np.abs(np.diag(R))
    tol = max(X.shape) * np.finfo(float).eps * (d[0] if d.size else 0.0)
    dep = [names[piv[k]] for k in range(d.size) if d[k] <= tol]
    if dep:
        raise EstimationError(
            f"least_squares: regressor(s) {dep} are linearly dependent on the others "
            "(X is rank deficient); remove them or use stepwise()"
        )


def _constant_columns(X) -> np.ndarray:
    return np.all(X == X[:1], axis=0) & (X[0] != 0)


def least_squares(
    X,
    z,
    names: Sequence[str] | None = None,
    *,
    method: str = "ols",
    colored: bool | None = None,
    segments: Sequence[int] | None = None,
    confidence: float = 0.95,
    exact: Sequence[str] | None = None,
    error_scale=None,
    tls_std: str = "asymptotic",
    r2: str = "residual",
    output: str = "z",
) -> RegressionResult:
    """Equation-error least squares with conventional and coloured-residual errors.

    Parameters
    ----------
    X : array_like, shape (N, p)
        Regressors, one column per parameter (include a column of ones for a
        constant term; SIDPAC puts it last). Complex regressors (Fourier
        transforms) give the real-parameter complex least-squares estimate.
    z : array_like, shape (N,)
        Dependent variable (e.g. an in-flight coefficient), real or complex.
    names : sequence of str, optional
        Parameter names (default ``x1..xp``).
    method : {'ols', 'tls'}
        Ordinary or total least squares (errors in the regressors too).
    colored : bool, optional
        Also compute the covariance corrected for coloured residuals (default:
        True for real data; complex data have no such correction).
    segments : sequence of int, optional
        Lengths of concatenated maneuvers (data partitioning), summing to N.
    confidence : float, default 0.95
        Level of the confidence intervals, in (0, 1).
    exact : sequence of str, optional
        TLS only: columns free of error (default: the constant columns).
    error_scale : array_like, shape (p + 1,), optional
        TLS only: error standard deviation of each column of ``[X z]``; the
        columns are scaled by it so that the TLS assumption (equal error variance)
        holds, and the estimates are scaled back.
    tls_std : {'asymptotic', 'fvsysid'}
        TLS only: ``'asymptotic'`` (default) is the first-order covariance of the TLS
        estimate (module docstring); ``'fvsysid'`` is FVSysID's (``LS_Stat``): the OLS
        formula :math:`s^2(X^TX)^{-1}` with :math:`s^2` from the residuals
        :math:`z - X\\hat\\theta_{TLS}` over N − p, which ignores the errors in the
        regressors and is smaller.
    r2 : {'residual', 'explained'}
        ``'residual'`` (default): :math:`R^2 = 1 - \\mathrm{SSE}/\\mathrm{SST}`;
        ``'explained'``: :math:`\\sum(\\hat z-\\bar z)^2/\\mathrm{SST}` (FVSysID's
        ``LS_Stat``). They are equal for OLS with a constant term and differ for TLS,
        whose residuals are not orthogonal to the fit.
    output : str
        Name of ``z`` for the summary.

    Returns
    -------
    RegressionResult

    Raises
    ------
    EstimationError
        Shapes, non-finite values, N ≤ p or linearly dependent regressors.
    OptionError
        Unknown method, bad confidence level, ``segments`` not summing to N;
        ``method='tls'`` or ``colored=True`` with complex data.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = rng.normal(size=200)
    >>> z = 2 * x + 1 + 0.01 * rng.normal(size=200)
    >>> res = least_squares(np.column_stack([x, np.ones(200)]), z, ["x", "const"])
    >>> round(res["x"], 2)
    2.0
    """
    if method not in _METHODS:
        raise OptionError(f"least_squares: method must be one of {_METHODS}, got {method!r}")
    if not 0.0 < confidence < 1.0:
        raise OptionError(f"least_squares: confidence must lie in (0, 1), got {confidence!r}")
    _check_definitions(tls_std, r2, "least_squares")
    X, z, names = _check_inputs(X, z, names)
    n, p = X.shape
    if np.iscomplexobj(X):
        if method == "tls" or colored:
            what = "method='tls'" if method == "tls" else "colored=True"
            raise OptionError(
                f"least_squares: {what} has no complex (frequency-domain) variant; "
                "use method='ols' with colored=False for complex regressors")
        colored = False
    elif colored is None:
        colored = True
    if segments is None:
        segments = (n,)
    segments = tuple(int(s) for s in segments)
    if sum(segments) != n or min(segments) < 1:
        raise OptionError(f"least_squares: segments {segments} must be positive and sum to N = {n}")
    const = _constant_columns(X)
    if method == "ols":
        if exact is not None or error_scale is not None or tls_std != "asymptotic":
            raise OptionError(
                "least_squares: exact, error_scale and tls_std apply to method='tls' only")
        fit = _ols(X, z)
    else:
        ex = _exact_mask(exact, names, const, "least_squares")
        if error_scale is None:
            fit = _tls(X, z[:, None], ex, tls_std)[0]
        else:
            sc = np.asarray(error_scale, dtype=float).reshape(-1)
            if sc.size != p + 1 or not np.all(sc > 0):
                raise OptionError(f"least_squares: error_scale needs {p + 1} positive values")
            f = _tls(X / sc[:p], (z / sc[p])[:, None], ex, tls_std)[0]
            theta = f.theta * sc[p] / sc[:p]
            fit = _Fit(theta, f.xtx_inv * np.outer(1 / sc[:p], 1 / sc[:p]) * sc[p] ** 2,
                       z - X @ theta, f.cov_scale, f.note)
    return _assemble(X, z, names, fit, method=method, colored=colored, segments=segments,
                     confidence=confidence, has_constant=bool(const.any()), output=output,
                     r2_definition=r2, options={"tls_std": tls_std} if method == "tls" else None)


_TLS_STD = ("asymptotic", "fvsysid")
_R2 = ("residual", "explained")


def _check_definitions(tls_std, r2, where):
    if tls_std not in _TLS_STD:
        raise OptionError(f"{where}: tls_std must be one of {_TLS_STD}, got {tls_std!r}")
    if r2 not in _R2:
        raise OptionError(f"{where}: r2 must be one of {_R2}, got {r2!r}")


def _exact_mask(exact, names, const, where) -> np.ndarray:
    if exact is None:
        return const.copy()
    unknown = [e for e in exact if e not in names]
    if unknown:
        raise OptionError(f"{where}: exact names {unknown} are not regressors")
    return np.array([s in exact for s in names])


def total_least_squares(
    X,
    Z,
    names: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    *,
    exact: Sequence[str] | None = None,
    tls_std: str = "asymptotic",
    r2: str = "residual",
    colored: bool = True,
    segments: Sequence[int] | None = None,
    confidence: float = 0.95,
) -> tuple[RegressionResult, ...]:
    """Multivariate total least squares: several outputs on the same regressors, one SVD.

    The composed matrix ``[X Z]`` is decomposed once; the ``d`` right singular
    vectors of its smallest singular values give all outputs' estimates at once,
    :math:`\\Theta = -V_{12}V_{22}^{-1}` (Jategaonkar 2015 §6.9.2, FVSysID's
    ``attasLonLat_mV_TLS``; with ``exact`` columns the mixed LS–TLS form of the module
    docstring). The multivariate estimates differ from output-by-output TLS: the
    error matrix of the regressors is shared.

    Parameters
    ----------
    X : array_like, shape (N, p)
        Regressors common to every output.
    Z : array_like, shape (N, d)
        Dependent variables.
    names, outputs : sequence of str, optional
        Regressor and output names.
    exact : sequence of str, optional
        Columns free of error (default: the constant columns; ``[]`` treats every
        column as noisy, as FVSysID does).
    tls_std, r2, colored, segments, confidence
        As in :func:`least_squares`; the asymptotic covariance uses one error
        variance per noisy column, the sum of the ``d`` smallest squared singular
        values over ``d (N - p)``.

    Returns
    -------
    tuple of RegressionResult
        One per output, ``method='tls'``.
    """
    _check_definitions(tls_std, r2, "total_least_squares")
    if not 0.0 < confidence < 1.0:
        raise OptionError(
            f"total_least_squares: confidence must lie in (0, 1), got {confidence!r}")
    Z = np.asarray(Z, dtype=np.float64)
    if Z.ndim == 1:
        Z = Z[:, None]
    if Z.ndim != 2:
        raise EstimationError(f"total_least_squares: Z must be (N, d), got shape {Z.shape}")
    d = Z.shape[1]
    outputs = tuple(outputs) if outputs is not None else tuple(f"z{j + 1}" for j in range(d))
    if len(outputs) != d:
        raise EstimationError(f"total_least_squares: {len(outputs)} output names for {d} "
                              "columns of Z")
    checked = [_check_inputs(X, Z[:, j], names) for j in range(d)]
    X, _, names = checked[0]
    n = X.shape[0]
    segments = tuple(int(s) for s in (segments if segments is not None else (n,)))
    if sum(segments) != n or min(segments) < 1:
        raise OptionError(
            f"total_least_squares: segments {segments} must be positive and sum to N = {n}")
    const = _constant_columns(X)
    fits = _tls(X, Z, _exact_mask(exact, names, const, "total_least_squares"), tls_std)
    return tuple(
        _assemble(X, Z[:, j], names, f, method="tls", colored=colored, segments=segments,
                  confidence=confidence, has_constant=bool(const.any()), output=outputs[j],
                  r2_definition=r2, options={"tls_std": tls_std, "multivariate": d})
        for j, f in enumerate(fits))


def _assemble(X, z, names, fit: _Fit, *, method, colored, segments, confidence, has_constant,
              output, options=None, r2_definition="residual") -> RegressionResult:
    n, p = X.shape
    dof = n - p
    v = fit.residuals
    sse = _sumsq(v)
    sst = _sumsq(z - z.mean())
    cov = fit.cov_scale * fit.xtx_inv
    std = np.sqrt(np.diag(cov))
    if colored:
        cov_c = colored_residual_covariance(X, v, fit.xtx_inv, segments)
        std_c = np.sqrt(np.diag(cov_c))
    else:
        cov_c = np.full((p, p), np.nan)
        std_c = np.full(p, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(std, std)
        t_values = fit.theta / std
    if r2_definition == "explained":
        fc = (z - v) - z.mean()
        r2 = _sumsq(fc) / sst if sst > 0 else np.nan
    else:
        r2 = 1.0 - sse / sst if sst > 0 else np.nan
    # leverage h_i = x_i^T (X^T X)^-1 x_i: PRESS and prediction intervals
    xtx_inv = fit.xtx_inv if method == "ols" else _inv(X.T @ X)
    leverage = np.real(np.einsum("ij,ij->i", X @ xtx_inv, X.conj()))
    press = float(np.sum(np.abs(v / (1.0 - np.minimum(leverage, 1.0 - 1e-12))) ** 2))
    r2_adj = 1.0 - (1.0 - r2) * (n - 1) / dof if has_constant else 1.0 - (1.0 - r2) * n / dof
    s2 = sse / dof
    if has_constant and p > 1:
        f_total = ((sst - sse) / (p - 1)) / s2 if s2 > 0 else np.inf
    else:
        f_total = np.nan
    pse = sse / n + (sst / n) * p / n
    basis = std_c if colored else std
    half = special.stdtrit(dof, 0.5 + confidence / 2.0) * basis  # Student-t quantile
    return RegressionResult(
        names=names, estimates=fit.theta, std=std, std_colored=std_c, covariance=cov,
        covariance_colored=cov_c, correlation=corr, r2=r2, r2_adjusted=r2_adj,
        fit_error=float(np.sqrt(s2)), f_partial=t_values ** 2, f_total=float(f_total),
        pse=float(pse), t_values=t_values, confidence=confidence, ci_lower=fit.theta - half,
        ci_upper=fit.theta + half, n_samples=n, dof=dof, fitted=z - v, residuals=v,
        method=method, has_constant=has_constant, segments=segments, output=output,
        options=dict(options or {}, colored=colored, r2=r2_definition,
                     **({"covariance": fit.note} if fit.note else {})),
        press=press, leverage=leverage,
    )


def least_squares_data(
    data,
    output: str,
    terms,
    *,
    constant: bool = True,
    derived=None,
    **options,
) -> RegressionResult:
    """Least squares on one or several maneuvers with regressors named by expressions.

    Parameters
    ----------
    data : FlightData or sequence of FlightData
        Maneuvers; several are concatenated (data partitioning: no time
        continuity is needed, the coloured-residual correction is applied per
        maneuver).
    output : str
        Channel holding the dependent variable (e.g. ``'Cn'``).
    terms : sequence of str or RegressorPool
        Regressor expressions in the pool grammar (``'beta'``, ``'alpha^2*de'``,
        ``'(alpha-0.1)+'``), see :mod:`aerosid.estimation.regressors`.
    constant : bool, default True
        Append a constant term named ``'const'`` (last, as SIDPAC does) unless
        ``terms`` already holds one.
    derived : mapping, optional
        Extra derived variables ``name -> Derived`` for the expressions.
    **options
        Passed to :func:`least_squares` (``method``, ``colored``, ``confidence``...).

    Returns
    -------
    RegressionResult
    """
    from aerosid.estimation.regressors import (
        RegressorPool,
        channel_units,
        parameter_units,
        stack_maneuvers,
    )

    if "segments" in options or "names" in options:
        raise OptionError("least_squares_data: segments and names come from the data and terms")
    pool = terms if isinstance(terms, RegressorPool) else RegressorPool.from_names(
        terms, derived=derived)
    if constant and not pool.has_constant:
        pool = pool.with_constant()
    source, segments = stack_maneuvers(data)
    X = pool.matrix(source)
    if output not in source:
        raise EstimationError(f"least_squares_data: no output channel {output!r} in the data")
    z = np.asarray(source[output], dtype=np.float64)
    fit = least_squares(X, z, pool.names, segments=segments, output=output, **options)
    return dataclasses.replace(fit, units=parameter_units(pool.terms, output,
                                                          channel_units(data)))
