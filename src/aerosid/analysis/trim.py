"""Trim and linearisation of nonlinear models with exact JAX Jacobians.

**Trim.** A steady rectilinear flight condition solves

.. math:: f_i(x, u, p) = 0 \\ (i \\in \\mathcal S), \\qquad c(x, u) = 0,

for the free states and inputs (e.g. angle of attack, pitch attitude, elevator and
thrust at a given airspeed), where :math:`\\mathcal S` are the states that must be
steady (all by default) and :math:`c` optional constraints such as the flight-path
angle :math:`\\gamma = \\theta - \\alpha` (wings level, no wind). The system is
solved by ``scipy.optimize.least_squares`` with the Jacobian of the residuals
from ``jax.jacfwd`` (exact, not finite differences).

**Linearisation.** About a point :math:`(x_0, u_0)`,

.. math:: A = \\partial f/\\partial x,\\ B = \\partial f/\\partial u,\\
          C = \\partial h/\\partial x,\\ D = \\partial h/\\partial u,

again by forward-mode differentiation of the model's JAX functions. The result
keeps the state/input/output names and splits into the longitudinal (u/V, w/α,
q, θ) and lateral-directional (v/β, p, r, φ, ψ) subsystems by the states' roles.

References
----------
Stevens, B. L., Lewis, F. L., Johnson, E. N., *Aircraft Control and Simulation*,
3rd ed., Wiley 2016, sect. 3.6-3.7 (trim and linearisation).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

import aerosid.models  # noqa: F401  (enables float64 JAX)
from aerosid.analysis.modes import ModalAnalysis, modal_analysis, state_role
from aerosid.errors import ModelError
from aerosid.models._jax import jax, jnp

__all__ = ["Linearisation", "TrimResult", "linearise", "split_subsystems", "trim"]

_LON_ROLES = {"u", "w", "q", "theta"}
_LAT_ROLES = {"v", "p", "r", "phi", "psi"}


def _params(model, parameters) -> dict[str, float]:
    pp = dict(model.parameters)
    unknown = set(parameters or {}) - set(pp)
    if unknown:
        raise ModelError(f"{model.name}: unknown parameter(s) {sorted(unknown)}; "
                         f"known: {list(pp)}")
    pp.update({k: float(v) for k, v in (parameters or {}).items()})
    return pp


def _named_vector(values, names, what, model) -> np.ndarray:
    if isinstance(values, Mapping):
        unknown = set(values) - set(names)
        if unknown:
            raise ModelError(f"{model.name}: {what} names unknown {sorted(unknown)}; "
                             f"known: {list(names)}")
        missing = [n for n in names if n not in values]
        if missing:
            raise ModelError(f"{model.name}: {what} lacks {missing}")
        v = np.array([float(values[n]) for n in names])
    else:
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        if v.size != len(names):
            raise ModelError(f"{model.name}: {what} needs {len(names)} values for {list(names)}, "
                             f"got {v.size}")
    if not np.all(np.isfinite(v)):
        raise ModelError(f"{model.name}: {what} has non-finite values")
    return v


# ---------------------------------------------------------------------------- trim
@dataclass(frozen=True, eq=False)
class TrimResult:
    """Result of :func:`trim`.

    Attributes
    ----------
    states, inputs : mapping of str to float
        Trimmed state and input values (SI units, radians).
    x, u : ndarray
        The same as vectors in model order.
    xdot : ndarray
        :math:`f(x, u)` at the solution (≈ 0 for the steady states).
    residual_norm : float
        Euclidean norm of all trim residuals.
    success : bool
        Converged and residual below the tolerance.
    message : str
        Solver message.
    free : tuple of str
        Names solved for.
    """

    states: Mapping[str, float]
    inputs: Mapping[str, float]
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    residual_norm: float
    success: bool
    message: str
    free: tuple[str, ...]

    def summary(self) -> str:
        lines = [f"trim {'converged' if self.success else 'FAILED'}: |residual| = "
                 f"{self.residual_norm:.3e} ({self.message})"]
        for n, v in self.states.items():
            lines.append(f"  state {n:<10} {v:14.7g}{'  (free)' if n in self.free else ''}")
        for n, v in self.inputs.items():
            lines.append(f"  input {n:<10} {v:14.7g}{'  (free)' if n in self.free else ''}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"states": dict(self.states), "inputs": dict(self.inputs),
                "xdot": self.xdot.tolist(), "residual_norm": self.residual_norm,
                "success": self.success, "message": self.message, "free": list(self.free)}


def trim(
    model,
    x_guess,
    u_guess,
    *,
    free: Sequence[str],
    steady: Sequence[str] | None = None,
    flight_path_angle: float | None = None,
    constraints: Callable | None = None,
    parameters: Mapping[str, float] | None = None,
    tol: float = 1e-10,
) -> TrimResult:
    """Solve for a steady flight condition.

    Parameters
    ----------
    model : aerosid.Model
    x_guess, u_guess : mapping or array_like
        Start values of all states and inputs; the non-free ones are held.
    free : sequence of str
        States and inputs to solve for (e.g. ``['alpha', 'theta', 'de', 'thrust']``).
    steady : sequence of str, optional
        States whose derivative must vanish (default: all states).
    flight_path_angle : float, optional
        :math:`\\gamma` [rad]; adds :math:`\\theta - \\alpha - \\gamma = 0` (needs states
        ``theta`` and ``alpha``; wings level, no wind).
    constraints : callable ``(x, u) -> array``, optional
        Further residuals in ``jax.numpy`` (zero at the solution).
    parameters : mapping, optional
        Parameter values overriding the model's.
    tol : float
        Residual norm below which the trim counts as converged.

    Returns
    -------
    TrimResult
    """
    if not model.states:
        raise ModelError(f"{model.name}: a model without states cannot be trimmed")
    pp = _params(model, parameters)
    x0 = _named_vector(x_guess, model.states, "x_guess", model)
    u0 = _named_vector(u_guess, model.inputs, "u_guess", model)
    free = tuple(free)
    names = (*model.states, *model.inputs)
    bad = [n for n in free if n not in names]
    if bad or not free:
        raise ModelError(f"{model.name}: free must name states/inputs among {list(names)}, "
                         f"got {list(free)}")
    steady = tuple(model.states) if steady is None else tuple(steady)
    bad = [n for n in steady if n not in model.states]
    if bad:
        raise ModelError(f"{model.name}: steady names unknown states {bad}")
    steady_idx = jnp.array([model.states.index(n) for n in steady], dtype=jnp.int32)
    gamma_idx = None
    if flight_path_angle is not None:
        if "theta" not in model.states or "alpha" not in model.states:
            raise ModelError(f"{model.name}: flight_path_angle needs states 'theta' and 'alpha'")
        if not math.isfinite(flight_path_angle):
            raise ModelError("flight_path_angle must be finite [rad]")
        gamma_idx = (model.states.index("theta"), model.states.index("alpha"))
    base = jnp.asarray(np.concatenate([x0, u0]))
    pos = jnp.array([names.index(n) for n in free], dtype=jnp.int32)
    nx = model.n_states

    def residual(z):
        xu = base.at[pos].set(z)
        x, u = xu[:nx], xu[nx:]
        r = [model.f(0.0, x, u, pp)[steady_idx]]
        if gamma_idx is not None:
            r.append(jnp.atleast_1d(x[gamma_idx[0]] - x[gamma_idx[1]] - flight_path_angle))
        if constraints is not None:
            r.append(jnp.atleast_1d(jnp.asarray(constraints(x, u), dtype=jnp.float64)))
        return jnp.concatenate(r)

    fun = jax.jit(residual)
    jac = jax.jit(jax.jacfwd(residual))
    z0 = np.asarray(base[pos])
    n_res = int(fun(jnp.asarray(z0)).size)
    if n_res < len(free):
        raise ModelError(f"{model.name}: {len(free)} free variables but only {n_res} trim "
                         "equations; fix some variables or add constraints")
    from scipy.optimize import least_squares  # on use: scipy.optimize takes ~0.3 s

    sol = least_squares(lambda z: np.asarray(fun(jnp.asarray(z))),
                        z0, jac=lambda z: np.asarray(jac(jnp.asarray(z))),
                        method="lm" if n_res >= len(free) else "trf",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    xu = np.asarray(base.at[pos].set(jnp.asarray(sol.x)))
    x, u = xu[:nx], xu[nx:]
    xdot = np.asarray(model.f(0.0, jnp.asarray(x), jnp.asarray(u), pp))
    rn = float(np.linalg.norm(sol.fun))
    return TrimResult(
        states=MappingProxyType(dict(zip(model.states, map(float, x), strict=True))),
        inputs=MappingProxyType(dict(zip(model.inputs, map(float, u), strict=True))),
        x=x, u=u, xdot=xdot, residual_norm=rn, success=bool(sol.success and rn <= tol),
        message=str(sol.message), free=free)


# ---------------------------------------------------------------------------- linearise
@dataclass(frozen=True, eq=False)
class Linearisation:
    """Linear model :math:`\\dot{\\delta x} = A\\delta x + B\\delta u`,
    :math:`\\delta y = C\\delta x + D\\delta u` about :math:`(x_0, u_0)`.

    Attributes
    ----------
    A, B, C, D : ndarray
        Jacobians, shapes (n, n), (n, m), (ny, n), (ny, m).
    states, inputs, outputs : tuple of str
    x0, u0, y0 : ndarray
        Operating point and its outputs.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray

    def subsystem(self, states: Sequence[str], inputs: Sequence[str] | None = None,
                  outputs: Sequence[str] | None = None) -> Linearisation:
        """Rows/columns of the named states, inputs and outputs (coupling dropped)."""
        def idx(names, pool, what):
            bad = [n for n in names if n not in pool]
            if bad:
                raise ModelError(f"subsystem: unknown {what} {bad}; known: {list(pool)}")
            return [pool.index(n) for n in names]

        si = idx(states, self.states, "states")
        ii = idx(self.inputs if inputs is None else inputs, self.inputs, "inputs")
        oi = idx(self.outputs if outputs is None else outputs, self.outputs, "outputs")
        return Linearisation(
            self.A[np.ix_(si, si)], self.B[np.ix_(si, ii)], self.C[np.ix_(oi, si)],
            self.D[np.ix_(oi, ii)], tuple(self.states[i] for i in si),
            tuple(self.inputs[i] for i in ii), tuple(self.outputs[i] for i in oi),
            self.x0[si], self.u0[ii], self.y0[oi])

    def modal_analysis(self, **options) -> ModalAnalysis:
        """:func:`~aerosid.analysis.modes.modal_analysis` of (A, B) with the state names."""
        return modal_analysis(self.A, self.B, states=self.states, inputs=self.inputs, **options)

    def to_dict(self) -> dict:
        return {k: getattr(self, k).tolist() for k in ("A", "B", "C", "D", "x0", "u0", "y0")} | {
            "states": list(self.states), "inputs": list(self.inputs),
            "outputs": list(self.outputs)}


def linearise(model, x0, u0, *, parameters: Mapping[str, float] | None = None,
              t: float = 0.0) -> Linearisation:
    """Exact Jacobians A, B, C, D of ``model`` at ``(x0, u0)`` (``jax.jacfwd``).

    Parameters
    ----------
    model : aerosid.Model
    x0, u0 : mapping, array_like or TrimResult
        Operating point (a :class:`TrimResult` may be passed as ``x0`` with ``u0=None``).
    parameters : mapping, optional
        Parameter values overriding the model's.
    t : float
        Time [s] at which f and h are evaluated.
    """
    if isinstance(x0, TrimResult):
        if u0 is not None:
            raise ModelError("linearise: pass u0=None together with a TrimResult")
        x0, u0 = x0.x, x0.u
    pp = _params(model, parameters)
    x = jnp.asarray(_named_vector(x0, model.states, "x0", model))
    u = jnp.asarray(_named_vector(u0, model.inputs, "u0", model))
    *mats, y0 = _jacobians(model)(x, u, pp, float(t))
    out = [np.asarray(m, dtype=np.float64) for m in mats]
    if not all(np.all(np.isfinite(m)) for m in out):
        raise ModelError(f"{model.name}: non-finite Jacobian at the operating point")
    return Linearisation(*out, tuple(model.states), tuple(model.inputs), tuple(model.outputs),
                         np.asarray(x), np.asarray(u), np.asarray(y0))


_JACOBIANS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _jacobians(model):
    """One compiled ``(x, u, p, t) -> (A, B, C, D, y)`` per model, reused across calls."""
    fn = _JACOBIANS.get(model)
    if fn is None:
        def jacobians(x, u, p, t):
            def f(xx, uu):
                return model.f(t, xx, uu, p)

            def h(xx, uu):
                return model.h(t, xx, uu, p)

            A, B = jax.jacfwd(f, argnums=(0, 1))(x, u)
            C, D = jax.jacfwd(h, argnums=(0, 1))(x, u)
            return A, B, C, D, h(x, u)

        fn = _JACOBIANS[model] = jax.jit(jacobians)
    return fn


def split_subsystems(lin: Linearisation, *, longitudinal_inputs: Sequence[str] | None = None,
                     lateral_inputs: Sequence[str] | None = None) -> dict[str, Linearisation]:
    """Longitudinal and lateral-directional subsystems by the states' roles.

    States named u/V, w/alpha, q, theta are longitudinal; v/beta, p, r, phi, psi
    lateral-directional; other states (positions, engine states) are dropped.
    Inputs default to all inputs for both (give the lists to separate them, e.g.
    ``['de', 'thrust']`` and ``['da', 'dr']``). Outputs follow their names when
    they coincide with a state, otherwise all outputs are kept.

    Returns
    -------
    dict
        ``{'longitudinal': Linearisation, 'lateral': Linearisation}`` (only those present).
    """
    out = {}
    for key, roles, ins in (("longitudinal", _LON_ROLES, longitudinal_inputs),
                            ("lateral", _LAT_ROLES, lateral_inputs)):
        states = [s for s in lin.states if state_role(s) in roles]
        if not states:
            continue
        outputs = [o for o in lin.outputs if o in states] or list(lin.outputs)
        out[key] = lin.subsystem(states, ins, outputs)
    return out
