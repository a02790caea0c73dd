r"""Transfer-function and low-order-equivalent-system identification (SIDPAC ``tfest``, ``loest``).

A single-input single-output transfer function with numerator order ``m``,
monic denominator of order ``n`` and an equivalent time delay :math:`\tau`,

.. math:: \frac{y(s)}{u(s)} = \frac{b_m s^m + \dots + b_0}{s^n + a_{n-1}s^{n-1}
          + \dots + a_0}\, e^{-\tau s},

is identified from the Fourier transforms :math:`\tilde u, \tilde z` at the analysis
frequencies. **Equation error** (``tfest``): multiplying out the denominator gives
a regression, linear in the coefficients,

.. math:: \frac{(i\omega)^n\tilde z}{(i\omega)^{n-1}} =
          \sum_{j=0}^{m} b_j \frac{(i\omega)^j e^{-i\omega\tau}\tilde u}{(i\omega)^{n-1}}
          - \sum_{i=0}^{n-1} a_i \frac{(i\omega)^i\tilde z}{(i\omega)^{n-1}} + \nu ,

(SIDPAC's scaling by :math:`(i\omega)^{1-n}`), solved by complex least squares.
**Equivalent time delay** (``loest``): the cost of that regression, minimised over
the coefficients, is minimised over :math:`\tau \in [0, \tau_{max}]` (a grid of
101 delays, then a bounded scalar search between the best one's neighbours: the
cost has several minima in :math:`\tau`); the std of :math:`\tau` comes from the regressor
:math:`\partial\hat y/\partial\tau` appended, as in SIDPAC. With
``fit='output_error'`` the equation-error answer starts a nonlinear fit of
magnitude and phase together, minimising :math:`\sum_k|\tilde z_k -
H(i\omega_k)\tilde u_k|^2` over coefficients and delay (``scipy.optimize``),
std :math:`s^2 (J^TJ)^{-1}` with :math:`s^2 = \sum|v|^2/(N-p)`.

The result carries the modal values of the denominator (natural frequency and
damping of every root pair, :math:`\omega_n = |s|`, :math:`\zeta = -\mathrm{Re}\,s/|s|`)
and the time-domain check: the identified transfer function simulated with the
measured input (zero initial state) against the measured output, with R².

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, sec. 7.6.
Tischler, M. B. and Remple, R. K., *Aircraft and Rotorcraft System Identification*,
2nd ed., AIAA 2012, ch. 11 (low-order equivalent systems).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import optimize, signal

from aerosid.data import FlightData, frozen_array
from aerosid.errors import OptionError
from aerosid.estimation.frequency._spectra import frequency_grid, transforms
from aerosid.estimation.frequency.results import complex_json
from aerosid.estimation.regression import least_squares
from aerosid.estimation.results import jsonable

__all__ = ["TransferFunctionResult", "loest", "tfest"]

_FITS = ("equation_error", "output_error")


@dataclass(frozen=True, eq=False)
class TransferFunctionResult:
    """An identified SISO transfer function with its error bounds (immutable).

    Attributes
    ----------
    numerator, denominator : ndarray
        Coefficients in descending powers of s (``denominator[0] == 1``).
    delay, delay_std : float
        Equivalent time delay [s] and its std (0 and NaN when not estimated).
    names : tuple of str
        ``b<m> .. b0, a<n-1> .. a0`` (and ``tau`` when estimated).
    estimates, std : ndarray, shape (p,)
    covariance : ndarray, shape (p, p)
    fit_variance : float
        :math:`s^2` of the frequency-domain fit.
    natural_frequency, damping : ndarray
        :math:`\\omega_n` [rad/s] and :math:`\\zeta` of the denominator roots (one per
        real root or complex pair).
    frequency : ndarray, shape (nf,)
        Analysis frequencies [Hz].
    response : ndarray of complex, shape (nf,)
        Identified frequency response :math:`H(i\\omega)` at ``frequency``.
    measured_response : ndarray of complex, shape (nf,)
        :math:`\\tilde z/\\tilde u` from the data.
    time, simulated, measured : ndarray, shape (n,)
        Time-domain check: the model driven by the measured input, and the data.
    r2 : float
        R² of ``simulated`` against ``measured`` (fraction; NaN when the model is
        not strictly proper and cannot be simulated).
    input, output, method : str
    options : mapping
    """

    numerator: np.ndarray
    denominator: np.ndarray
    delay: float
    delay_std: float
    names: tuple[str, ...]
    estimates: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    fit_variance: float
    natural_frequency: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    response: np.ndarray
    measured_response: np.ndarray
    time: np.ndarray
    simulated: np.ndarray
    measured: np.ndarray
    r2: float
    input: str = "u"
    output: str = "z"
    method: str = "tfest"
    options: dict[str, Any] = field(default_factory=dict)

    _ARRAYS = ("numerator", "denominator", "estimates", "std", "covariance",
               "natural_frequency", "damping", "frequency", "response", "measured_response",
               "time", "simulated", "measured")

    def __post_init__(self):
        for name in self._ARRAYS:
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "names", tuple(self.names))

    def __getitem__(self, name: str) -> float:
        try:
            return float(self.estimates[self.names.index(name)])
        except ValueError:
            raise OptionError(f"no coefficient {name!r}; coefficients are "
                              f"{', '.join(self.names)}") from None

    def summary(self) -> str:
        """Transfer function, coefficient table, modes and the time-domain R²."""
        def poly(c):
            n = len(c) - 1
            return " + ".join(f"{v:.6g} s^{n - k}" if n - k > 1 else
                              (f"{v:.6g} s" if n - k == 1 else f"{v:.6g}")
                              for k, v in enumerate(c))

        lines = [f"{self.method}: {self.output}/{self.input} = ({poly(self.numerator)}) / "
                 f"({poly(self.denominator)})" + (f" exp(-{self.delay:.4g} s)"
                                                  if self.delay else "")]
        head = f"{'name':<8}{'value':>14}{'std':>12}{'std %':>9}"
        lines += [head, "-" * len(head)]
        for k, name in enumerate(self.names):
            v, s = self.estimates[k], self.std[k]
            pct = 100 * s / abs(v) if v != 0 else np.inf
            lines.append(f"{name:<8}{v:>14.6g}{s:>12.4g}{pct:>9.2f}")
        lines.append("-" * len(head))
        lines.append("modes: " + ", ".join(f"wn {w:.4g} rad/s, zeta {z:.3g}" for w, z in
                                           zip(self.natural_frequency, self.damping,
                                               strict=True)))
        lines.append(f"fit variance s^2 = {self.fit_variance:.4g}; time-domain R^2 = "
                     f"{100 * self.r2:.2f} %")
        return "\n".join(lines)

    def to_dict(self, *, include_series: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary (complex responses as ``{'real', 'imag'}``)."""
        out: dict[str, Any] = {"kind": "TransferFunctionResult", "names": list(self.names)}
        for name in self._ARRAYS:
            if name in ("time", "simulated", "measured") and not include_series:
                continue
            out[name] = complex_json(getattr(self, name))
        out.update(delay=self.delay, delay_std=jsonable(self.delay_std),
                   fit_variance=self.fit_variance, r2=jsonable(self.r2), input=self.input,
                   output=self.output, method=self.method, options=jsonable(self.options))
        return out


def _regression(U, Z, jw, nord, dord, tau):
    """SIDPAC's scaled regression: dependent variable (N,), regressors (N, p)."""
    Ul = U * np.exp(-jw * tau)
    scale = jw ** (dord - 1)
    num = [Ul * jw ** j for j in range(nord, -1, -1)]
    den = [-Z * jw ** i for i in range(dord - 1, -1, -1)]
    return Z * jw ** dord / scale, np.column_stack(num + den) / scale[:, None]


def _response(num, den, tau, jw):
    return np.polyval(num, jw) / np.polyval(den, jw) * np.exp(-jw * tau)


def _modes(den):
    roots = np.roots(den)
    roots = roots[np.imag(roots) >= 0]                 # one per complex pair
    wn = np.abs(roots)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -np.real(roots) / wn, np.nan)
    order = np.argsort(wn)
    return wn[order], zeta[order]


def _simulate(num, den, tau, t, u):
    if len(num) >= len(den):
        return np.full(t.size, np.nan)
    ul = np.interp(t - tau, t, u, left=0.0) if tau > 0 else u
    _, y, _ = signal.lsim((num, den), ul, t - t[0])
    return np.asarray(y)


def _r2(z, y) -> float:
    if not np.all(np.isfinite(y)):
        return float("nan")
    zc = z - z.mean()
    return float(1.0 - np.sum((z - y) ** 2) / np.sum(zc * zc))


def _names(nord, dord):
    return tuple(f"b{j}" for j in range(nord, -1, -1)) + tuple(
        f"a{i}" for i in range(dord - 1, -1, -1))


def _check_orders(nord, dord, where):
    try:
        nord, dord = int(nord), int(dord)
    except (TypeError, ValueError):
        raise OptionError(f"{where}: orders must be integers") from None
    if nord < 0 or dord < 1 or nord > dord:
        raise OptionError(f"{where}: need 0 <= numerator_order <= denominator_order, "
                          f"denominator_order >= 1; got {nord}, {dord}")
    return nord, dord


def _fit(data, input, output, *, numerator_order, denominator_order, frequency, band,
         spacing, detrend, where, tau_search=None, fit="equation_error", delay=0.0):
    if not isinstance(data, FlightData):
        raise OptionError(f"{where}: data must be one FlightData (a SISO record)")
    if fit not in _FITS:
        raise OptionError(f"{where}: fit must be one of {_FITS}, got {fit!r}")
    nord, dord = _check_orders(numerator_order, denominator_order, where)
    f = frequency_grid(where, frequency, band, spacing)
    U = transforms([data], [input], f, detrend=detrend, where=where)[:, 0]
    Z = transforms([data], [output], f, detrend=detrend, where=where)[:, 0]
    jw = 2j * np.pi * f
    names = _names(nord, dord)
    if (nord + 1 + dord) + (tau_search is not None) >= f.size:
        raise OptionError(f"{where}: {f.size} frequencies are too few for "
                          f"{nord + 1 + dord} coefficients")

    def solve(tau):
        zr, xr = _regression(U, Z, jw, nord, dord, tau)
        return least_squares(xr, zr, names, colored=False, output=output), xr

    tau = delay
    if tau_search is not None:
        grid = np.linspace(0.0, tau_search, 101)       # the cost is multimodal in tau:
        costs = [solve(g)[0].fit_error for g in grid]  # grid first, then refine the bracket
        k = int(np.argmin(costs))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        res = optimize.minimize_scalar(lambda s: float(solve(s)[0].fit_error), bounds=(lo, hi),
                                       method="bounded", options={"xatol": 1e-7})
        tau = float(res.x) if res.fun <= costs[k] else float(grid[k])
    lsq, xr = solve(tau)
    theta = np.array(lsq.estimates)
    cov = np.array(lsq.covariance)
    s2 = lsq.fit_error ** 2
    out_names = names
    if tau_search is not None:                          # std of tau: d(yhat)/d(tau) appended
        dtau = (xr[:, :nord + 1] * -jw[:, None]) @ theta[:nord + 1]
        xa = np.column_stack([xr, dtau])
        cov = s2 * np.linalg.inv(np.real(xa.conj().T @ xa))
        theta = np.append(theta, tau)
        out_names = (*names, "tau")
    if fit == "output_error":
        theta, cov, s2 = _output_error_refine(theta, U, Z, jw, nord, dord,
                                              None if tau_search is not None else tau)
    num = theta[:nord + 1]
    den = np.concatenate([[1.0], theta[nord + 1:nord + 1 + dord]])
    tau = float(theta[-1]) if tau_search is not None else tau
    wn, zeta = _modes(den)
    u, z = data[input], data[output]
    y = _simulate(num, den, tau, data.time, u)
    std = np.sqrt(np.abs(np.diag(cov)))
    return TransferFunctionResult(
        numerator=num, denominator=den, delay=tau,
        delay_std=float(std[-1]) if tau_search is not None else float("nan"),
        names=out_names, estimates=theta, std=std, covariance=cov, fit_variance=float(s2),
        natural_frequency=wn, damping=zeta, frequency=f,
        response=_response(num, den, tau, jw), measured_response=Z / U, time=data.time,
        simulated=y, measured=z, r2=_r2(z, y), input=input, output=output,
        method=where, options={"numerator_order": nord, "denominator_order": dord,
                               "detrend": detrend, "fit": fit,
                               "tau_max": tau_search})


def _output_error_refine(theta0, U, Z, jw, nord, dord, tau):
    """Nonlinear least squares on Z - H(jw) U (magnitude and phase together).

    ``tau`` is the fixed delay, or None when it is the last entry of ``theta0``.
    """
    def residual(th):
        num = th[:nord + 1]
        den = np.concatenate([[1.0], th[nord + 1:nord + 1 + dord]])
        v = Z - _response(num, den, th[-1] if tau is None else tau, jw) * U
        return np.concatenate([v.real, v.imag])

    sol = optimize.least_squares(residual, theta0, method="lm", xtol=1e-12, ftol=1e-12)
    n, p = Z.size, theta0.size
    r = sol.fun
    s2 = float(r @ r) / (n - p)
    cov = s2 * np.linalg.inv(sol.jac.T @ sol.jac)
    return sol.x, cov, s2


def tfest(data: FlightData, input: str, output: str, *, numerator_order: int,
          denominator_order: int, frequency=None, band=None, spacing=None,
          delay: float = 0.0, detrend: str = "none",
          fit: str = "equation_error") -> TransferFunctionResult:
    """Transfer function ``output/input`` by frequency-domain equation error (SIDPAC ``tfest``).

    Parameters
    ----------
    data : FlightData
        One uniformly sampled record.
    input, output : str
        Channel names.
    numerator_order, denominator_order : int
        ``0 <= m <= n``, ``n >= 1``.
    frequency, band, spacing :
        Analysis frequencies [Hz] (see :func:`~aerosid.estimation.frequency.fd_regression`).
    delay : float
        A known time delay [s] applied to the input (default 0); :func:`loest`
        estimates it.
    detrend : {'none', 'endpoints'}
        ``'none'`` (default, as SIDPAC's ``tfest``) transforms the signals as they are.
    fit : {'equation_error', 'output_error'}
        Equation error alone, or refined by a fit of magnitude and phase.

    Returns
    -------
    TransferFunctionResult
    """
    if not np.isfinite(delay) or delay < 0:
        raise OptionError(f"tfest: delay must be >= 0 s, got {delay!r}")
    return _fit(data, input, output, numerator_order=numerator_order,
                denominator_order=denominator_order, frequency=frequency, band=band,
                spacing=spacing, detrend=detrend, where="tfest", fit=fit, delay=float(delay))


def loest(data: FlightData, input: str, output: str, *, numerator_order: int,
          denominator_order: int, frequency=None, band=None, spacing=None,
          max_delay: float = 0.5, detrend: str = "none",
          fit: str = "equation_error") -> TransferFunctionResult:
    """Low-order equivalent system with equivalent time delay (SIDPAC ``loest``).

    Parameters
    ----------
    data, input, output, numerator_order, denominator_order, frequency, band, spacing,
    detrend, fit :
        As :func:`tfest`.
    max_delay : float
        Upper end of the delay search [s] (default 0.5 s, SIDPAC's default range).

    Returns
    -------
    TransferFunctionResult
        With ``tau`` among the estimates and ``delay_std``.
    """
    if not (np.isfinite(max_delay) and max_delay > 0):
        raise OptionError(f"loest: max_delay must be > 0 s, got {max_delay!r}")
    return _fit(data, input, output, numerator_order=numerator_order,
                denominator_order=denominator_order, frequency=frequency, band=band,
                spacing=spacing, detrend=detrend, where="loest", tau_search=float(max_delay),
                fit=fit)
