"""Trim and linear models of the nonlinear airship over speed, heaviness and CG height.

:func:`trim_sweep` trims :func:`aerosid.models.airship.airship` in steady, level,
rectilinear flight (airship study sect. 3.2.1: :math:`p = q = r = v = \\phi = 0`,
eq. 3.2-3.3) at many conditions at once: for each forward speed :math:`u_0` it solves

.. math:: \\dot u = \\dot w = \\dot q = 0, \\qquad \\dot z = -u_0\\sin\\theta + w\\cos\\theta = 0

for :math:`w_0, \\theta_0`, the elevator :math:`\\eta_0` and the thrust :math:`T_0` by
Newton's method, condition by condition. The model is evaluated with NumPy (its equations
take the array namespace, :func:`aerosid.models.airship.airship`), so a sweep compiles
nothing: the Jacobians, the Newton step's and the linear models', are complex-step
derivatives, :math:`\\partial f/\\partial v_j = \\mathrm{Im}\\,f(v + ih e_j)/h` with
:math:`h = 10^{-100}`, exact to the rounding of :math:`f`'s own (no difference of nearby
values). The model is then linearised at every trim point and split into the study's
longitudinal
:math:`(\\delta u, \\delta w, \\delta q, \\delta\\theta)` model with inputs
:math:`(\\eta, T)` (eqs. 3.7-3.11) and the lateral-directional
:math:`(\\delta v, \\delta p, \\delta r, \\delta\\phi)` model with inputs
:math:`(\\zeta, \\xi)` (eqs. 3.12-3.16), both with the observation matrices of the
model's sensor outputs (eqs. 3.17-3.27, here exact rather than with small terms
dropped). Root loci over the swept quantity (figs. 3.4, 3.7, 3.8) and the named
airship modes (surge, heave/pitch subsidence, longitudinal pendulum; sideslip and
yaw subsidence, roll pendulum) follow from the linear models.

References
----------
Airship study (seed 000), sect. 3.2-3.3.
Squire, W., Trapp, G., "Using complex variables to estimate derivatives of real
functions", SIAM Review 40(1), 1998, pp. 110-112.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

import numpy as np

from aerosid.analysis.modes import ModalAnalysis, RootLocus, modal_analysis, root_locus
from aerosid.analysis.trim import Linearisation
from aerosid.errors import ModelError
from aerosid.models.airship import LATERAL_NAMES, LONGITUDINAL_NAMES, lotte

__all__ = ["LATERAL", "LONGITUDINAL", "AirshipSweep", "lotte_a_priori", "study_derivatives",
           "trim_sweep"]

LONGITUDINAL = {"states": ("u", "w", "q", "theta"), "inputs": ("de", "thrust"),
                "outputs": ("u_A", "w_A", "q", "theta", "ax", "az")}
"""The study's longitudinal model: states, inputs and observations (eqs. 3.9, 3.17)."""
LATERAL = {"states": ("v", "p", "r", "phi"), "inputs": ("dr", "da"),
           "outputs": ("v_A", "p", "r", "phi", "ay")}
"""The study's lateral-directional model: states, inputs and observations (eqs. 3.14, 3.24)."""

_BODY = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "x", "y", "z")


@dataclass(frozen=True, eq=False)
class AirshipSweep:
    """Trim points and exact linear models of an airship over a set of conditions.

    Attributes
    ----------
    conditions : mapping of str to ndarray, each shape (k,)
        ``u0`` [m/s], ``altitude`` [m] and every parameter that was swept.
    x, u : ndarray, shapes (k, n_x), (k, n_u)
        Trimmed states and inputs (model order).
    residual : ndarray, shape (k,)
        Norm of the trim residuals (accelerations [m/s², rad/s²] and climb rate [m/s]).
    success : ndarray of bool, shape (k,)
        Residual below ``tol``.
    A, B, C, D : ndarray, shapes (k, n_x, n_x), (k, n_x, n_u), (k, n_y, n_x), (k, n_y, n_u)
        Jacobians at each trim point (C, D with no rows, n_y = 0, for a sweep trimmed
        without its observations).
    states, inputs, outputs : tuple of str
        ``outputs`` is empty for a sweep trimmed without its observations.
    """

    conditions: Mapping[str, np.ndarray]
    x: np.ndarray
    u: np.ndarray
    residual: np.ndarray
    success: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def __len__(self) -> int:
        return self.x.shape[0]

    def linearisation(self, i: int) -> Linearisation:
        """The full linear model at condition ``i``."""
        if not -len(self) <= i < len(self):
            raise ModelError(f"AirshipSweep: condition index {i} out of range (0..{len(self) - 1})")
        y0 = np.full(len(self.outputs), np.nan)
        return Linearisation(self.A[i], self.B[i], self.C[i], self.D[i], self.states,
                             self.inputs, self.outputs, self.x[i], self.u[i], y0)

    def subsystem(self, i: int, which: str = "longitudinal") -> Linearisation:
        """The study's longitudinal or lateral-directional model at condition ``i`` (with
        the study's observations that the sweep has)."""
        spec = _spec(which)
        outputs = [o for o in spec["outputs"] if o in self.outputs]
        return self.linearisation(i).subsystem(spec["states"], spec["inputs"], outputs)

    def eigenvalues(self, which: str = "longitudinal") -> np.ndarray:
        """Eigenvalues of the subsystem at every condition, shape (k, 4), tracked by branch."""
        return self.root_locus(which).eigenvalues

    def root_locus(self, which: str = "longitudinal") -> RootLocus:
        """Root locus over the conditions (in sweep order; ``values`` = condition index)."""
        idx = [self.states.index(s) for s in _spec(which)["states"]]
        A = self.A[:, idx][:, :, idx]
        return root_locus(lambda k: A[int(k)], np.arange(len(self), dtype=np.float64))

    def modes(self, i: int, which: str = "longitudinal") -> ModalAnalysis:
        """Named airship modes (sect. 3.3) of the subsystem at condition ``i``."""
        sub = self.subsystem(i, which)
        return modal_analysis(sub.A, sub.B, states=sub.states, inputs=sub.inputs,
                              vehicle="airship")

    def summary(self) -> str:
        keys = list(self.conditions)
        head = "  ".join(f"{k:>10}" for k in keys)
        lines = [f"airship trim sweep: {len(self)} conditions, "
                 f"{int(self.success.sum())} trimmed",
                 f"{head}  {'w0':>8} {'theta0':>8} {'de0':>8} {'thrust0':>8}  "
                 "longitudinal eigenvalues"]
        lam = self.eigenvalues("longitudinal")
        iw, it = self.states.index("w"), self.states.index("theta")
        ie, iT = self.inputs.index("de"), self.inputs.index("thrust")
        for i in range(len(self)):
            vals = "  ".join(f"{self.conditions[k][i]:10.4g}" for k in keys)
            ev = ", ".join(f"{z.real:.3f}{z.imag:+.3f}j" for z in lam[i] if z.imag >= 0)
            lines.append(f"{vals}  {self.x[i, iw]:8.4f} {np.degrees(self.x[i, it]):8.3f} "
                         f"{np.degrees(self.u[i, ie]):8.3f} {self.u[i, iT]:8.3f}  {ev}"
                         f"{'' if self.success[i] else '  (not trimmed)'}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"conditions": {k: v.tolist() for k, v in self.conditions.items()},
                "x": self.x.tolist(), "u": self.u.tolist(), "residual": self.residual.tolist(),
                "success": self.success.tolist(), "A": self.A.tolist(), "B": self.B.tolist(),
                "C": self.C.tolist(), "D": self.D.tolist(), "states": list(self.states),
                "inputs": list(self.inputs), "outputs": list(self.outputs)}


def _spec(which: str) -> dict:
    if which == "longitudinal":
        return LONGITUDINAL
    if which == "lateral":
        return LATERAL
    raise ModelError(f"subsystem must be 'longitudinal' or 'lateral', got {which!r}")


class _ComplexStep:
    """NumPy as the array namespace of the airship's equations (``xp``), real or complex:
    ``abs`` is ``-z`` where the real part is negative and ``z`` elsewhere, which keeps the
    imaginary part a derivative (as JAX differentiates ``abs``, +1 at zero)."""

    def __getattr__(self, name):
        return getattr(np, name)

    @staticmethod
    def cross(a, b):
        """a × b along the last axis of 3-vectors (NumPy's products, without its axis moves)."""
        a0, a1, a2, b0, b1, b2 = a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2]
        return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)

    @staticmethod
    def abs(z):
        return np.where(z.real < 0, -z, z)


_XP = _ComplexStep()
#: the imaginary step of the complex-step derivatives: f(v + ih e_j) = f(v) + ih ∂f/∂v_j
#: to O(h²), so the derivative comes without a difference of nearby values (to rounding)
_STEP = 1e-100


def _derivatives(fun, v: np.ndarray, columns) -> np.ndarray:
    """Columns ``columns`` of the Jacobian of ``fun`` at the real ``v``, shape
    (len(fun(v)), len(columns)), by complex steps (Squire & Trapp 1998)."""
    out = []
    for j in columns:
        w = v.astype(np.complex128)
        w[j] += 1j * _STEP
        out.append(np.imag(fun(w)) / _STEP)
    return np.stack(out, axis=-1)


def _trim_point(model, u0: float, altitude: float, p: dict, iterations: int,
                observations: bool):
    """Newton's method from zv = (w, θ, η, T) = 0 at one condition (at most
    ``iterations`` steps, fewer when an iterate repeats); the residuals, state, input and
    Jacobians A, B (C, D with ``observations``) at its last iterate.

    The step's Jacobian is that of the residuals (u', w', q', climb rate) by the
    unknowns, by complex steps; the residuals are the real model's.
    """
    nx = model.n_states
    ix = [model.states.index(n) for n in ("w", "theta")]
    iu = [model.inputs.index(n) for n in ("de", "thrust")]
    isteady = [model.states.index(n) for n in ("u", "w", "q")]
    iu0, iz, ith = model.states.index("u"), model.states.index("z"), model.states.index("theta")

    def assemble(zv):
        x = np.zeros(nx, dtype=zv.dtype)
        x[iu0], x[iz], x[ix] = u0, -altitude, zv[:2]
        u = np.zeros(model.n_inputs, dtype=zv.dtype)
        u[iu] = zv[2:]
        return x, u

    def residuals(zv):
        x, u = assemble(zv)
        climb = -x[iu0] * np.sin(x[ith]) + x[ix[0]] * np.cos(x[ith])
        return np.append(model.f(0.0, x, u, p, xp=_XP)[isteady], climb)

    zv = np.zeros(4)
    for _ in range(iterations):
        try:
            step = np.linalg.solve(_derivatives(residuals, zv, range(4)), residuals(zv))
        except np.linalg.LinAlgError:    # a singular Jacobian: not trimmed
            zv = np.full(4, np.nan)
            break
        zv, last = zv - step, zv
        if np.array_equal(zv, last):
            break
    x, u = assemble(zv)
    xu = np.concatenate([x, u])

    def jacobians(fn):
        """(∂fn/∂x, ∂fn/∂u) at the last iterate."""
        J = _derivatives(lambda v: fn(0.0, v[:nx], v[nx:], p, xp=_XP), xu, range(xu.size))
        return [J[:, :nx], J[:, nx:]]

    out = [residuals(zv), x, u, *jacobians(model.f)]
    return out + jacobians(model.h) if observations else out


def trim_sweep(model, u0, *, parameters: Mapping[str, object] | None = None,
               altitude=None, iterations: int = 25, tol: float = 1e-8,
               observations: bool = True) -> AirshipSweep:
    """Trim and linearise an airship at many level-flight conditions at once.

    Parameters
    ----------
    model : Model
        An airship model from :func:`aerosid.models.airship.airship` without actuators
        (states ``u ... z``, inputs ``de, da, dr, thrust, ...``; ``f`` and ``h`` taking
        the array namespace ``xp``).
    u0 : float or array_like, shape (k,)
        Forward trim speeds [m/s] (the study sweeps 4-12 m/s, fig. 3.4).
    parameters : mapping, optional
        Model parameters, each a number or an array of shape (k,) to sweep, e.g.
        ``{"heaviness": np.linspace(0.85, 1.0, 16)}`` (fig. 3.7) or
        ``{"z_cg": d * np.linspace(0.2, 0.5, 16)}`` (fig. 3.8).
    altitude : float or array_like, optional
        Altitude [m] (default: the model's reference altitude).
    iterations : int
        Newton iterations at most (fewer where an iterate repeats itself).
    tol : float
        Residual norm below which a condition counts as trimmed.
    observations : bool
        Also the observation matrices C, D of the model's outputs; False: the sweep has
        A and B only (no outputs), in about 15 % less time.

    Returns
    -------
    AirshipSweep
    """
    if (tuple(model.states) != _BODY or not {"de", "thrust"} <= set(model.inputs)
            or not all("xp" in inspect.signature(fn).parameters for fn in (model.f, model.h))):
        raise ModelError(f"{model.name}: trim_sweep needs an airship model without actuator "
                         "states (aerosid.models.airship.airship(actuators=False))")
    pp = dict(model.parameters)
    unknown = set(parameters or {}) - set(pp)
    if unknown:
        raise ModelError(f"{model.name}: unknown parameter(s) {sorted(unknown)}")
    if altitude is None:
        altitude = model.metadata.get("altitude", 0.0)
    swept = {"u0": u0, "altitude": altitude, **(parameters or {})}
    arrays = {}
    for k, v in swept.items():
        a = np.asarray(v, dtype=np.float64)
        if a.ndim > 1 or not np.all(np.isfinite(a)):
            raise ModelError(f"trim_sweep: {k} must be a finite number or 1-D array, got {v!r}")
        arrays[k] = a
    sizes = {a.size for a in arrays.values() if a.ndim == 1}
    if len(sizes) > 1:
        raise ModelError(f"trim_sweep: swept arrays differ in length {sorted(sizes)}")
    k = sizes.pop() if sizes else 1
    full = {n: np.broadcast_to(a, (k,)).copy() for n, a in arrays.items()}
    if np.any(full["u0"] <= 0):
        raise ModelError("trim_sweep: u0 must be positive [m/s]")
    with np.errstate(all="ignore"):      # a condition that does not trim: success False
        points = [_trim_point(model, float(full["u0"][i]), float(full["altitude"][i]),
                              {n: float(full[n][i]) if n in full else v for n, v in pp.items()},
                              int(iterations), bool(observations)) for i in range(k)]
    r, x, u, A, B, *CD = (np.stack(a) for a in zip(*points, strict=True))
    outputs = tuple(model.outputs) if observations else ()
    C, D = CD or (np.zeros((k, 0, model.n_states)), np.zeros((k, 0, model.n_inputs)))
    res = np.linalg.norm(r, axis=1)
    shown = {n: full[n] for n in ("u0", "altitude")}
    shown.update({n: full[n] for n in (parameters or {})})
    ok = np.isfinite(res) & (res <= tol)
    return AirshipSweep(MappingProxyType(shown), x, u, res, ok, A, B, C, D,
                        tuple(model.states), tuple(model.inputs), outputs)


def study_derivatives(sweep: AirshipSweep, i: int = 0, which: str = "longitudinal") -> dict:
    """The subsystem's derivatives at condition ``i`` under the study's names (Table C.2).

    Longitudinal: :data:`~aerosid.models.airship.LONGITUDINAL_NAMES` and ``X_de, Z_de,
    M_de``; lateral: :data:`~aerosid.models.airship.LATERAL_NAMES`, ``Y_dr ... N_da`` and
    ``phi_r`` (φ' per r). Units SI (per rad, per m/s), as the linear models'
    (:func:`~aerosid.models.airship.airship_longitudinal`).
    """
    sub = sweep.subsystem(i, which)
    lon = which == "longitudinal"
    names = LONGITUDINAL_NAMES if lon else LATERAL_NAMES
    out = {n: float(sub.A[r, c]) for r, row in enumerate(names) for c, n in enumerate(row)}
    for c in (("de",) if lon else ("dr", "da")):
        k = sub.inputs.index(c)
        for r, row in enumerate(names):
            out[f"{row[0][0]}_{c}"] = float(sub.B[r, k])
    if not lon:
        out["phi_r"] = float(sub.A[3, 2])
    return out


@cache
def _nominal_lotte():
    return lotte()


@cache
def lotte_a_priori(u0: float = 9.5, heaviness: float = 0.98) -> AirshipSweep:
    """The a priori model of the study: nominal Lotte trimmed and linearised at ``u0`` [m/s]
    and heaviness B/G (one condition; A and B, without the observations: the study's
    linear models have their own). Cached in the process.
    """
    return trim_sweep(_nominal_lotte(), np.array([float(u0)]),
                      parameters={"heaviness": float(heaviness)}, observations=False)
