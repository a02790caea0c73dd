"""Recursive (sequential) estimation: augmented-state EKF and UKF, recursive least squares.

Augmented-state filters
-----------------------
The free parameters θ are appended to the state as random-walk states,

.. math::

    s_k = \\begin{bmatrix} x_k \\\\ \\theta_k \\end{bmatrix}, \\quad
    s_{k+1} = \\begin{bmatrix} \\mathrm{RK4}(x_k; u_k, u_{k+1}, \\theta_k) \\\\ \\theta_k
    \\end{bmatrix} + w_k, \\quad z_k = h(x_k, u_k, \\theta_k) + b_y + v_k,

with :math:`w_k \\sim N(0, \\operatorname{blockdiag}(F F^T \\Delta t,\\,
\\sigma_\\theta^2 I))` and :math:`v_k \\sim N(0, R)`; the same RK4 step as output
error (:func:`aerosid.models.simulate.rk4_step`). The filters run over each
maneuver with ``lax.scan``; several maneuvers are processed one after the
other, the parameter estimate and its covariance carried over, the state reset
to each maneuver's initial state.

* :func:`ekf` — extended Kalman filter: the transition and observation
  Jacobians are exact (``jax.jacfwd`` of the RK4 step and of h), the update is in
  Joseph form.
* :func:`ukf` — unscented Kalman filter with a sigma-point strategy object
  (:class:`MerweScaledSigmaPoints`, Van der Merwe 2004), additive noise.

Recursive least squares
-----------------------
:func:`rls` estimates :math:`z_k = x_k^T\\theta + e_k` with exponential
forgetting λ (Ljung & Söderström 1983):
:math:`K = P x/(\\lambda + x^T P x)`, :math:`\\theta \\leftarrow \\theta + K(z -
x^T\\theta)`, :math:`P \\leftarrow (P - K x^T P)/\\lambda`; the residual variance
is estimated with the same forgetting and the standard deviations are
:math:`\\hat\\sigma\\sqrt{\\operatorname{diag} P}`. With λ = 1 and a diffuse
start it converges to ordinary least squares.

Every function returns a frozen :class:`RecursiveResult` with the parameter
time histories and their standard deviations.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 7.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA, 2006, ch. 7.
Van der Merwe, R., *Sigma-Point Kalman Filters for Probabilistic Inference in
Dynamic State-Space Models*, PhD thesis, OGI, 2004.
"""

from __future__ import annotations

import json
import math
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.data import frozen_array
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.problem import build_problem
from aerosid.estimation.results import jsonable
from aerosid.models._jax import jax, jnp
from aerosid.models.simulate import rk4_step

__all__ = ["MerweScaledSigmaPoints", "RecursiveResult", "ekf", "rls", "ukf"]


# ---------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class RecursiveResult:
    """Parameter time histories of a recursive estimator.

    Attributes
    ----------
    method : str
        ``'ekf'``, ``'ukf'`` or ``'rls'``.
    model : str
    names : tuple of str
        Estimated parameters, in column order.
    time : ndarray, shape (N,)
        Sample times of all maneuvers, concatenated [s].
    history, std_history : ndarray, shape (N, n_p)
        Estimates and standard deviations after each measurement update.
    covariance : ndarray, shape (n_p, n_p)
        Final parameter covariance.
    innovations : ndarray, shape (N, n_y)
        Measurement minus predicted output (a-priori).
    states : ndarray, shape (N, n_x)
        Filtered states (empty for RLS).
    fixed : mapping
        Values of the parameters that were held fixed.
    options : mapping
    """

    method: str
    model: str
    names: tuple[str, ...]
    time: np.ndarray
    history: np.ndarray
    std_history: np.ndarray
    covariance: np.ndarray
    innovations: np.ndarray
    states: np.ndarray
    fixed: Any = field(default_factory=dict)
    options: Any = field(default_factory=dict)

    def __post_init__(self):
        for n in ("time", "history", "std_history", "covariance", "innovations", "states"):
            object.__setattr__(self, n, frozen_array(getattr(self, n)))
        object.__setattr__(self, "fixed", MappingProxyType(dict(self.fixed)))
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))

    @property
    def values(self) -> dict[str, float]:
        """Final estimates by name."""
        return dict(zip(self.names, self.history[-1].tolist(), strict=True))

    @property
    def std(self) -> dict[str, float]:
        """Final standard deviations by name."""
        return dict(zip(self.names, self.std_history[-1].tolist(), strict=True))

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.history)))

    def summary(self) -> str:
        lines = [f"{self.method} — {self.model}: {self.time.size} samples",
                 f"{'parameter':<18}{'value':>14}{'std':>12}"]
        lines += [f"{n:<18}{v:>14.6g}{s:>12.4g}" for n, v, s in
                  zip(self.names, self.history[-1], self.std_history[-1], strict=True)]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        s = self.std
        return {"method": self.method, "model": self.model, "converged": self.finite,
                "parameters": {n: {"value": v, "std": s[n], "free": True}
                               for n, v in self.values.items()},
                "fixed": dict(self.fixed), "time": self.time.tolist(),
                "history": self.history.tolist(), "std_history": self.std_history.tolist(),
                "covariance": self.covariance.tolist(),
                "innovations": self.innovations.tolist(), "states": self.states.tolist(),
                "options": jsonable(dict(self.options))}

    def to_json(self) -> str:
        return json.dumps(self.to_dict())



# ---------------------------------------------------------------------------- sigma points
@dataclass(frozen=True)
class MerweScaledSigmaPoints:
    """Scaled sigma points (Van der Merwe 2004): 2n + 1 points, spread α, prior β, κ."""

    alpha: float = 0.5
    beta: float = 2.0
    kappa: float = 0.0

    def __post_init__(self):
        if not (self.alpha > 0 and self.beta >= 0):
            raise OptionError("sigma points: alpha must be > 0 and beta >= 0")

    def weights(self, n: int):
        lam = self.alpha**2 * (n + self.kappa) - n
        wm = np.full(2 * n + 1, 0.5 / (n + lam))
        wc = wm.copy()
        wm[0] = lam / (n + lam)
        wc[0] = wm[0] + 1.0 - self.alpha**2 + self.beta
        return jnp.asarray(wm), jnp.asarray(wc), n + lam

    def points(self, mean, cov, scale):
        L = jnp.linalg.cholesky(scale * cov)
        return jnp.concatenate([mean[None], mean[None] + L.T, mean[None] - L.T], axis=0)


# ---------------------------------------------------------------------------- kernels
def _psd(P):
    return 0.5 * (P + P.T)


class _Kernels:
    """Compiled scans for one (model, layout, positions) structure."""

    def __init__(self, model, layout, sigma):
        self.model, self.layout, self.sigma = model, layout, sigma
        self.ekf = jax.jit(self._ekf, static_argnames=("positions", "theta_index"))
        self.ukf = jax.jit(self._ukf, static_argnames=("positions", "theta_index"))

    def _parts(self, full, theta, positions, theta_index):
        full = full.at[jnp.array(positions, dtype=jnp.int32)].set(
            theta[jnp.array(theta_index, dtype=jnp.int32)]) if positions else full
        p, _, by, _, _ = self.layout.split(full)
        return p, by

    def _fns(self, full, positions, theta_index, nx):
        f, h = self.model.f, self.model.h

        def trans(s, tk, dtk, uk, uk1):
            x, th = s[:nx], s[nx:]
            p, _ = self._parts(full, th, positions, theta_index)
            return jnp.concatenate([rk4_step(f, tk, dtk, x, uk, uk1, p), th])

        def meas(s, tk, uk):
            x, th = s[:nx], s[nx:]
            p, by = self._parts(full, th, positions, theta_index)
            return h(tk, x, uk, p) + by

        return trans, meas

    @staticmethod
    def _inputs(t, u):
        dt = (t[-1] - t[0]) / (t.shape[0] - 1)
        return jnp.diff(t, append=t[-1:] + dt), jnp.concatenate([u[1:], u[-1:]], axis=0)

    def _ekf(self, s0, P0, Q, R, full, t, u, z, positions, theta_index):
        nx = self.model.n_states
        trans, meas = self._fns(full, positions, theta_index, nx)
        dts, uk1 = self._inputs(t, u)
        n = s0.shape[0]

        def step(carry, k):
            s, P = carry
            tk, dtk, uk, un, zk = k
            H = jax.jacfwd(meas)(s, tk, uk)
            e = zk - meas(s, tk, uk)
            S = H @ P @ H.T + R
            K = jnp.linalg.solve(S, H @ P).T
            sp = s + K @ e
            IKH = jnp.eye(n) - K @ H
            Pp = _psd(IKH @ P @ IKH.T + K @ R @ K.T)
            Phi = jax.jacfwd(trans)(sp, tk, dtk, uk, un)
            Pn = _psd(Phi @ Pp @ Phi.T + Q)
            return (trans(sp, tk, dtk, uk, un), Pn), (sp, jnp.sqrt(jnp.diag(Pp)), e, Pp)

        (_, _), (ss, sd, es, Ps) = jax.lax.scan(step, (s0, P0), (t, dts, u, uk1, z))
        return ss, sd, es, Ps[-1]

    def _ukf(self, s0, P0, Q, R, full, t, u, z, positions, theta_index):
        nx = self.model.n_states
        trans, meas = self._fns(full, positions, theta_index, nx)
        dts, uk1 = self._inputs(t, u)
        n = s0.shape[0]
        wm, wc, scale = self.sigma.weights(n)

        def step(carry, k):
            s, P = carry
            tk, dtk, uk, un, zk = k
            X = self.sigma.points(s, P, scale)
            Y = jax.vmap(lambda x: meas(x, tk, uk))(X)
            ym = wm @ Y
            dY, dX = Y - ym, X - s
            S = (wc[:, None] * dY).T @ dY + R
            Pxy = (wc[:, None] * dX).T @ dY
            K = jnp.linalg.solve(S, Pxy.T).T
            e = zk - ym
            sp = s + K @ e
            Pp = _psd(P - K @ S @ K.T)
            Xp = self.sigma.points(sp, Pp, scale)
            Xn = jax.vmap(lambda x: trans(x, tk, dtk, uk, un))(Xp)
            sn = wm @ Xn
            dXn = Xn - sn
            Pn = _psd((wc[:, None] * dXn).T @ dXn + Q)
            return (sn, Pn), (sp, jnp.sqrt(jnp.clip(jnp.diag(Pp), 0.0)), e, Pp)

        (_, _), (ss, sd, es, Ps) = jax.lax.scan(step, (s0, P0), (t, dts, u, uk1, z))
        return ss, sd, es, Ps[-1]


_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _kernels(model, layout, sigma) -> _Kernels:
    per = _KERNELS.setdefault(model, {})
    key = (layout, sigma)
    if key not in per:
        per[key] = _Kernels(model, layout, sigma)
    return per[key]


# ---------------------------------------------------------------------------- front door
def _vector(value, n: int, label: str, default: float) -> np.ndarray:
    if value is None:
        return np.full(n, default)
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy() if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise OptionError(f"{label} must be a non-negative number or {n} non-negative numbers")
    return arr


def _augmented(method, model, data, *, measurement_noise, process_noise, parameter_noise,
               parameter_std0, state_std0, sigma_points, keywords):
    for bad in ("input_delay", "output_delay", "stabilization", "per_maneuver"):
        if keywords.get(bad):
            raise OptionError(f"{method} does not support {bad!r}")
    if keywords.get("x0_free"):
        raise OptionError(f"{method}: initial states are filter states; give their "
                          "uncertainty with state_std0 instead of x0_free")
    if not model.states:
        raise EstimationError(f"{model.name}: {method} needs a model with states")
    problem = build_problem(model, data, **keywords)
    free = problem.free
    theta0 = problem.theta0
    nx, ny, n_t = model.n_states, model.n_outputs, len(free)
    if isinstance(parameter_std0, Mapping):
        unknown = sorted(set(parameter_std0) - {p.name for p in free})
        if unknown:
            raise OptionError(f"parameter_std0 names unknown free parameter(s) {unknown}")
        sd0 = np.array([float(parameter_std0.get(p.name, max(abs(p.value), 0.1)))
                        for p in free])
    elif parameter_std0 is None:
        sd0 = np.maximum(np.abs(theta0), 0.1)
    else:
        sd0 = _vector(parameter_std0, n_t, "parameter_std0", 0.0)
    sdx = _vector(state_std0, nx, "state_std0", 1e-6)
    fdiag = _vector(process_noise, nx, "process_noise", 0.0)
    pn = _vector(parameter_noise, n_t, "parameter_noise", 0.0)
    if measurement_noise is None:  # white-noise level from first differences
        Z = np.concatenate([np.diff(m.measured, axis=0) for m in problem.maneuvers])
        R = np.diag(np.maximum(np.var(Z, axis=0) / 2.0, 1e-12))
    else:
        R = np.asarray(measurement_noise, dtype=float)
        if R.ndim == 1:
            R = np.diag(R)
        if R.shape != (ny, ny) or not np.all(np.isfinite(R)):
            raise OptionError(f"measurement_noise must be {ny} variances or a {ny}x{ny} matrix")
    if np.any(sd0 <= 0):
        raise OptionError("parameter_std0 must be positive")
    sigma = sigma_points if sigma_points is not None else MerweScaledSigmaPoints()
    if not isinstance(sigma, MerweScaledSigmaPoints):
        raise OptionError("sigma_points must be a MerweScaledSigmaPoints")
    kern = _kernels(model, problem.layout, sigma)
    run = kern.ekf if method == "ekf" else kern.ukf
    theta, Pt = theta0.copy(), np.diag(sd0**2)
    hist, sds, inns, states, times = [], [], [], [], []
    for m in problem.maneuvers:
        x0 = np.asarray(m.full)[len(problem.layout.parameters):][:nx]
        dt = (m.time[-1] - m.time[0]) / (m.time.size - 1)
        s0 = np.r_[x0, theta]
        P0 = np.zeros((nx + n_t, nx + n_t))
        P0[:nx, :nx] = np.diag(sdx**2)
        P0[nx:, nx:] = Pt
        Q = np.diag(np.r_[fdiag**2 * dt, pn**2])
        ss, sd, es, Pf = run(jnp.asarray(s0), jnp.asarray(P0), jnp.asarray(Q), jnp.asarray(R),
                             jnp.asarray(m.full), m.time, m.inputs, m.measured,
                             positions=tuple(m.positions), theta_index=tuple(m.theta_index))
        ss, sd, Pf = np.asarray(ss), np.asarray(sd), np.asarray(Pf)
        hist.append(ss[:, nx:])
        sds.append(sd[:, nx:])
        states.append(ss[:, :nx])
        inns.append(np.asarray(es))
        times.append(m.time)
        theta, Pt = ss[-1, nx:], Pf[nx:, nx:]
    opts = {"measurement_noise": R, "process_noise": fdiag, "parameter_noise": pn,
            "parameter_std0": sd0, "state_std0": sdx}
    if method == "ukf":
        opts["sigma_points"] = {"alpha": sigma.alpha, "beta": sigma.beta, "kappa": sigma.kappa}
    return RecursiveResult(
        method=method, model=model.name, names=tuple(p.name for p in free),
        time=np.concatenate(times), history=np.concatenate(hist),
        std_history=np.concatenate(sds), covariance=Pt, innovations=np.concatenate(inns),
        states=np.concatenate(states), fixed={p.name: p.value for p in problem.parameters
                                              if not p.free}, options=opts)


_DOC_COMMON = """
    Parameters
    ----------
    model : Model or LinearModel
    data : FlightData or list of FlightData
        Maneuvers processed one after the other.
    measurement_noise : array_like, shape (n_y,) or (n_y, n_y), optional
        Covariance R of the measurement noise (default: half the variance of
        the first differences of each measured output, a white-noise estimate).
    process_noise : float or array_like, shape (n_x,), optional
        Diagonal of F (state process noise, continuous intensity); default 0.
    parameter_noise : float or array_like, optional
        Per-sample random-walk standard deviation of each parameter; default 0.
    parameter_std0 : float, array or mapping name -> std, optional
        Prior standard deviation of the parameters (default max(|θ0|, 0.1)).
    state_std0 : float or array_like, optional
        Standard deviation of the initial state (default 1e-6: x0 known).
    inputs, outputs, parameters, fixed, bounds, x0, output_bias
        As in :func:`aerosid.estimation.output_error.output_error` (bounds are
        not enforced by the filters).

    Returns
    -------
    RecursiveResult
"""


def ekf(model, data, *, measurement_noise=None, process_noise=None, parameter_noise=None,
        parameter_std0=None, state_std0=None, inputs=None, outputs=None, parameters=None,
        fixed: Sequence[str] = (), bounds=None, x0="measured", output_bias: Sequence[str] = (),
        progress=None, **unsupported) -> RecursiveResult:
    """Augmented-state extended Kalman filter: parameters as random-walk states."""
    _reject(unsupported, "ekf")
    return _augmented("ekf", model, data, measurement_noise=measurement_noise,
                      process_noise=process_noise, parameter_noise=parameter_noise,
                      parameter_std0=parameter_std0, state_std0=state_std0, sigma_points=None,
                      keywords=dict(inputs=inputs, outputs=outputs, parameters=parameters,
                                    fixed=fixed, bounds=bounds, x0=x0,
                                    output_bias=output_bias))


def ukf(model, data, *, measurement_noise=None, process_noise=None, parameter_noise=None,
        parameter_std0=None, state_std0=None, sigma_points=None, inputs=None, outputs=None,
        parameters=None, fixed: Sequence[str] = (), bounds=None, x0="measured",
        output_bias: Sequence[str] = (), progress=None, **unsupported) -> RecursiveResult:
    """Augmented-state unscented Kalman filter (sigma points: :class:`MerweScaledSigmaPoints`)."""
    _reject(unsupported, "ukf")
    if isinstance(sigma_points, Mapping):
        sigma_points = MerweScaledSigmaPoints(**sigma_points)
    return _augmented("ukf", model, data, measurement_noise=measurement_noise,
                      process_noise=process_noise, parameter_noise=parameter_noise,
                      parameter_std0=parameter_std0, state_std0=state_std0,
                      sigma_points=sigma_points,
                      keywords=dict(inputs=inputs, outputs=outputs, parameters=parameters,
                                    fixed=fixed, bounds=bounds, x0=x0,
                                    output_bias=output_bias))


ekf.__doc__ += _DOC_COMMON
ukf.__doc__ += _DOC_COMMON + """    sigma_points : MerweScaledSigmaPoints or mapping, optional
"""


def _reject(unsupported, method):
    if unsupported:
        raise OptionError(f"{method} does not accept {sorted(unsupported)}")


# ---------------------------------------------------------------------------- RLS
@jax.jit
def _rls_scan(X, z, theta0, P0, lam):
    def step(carry, k):
        th, P, ss, w = carry
        x, zk = k
        Px = P @ x
        K = Px / (lam + x @ Px)
        e = zk - x @ th
        th = th + K * e
        P = (P - jnp.outer(K, Px)) / lam
        r = zk - x @ th  # a-posteriori residual
        w = lam * w + 1.0
        ss = lam * ss + r**2
        return (th, 0.5 * (P + P.T), ss, w), (th, jnp.diag(P), ss / w, e)

    _, out = jax.lax.scan(step, (theta0, P0, 0.0, 0.0), (X, z))
    return out


def rls(regressors, z, *, forgetting: float = 1.0, theta0=None, P0: float | None = None,
        noise_variance: float | None = None, names: Sequence[str] | None = None, time=None,
        model: str = "regression") -> RecursiveResult:
    """Recursive least squares with exponential forgetting.

    Parameters
    ----------
    regressors : array_like, shape (N, n_p)
        Regressor matrix X (one row per sample).
    z : array_like, shape (N,)
        Dependent variable.
    forgetting : float in (0, 1]
        Forgetting factor λ (1: no forgetting; memory ≈ 1/(1 − λ) samples).
    theta0 : array_like, shape (n_p,), optional
        Start estimate (zeros).
    P0 : float, optional
        Diffuse start covariance P0·I (default 1e6 / mean(x²)).
    noise_variance : float, optional
        Known residual variance σ²; default: estimated recursively (same forgetting).
    names : sequence of str, optional
    time : array_like, shape (N,), optional

    Returns
    -------
    RecursiveResult
        ``std_history`` = σ̂ sqrt(diag P).
    """
    X = np.asarray(regressors, dtype=float)
    z = np.asarray(z, dtype=float).reshape(-1)
    if X.ndim != 2 or X.shape[0] != z.size or X.shape[0] < 2:
        raise OptionError(f"regressors must have shape (N, n_p) with N = len(z) = {z.size}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(z))):
        raise OptionError("regressors and z must be finite")
    if not (0.0 < forgetting <= 1.0):
        raise OptionError(f"forgetting must lie in (0, 1], got {forgetting!r}")
    n = X.shape[1]
    names = tuple(names) if names is not None else tuple(f"theta{i + 1}" for i in range(n))
    if len(names) != n:
        raise OptionError(f"names must have {n} entries")
    th0 = np.zeros(n) if theta0 is None else np.asarray(theta0, dtype=float)
    if th0.shape != (n,):
        raise OptionError(f"theta0 must have {n} values")
    p0 = 1e6 / max(float(np.mean(X**2)), 1e-300) if P0 is None else float(P0)
    if not (p0 > 0 and math.isfinite(p0)):
        raise OptionError("P0 must be positive")
    th, dP, s2, e = (np.asarray(a) for a in _rls_scan(jnp.asarray(X), jnp.asarray(z),
                                                      jnp.asarray(th0), jnp.eye(n) * p0,
                                                      float(forgetting)))
    if noise_variance is not None:
        s2 = np.full_like(s2, float(noise_variance))
    else:  # degrees-of-freedom correction of the (weighted) residual variance
        w = np.arange(1, z.size + 1, dtype=float) if forgetting == 1 else \
            (1 - forgetting ** np.arange(1, z.size + 1)) / (1 - forgetting)
        s2 = s2 * w / np.maximum(w - n, 1.0)
    sd = np.sqrt(np.clip(dP, 0.0, None) * s2[:, None])
    Pf = _rls_final_cov(X, forgetting, p0, n) * s2[-1]
    t = np.arange(z.size, dtype=float) if time is None else np.asarray(time, dtype=float)
    return RecursiveResult(method="rls", model=model, names=names, time=t, history=th,
                           std_history=sd, covariance=Pf, innovations=e[:, None],
                           states=np.zeros((z.size, 0)),
                           options={"forgetting": forgetting, "P0": p0})


def _rls_final_cov(X, lam, p0, n):
    w = lam ** np.arange(X.shape[0])[::-1]
    A = (X * w[:, None]).T @ X + np.eye(n) * lam ** X.shape[0] / p0
    return np.linalg.inv(A)

