"""Simulation on the data's own sample grid, with exact sensitivities.

Integration
-----------
The default integrator is the classical 4th-order Runge–Kutta scheme with one
step per sample interval :math:`[t_k, t_{k+1}]` and the inputs interpolated
linearly between samples: the first stage uses :math:`u(t_k)`, the two middle
stages the mean :math:`\\tfrac12(u(t_k) + u(t_{k+1}))` and the last stage
:math:`u(t_{k+1})`. This is exactly the integrator of the FVSysID reference
(with it the HFB-320 reference det(R) is reproduced to 1e-8). Non-uniform
sample intervals are allowed. For :class:`~aerosid.models.linear.LinearModel`
the ``"exact"`` integrator discretises exactly for inputs that are linear
between samples (first-order hold, via the matrix exponential of an augmented
matrix); it needs a uniform grid. ``"rk2"`` is SIDPAC's second-order
Runge–Kutta (midpoint) scheme of ``lsims``/``nldyn`` and ``"ab3"`` its
third-order Adams–Bashforth scheme (``adamb3``), both offered only to reproduce
SIDPAC results.

Conventions of the peers
------------------------
Two details where FVSysID and aerosid differ are selectable:

* ``stabilization_convention`` (output error with artificial stabilisation,
  :math:`x \\leftarrow x + K(z_k - y_k)`): ``"aerosid"`` corrects the state
  from sample 1 on and computes each output from the corrected state;
  ``"fvsysid"`` (FVSysID's ``costfun_oem``, test case 9) computes each output
  from the predicted state and then corrects it, at every sample including the
  first.
* ``delay_convention`` (estimable time delays): ``"interpolate"`` evaluates
  :math:`s(t_k - \\tau)` by linear interpolation on the record, so a negative
  delay interpolates towards the next sample; ``"fvsysid"`` (FVSysID's
  ``timeDelay``, test case 33) uses the straight line through the current and
  the previous sample, :math:`s_k + \\tfrac{\\tau}{\\Delta t}(s_{k-1} - s_k)`, so a
  negative delay extrapolates from the past (and, as in FVSysID, a delay longer
  than one sample also extrapolates from these two samples). Both act on the
  sample grid; the delayed inputs are then linear between samples as any input.

Parameter vector
----------------
The compiled functions take one flat vector per maneuver,
``full = [model parameters..., x0..., output biases..., delays...]``
(see :class:`Layout`), so that free/fixed flags, per-maneuver values and
biases are all handled by the estimator by choosing which entries of ``full``
are free. Sensitivities :math:`\\partial y / \\partial \\theta` are computed
exactly by forward-mode automatic differentiation (``jax.jacfwd``) through the
whole integration; central finite differences are available for comparison.

Caching
-------
One :class:`Simulator` is kept per (model, integrator, delay/stabilisation
structure); its ``jax.jit`` functions compile once per data shape and set of
free entries and are then reused across iterations, relaxation rounds,
maneuvers of equal length and repeated calls.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from aerosid.errors import ModelError
from aerosid.models._jax import jax, jnp

__all__ = ["Layout", "Simulator", "get_simulator", "rk4_step", "simulate"]


@dataclass(frozen=True)
class Layout:
    """Positions of the blocks of the flat per-maneuver parameter vector ``full``.

    Attributes
    ----------
    parameters : tuple of str
        Model parameter names (block 1).
    states : tuple of str
        Initial-state entries x0 (block 2).
    outputs : tuple of str
        Additive output biases, one per output (block 3).
    input_delays : tuple of str
        Inputs with an estimable time delay [s] (block 4).
    output_delays : tuple of str
        Outputs with an estimable time delay [s] (block 5).
    """

    parameters: tuple[str, ...]
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    input_delays: tuple[str, ...] = ()
    output_delays: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Entry names of ``full``: parameters, ``x0_<state>``, ``bias_<output>``, delays."""
        return (
            *self.parameters,
            *(f"x0_{s}" for s in self.states),
            *(f"bias_{o}" for o in self.outputs),
            *(f"delay_{i}" for i in self.input_delays),
            *(f"delay_{o}" for o in self.output_delays),
        )

    @property
    def size(self) -> int:
        return len(self.names)

    def split(self, full):
        """Split ``full`` into (parameter dict, x0, output bias, input delays, output delays)."""
        n_p, n_x, n_y = len(self.parameters), len(self.states), len(self.outputs)
        n_di = len(self.input_delays)
        p = {name: full[i] for i, name in enumerate(self.parameters)}
        x0 = full[n_p:n_p + n_x]
        by = full[n_p + n_x:n_p + n_x + n_y]
        di = full[n_p + n_x + n_y:n_p + n_x + n_y + n_di]
        do = full[n_p + n_x + n_y + n_di:]
        return p, x0, by, di, do


def _delayed(t, signal, delays):
    """Columns of ``signal`` delayed by ``delays`` [s]: s(t - tau) by linear interpolation."""
    cols = [jnp.interp(t - tau, t, signal[:, j]) for j, tau in enumerate(delays)]
    return jnp.stack(cols, axis=1)


def _delayed_two_point(t, signal, delays):
    """FVSysID's delay: s_k + (tau / dt_k)(s_{k-1} - s_k), with s_{-1} = s_0 (shape (N, n))."""
    prev = jnp.concatenate([signal[:1], signal[:-1]], axis=0)
    dt = jnp.concatenate([t[1:2] - t[:1], jnp.diff(t)])
    return signal + (jnp.asarray(delays)[None, :] / dt[:, None]) * (prev - signal)


#: delay conventions: name -> delayed(t, signal, delays)
DELAYS = {"interpolate": _delayed, "fvsysid": _delayed_two_point}


def rk4_step(f, tk, dt, x, uk, uk1, p):
    """One RK4 step over ``[tk, tk + dt]`` with the input linear between ``uk`` and ``uk1``.

    The stages use ``uk``, the mean of ``uk`` and ``uk1`` (twice) and ``uk1``:
    the FVSysID integrator. Pure JAX; shared by the simulator and the filters.
    """
    um = 0.5 * (uk + uk1)
    s1 = f(tk, x, uk, p)
    s2 = f(tk + 0.5 * dt, x + 0.5 * dt * s1, um, p)
    s3 = f(tk + 0.5 * dt, x + 0.5 * dt * s2, um, p)
    s4 = f(tk + dt, x + dt * s3, uk1, p)
    return x + dt / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)


def _rk2_midpoint(f, tk, dt, x, fk, uk, uk1, p):
    """SIDPAC's RK2 (midpoint) step from ``x`` with slope ``fk``; input mean at the midpoint."""
    return x + dt * f(tk + 0.5 * dt, x + 0.5 * dt * fk, 0.5 * (uk + uk1), p)


def _one_step_states(advance):
    """Integrator from a one-step map ``advance(f, tk, dt, x, uk, uk1, p)``.

    ``correct(k, x)`` returns (state carried on, state stored) after step k
    (artificial stabilisation, see :class:`Simulator`); the stored states of
    samples 1..N-1 are returned, shape (N-1, n_states).
    """
    def states(f, t, u, x0, p, correct):
        def step(x, k_inputs):
            tk, dt, uk, uk1, k1 = k_inputs
            return correct(k1, advance(f, tk, dt, x, uk, uk1, p))

        ks = jnp.arange(1, t.shape[0])
        return jax.lax.scan(step, x0, (t[:-1], jnp.diff(t), u[:-1], u[1:], ks))[1]

    return states


def _rk2_step(f, tk, dt, x, uk, uk1, p):
    return _rk2_midpoint(f, tk, dt, x, f(tk, x, uk, p), uk, uk1, p)


def _ab3_states(f, t, u, x0, p, correct):
    """SIDPAC's ``adamb3``: two midpoint RK2 steps, then 3rd-order Adams–Bashforth.

    :math:`x_{k+1} = x_k + \\tfrac{\\Delta t}{12}(23 f_k - 16 f_{k-1} + 5 f_{k-2})`
    with the inputs at the sample times (the RK2 start-up steps use the input mean
    at the midpoint). Offered to reproduce SIDPAC results; RK4 is more accurate.
    """
    f0 = f(t[0], x0, u[0], p)

    def step(carry, k_inputs):
        x, f1, f2 = carry
        k, tk, dt, uk, uk1 = k_inputs
        fk = f(tk, x, uk, p)
        rk2 = _rk2_midpoint(f, tk, dt, x, fk, uk, uk1, p)
        ab3 = x + dt / 12.0 * (23.0 * fk - 16.0 * f1 + 5.0 * f2)
        xn, xs = correct(k + 1, jnp.where(k < 2, rk2, ab3))
        return (xn, fk, f1), xs

    ks = jnp.arange(t.shape[0] - 1)
    return jax.lax.scan(step, (x0, f0, f0), (ks, t[:-1], jnp.diff(t), u[:-1], u[1:]))[1]


#: integrators for any model: name -> states(f, t, u, x0, p, correct), samples 1..N-1
#: ("rk2": SIDPAC's midpoint scheme of lsims/nldyn, input mean at the midpoint)
INTEGRATORS = {"rk4": _one_step_states(rk4_step), "rk2": _one_step_states(_rk2_step),
               "ab3": _ab3_states}


def _exact_linear_states(matrices, biases, t, u, x0, p, correct):
    """Exact discretisation for inputs linear between samples (first-order hold)."""
    A, B, _, _ = matrices(p)
    bx, _ = biases(p)
    n, m = A.shape[0], B.shape[1] + 1
    dt = t[1] - t[0]
    Bb = jnp.concatenate([B, bx[:, None]], axis=1)
    ub = jnp.concatenate([u, jnp.ones((u.shape[0], 1))], axis=1)
    big = jnp.zeros((n + 2 * m, n + 2 * m))
    big = big.at[:n, :n].set(A * dt).at[:n, n:n + m].set(Bb * dt)
    big = big.at[n:n + m, n + m:].set(jnp.eye(m))
    E = jax.scipy.linalg.expm(big)
    Phi, G1, G2 = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
    # x_{k+1} = Phi x_k + G1 u_k + G2 (u_{k+1} - u_k)
    def step(x, k_inputs):
        uk, uk1, k1 = k_inputs
        return correct(k1, Phi @ x + G1 @ uk + G2 @ (uk1 - uk))

    ks = jnp.arange(1, t.shape[0])
    return jax.lax.scan(step, x0, (ub[:-1], ub[1:], ks))[1]


class Simulator:
    """Compiled simulation and sensitivity functions for one model structure.

    Use :func:`get_simulator` to obtain the cached instance for a model.

    Parameters
    ----------
    model : Model
    layout : Layout
        Which entries make up the per-maneuver vector ``full``.
    integrator : {'rk4', 'exact', 'rk2', 'ab3'}
        ``'exact'`` needs a :class:`~aerosid.models.linear.LinearModel` and a uniform grid;
        ``'rk2'`` and ``'ab3'`` are SIDPAC's midpoint Runge–Kutta and Adams–Bashforth
        schemes (for comparisons with SIDPAC).
    stabilization : array_like, shape (n_states, n_outputs), optional
        Fixed gain K of output error with artificial stabilisation: the state is
        corrected by ``K (z - y)``, which keeps the simulation of an open-loop
        unstable model bounded.
    stabilization_convention : {'aerosid', 'fvsysid'}
        ``'aerosid'``: correct after each step (from sample 1 on), outputs from the
        corrected state. ``'fvsysid'``: outputs from the predicted state, then
        correct, at every sample including the first (FVSysID test case 9).
    delay_convention : {'interpolate', 'fvsysid'}
        How delayed signals are evaluated on the sample grid (see the module notes).
    """

    def __init__(self, model, layout: Layout, *, integrator: str = "rk4", stabilization=None,
                 stabilization_convention: str = "aerosid",
                 delay_convention: str = "interpolate"):
        if integrator not in (*INTEGRATORS, "exact"):
            raise ModelError(f"integrator must be one of {[*INTEGRATORS, 'exact']}, "
                             f"got {integrator!r}")
        if stabilization_convention not in ("aerosid", "fvsysid"):
            raise ModelError("stabilization_convention must be 'aerosid' or 'fvsysid', "
                             f"got {stabilization_convention!r}")
        if delay_convention not in DELAYS:
            raise ModelError(f"delay_convention must be one of {list(DELAYS)}, "
                             f"got {delay_convention!r}")
        self.stabilization_convention = stabilization_convention
        self.delayed = DELAYS[delay_convention]
        if integrator == "exact" and not hasattr(model, "matrices"):
            raise ModelError(f"{model.name}: integrator 'exact' needs a LinearModel")
        self.model = model
        self.layout = layout
        self.integrator = integrator
        K = None if stabilization is None else jnp.asarray(stabilization, dtype=jnp.float64)
        if K is not None and K.shape != (model.n_states, model.n_outputs):
            raise ModelError(
                f"{model.name}: stabilization gain must have shape "
                f"({model.n_states}, {model.n_outputs}), got {K.shape}"
            )
        self.stabilization = K
        self.outputs = jax.jit(self._outputs)
        self.states = jax.jit(self._states)
        # the one compiled sensitivity pass: the estimator's normal equations, the
        # Cramér–Rao bounds and the coloured-residual correction all contract its J
        self._jac = jax.jit(self._jacobian, static_argnames=("positions",))
        # the same pass over maneuvers of equal length at once (leading axis: maneuver)
        self._jac_batch = jax.jit(self._jacobian_batch, static_argnames=("positions",))

    # ---------------------------------------------------------------- pure kernels
    def _trajectory(self, full, t, u, z):
        model, lay = self.model, self.layout
        p, x0, by, di, do = lay.split(full)
        if lay.input_delays:
            idx = [model.inputs.index(n) for n in lay.input_delays]
            u = u.at[:, jnp.array(idx)].set(self.delayed(t, u[:, jnp.array(idx)], di))
        h = model.h
        K = self.stabilization
        predicted = self.stabilization_convention == "fvsysid"

        def correct(k, x):  # (state carried on, state stored) at sample k
            if K is None:
                return x, x
            xc = x + K @ (z[k] - h(t[k], x, u[k], p))
            return xc, (x if predicted else xc)

        if not model.states:
            xs = jnp.zeros((t.shape[0], 0))
        else:
            # FVSysID corrects the first sample too; aerosid starts from x0 as given
            x_start = correct(0, x0)[0] if predicted else x0
            if self.integrator == "exact":
                later = _exact_linear_states(model.spec["matrices"], model.biases, t, u,
                                             x_start, p, correct)
            else:
                later = INTEGRATORS[self.integrator](model.f, t, u, x_start, p, correct)
            xs = jnp.concatenate([x0[None, :], later], axis=0)
        y = jax.vmap(lambda tk, xk, uk: h(tk, xk, uk, p))(t, xs, u) + by
        if lay.output_delays:
            idx = jnp.array([model.outputs.index(n) for n in lay.output_delays])
            y = y.at[:, idx].set(self.delayed(t, y[:, idx], do))
        return xs, y

    def _outputs(self, full, t, u, z):
        return self._trajectory(full, t, u, z)[1]

    def _states(self, full, t, u, z):
        return self._trajectory(full, t, u, z)[0]

    def _jacobian(self, sub, full, t, u, z, positions):
        idx = jnp.array(positions, dtype=jnp.int32)

        def y_of(s):
            y = self._outputs(full.at[idx].set(s), t, u, z)
            return y, y

        J, y = jax.jacfwd(y_of, has_aux=True)(sub)  # the outputs come with the tangents
        return y, J

    def _jacobian_batch(self, sub, full, t, u, z, positions):
        return jax.vmap(lambda *a: self._jacobian(*a, positions))(sub, full, t, u, z)

    # ---------------------------------------------------------------- public API
    def jacobian(self, sub, full, t, u, z, positions, *, method: str = "exact", step=1e-6):
        """Outputs ``y`` (N, ny) and sensitivities ``dy/dsub`` (N, ny, n_sub).

        ``positions`` are the indices of ``sub`` inside ``full``. ``method='fd'``
        uses central finite differences with relative step ``step`` instead of
        forward-mode differentiation (for comparison only).
        """
        positions = tuple(int(i) for i in positions)
        sub = jnp.asarray(sub, dtype=jnp.float64)
        full = jnp.asarray(full, dtype=jnp.float64)
        if method == "exact":
            return self._jac(sub, full, t, u, z, positions=positions)
        if method != "fd":
            raise ModelError(f"sensitivity method must be 'exact' or 'fd', got {method!r}")
        idx = jnp.array(positions, dtype=jnp.int32)
        y = self.outputs(full.at[idx].set(sub), t, u, z)
        cols = []
        for a in range(sub.shape[0]):
            h = step * max(1.0, abs(float(sub[a])))
            up = self.outputs(full.at[idx].set(sub.at[a].add(h)), t, u, z)
            dn = self.outputs(full.at[idx].set(sub.at[a].add(-h)), t, u, z)
            cols.append((up - dn) / (2.0 * h))
        return y, jnp.stack(cols, axis=-1)

    def output_moments(self, sub, full, t, u, z, positions):
        """Outputs and, per output i, ``Σ_k J_kiᵀ J_ki`` (ny, n, n) and ``Σ_k J_kiᵀ e_ki`` (ny, n).

        With a diagonal weight W these give the Gauss–Newton normal equations
        for any W after one pass: ``M = Σ_i W_ii (JᵀJ)_i``, ``g = Σ_i W_ii (Jᵀe)_i``.
        Host-side numpy arrays.
        """
        y, J = self.jacobian(sub, full, t, u, z, positions)
        y, Ji = np.asarray(y), np.asarray(J).transpose(1, 0, 2)  # (ny, N, n)
        e = (np.asarray(z) - y).T[:, None, :]  # (ny, 1, N)
        return y, Ji.transpose(0, 2, 1) @ Ji, (e @ Ji)[:, 0, :]

    def output_moments_batch(self, sub, full, t, u, z, positions):
        """:meth:`output_moments` of M maneuvers of equal length in one vectorised pass.

        Every argument has a leading maneuver axis (``sub`` (M, n), ``full``
        (M, n_full), ``t`` (M, N), ``u`` (M, N, nu), ``z`` (M, N, ny)); returns
        ``y`` (M, N, ny), ``(JᵀJ)_i`` (M, ny, n, n) and ``(Jᵀe)_i`` (M, ny, n).
        """
        positions = tuple(int(i) for i in positions)
        y, J = self._jac_batch(jnp.asarray(sub, dtype=jnp.float64),
                               jnp.asarray(full, dtype=jnp.float64), t, u, z,
                               positions=positions)
        y, Ji = np.asarray(y), np.asarray(J).transpose(0, 2, 1, 3)  # (M, ny, N, n)
        e = (np.asarray(z) - y).transpose(0, 2, 1)[:, :, None, :]  # (M, ny, 1, N)
        return y, Ji.transpose(0, 1, 3, 2) @ Ji, (e @ Ji)[:, :, 0, :]

    def information(self, sub, full, t, u, z, weight, positions):
        """Outputs, information matrix ``Σ Jᵀ W J`` and gradient ``Σ Jᵀ W (z − y)`` (numpy)."""
        y, J = self.jacobian(sub, full, t, u, z, positions)
        y, J = np.asarray(y), np.asarray(J)
        N, ny, n = J.shape
        WJ = np.einsum("ij,nja->nia", np.asarray(weight), J).reshape(N * ny, n)
        return y, J.reshape(N * ny, n).T @ WJ, WJ.T @ (np.asarray(z) - y).reshape(N * ny)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def get_simulator(model, layout: Layout, *, integrator: str = "rk4", stabilization=None,
                  stabilization_convention: str = "aerosid",
                  delay_convention: str = "interpolate") -> Simulator:
    """The cached :class:`Simulator` for ``model`` with this layout and options."""
    per_model = _CACHE.setdefault(model, {})
    key = (layout, integrator,
           None if stabilization is None else np.asarray(stabilization, dtype=float).tobytes(),
           stabilization_convention, delay_convention)
    sim = per_model.get(key)
    if sim is None:
        sim = Simulator(model, layout, integrator=integrator, stabilization=stabilization,
                        stabilization_convention=stabilization_convention,
                        delay_convention=delay_convention)
        per_model[key] = sim
    return sim


def simulate(model, time, inputs, *, parameters=None, x0=None, integrator: str = "rk4"):
    """Simulate ``model`` on the grid ``time`` for the input history ``inputs``.

    Parameters
    ----------
    model : Model
    time : array_like, shape (N,)
        Sample times [s], strictly increasing.
    inputs : array_like, shape (N, n_inputs)
        Input samples in the model's input order (SI units).
    parameters : mapping, optional
        Parameter values overriding the model's start values.
    x0 : array_like, shape (n_states,), optional
        Initial state (default zeros).
    integrator : {'rk4', 'exact', 'rk2', 'ab3'}

    Returns
    -------
    x : ndarray, shape (N, n_states)
    y : ndarray, shape (N, n_outputs)

    Examples
    --------
    >>> from aerosid.models.library import short_period
    >>> import numpy as np
    >>> t = np.arange(0, 5, 0.05); u = np.where(t < 1, 0.02, 0.0)[:, None]
    >>> x, y = simulate(short_period(), t, u)
    >>> y.shape
    (100, 2)
    """
    t = np.asarray(time, dtype=np.float64)
    u = np.asarray(inputs, dtype=np.float64).reshape(t.size, -1)
    if u.shape[1] != model.n_inputs:
        raise ModelError(
            f"{model.name}: inputs must have shape (N, {model.n_inputs}) for {list(model.inputs)}"
        )
    pp = dict(model.parameters)
    unknown = set(parameters or {}) - set(pp)
    if unknown:
        raise ModelError(f"{model.name}: unknown parameter(s) {sorted(unknown)}")
    pp.update(parameters or {})
    layout = Layout(model.parameter_names, model.states, model.outputs)
    sim = get_simulator(model, layout, integrator=integrator)
    x0 = np.zeros(model.n_states) if x0 is None else np.asarray(x0, dtype=np.float64)
    full = jnp.concatenate([jnp.array([pp[n] for n in layout.parameters]),
                            jnp.asarray(x0), jnp.zeros(model.n_outputs)])
    z = jnp.zeros((t.size, model.n_outputs))
    return np.asarray(sim.states(full, t, u, z)), np.asarray(sim.outputs(full, t, u, z))
