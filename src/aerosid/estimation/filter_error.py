"""Maximum-likelihood filter-error method (process and measurement noise).

Model
-----
.. math::

    \\dot x = f(t, x, u, \\theta) + F w, \\qquad
    z_k = h(t_k, x_k, u_k, \\theta) + b_y + v_k,

with w continuous white process noise of unit intensity (turbulence), F the
process-noise distribution matrix (diagonal by default; its entries are
parameters with role ``"noise"``, named ``F_<state>`` or ``F_<row>_<col>``),
and v white measurement noise.

Filter
------
The likelihood is evaluated with the innovations of a Kalman filter
(Jategaonkar 2015, sec. 5.5; Maine & Iliff 1985): prediction by the same RK4
step as output error (:func:`aerosid.models.simulate.rk4_step`), correction
with a constant gain,

.. math::

    \\tilde y_k = h(\\tilde x_k), \\quad e_k = z_k - \\tilde y_k, \\quad
    \\hat x_k = \\tilde x_k + K e_k, \\quad
    \\tilde x_{k+1} = \\mathrm{RK4}(\\hat x_k; u_k, u_{k+1}),

where K is the steady-state gain of the model linearised at the initial state
and first input (as FVSysID; A and C are exact JAX Jacobians), from the
continuous or discrete Riccati equation of :mod:`aerosid.estimation.kalman`
with the innovation covariance R. ``gain='time-varying'`` instead propagates
the covariance along the trajectory (an extended Kalman filter with
per-sample Jacobians, measurement noise :math:`R - C P C^T` of the
steady-state solution).

Relaxation (MMLE3, airship study sec. 4.5; FVSysID ``ml_fem``)
-------------------------------------------------------------
1. with R fixed, one Gauss–Newton step on θ and F for
   :math:`\\tfrac12\\sum_k e_k^T R^{-1} e_k`; the sensitivities
   :math:`\\partial e_k/\\partial\\theta` are exact (``jax.jacfwd`` through the
   filter *and* through the Riccati solution, whose derivative is obtained by
   implicit differentiation on the host and enters the filter as the tangent of
   K), so the dependence of K on θ and F is included;
2. the step satisfies the linearised constraint
   :math:`\\operatorname{diag}(KC) + \\nabla\\operatorname{diag}(KC)\\,\\Delta \\le 1`
   (so that :math:`GG^T = R - CPC^T` stays positive): the quadratic programme
   :math:`\\min \\tfrac12 (\\Delta-\\Delta_u)^T M (\\Delta-\\Delta_u)` subject to
   these constraints is solved by an active-set iteration on its KKT system
   (airship study eqs. 4.28–4.32); the step is halved while det R rises. An
   iterate outside the constraint (the revision of R in 3. raises K and with it
   diag(KC)) gets a restoring step (:math:`b < 0`), which is taken when it
   reduces the excess over the limit even if det R rises: the search then ends
   on the boundary, feasible, rather than stalling outside it;
3. from iteration ``update_from`` (3, as FVSysID) on, R is revised in closed
   form :math:`R = \\operatorname{diag}\\tfrac1N\\sum e_k e_k^T` after every
   step, and F is compensated for the revision so the gain stays consistent
   (airship study eq. 4.33; Jategaonkar 2015 eq. 5.41)

   .. math::

       F_{ij} \\leftarrow F_{ij}\\,
       \\frac{\\sum_k C_{ki}^2 \\sqrt{r_{kk}^{new}/r_{kk}^{old}} / r_{kk}^{old}}
            {\\sum_k C_{ki}^2 / r_{kk}^{old}},

   halved back (twice, then undone) if it raises det R. The result is
   CONVERGED when the relative change of det R falls below ``tol_cost`` *and*
   the constrained Gauss–Newton step that remains (the step projected onto the
   linearised feasible set, in the metric of M) is below ``tol_step`` = 0.1
   Cramér–Rao standard deviations in every system parameter (not F: near the
   KC constraint and near F = 0 the Gauss–Newton model of the F entries is poor
   and their steps can stall); a fit worse than a
   constant model is never CONVERGED (POOR_FIT). Process-noise entries on a
   bound or within 2 std of zero are listed in ``extras['insignificant_noise']``
   with a :class:`~aerosid.errors.ProcessNoiseWarning`.

With F = 0 the gain vanishes and the method *is* output error (R is then
revised every iteration, as in :func:`aerosid.estimation.output_error.output_error`).
Cramér–Rao bounds: :math:`\\sqrt{\\operatorname{diag} M^{-1}}` at the optimum.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 5.
Maine, R. E. and Iliff, K. W., *Identification of Dynamic Systems*, NASA RP-1138, 1985.
Airship study (Lotte), ch. 4.3–4.5.
"""

from __future__ import annotations

import functools
import math
import warnings
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import special

from aerosid.errors import EstimationError, OptionError, ProcessNoiseWarning
from aerosid.estimation._compile import cpu_compiler_options
from aerosid.estimation.kalman import FORMS, discrete_noise, gain_tangents, steady_state_gain
from aerosid.estimation.optimizers import TOL_STEP, check_tolerances, solve_step, step_in_std
from aerosid.estimation.output_error import residual_covariance
from aerosid.estimation.problem import FreeParameters, Problem, build_problem
from aerosid.estimation.progress import iteration_progress
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status, poor_fit_verdict
from aerosid.models._jax import jax, jnp, stored_jit, structure_digest
from aerosid.models.parameters import Parameter
from aerosid.models.simulate import Layout, rk4_step

__all__ = ["FilterProblem", "build_filter_problem", "constrained_step", "filter_error",
           "innovation_whiteness"]

GAINS = ("steady", "time-varying")


# ---------------------------------------------------------------------------- problem
@dataclass(frozen=True, eq=False)
class FilterProblem(FreeParameters):
    """An output-error :class:`Problem` extended by the process-noise parameters.

    The free-parameter vector is ``[free parameters of base..., free F entries...]``;
    each maneuver's kernel vector is ``[base full vector..., all F entries...]``.
    """

    base: Problem
    noise: tuple[Parameter, ...]
    entries: tuple[tuple[int, int], ...]  #: (row, column) of F for each noise parameter
    positions: tuple[tuple[int, ...], ...]  #: free positions in each maneuver's kernel vector
    theta_index: tuple[np.ndarray, ...]
    kernels: object

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return (*self.base.parameters, *self.noise)

    @property
    def n_base(self) -> int:
        return len(self.base.free)

    @property
    def noise_free(self) -> np.ndarray:
        """Mask over θ: True for the free F entries."""
        return np.r_[np.zeros(self.n_base, bool), np.ones(len(self.free) - self.n_base, bool)]

    def vector(self, k: int, theta) -> np.ndarray:
        """Kernel vector ``[full, F entries]`` of maneuver ``k`` at ``theta``."""
        m = self.base.maneuvers[k]
        theta = np.asarray(theta, dtype=np.float64)
        full = np.asarray(self.base.full_vector(m, theta[:self.n_base]))
        fvals = np.array([p.value for p in self.noise])
        free_noise = [i for i, p in enumerate(self.noise) if p.free]
        fvals[free_noise] = theta[self.n_base:]
        return np.r_[full, fvals]

    def F_matrix(self, theta) -> np.ndarray:
        n = len(self.base.model.states)
        theta = np.asarray(theta)
        vals = np.array([p.value for p in self.noise])
        vals[[i for i, p in enumerate(self.noise) if p.free]] = theta[self.n_base:]
        F = np.zeros((n, n))
        for (i, j), v in zip(self.entries, vals, strict=True):
            F[i, j] = v
        return F


def _noise_parameters(model, process_noise, noise_fixed, bounds):
    """F entries as noise parameters: a mapping state -> value, a vector, or an n×n matrix."""
    states, n = model.states, model.n_states
    if process_noise is None:
        return (), ()
    if isinstance(process_noise, Mapping):
        unknown = sorted(set(process_noise) - set(states))
        if unknown:
            raise EstimationError(f"process_noise names unknown state(s) {unknown}; "
                                  f"the model has {list(states)}")
        diag = np.array([float(process_noise.get(s, 0.0)) for s in states])
        matrix, given = np.diag(diag), {states.index(s) for s in process_noise}
        cells = [(i, i) for i in sorted(given)]
    else:
        arr = np.asarray(process_noise, dtype=float)
        if arr.shape == (n,):
            matrix, cells = np.diag(arr), [(i, i) for i in range(n)]
        elif arr.shape == (n, n):
            matrix = arr
            cells = [(i, j) for i in range(n) for j in range(n) if arr[i, j] != 0 or i == j]
        else:
            raise EstimationError(f"process_noise must be a mapping state -> value, {n} "
                                  f"values or a {n}x{n} matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(matrix)):
        raise EstimationError("process_noise contains non-finite values")
    names = [f"F_{states[i]}" if i == j else f"F_{states[i]}_{states[j]}" for i, j in cells]
    unknown = sorted(set(noise_fixed) - set(names))
    if unknown:
        raise EstimationError(f"noise_fixed names unknown noise parameter(s) {unknown}; "
                              f"they are {names}")
    params = []
    for name, (i, j) in zip(names, cells, strict=True):
        lo, hi = bounds.get(name, (-math.inf, math.inf))
        params.append(Parameter(name, float(matrix[i, j]), name not in noise_fixed, lo, hi,
                                role="noise"))
    return tuple(params), tuple(cells)


def build_filter_problem(model, data, *, process_noise=None, noise_fixed=(), noise_bounds=None,
                         form="continuous", gain="steady", **keywords) -> FilterProblem:
    """Validate the filter-error settings; extend :func:`build_problem` by the F block."""
    if not model.states:
        raise EstimationError(f"{model.name}: filter error needs a model with states")
    for bad in ("input_delay", "output_delay", "stabilization"):
        if keywords.get(bad):
            raise OptionError(f"filter error does not support {bad!r} (use output_error)")
    if keywords.get("integrator", "rk4") != "rk4":
        raise OptionError("filter error predicts with the RK4 step: integrator must be 'rk4'")
    base = build_problem(model, data, **keywords)
    for k, m in enumerate(base.maneuvers):  # build_problem checked the uniform step
        if m.time.size < 3:
            raise EstimationError(f"{m.source or f'maneuver {k + 1}'}: filter error needs "
                                  "at least 3 samples")
    nb = {str(k): (float(lo) if lo is not None else -math.inf,
                   float(hi) if hi is not None else math.inf)
          for k, (lo, hi) in dict(noise_bounds or {}).items()}
    noise, cells = _noise_parameters(model, process_noise, tuple(noise_fixed), nb)
    size = base.layout.size
    n_base = len(base.free)
    free_noise = [i for i, p in enumerate(noise) if p.free]
    positions, tidx = [], []
    for m in base.maneuvers:
        positions.append(tuple(m.positions) + tuple(size + i for i in free_noise))
        tidx.append(np.r_[m.theta_index, n_base + np.arange(len(free_noise))].astype(np.int64))
    kernels = get_kernels(model, base.layout, cells, form=form, gain=gain)
    return FilterProblem(base, noise, cells, tuple(positions), tuple(tidx), kernels)


# ---------------------------------------------------------------------------- kernels
class FilterKernels:
    """Compiled linearisation, innovation filter and exact sensitivities for one model structure.

    Three kernels: ``linearization`` (A, C, Q = F Fᵀ and, for the discrete form, Φ and
    Q_d at the initial state and first input, with their Jacobians in the kernel
    vector; independent of the data length), ``evaluate`` (the innovations for a
    given gain) and ``information`` (the innovations' exact sensitivities and the
    Gauss–Newton information matrix and gradient). The Riccati equation is solved
    between them on the host (:mod:`aerosid.estimation.kalman`): its derivative
    enters ``information`` as the tangent of K (and P) in the free parameters.
    """

    def __init__(self, model, layout: Layout, cells, *, form: str, gain: str):
        self.model, self.layout, self.cells = model, layout, tuple(cells)
        self.form, self.gain = form, gain
        self._compiled: dict = {}

    def _kernel(self, name: str, fn, args, static: tuple = ()):
        """The compiled ``fn`` for these argument shapes (and static values).

        With a kernel store set (``aerosid run``: next to JAX's persistent compilation
        cache) the compiled kernel is kept, keyed on the model's structure
        (:func:`_structure_key`): a later process loads it instead of tracing and
        compiling the differentiated filter again (:func:`~aerosid.models._jax.stored_jit`).
        """
        args = tuple(np.asarray(a, dtype=np.float64) for a in args)  # no copy of data
        key = (name, static, tuple(a.shape for a in args))
        kern = self._compiled.get(key)
        if kern is None:
            options = cpu_compiler_options()  # the quicker CPU options, where known
            kern = stored_jit(fn, args, lambda: _structure_key(self, name, args, static),
                              **({"compiler_options": options} if options else {}))
            self._compiled[key] = kern
        return kern(*args)

    @functools.cached_property
    def structure_digest(self) -> str:
        """Digest of the model structure and options (:func:`_structure_digest`)."""
        return _structure_digest(self)

    def linearization(self, ext, t0, u0, dt):
        """A, C, Q (and Φ, Q_d) at (t0, x0, u0) and their Jacobians (trailing axis: ext)."""
        return self._kernel("linearization", self._linearization, (ext, t0, u0, dt))

    def evaluate(self, ext, t, u, z, R, K, P):
        """Innovations (N, ny) of the filter with gain K (time-varying: initial P) (compiled)."""
        return self._kernel("evaluate", self._filter, (ext, t, u, z, R, K, P))

    def information(self, sub, ext, t, u, z, R, K, P, dK, dP, positions):
        """Innovations, information matrix and gradient (of −½Σeᵀ R⁻¹ e) (compiled).

        ``dK`` (k, n, m) and ``dP`` (k, n, n) are the tangents of K and P in the
        ``k`` free entries ``sub`` of the kernel vector at ``positions``.
        """
        positions = tuple(int(i) for i in positions)
        fn = functools.partial(self._information, positions=positions)
        return self._kernel("information", fn, (sub, ext, t, u, z, R, K, P, dK, dP), positions)

    def _split(self, ext):
        lay, n = self.layout, self.model.n_states
        full, fvals = ext[:lay.size], ext[lay.size:]
        p, x0, by, _, _ = lay.split(full)
        F = jnp.zeros((n, n))
        if self.cells:
            rows = jnp.array([c[0] for c in self.cells])
            cols = jnp.array([c[1] for c in self.cells])
            F = F.at[rows, cols].set(fvals)
        return p, x0, by, F

    def _matrices(self, ext, t0, u0, dt):
        model = self.model
        p, x0, _, F = self._split(ext)
        A = jax.jacfwd(model.f, argnums=1)(t0, x0, u0, p)
        C = jax.jacfwd(model.h, argnums=1)(t0, x0, u0, p)
        Q = F @ F.T
        if self.form == "discrete":
            return (A, C, Q, *discrete_noise(A, Q, dt))
        return A, C, Q

    def _linearization(self, ext, t0, u0, dt):
        def with_aux(e):
            out = self._matrices(e, t0, u0, dt)
            return out, out

        tangents, values = jax.jacfwd(with_aux, has_aux=True)(ext)
        return values, tangents

    def _filter(self, ext, t, u, z, R, K, P):
        """Innovations (N, ny) with the constant gain K, or the covariance from P."""
        model = self.model
        f, h = model.f, model.h
        p, x0, by, F = self._split(ext)
        dt = (t[-1] - t[0]) / (t.shape[0] - 1)
        dts = jnp.diff(t, append=t[-1:] + dt)
        uk1 = jnp.concatenate([u[1:], u[-1:]], axis=0)
        if self.gain == "steady":
            def step(x, k_in):
                tk, dtk, uk, uk1, zk = k_in
                e = zk - h(tk, x, uk, p) - by
                xh = x + K @ e
                return rk4_step(f, tk, dtk, xh, uk, uk1, p), e

            _, e = jax.lax.scan(step, x0, (t, dts, u, uk1, z))
            return e
        A = jax.jacfwd(f, argnums=1)(t[0], x0, u[0], p)
        C = jax.jacfwd(h, argnums=1)(t[0], x0, u[0], p)
        V = R - C @ P @ C.T
        V = 0.5 * (V + V.T)
        _, Qd = discrete_noise(A, F @ F.T, dt)
        n = x0.shape[0]

        def step(carry, k_in):
            x, Pm = carry
            tk, dtk, uk, uk1, zk = k_in
            Ck = jax.jacfwd(h, argnums=1)(tk, x, uk, p)
            e = zk - h(tk, x, uk, p) - by
            S = Ck @ Pm @ Ck.T + V
            Kk = jnp.linalg.solve(S, Ck @ Pm).T
            xh = x + Kk @ e
            IKC = jnp.eye(n) - Kk @ Ck
            Pp = IKC @ Pm @ IKC.T + Kk @ V @ Kk.T
            Phi = jax.jacfwd(lambda xx: rk4_step(f, tk, dtk, xx, uk, uk1, p))(xh)
            Pn = Phi @ Pp @ Phi.T + Qd
            return (rk4_step(f, tk, dtk, xh, uk, uk1, p), 0.5 * (Pn + Pn.T)), e

        _, e = jax.lax.scan(step, (x0, P), (t, dts, u, uk1, z))
        return e

    def _information(self, sub, ext, t, u, z, R, K, P, dK, dP, positions):
        idx = jnp.array(positions, dtype=jnp.int32)

        def innovations(s):
            # K and P to first order in s: their exact tangents at s = sub (from the host's
            # implicit differentiation of the Riccati equation), their values there
            ds = s - sub
            return self._filter(ext.at[idx].set(s), t, u, z, R,
                                K + jnp.tensordot(ds, dK, axes=1),
                                P + jnp.tensordot(ds, dP, axes=1))

        def with_aux(s):
            e = innovations(s)
            return e, e

        Je, e = jax.jacfwd(with_aux, has_aux=True)(sub)
        W = jnp.linalg.inv(R)
        WJ = jnp.einsum("ij,nja->nia", W, Je)
        M = jnp.einsum("nia,nib->ab", Je, WJ)
        g = -jnp.einsum("nia,ni->a", WJ, e)  # e = z - y: d e/d theta = -d y/d theta
        return e, M, g


_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: the modules whose code the filter kernels trace (their source is part of the export key)
_TRACED_MODULES = ("aerosid.estimation.filter_error", "aerosid.estimation.kalman",
                   "aerosid.models.simulate")


def _structure_key(kern: FilterKernels, name: str, args, static) -> str:
    """A digest of everything a traced filter kernel depends on.

    The kernel's name, static arguments and argument shapes, and the digest of
    its model structure (:func:`_structure_digest`, computed once per
    :class:`FilterKernels`).
    """
    import hashlib

    digest = hashlib.sha256(kern.structure_digest.encode())
    for part in (name, repr(static), repr([(a.shape, str(a.dtype)) for a in args])):
        digest.update(part.encode() + b"\0")
    return digest.hexdigest()


def _structure_digest(kern: FilterKernels) -> str:
    """A digest of what every kernel of ``kern`` depends on, whatever its arguments.

    The model enters through the jaxpr of one evaluation of its ``f`` and ``h``
    (:func:`~aerosid.models._jax.structure_digest`), the rest through the layout,
    F structure, form and gain and the source of the modules that trace the kernels.
    """
    model = kern.model

    def one_step(ext, t0, u0):
        p, x0, _, _ = kern._split(ext)
        return model.f(t0, x0, u0, p), model.h(t0, x0, u0, p)

    args = (np.zeros(kern.layout.size + len(kern.cells)), np.zeros(()),
            np.zeros(len(model.inputs)))
    return structure_digest((repr(kern.layout), repr(kern.cells), kern.form, kern.gain),
                            traced=[(one_step, args)], modules=_TRACED_MODULES)


def get_kernels(model, layout: Layout, cells, *, form: str = "continuous",
                gain: str = "steady") -> FilterKernels:
    """The cached :class:`FilterKernels` of ``model`` for this layout, F structure and options."""
    per_model = _KERNELS.setdefault(model, {})
    key = (layout, tuple(cells), form, gain)
    kern = per_model.get(key)
    if kern is None:
        kern = per_model[key] = FilterKernels(model, layout, cells, form=form, gain=gain)
    return kern


# ---------------------------------------------------------------------------- pure steps
def constrained_step(M, g, delta, G, b, *, max_rounds: int = 50) -> tuple[np.ndarray, tuple]:
    """Quadratic-programme step: min ½(Δ−δ)ᵀM(Δ−δ) subject to G Δ ≤ b (active set).

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Information matrix (positive definite on the free parameters).
    g : ndarray, shape (n,)
        Unused except for its length (kept for symmetry with :func:`solve_step`).
    delta : ndarray, shape (n,)
        Unconstrained Gauss–Newton step.
    G : ndarray, shape (m, n)
        Jacobian of the constraint functions (rows of ∂diag(KC)/∂θ).
    b : ndarray, shape (m,)
        Allowed increase, ``1 − diag(KC)``.

    Returns
    -------
    step : ndarray, shape (n,)
    active : tuple of int
        Indices of the constraints active at the solution.

    Notes
    -----
    Primal active-set iteration on the KKT system
    :math:`\\Delta = \\delta - M^{-1} G_A^T \\lambda`,
    :math:`(G_A M^{-1} G_A^T)\\lambda = G_A\\delta - b_A`: a constraint with
    :math:`\\lambda < 0` is released, the most violated one added, until the set
    is consistent (airship study eq. 4.32, repeated "until the correct set of
    active constraints is obtained").
    """
    delta = np.asarray(delta, float)
    G, b = np.atleast_2d(np.asarray(G, float)), np.asarray(b, float)
    viol = G @ delta - b
    if not np.any(viol > 0):
        return delta, ()
    Minv = np.linalg.pinv(M)
    active = [int(np.argmax(viol))]
    step = delta
    for _ in range(max_rounds):
        GA = G[active]
        S = GA @ Minv @ GA.T
        lam = np.linalg.lstsq(S, GA @ delta - b[active], rcond=None)[0]
        if np.any(lam < 0):
            active.pop(int(np.argmin(lam)))
            if not active:
                step = delta
                break
            continue
        step = delta - Minv @ GA.T @ lam
        viol = G @ step - b
        viol[active] = -np.inf
        if not np.any(viol > 1e-12):
            break
        active.append(int(np.argmax(viol)))
    return step, tuple(sorted(active))


def compensate_F(F, C, R_old, R_new) -> np.ndarray:
    """F compensation for the revision of R (airship study eq. 4.33; FVSysID ``fcompn``).

    Row i of F is scaled by
    ``Σ_k C_ki² sqrt(r_kk_new / r_kk_old) / r_kk_old  /  Σ_k C_ki² / r_kk_old``.
    """
    ri_old = 1.0 / np.diag(R_old)
    ratio = np.sqrt(np.diag(R_new) / np.diag(R_old))
    C2 = np.asarray(C) ** 2
    den = C2.T @ ri_old
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(den > 0, (C2.T @ (ri_old * ratio)) / den, 1.0)
    return np.asarray(F) * factor[:, None]


def innovation_whiteness(innovations, *, max_lag: int = 20) -> dict:
    """Whiteness of the innovations per output: autocorrelation, band share, Ljung–Box.

    Returns a dict with ``autocorrelation`` (n_y, max_lag) at lags 1…max_lag,
    ``band`` (the 95 % white-noise half-width 1.96/√N), ``inside_band`` (share of
    lags inside it), ``ljung_box`` Q and ``p_value`` (χ² with max_lag dof).
    """
    e = np.asarray(innovations, float)
    e = e - e.mean(axis=0)
    N = e.shape[0]
    L = int(min(max_lag, N - 2))
    den = np.sum(e**2, axis=0)
    den = np.where(den > 0, den, 1.0)
    rho = np.stack([np.sum(e[:-k] * e[k:], axis=0) / den for k in range(1, L + 1)], axis=1)
    band = 1.959964 / math.sqrt(N)
    Q = N * (N + 2) * np.sum(rho**2 / (N - np.arange(1, L + 1)), axis=1)
    return {"autocorrelation": rho, "band": band,
            "inside_band": np.mean(np.abs(rho) <= band, axis=1),
            "ljung_box": Q, "p_value": special.chdtrc(L, Q), "max_lag": L}


# ---------------------------------------------------------------------------- the loop
@dataclass(frozen=True)
class _Gain:
    """The steady-state gain of one maneuver at θ and, when asked, its tangents."""

    ext: np.ndarray  #: kernel vector
    K: np.ndarray  #: (n, m)
    C: np.ndarray  #: (m, n) observation matrix of the linearised model
    P: np.ndarray  #: (n, n)
    kc: np.ndarray  #: diag(K C), (n,)
    dK: np.ndarray | None = None  #: (k, n, m) in the maneuver's free entries
    dP: np.ndarray | None = None  #: (k, n, n)
    dkc: np.ndarray | None = None  #: (n, k) Jacobian of diag(K C)


def _gain(fp: FilterProblem, k: int, theta, R, *, tangents: bool) -> _Gain:
    """Linearise maneuver ``k`` at θ (compiled) and solve its Riccati equation (host)."""
    kern, m = fp.kernels, fp.base.maneuvers[k]
    ext = fp.vector(k, theta)
    t = m.time
    dt = (t[-1] - t[0]) / (t.size - 1)
    values, jac = kern.linearization(ext, t[0], m.inputs[0], dt)
    values = [np.asarray(v) for v in values]
    A, C, Q = values[:3]
    discrete = dict(zip(("Phi", "Qd"), values[3:], strict=False))
    n, ny = A.shape[0], C.shape[0]
    if kern.cells:
        K, P = steady_state_gain(A, C, R, Q, dt, form=kern.form, **discrete)
    else:  # no process noise: K = 0 exactly, the filter is the output-error simulation
        K, P = np.zeros((n, ny)), np.zeros((n, n))
    kc = np.diag(K @ C)
    if not tangents:
        return _Gain(ext, K, C, P, kc)
    pos = list(fp.positions[k])
    dA, dC, dQ, *rest = (np.moveaxis(np.asarray(d)[..., pos], -1, 0) for d in jac)
    if kern.cells:
        more = dict(zip(("dPhi", "dQd"), rest, strict=False))
        dP, dK = gain_tangents(P, A, C, R, Q, dt, dA, dC, dQ, form=kern.form, **discrete,
                               **more)
    else:
        dP, dK = np.zeros((len(pos), n, n)), np.zeros((len(pos), n, ny))
    dkc = np.einsum("kij,ji->ik", dK, C) + np.einsum("ij,kji->ik", K, dC)
    return _Gain(ext, K, C, P, kc, dK, dP, dkc)


def _evaluate(fp: FilterProblem, theta, R, full_R: bool):
    """Innovations per maneuver, revised R, det R, K, C, diag(KC); inf when not finite."""
    kern = fp.kernels
    out = []
    for k, m in enumerate(fp.base.maneuvers):
        gk = _gain(fp, k, theta, R, tangents=False)
        e = kern.evaluate(gk.ext, m.time, m.inputs, m.measured, R, gk.K, gk.P)
        out.append((np.asarray(e), gk.K, gk.C, gk.P, gk.kc))
    es = [o[0] for o in out]
    if not all(np.all(np.isfinite(e)) for e in es):
        return out, None, math.inf
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged trial step: cost = inf
        Rn = residual_covariance(es, full=full_R)
        det = float(np.linalg.det(Rn))
    return out, Rn, det if np.isfinite(det) and det > 0 else math.inf


def _information(fp: FilterProblem, theta, R):
    """Information matrix, gradient, diag(KC) and its Jacobian, summed over the maneuvers."""
    n = len(fp.free)
    M, g = np.zeros((n, n)), np.zeros(n)
    kcs, Gs = [], []
    for k, m in enumerate(fp.base.maneuvers):
        pos, ix = fp.positions[k], fp.theta_index[k]
        gk = _gain(fp, k, theta, R, tangents=True)
        _, Mk, gvec = fp.kernels.information(np.asarray(theta)[ix], gk.ext, m.time, m.inputs,
                                             m.measured, R, gk.K, gk.P, gk.dK, gk.dP, pos)
        np.add.at(M, (ix[:, None], ix[None, :]), np.asarray(Mk))
        np.add.at(g, ix, np.asarray(gvec))
        Gk = np.zeros((gk.kc.shape[0], n))
        np.add.at(Gk, (slice(None), ix), gk.dkc)
        kcs.append(gk.kc)
        Gs.append(Gk)
    return M, g, np.concatenate(kcs), np.concatenate(Gs)


def _covariance(M):
    try:
        cov = np.linalg.inv(M)
        if np.all(np.isfinite(cov)) and np.all(np.diag(cov) > 0):
            return cov, True
    except np.linalg.LinAlgError:
        pass
    return np.linalg.pinv(M), False


def insignificant_noise(fp: FilterProblem, theta, cov, at_bound) -> list[str]:
    """Free process-noise entries on a bound or within 2 Cramér–Rao std of zero."""
    names = [p.name for p in fp.free[fp.n_base:]]
    std = np.sqrt(np.clip(np.diag(cov)[fp.n_base:], 0.0, None))
    return [n for n, f, s in zip(names, np.asarray(theta)[fp.n_base:], std, strict=True)
            if n in at_bound or not abs(f) > 2.0 * s]


def _output_error_residuals(fp: FilterProblem, theta) -> list[np.ndarray]:
    """Residuals z − y of the simulation at θ (the filter with K = 0: no second compilation)."""
    if fp.kernels.gain != "steady":  # the time-varying filter has no zero-gain form
        ys = fp.base.simulate(theta[:fp.n_base])
        return [m.measured - y for m, y in zip(fp.base.maneuvers, ys, strict=True)]
    out = []
    for k, m in enumerate(fp.base.maneuvers):
        n, ny = len(fp.base.model.states), m.measured.shape[1]
        out.append(np.asarray(fp.kernels.evaluate(fp.vector(k, theta), m.time, m.inputs,
                                                  m.measured, np.eye(ny), np.zeros((n, ny)),
                                                  np.zeros((n, n)))))
    return out


def _kc_excess(kc, kc_max) -> float:
    """How far diag(KC) exceeds its limit (0 when the constraint holds)."""
    return float(np.max(np.asarray(kc) - kc_max, initial=0.0))


def _relaxation(fp: FilterProblem, *, max_iter, tol_cost, tol_step, update_from, kc_max, full_R,
                R0, progress):
    theta = fp.theta0
    lo, hi = fp.lower, fp.upper
    n_free_noise = int(fp.noise_free.sum())
    if R0 is None:  # output-error residuals (K = 0), as FVSysID
        R = residual_covariance(_output_error_residuals(fp, theta), full=full_R)
        if not np.all(np.isfinite(R)):
            raise EstimationError("the simulation with the start values is not finite: check "
                                  "the start values")
    else:
        R = np.asarray(R0, float)
    if n_free_noise == 0 and not any(p.value for p in fp.noise):
        update_from = 1  # pure output error: revise R every iteration
    out, R_new, cost = _evaluate(fp, theta, R, full_R)
    if not math.isfinite(cost):
        raise EstimationError("the filter with the start values is not finite: check the start "
                              "values of the parameters and of F")
    costs, thetas, steps = [cost], [theta.copy()], []
    status, message, it = Status.MAX_ITERATIONS, f"stopped after max_iter = {max_iter}", 0
    n_active = 0
    with iteration_progress("filter error", progress) as report:
        report(0, cost)
        while it < max_iter:
            M, g, kc, G = _information(fp, theta, R)
            active = ((theta <= lo) & (g < 0)) | ((theta >= hi) & (g > 0))
            delta = solve_step(M, g, active)
            free_step = delta
            delta, act = constrained_step(M, g, free_step, G, kc_max - kc)
            n_active = len(act)
            # at an iterate outside KC <= kc_max (pushed there by the revision of R) the
            # step restores the constraint: it may cost likelihood, and is taken when it
            # reduces the excess
            excess = _kc_excess(kc, kc_max)
            accepted = False
            for attempt in range(11):
                trial = np.clip(theta + delta * 0.5**attempt, lo, hi)
                out_t, R_t, cost_t = _evaluate(fp, trial, R, full_R)
                if cost_t <= cost or (excess > 0 and math.isfinite(cost_t) and _kc_excess(
                        np.concatenate([o[4] for o in out_t]), kc_max) < excess):
                    accepted = True
                    break
            if not accepted:
                status = Status.STALLED if math.isfinite(cost_t) else Status.DIVERGED
                message = f"no decrease of det R after 10 step halvings in iteration {it + 1}"
                break
            it += 1
            rel = abs(cost - cost_t) / abs(cost_t)
            theta, out, R_new, cost = trial, out_t, R_t, cost_t
            costs.append(cost)
            thetas.append(theta.copy())
            report(it, cost)
            met = rel if it >= update_from and rel < tol_cost else None
            if it >= update_from:
                if met is not None:  # converged unless the step that remains is large
                    M, g, kc, G = _information(fp, theta, R)
                    active = ((theta <= lo) & (g < 0)) | ((theta >= hi) & (g > 0))
                    rest, _ = constrained_step(M, g, solve_step(M, g, active), G, kc_max - kc)
                    steps.append(step_in_std(M, rest, active, among=~fp.noise_free))
                    if steps[-1] < tol_step:
                        status = Status.CONVERGED
                        message = (f"relative change of det R {met:.2e} < {tol_cost:g} and "
                                   f"remaining Gauss-Newton step {steps[-1]:.2e} std < "
                                   f"{tol_step:g}")
                        break
                theta, R, out, R_new, cost = _revise(fp, theta, R, R_new, out, cost, full_R)
                costs[-1], thetas[-1] = cost, theta.copy()
    return theta, R, out, R_new, cost, costs, thetas, it, status, message, n_active, steps


def _revise(fp, theta, R, R_new, out, cost, full_R):
    """Closed-form R revision and F compensation (with FVSysID's halving safeguard)."""
    mask = fp.noise_free
    if not mask.any():
        out2, R2, cost2 = _evaluate(fp, theta, R_new, full_R)
        return theta, R_new, out2, R2, cost2
    # the observation matrix of each maneuver (linearised per maneuver), its squares
    # averaged with the sample counts as weights: the compensation uses C² only
    n = np.array([m.time.size for m in fp.base.maneuvers], dtype=float)
    C = np.sqrt(sum(nk * np.asarray(o[2]) ** 2 for nk, o in zip(n, out, strict=True)) / n.sum())
    F_old = fp.F_matrix(theta)
    F_new = compensate_F(F_old, C, R, R_new)
    free_cells = [c for c, p in zip(fp.entries, fp.noise, strict=True) if p.free]
    f_old = theta[mask]
    f_new = np.array([F_new[i, j] for i, j in free_cells])
    for attempt in range(3):
        trial = theta.copy()
        trial[mask] = f_new if attempt == 0 else 0.5 * (f_new + f_old) if attempt == 1 else \
            0.25 * f_new + 0.75 * f_old
        out2, R2, cost2 = _evaluate(fp, trial, R_new, full_R)
        if cost2 <= cost:
            return trial, R_new, out2, R2, cost2
    return theta, R, out, R_new, cost  # restore the previous F and R


def filter_error(
    model,
    data,
    *,
    process_noise=None,
    noise_fixed: Sequence[str] = (),
    noise_bounds=None,
    form: str = "continuous",
    gain: str = "steady",
    inputs=None,
    outputs=None,
    parameters=None,
    fixed: Sequence[str] = (),
    bounds=None,
    x0="measured",
    x0_free: bool | Sequence[str] = False,
    per_maneuver: Sequence[str] = (),
    output_bias: Sequence[str] = (),
    noise: str = "diagonal",
    R0=None,
    max_iter: int = 50,
    tol_cost: float = 1e-4,
    tol_step: float = TOL_STEP,
    update_from: int = 3,
    kc_max: float = 1.0,
    integrator: str = "rk4",
    progress: bool | None = None,
) -> EstimationResult:
    """Estimate parameters and process noise by the maximum-likelihood filter-error method.

    Parameters
    ----------
    model : Model or LinearModel
        Continuous-time model with states; linear models are handled exactly
        (their Jacobians are A and C).
    data : FlightData or list of FlightData
        One or several uniformly sampled maneuvers.
    process_noise : mapping state -> value, array (n_states,) or (n_states, n_states), optional
        Start values of the process-noise distribution matrix F (diagonal from
        a mapping or a vector; a matrix makes every non-zero entry and the
        diagonal a parameter). None: F = 0, i.e. output error.
    noise_fixed : sequence of str
        F entries (``'F_<state>'``) held at their start value.
    noise_bounds : mapping name -> (lower, upper), optional
    form : {'continuous', 'discrete'}
        Riccati equation of the steady-state gain (:mod:`aerosid.estimation.kalman`).
    gain : {'steady', 'time-varying'}
        Constant gain (FVSysID) or covariance propagated along the trajectory.
    inputs, outputs, parameters, fixed, bounds, x0, x0_free, per_maneuver, output_bias
        As in :func:`aerosid.estimation.output_error.output_error`.
    noise : {'diagonal', 'full'}
        Structure of the innovation covariance R.
    R0 : array_like, shape (n_outputs, n_outputs), optional
        Starting R (default: from the output-error residuals at the start values).
    max_iter : int
    tol_cost : float
        Convergence on the relative change of det R (after ``update_from``) ...
    tol_step : float, default 0.1
        ... together with the remaining (constrained) Gauss–Newton step below this
        many Cramér–Rao standard deviations in every free system parameter. Both
        tolerances must be finite and positive.
    update_from : int
        First iteration after which R is revised and F compensated (FVSysID: 3).
    kc_max : float
        Upper limit of the diagonal of K C (1).
    integrator : {'rk4'}
    progress : bool or None

    Returns
    -------
    EstimationResult
        ``method='filter_error'``; ``maneuvers[k].simulated`` holds the filter's
        predicted outputs; ``extras``: ``F``, ``K`` and ``P`` (first maneuver),
        ``KC_diagonal``, ``R_weighting`` (the R of the last revision),
        ``active_constraints``, ``whiteness`` (innovation statistics),
        ``step_in_std`` (the remaining Gauss–Newton step of the system parameters
        in std, at each iteration that met the cost criterion) and
        ``insignificant_noise`` (F entries on a bound or within 2 std of zero).

    Warns
    -----
    ProcessNoiseWarning
        When ``insignificant_noise`` is not empty.

    Raises
    ------
    EstimationError, OptionError
        Bad options or names, non-uniform sampling, a non-finite start.

    Examples
    --------
    >>> from aerosid.models.library import hfb320_longitudinal  # doctest: +SKIP
    >>> res = filter_error(hfb320_longitudinal(), data, x0=x0,
    ...                    process_noise={"V": 0.02, "alpha": 0.002, "theta": 0.02, "q": 0.02})

    References
    ----------
    Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 5.
    """
    if form not in FORMS:
        raise OptionError(f"form must be one of {FORMS}, got {form!r}")
    if gain not in GAINS:
        raise OptionError(f"gain must be one of {GAINS}, got {gain!r}")
    if noise not in ("diagonal", "full"):
        raise OptionError(f"noise must be 'diagonal' or 'full', got {noise!r}")
    if not (isinstance(max_iter, int) and max_iter >= 0):
        raise OptionError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    if not (isinstance(update_from, int) and update_from >= 1):
        raise OptionError(f"update_from must be an integer >= 1, got {update_from!r}")
    check_tolerances(tol_cost=tol_cost, tol_step=tol_step, kc_max=kc_max)
    fp = build_filter_problem(
        model, data, process_noise=process_noise, noise_fixed=noise_fixed,
        noise_bounds=noise_bounds, form=form, gain=gain, inputs=inputs, outputs=outputs,
        parameters=parameters, fixed=fixed, bounds=bounds, x0=x0, x0_free=x0_free,
        per_maneuver=per_maneuver, output_bias=output_bias, integrator=integrator)
    if R0 is not None:
        R0 = np.asarray(R0, float)
        ny = model.n_outputs
        if R0.shape != (ny, ny) or not np.all(np.isfinite(R0)):
            raise OptionError(f"R0 must be a finite {ny}x{ny} matrix")
    (theta, R, out, R_new, cost, costs, thetas, it, status, message, n_active,
     steps) = _relaxation(fp, max_iter=max_iter, tol_cost=tol_cost, tol_step=tol_step,
                          update_from=update_from, kc_max=kc_max, full_R=noise == "full",
                          R0=R0, progress=progress)
    M, _, kc, _ = _information(fp, theta, R_new)
    cov, ok = _covariance(M)
    if not ok and status is Status.CONVERGED:
        status, message = Status.SINGULAR, "information matrix singular: not identifiable"
    at_bound = tuple(p.name for p, t, a, b in zip(fp.free, theta, fp.lower, fp.upper,
                                                  strict=True) if t <= a or t >= b)
    fits = tuple(ManeuverFit(m.time, m.measured, m.measured - o[0], m.inputs, m.source)
                 for m, o in zip(fp.base.maneuvers, out, strict=True))
    status, message = poor_fit_verdict(status, message, fits, model.outputs)
    weak = insignificant_noise(fp, theta, cov, at_bound)
    if weak:
        warnings.warn(ProcessNoiseWarning(
            f"{model.name}: process noise {', '.join(weak)} not significant (on its bound, or "
            "|F| < 2 std): the data show no process noise there; fix it at 0 or use output "
            "error"), stacklevel=2)
    extras = {"F": fp.F_matrix(theta), "K": out[0][1], "P": out[0][3],
              "C": out[0][2], "KC_diagonal": np.concatenate([o[4] for o in out]),
              "R_weighting": R, "active_constraints": n_active,
              "whiteness": innovation_whiteness(np.concatenate([o[0] for o in out])),
              "step_in_std": np.array(steps), "insignificant_noise": weak}
    options = {"form": form, "gain": gain, "noise": noise, "max_iter": max_iter,
               "tol_cost": tol_cost, "tol_step": tol_step, "update_from": update_from,
               "kc_max": kc_max, "integrator": integrator}
    return EstimationResult(
        method="filter_error", model=model.name, parameters=fp.with_values(theta),
        covariance=cov, R=R_new, cost=cost, cost_history=np.array(costs),
        parameter_history=np.array(thetas).reshape(len(thetas), -1), iterations=it,
        status=status, message=message, outputs=model.outputs, inputs=model.inputs,
        maneuvers=fits, at_bound=at_bound, options=options, extras=extras)

