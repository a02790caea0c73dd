"""Trim and linear models of the nonlinear airship over speed, heaviness and CG height.

:func:`trim_sweep` trims :func:`aerosid.models.airship.airship` in steady, level,
rectilinear flight (airship study sect. 3.2.1: :math:`p = q = r = v = \\phi = 0`,
eq. 3.2-3.3) at many conditions at once: for each forward speed :math:`u_0` it solves

.. math:: \\dot u = \\dot w = \\dot q = 0, \\qquad \\dot z = -u_0\\sin\\theta + w\\cos\\theta = 0

for :math:`w_0, \\theta_0`, the elevator :math:`\\eta_0` and the thrust :math:`T_0` by
Newton's method with the exact JAX Jacobian, vectorised over the conditions (one
compiled function per model). The model is then linearised at every trim point
(exact forward-mode Jacobians) and split into the study's longitudinal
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
"""

from __future__ import annotations

import io
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

import numpy as np

import aerosid.models  # noqa: F401  (enables float64 JAX)
from aerosid.analysis.modes import ModalAnalysis, RootLocus, modal_analysis, root_locus
from aerosid.analysis.trim import Linearisation
from aerosid.errors import ModelError
from aerosid.models._jax import jax, jnp, structure_digest
from aerosid.models._store import get_store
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
_FREE = ("w", "theta", "de", "thrust")
_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: the code the a priori model's numbers depend on (the nominal model, its trim, ISA)
_A_PRIORI_MODULES = ("aerosid.analysis.airship", "aerosid.models.airship", "aerosid.atmosphere",
                     "aerosid.models.model", "aerosid.models.factory", "aerosid.models._jax")
_ARRAYS = ("x", "u", "residual", "success", "A", "B", "C", "D")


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


def _kernel(model, observations: bool):
    """One compiled ``(zv, u0, altitude, p) -> (r, zv_next, x, u, A, B[, C, D])`` per
    model, vectorised over the conditions: the trim residuals ``r`` of the unknowns
    ``zv`` = (w, θ, η, T), the Newton step's next iterate ``zv_next`` and the model's
    Jacobians at ``zv`` (C, D with ``observations``; without, the kernel compiles in
    about 20 % less time).

    The Newton step's Jacobian J is assembled from the columns of A and B (and the
    climb rate's own derivatives), so one forward-mode pass gives both the step and
    the linear model: :func:`_newton` calls this one kernel, which compiles in less than
    half the time of a compiled loop that differentiates the residuals again inside it.
    The residuals and the linear model are that loop's to the last bit; J may differ
    from its Jacobian in a last bit, which leaves the iterates the same almost always
    (16 conditions at 4-12 m/s and B/G 0.85-1.02: one, B/G 0.99, ends an ulp apart).
    """
    fn = _KERNELS.get(model, {}).get(observations)
    if fn is not None:
        return fn
    nx, nu = model.n_states, model.n_inputs
    ix = [model.states.index(n) for n in ("w", "theta")]
    iu = [model.inputs.index(n) for n in ("de", "thrust")]
    isteady = jnp.array([model.states.index(n) for n in ("u", "w", "q")])
    iu0, iz, ith = model.states.index("u"), model.states.index("z"), model.states.index("theta")

    def assemble(zv, u0, altitude):
        x = jnp.zeros(nx).at[iu0].set(u0).at[iz].set(-altitude).at[jnp.array(ix)].set(zv[:2])
        u = jnp.zeros(nu).at[jnp.array(iu)].set(zv[2:])
        return x, u

    def climb(x):
        return -x[iu0] * jnp.sin(x[ith]) + x[ix[0]] * jnp.cos(x[ith])

    def point(zv, u0, altitude, p):
        def f(xx, uu):
            xdot = model.f(0.0, xx, uu, p)
            return xdot, xdot

        x, u = assemble(zv, u0, altitude)
        (A, B), xdot = jax.jacfwd(f, argnums=(0, 1), has_aux=True)(x, u)
        r = jnp.concatenate([xdot[isteady], climb(x)[None]])
        steady = jnp.concatenate([A[isteady][:, jnp.array(ix)], B[isteady][:, jnp.array(iu)]],
                                 axis=1)
        dclimb = jax.grad(climb)(x)[jnp.array(ix)]
        J = jnp.concatenate([steady, jnp.concatenate([dclimb, jnp.zeros(2)])[None]])
        step = zv - jnp.linalg.solve(J, r)
        if not observations:
            return r, step, x, u, A, B
        C, D = jax.jacfwd(lambda xx, uu: model.h(0.0, xx, uu, p), argnums=(0, 1))(x, u)
        return r, step, x, u, A, B, C, D

    fn = jax.jit(jax.vmap(point))
    _KERNELS.setdefault(model, {})[observations] = fn
    return fn


def _newton(model, u0, altitude, p, iterations: int, observations: bool):
    """``iterations`` Newton steps from zv = 0 at every condition; the kernel's outputs
    at the last iterate."""
    kernel = _kernel(model, observations)
    zv = jnp.zeros((u0.shape[0], 4))
    for _ in range(iterations):
        zv = kernel(zv, u0, altitude, p)[1]
    return kernel(zv, u0, altitude, p)


def trim_sweep(model, u0, *, parameters: Mapping[str, object] | None = None,
               altitude=None, iterations: int = 25, tol: float = 1e-8,
               observations: bool = True) -> AirshipSweep:
    """Trim and linearise an airship at many level-flight conditions at once.

    Parameters
    ----------
    model : Model
        An airship model from :func:`aerosid.models.airship.airship` without actuators
        (states ``u ... z``, inputs ``de, da, dr, thrust, ...``).
    u0 : float or array_like, shape (k,)
        Forward trim speeds [m/s] (the study sweeps 4-12 m/s, fig. 3.4).
    parameters : mapping, optional
        Model parameters, each a number or an array of shape (k,) to sweep, e.g.
        ``{"heaviness": np.linspace(0.85, 1.0, 16)}`` (fig. 3.7) or
        ``{"z_cg": d * np.linspace(0.2, 0.5, 16)}`` (fig. 3.8).
    altitude : float or array_like, optional
        Altitude [m] (default: the model's reference altitude).
    iterations : int
        Newton iterations (fixed, so that the sweep compiles once).
    tol : float
        Residual norm below which a condition counts as trimmed.
    observations : bool
        Also the observation matrices C, D of the model's outputs; False: the sweep has
        A and B only (no outputs), which compiles quicker.

    Returns
    -------
    AirshipSweep
    """
    if tuple(model.states) != _BODY or not {"de", "thrust"} <= set(model.inputs):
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
    p = {n: jnp.asarray(full.get(n, np.full(k, v))) for n, v in pp.items()}
    r, _, x, u, A, B, *CD = (np.asarray(a) for a in _newton(
        model, jnp.asarray(full["u0"]), jnp.asarray(full["altitude"]), p, int(iterations),
        bool(observations)))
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
    linear models have their own).

    Cached in the process, and between processes in the kernel store when one is set
    (:mod:`aerosid.models._store`, as the command line does): the sweep's arrays keyed
    by the condition and the source of the code they depend on
    (:data:`_A_PRIORI_MODULES`, the JAX and NumPy versions), so that a later run
    neither builds, traces nor compiles the nonlinear model. A change of that code
    changes the key; the numbers are the same either way.
    """
    u0, heaviness = float(u0), float(heaviness)
    store = get_store()
    if store is None:
        return _trim_a_priori(u0, heaviness)
    key = "airship-a-priori-" + structure_digest(
        ("lotte_a_priori", repr(u0), repr(heaviness), np.__version__),
        modules=_A_PRIORI_MODULES)
    data = store.load(key)
    if data:
        try:
            return _sweep_from_bytes(data)
        except (ValueError, KeyError, OSError):  # damaged: computed again below
            pass
    sweep = _trim_a_priori(u0, heaviness)
    store.save(key, _sweep_to_bytes(sweep))
    return sweep


def _trim_a_priori(u0: float, heaviness: float) -> AirshipSweep:
    return trim_sweep(_nominal_lotte(), np.array([u0]), parameters={"heaviness": heaviness},
                      observations=False)


def _sweep_to_bytes(sweep: AirshipSweep) -> bytes:
    """The sweep as an ``.npz`` archive (exact float64; names as string arrays)."""
    buffer = io.BytesIO()
    np.savez(buffer, **{n: getattr(sweep, n) for n in _ARRAYS},
             **{f"condition_{n}": v for n, v in sweep.conditions.items()},
             states=np.array(sweep.states), inputs=np.array(sweep.inputs),
             outputs=np.array(sweep.outputs, dtype=str))
    return buffer.getvalue()


def _sweep_from_bytes(data: bytes) -> AirshipSweep:
    """The :class:`AirshipSweep` :func:`_sweep_to_bytes` wrote."""
    with np.load(io.BytesIO(data), allow_pickle=False) as archive:
        arrays = {n: archive[n] for n in archive.files}
    conditions = {n.removeprefix("condition_"): v for n, v in arrays.items()
                  if n.startswith("condition_")}
    names = {n: tuple(str(v) for v in arrays[n]) for n in ("states", "inputs", "outputs")}
    return AirshipSweep(MappingProxyType(conditions), *(arrays[n] for n in _ARRAYS), **names)
