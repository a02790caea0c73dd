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
exactly by forward-mode automatic differentiation (``jax.jacfwd``); central
finite differences are available for comparison.

Long records
------------
The Gauss–Newton moments (:meth:`Simulator.output_moments`) and the
information matrix (:meth:`Simulator.information`) are summed inside the
compiled pass. With a one-step integrator and no estimable delays the record is
integrated in stretches of equal length, at most ``chunk`` steps (:data:`CHUNK` by
default; 2183 samples: 2 of 1092, not 2 of 2000 with the second padded): each stretch
carries the state and its sensitivity ∂x/∂θ on to the next and adds its samples'
moments, so the memory of a pass does not grow with the record
length beyond the outputs themselves (a 1-hour 100 Hz 6-DoF record: about
115 MB instead of 2.3 GB; ``benchmarks/bench_memory.py``). The results equal
those of the whole record at once to rounding. Within a stretch the states come
from the plain integration loop; the Jacobians of every step,
:math:`\\Phi_k = \\partial x_{k+1}/\\partial x_k` and
:math:`\\Gamma_k = \\partial x_{k+1}/\\partial\\theta`, are then formed for all
steps at once (forward mode, vectorised over the stretch) and a second loop
carries only :math:`S_{k+1} = \\Phi_k S_k + \\Gamma_k`: on the CPU each operation
inside a loop costs about 0.1 µs whatever its size, and forward mode through the
integration loop puts every tangent operation of the model there (HFB-320, 601
samples, one thread: 1.3 ms per pass against 1.65 ms). The free output biases move
the outputs alone: their columns are left out of the step Jacobians and of S, and
their outputs' sensitivities are formed without state tangents (airship longitudinal
output error, 2 × 1200 samples, 13 derivatives and 5 biases free: 11.3 -> 9.1 ms).
A pass hands out the record's sensitivities J with the moments where they take at most
:data:`KEPT_SENSITIVITIES` entries (32 MiB; carried across the stretches): the
coloured-residual bounds take them from a pass that runs anyway (the held-value
sensitivities' of a staged estimate: :func:`aerosid.validation.staged.staged_bounds`)
instead of one (and a kernel) of their own.

Caching
-------
One :class:`Simulator` is kept per (model, integrator, delay/stabilisation
structure); its ``jax.jit`` functions compile once per data shape and set of
free entries (the joint moments pass once per data shape for all free sets of at
most ``FREE_BUCKET`` entries, which it takes as data) and are then reused across
iterations, relaxation rounds, maneuvers of equal length and repeated calls.
With a kernel store set (``aerosid run``) the compiled functions are kept between
processes, keyed on the model's structure (:class:`~aerosid.models._jax.StoredJit`),
so that a later run neither traces nor compiles them. A stabilisation gain K is an
argument of the kernels, not part of their structure: the simulators of the stabilised
start phase's gains (1.0 K, 0.2 K) share them through the store. The sub-models of one
model (:mod:`aerosid.models.transform`: measured states in place of integrated ones, some
outputs) share its kernels, where which states are measured and which outputs are given are
data (:class:`_Lift`): the tail-sitter's seven stages compile one moments pass and one
simulation instead of seven and eight (``aerosid run`` of the case, one thread, with the
equal stretches above: empty cache 71.5 -> 14.9 s CPU, cache filled 9.7 -> 7.7 s, the
warm estimate 4.6 s either way). Such a pass carries the sensitivities of the states its
free entries can move alone, at most :data:`STATE_BUCKET`, which states as data
(:meth:`_Lift.moved`): not the measured ones nor those no free entry reaches (the
tail-sitter's servo and motor states, by the aerodynamic coefficients), whose sensitivities
are zero to the last bit (a stage's pass 23-38 ms with its own kernel; with the shared one
52-58 ms carrying all 13 states, 37 ms carrying 4; ``aerosid run`` of the case, one thread:
cache filled 7.4 -> 6.5 s CPU, the warm estimate 5.2 -> 4.0 s, the same bits).
"""

from __future__ import annotations

import copy
import functools
import inspect
import weakref
from dataclasses import dataclass

import numpy as np

from aerosid.data import check_uniform_time
from aerosid.errors import ModelError
from aerosid.models._jax import StoredJit, cpu_options, jax, jnp, structure_digest
from aerosid.models.linear import mat_vec

__all__ = ["Layout", "Simulator", "get_simulator", "rk4_step", "simulate", "simulate_outputs"]


#: default longest stretch of a record [steps] whose sensitivities are held at once
#: (``Simulator.chunked``): about 2000 · n_outputs · n_free · 8 bytes
CHUNK = 2000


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
    return x + _rk4_increment(f, tk, dt, x, uk, uk1, p)


def _rk4_increment(f, tk, dt, x, uk, uk1, p):
    """:func:`rk4_step` less ``x``."""
    um = 0.5 * (uk + uk1)
    s1 = f(tk, x, uk, p)
    s2 = f(tk + 0.5 * dt, x + 0.5 * dt * s1, um, p)
    s3 = f(tk + 0.5 * dt, x + 0.5 * dt * s2, um, p)
    s4 = f(tk + dt, x + dt * s3, uk1, p)
    return dt / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)


def _rk2_midpoint_increment(f, tk, dt, x, fk, uk, uk1, p):
    """SIDPAC's RK2 (midpoint) step from ``x`` with slope ``fk``, less ``x``; input mean at
    the midpoint."""
    return dt * f(tk + 0.5 * dt, x + 0.5 * dt * fk, 0.5 * (uk + uk1), p)


def _rk2_midpoint(f, tk, dt, x, fk, uk, uk1, p):
    return x + _rk2_midpoint_increment(f, tk, dt, x, fk, uk, uk1, p)


def _rk2_increment(f, tk, dt, x, uk, uk1, p):
    return _rk2_midpoint_increment(f, tk, dt, x, f(tk, x, uk, p), uk, uk1, p)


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


#: one-step integrators: name -> increment(f, tk, dt, x, uk, uk1, p), the state at tk + dt
#: less x ("rk2": SIDPAC's midpoint scheme of lsims/nldyn, input mean at the midpoint)
ONE_STEP = {"rk4": _rk4_increment, "rk2": _rk2_increment}
INTEGRATOR_NAMES = ("rk4", "exact", "rk2", "ab3")


def _exact_linear_step(matrices, biases, p, dt):
    """Exact discretisation for inputs linear between samples (first-order hold), step dt:
    ``advance(tk, dtk, x, uk, uk1)`` -> x_{k+1} = Φ x_k + Γ1 u_k + Γ2 (u_{k+1} − u_k)
    (the state bias acting as an input held at 1)."""
    A, B, _, _ = matrices(p)
    bx, _ = biases(p)
    n, m = A.shape[0], B.shape[1] + 1
    Bb = jnp.concatenate([B, bx[:, None]], axis=1)
    big = jnp.zeros((n + 2 * m, n + 2 * m))
    big = big.at[:n, :n].set(A * dt).at[:n, n:n + m].set(Bb * dt)
    big = big.at[n:n + m, n + m:].set(jnp.eye(m))
    E = jax.scipy.linalg.expm(big)
    Phi, G1, G2 = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
    one = jnp.ones(1)

    def advance(tk, dtk, x, uk, uk1):
        ub, ub1 = jnp.concatenate([uk, one]), jnp.concatenate([uk1, one])
        return Phi @ x + G1 @ ub + G2 @ (ub1 - ub)

    return advance


#: XLA's CPU options of the moment passes: the classic loop emitters compile the
#: sensitivity pass in about 2/3 of the time and run it as fast (HFB-320 output error,
#: first estimate 2.85 -> 2.0 s CPU, warm 12-14 ms either way; LLVM's level 1 on top
#: compiles quicker still but runs the pass about 45 % slower). Rounding may differ
#: (the order of some reductions), not what is computed. One LLVM module instead of
#: parts compiled in parallel saves each part's set-up (0.95 -> 0.85 s CPU), the same code.
#: No YNNPACK library fusions (an empty ``xla_cpu_experimental_ynn_fusion_type``): XLA 0.10
#: hands the vectorised step Jacobians and observations (elementwise products and their
#: sums) to YNNPACK, whose float64 graphs run them about 5 times slower than XLA's own loops
#: (airship longitudinal output error, 2 x 1200 samples, 23 free: 16.7 -> 2.9 ms a pass;
#: the sums of 4 terms rounded in another order, 1e-16 relative).
_MOMENTS_CPU = {"xla_cpu_use_fusion_emitters": False, "xla_cpu_parallel_codegen_split_count": 1,
                "xla_cpu_experimental_ynn_fusion_type": ""}

#: XLA's CPU options of the plain simulations (outputs, states): no YNNPACK library fusions,
#: as in the moments passes (airship longitudinal, 1200 samples: 0.35 -> 0.25 ms a call),
#: and the classic loop emitters in one LLVM module, which compile the simulation in about
#: half the time and run it as fast (airship longitudinal: 0.24 -> 0.13 s CPU, 0.17 ms a call
#: either way; the tail-sitter's lifted simulation 2.1 -> 0.96 s, 13 -> 11 ms). The outputs
#: may round differently (3e-16 relative): result.json of the airship, HFB-320, ATTAS and
#: glider cases the same to the last bit, the tail-sitter's within 2e-16
_PLAIN_CPU = {"xla_cpu_experimental_ynn_fusion_type": "", "xla_cpu_use_fusion_emitters": False,
              "xla_cpu_parallel_codegen_split_count": 1}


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
    chunk : int or None
        Longest stretch [steps] of a record whose sensitivities the moments
        (:meth:`output_moments`, :meth:`information`) hold at once; None: the
        whole record in one pass. Results do not depend on it beyond rounding.
    """

    def __init__(self, model, layout: Layout, *, integrator: str = "rk4", stabilization=None,
                 stabilization_convention: str = "aerosid",
                 delay_convention: str = "interpolate", chunk: int | None = CHUNK):
        if chunk is not None and not (isinstance(chunk, int) and chunk >= 1):
            raise ModelError(f"chunk must be a positive integer or None, got {chunk!r}")
        self.chunk = chunk
        if integrator not in INTEGRATOR_NAMES:
            raise ModelError(f"integrator must be one of {list(INTEGRATOR_NAMES)}, "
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
        K = None if stabilization is None else np.asarray(stabilization, dtype=np.float64)
        if K is not None and K.shape != (model.n_states, model.n_outputs):
            raise ModelError(
                f"{model.name}: stabilization gain must have shape "
                f"({model.n_states}, {model.n_outputs}), got {K.shape}"
            )
        self.stabilization = K
        self._kernels: dict = {}  # name -> kernel, for the sub-models served by them
        # a sub-model: the kernels of the model it was made from (None: its own)
        self._lift = _Lift.of(self)
        # compiled (and, with a kernel store set, kept between processes: StoredJit)
        plain = cpu_options(_PLAIN_CPU)
        plain = {"compiler_options": plain} if plain else {}
        self.outputs = self._compiled("outputs", self._outputs, **plain)
        self.states = self._compiled("states", self._states, **plain)
        # the record's sensitivities J alone (jacobian(); sensitivities_batch() for a
        # record whose J is larger than the moments passes keep, KEPT_SENSITIVITIES)
        self._jac = self._compiled("jacobian", self._jacobian, ("positions",))
        # the sensitivity pass with the moments summed inside (long records in stretches),
        # and over maneuvers of equal length at once (leading axis: maneuver): the
        # estimator's normal equations, the Cramér–Rao bounds and, from the J it hands
        # out, the coloured-residual correction
        # (with XLA's classic loop emitters on the CPU: _MOMENTS_CPU)
        options = cpu_options(_MOMENTS_CPU)
        loops = {"compiler_options": options} if options else {}
        self._mom = self._compiled("moments", self._moments, ("positions", "contract"), **loops)
        self._mom_joint = self._compiled("moments_joint", self._moments_joint, ("positions",),
                                         **loops)
        # the same for small free sets, their entries passed as data (padded): one kernel
        # serves them all (a traced scatter runs the pass about 10 % slower than a static one)
        self._mom_small = self._compiled("moments_joint_small", self._moments_joint, **loops)

    def _compiled(self, name: str, fn, static: tuple[str, ...] = (), **jit_options):
        """``fn`` jitted, its traced kernels keyed on this simulator's structure.

        With a stabilisation gain the kernel takes K as its last array argument (passed
        on by the returned callable): simulators of gains of one shape share its kernels
        (the stabilised start phase's gains, :mod:`aerosid.estimation.output_error`).
        A sub-model's simulator calls the kernel of the model it was made from
        (:meth:`_Lift.kernel`).
        """
        if self._lift is not None:
            return self._lift.kernel(name, fn)

        def key(signature, static_values):
            lay = self.layout
            return structure_digest(
                (name, signature, [(k, getattr(v, "__name__", v)) for k, v in static_values],
                 lay, self.model.inputs, self.model.states, self.model.outputs,
                 self.integrator, self.stabilization_convention, self.delayed.__name__,
                 self.chunk, self.stabilization is not None, self._equations()))

        if self.stabilization is None:
            kernel = self._kernels[name] = StoredJit(fn, key, static, **jit_options)
            return kernel
        kernel = StoredJit(functools.partial(self._with_gain, fn.__name__), key, static,
                           **jit_options)
        gain = self.stabilization
        return lambda *arrays, **static_values: kernel(*arrays, gain, **static_values)

    def _equations(self) -> str:
        """A digest of the model's equations as the kernels trace them (their jaxprs, with
        the constants they close over) and of this module's source: traced once per model,
        layout and integrator, for all kernels of its simulators (:data:`_EQUATIONS`)."""
        model, lay = self.model, self.layout
        per_model = _EQUATIONS.setdefault(model, {})
        if (lay, self.integrator) in per_model:
            return per_model[lay, self.integrator]
        full = np.zeros(lay.size)  # numpy: traced abstractly, nothing runs eagerly
        t0, u0 = np.zeros(()), np.zeros(model.n_inputs)

        def one_step(full, t0, u0):  # the model's equations, through their jaxpr
            p, x0, _, _, _ = lay.split(full)
            out = (model.f(t0, x0, u0, p) if model.states else (), model.h(t0, x0, u0, p))
            if self.integrator == "exact":
                out = (*out, model.spec["matrices"](p), model.biases(p))
            return out

        digest = per_model[lay, self.integrator] = structure_digest(
            ("equations",), traced=[(one_step, (full, t0, u0))],
            modules=("aerosid.models.simulate",))
        return digest

    def _with_gain(self, method: str, *arrays, **static):
        """``method`` of a copy of this simulator whose gain K is ``arrays[-1]`` (traced),
        called with the other arrays."""
        traced = copy.copy(self)
        traced.stabilization = arrays[-1]
        return getattr(traced, method)(*arrays[:-1], **static)

    # ---------------------------------------------------------------- pure kernels
    def _setup(self, full, t, u):
        """(parameter dict, x0, output bias, output delays, inputs with their delays)."""
        model, lay = self.model, self.layout
        p, x0, by, di, do = lay.split(full)
        if lay.input_delays:
            idx = jnp.array([model.inputs.index(n) for n in lay.input_delays])
            u = u.at[:, idx].set(self.delayed(t, u[:, idx], di))
        return p, x0, by, do, u

    def _correction(self, p, t, u, z):
        """``correction(k, x)``: the artificial stabilisation's ``K (z_k − y_k)`` at sample k
        of this stretch (None without stabilisation)."""
        h, K = self.model.h, self.stabilization
        if K is None:
            return None
        return lambda k, x: mat_vec(K, z[k] - h(t[k], x, u[k], p))  # not a dot: linear.py

    def _corrector(self, p, t, u, z):
        """``correct(k, x)``: (state carried on, state stored) at sample k of this stretch."""
        correction = self._correction(p, t, u, z)
        predicted = self.stabilization_convention == "fvsysid"

        def correct(k, x):
            if correction is None:
                return x, x
            xc = x + correction(k, x)
            return xc, (x if predicted else xc)

        return correct

    def _start_state(self, p, x0, t, u, z):
        """The state integrated on from sample 0 (FVSysID corrects the first sample too)."""
        if self.stabilization_convention == "fvsysid":
            return self._corrector(p, t, u, z)(0, x0)[0]
        return x0

    def _advance(self, p, t, u, z, dt, *, increment: bool = False):
        """``advance(x, step)``: (state carried on, state stored) at sample k + 1 of this
        stretch from the state ``x`` carried on at sample k, ``step`` = (k, t_k, Δt_k, u_k,
        u_{k+1}) (one-step integrators; the steps of a stretch: :func:`_steps`).

        ``increment`` (the Runge–Kutta schemes; the exact discretisation always gives the
        states): both less ``x``, formed without ``x`` so that their derivatives by ``x`` are
        those of the step less the identity, not rounded against it.
        """
        correction = self._correction(p, t, u, z)
        predicted = self.stabilization_convention == "fvsysid"
        if self.integrator == "exact":
            one = _exact_linear_step(self.model.spec["matrices"], self.model.biases, p, dt)
            correct = self._corrector(p, t, u, z)

            def advance(x, step):
                k, tk, dtk, uk, uk1 = step
                return correct(k + 1, one(tk, dtk, x, uk, uk1))

            return advance
        rk, f = ONE_STEP[self.integrator], self.model.f

        def advance(x, step):
            k, tk, dtk, uk, uk1 = step
            dx = rk(f, tk, dtk, x, uk, uk1, p)
            xn = x + dx
            if correction is None:
                return (dx, dx) if increment else (xn, xn)
            dc = correction(k + 1, xn)
            if increment:
                return dx + dc, (dx if predicted else dx + dc)
            xc = xn + dc
            return xc, (xn if predicted else xc)

        return advance

    @property
    def _stores_carried(self) -> bool:
        """True when the state stored at a sample is the one carried on (no artificial
        stabilisation, or the corrected state is stored)."""
        return self.stabilization is None or self.stabilization_convention != "fvsysid"

    def _later_states(self, p, x_start, t, u, z, dt, *, carried: bool = False):
        """Stored states of samples 1..len(t)-1, integrating from ``x_start`` at ``t[0]``
        (``carried``: the pair (states carried on, states stored)).

        ``dt`` is the record's step (the exact discretisation's, the same in every stretch).
        """
        if self.integrator == "ab3":
            return _ab3_states(self.model.f, t, u, x_start, p, self._corrector(p, t, u, z))
        advance = self._advance(p, t, u, z, dt)

        def step(x, k_inputs):
            xn, xs = advance(x, k_inputs)
            return xn, ((xn, xs) if carried else xs)

        return jax.lax.scan(step, x_start, _steps(t, u))[1]

    def _observe(self, p, by, t, xs, u):
        """Outputs ``h`` plus the output bias at every sample (no output delays)."""
        h = self.model.h
        return jax.vmap(lambda tk, xk, uk: h(tk, xk, uk, p))(t, xs, u) + by

    def _trajectory(self, full, t, u, z):
        model, lay = self.model, self.layout
        p, x0, by, do, u = self._setup(full, t, u)
        if not model.states:
            xs = jnp.zeros((t.shape[0], 0))
        else:
            later = self._later_states(p, self._start_state(p, x0, t, u, z), t, u, z,
                                       t[1] - t[0])
            xs = jnp.concatenate([x0[None, :], later], axis=0)
        y = self._observe(p, by, t, xs, u)
        if lay.output_delays:
            idx = jnp.array([model.outputs.index(n) for n in lay.output_delays])
            y = y.at[:, idx].set(self.delayed(t, y[:, idx], do))
        return xs, y

    def _outputs(self, full, t, u, z):
        return self._trajectory(full, t, u, z)[1]

    def _states(self, full, t, u, z):
        return self._trajectory(full, t, u, z)[0]

    def _jacobian(self, sub, full, t, u, z, positions):
        idx = _positions(positions)

        def y_of(s):
            y = self._outputs(_placed(full, idx, s), t, u, z)
            return y, y

        J, y = jax.jacfwd(y_of, has_aux=True)(sub)  # the outputs come with the tangents
        return y, J

    @property
    def chunked(self) -> bool:
        """True when long records are processed in stretches of ``chunk`` steps.

        Needs ``chunk``, a state, a one-step integrator (not ``'ab3'``) and no estimable time
        delays (a delayed signal reaches across stretches); otherwise the whole
        record's sensitivities are formed at once.
        """
        lay = self.layout
        return self.chunk is not None and bool(self.model.states) \
            and self.integrator != "ab3" and not (lay.input_delays or lay.output_delays)

    def _moments(self, sub, full, t, u, z, weight, positions, contract, moved=None):
        """Outputs, sensitivities and ``contract``-ed sensitivity moments summed over the record.

        ``contract(J, e, weight, keep)`` maps the sensitivities ``J`` (n, ny, n_sub)
        and residuals ``e`` (n, ny) of a stretch of n samples (``keep``: which of
        them belong to the record) to a pytree of moments that add up over
        stretches. With :attr:`chunked` the record is integrated in stretches of
        at most ``chunk`` steps, the state and its sensitivity carried across
        the stretch boundaries, so that memory does not grow with the record
        length beyond the outputs themselves; otherwise in one pass.

        ``moved`` (an int array, padded with n_states; None: all states) are the states whose
        sensitivities the free entries can move, the others' zero to the last bit: only they are
        carried through the stretches (:meth:`_stretch_tangents`).

        Returns ``(y, J, moments)``: ``J`` (N, ny, n_sub) is the record's sensitivities
        where the pass holds them at once anyway (one stretch, or not :attr:`chunked`) or
        where they take at most :data:`KEPT_SENSITIVITIES` entries, else None (not kept
        across stretches).

        Why a size rule: the coloured-residual correction and the held-value sensitivities
        of a staged estimate (:mod:`aerosid.validation`) need the record's J at the estimate,
        and the run holds it then anyway (its ``(N, ny, n_free)`` arrays); a pass that keeps
        it serves them without a pass (and a compiled kernel) of its own, at the cost of
        writing J out in every pass of the estimate (the tail-sitter's 2183 samples, 2
        stretches: 0.14 MB a pass). Only a long record's would make the memory of every
        pass grow with the record length beyond the outputs (the 1-hour 100 Hz 6-DoF record
        of ``benchmarks/bench_memory.py``: 760 MB): above the limit it is not kept, and a
        caller that wants it takes a pass of its own (:meth:`sensitivities_batch`).
        """
        if not self.chunked:
            y, J = self._jacobian(sub, full, t, u, z, positions)
            return y, J, contract(J, z - y, weight, jnp.ones(t.shape[0], dtype=bool))
        idx = _positions(positions)
        # the states' sensitivities are carried for the entries that can reach the states
        # alone (the others' are zero, to the last bit): ``moving`` columns of ``sub``
        moving = self._moving_columns(idx, sub.shape[0])
        sub_m, idx_m = _columns(sub, moving), _columns_of(idx, moving)

        def start(s, _):  # the state observed at sample 0, and the one integrated on from it
            p, x0, _, _, _ = self._setup(_placed(full, idx_m, s), t, u)
            return x0, self._start_state(p, x0, t, u, z)

        (x0, x_start), (S_x0, S0) = _tangents(start, sub_m, jnp.zeros(0),
                                              jnp.zeros((0, sub_m.shape[0])))
        # each stretch observes the first C of its C + 1 samples (all samples through one
        # traced observation); the stretches, of equal length, cover the record and fewer
        # samples more than there are stretches
        n = t.shape[0]
        n_chunks = -(-n // self.chunk)
        C = -(-n // n_chunks)
        pad = n_chunks * C + 1 - n  # samples past the record's end, held input, masked out
        dt_end = t[-1] - t[-2]
        tp = jnp.concatenate([t, t[-1] + dt_end * jnp.arange(1, pad + 1)])
        up = jnp.concatenate([u, jnp.repeat(u[-1:], pad, axis=0)])
        zp = jnp.concatenate([z, jnp.repeat(z[-1:], pad, axis=0)])
        keep = np.arange(n_chunks * C).reshape(n_chunks, C) < n  # the record's samples
        masked = not keep.all()  # padded samples observed (else no mask is traced)

        def window(a):  # (n_chunks, C + 1, ...): stretch k's samples k C .. (k + 1) C
            return jnp.concatenate([a[:-1].reshape(n_chunks, C, *a.shape[1:]),
                                    a[C::C][:, None]], axis=1)

        ny = len(self.model.outputs)
        kept = n_chunks == 1 or n * ny * sub.shape[0] <= KEPT_SENSITIVITIES  # handed out

        def stretch(carry, piece):
            *start_states, acc = carry
            tc, uc, zc, kc = piece
            (yc, ends), Jc = self._stretch_tangents(sub, full, idx, moving, moved,
                                                    *start_states, tc, uc, zc, t[1] - t[0])
            more = contract(Jc, zc[:-1] - yc, weight, kc if masked else keep[0])
            return (*ends, jax.tree.map(jnp.add, acc, more)), (yc, Jc if kept else None)

        acc0 = contract(jnp.zeros((1, ny, sub.shape[0])), jnp.zeros((1, ny)), weight,
                        jnp.zeros(1, dtype=bool))  # zeros shaped as the moments
        (*_, acc), (ys, Js) = jax.lax.scan(
            stretch, (x_start, S0, x0, S_x0, acc0),
            (window(tp), window(up), window(zp), keep))
        J = None if Js is None else Js.reshape(n_chunks * C, *Js.shape[2:])[:n]
        return ys.reshape(n_chunks * C, -1)[:n], J, acc

    def _stretch_tangents(self, sub, full, idx, moving, moved, x, S, x_seen, S_seen, t, u, z,
                          dt):
        """Outputs of samples 0..n-2 of a stretch of n samples with their sensitivities to
        ``sub``, and the states at its end: integrated from the state ``x`` at ``t[0]``
        with its sensitivity ``S`` (n_states, n_moving) to the ``moving`` columns of ``sub``
        (:meth:`_moving_columns`; the states' sensitivities to the others are zero);
        ``x_seen`` (and ``S_seen``) is the state observed at ``t[0]`` (the stored one, which
        FVSysID's stabilisation convention does not carry on). ``moved`` (None: all states)
        are the states whose sensitivities can be other than zero (:meth:`_moments`): the
        step Jacobians are formed along their directions alone and the loop carries their
        rows of S alone. Returns ``(y, (x, S, x_seen, S_seen) at t[-1]), J``.

        The states come from the plain integration; the sensitivities then from the
        linearised steps, :math:`S_{k+1} = \\Phi_k S_k + \\Gamma_k` with the step's
        Jacobians :math:`\\Phi_k = \\partial x_{k+1}/\\partial x_k` and
        :math:`\\Gamma_k = \\partial x_{k+1}/\\partial\\theta` formed at all steps at once
        (forward mode, vectorised over the stretch). Equal to the forward-mode derivative
        of the whole integration to rounding, with a loop that carries only products of
        small matrices instead of every tangent operation of the model. For the
        Runge–Kutta schemes the Jacobians are those of the increment
        :math:`x_{k+1} - x_k` and :math:`S_{k+1} = S_k + (\\Phi_k - I) S_k + \\Gamma_k`,
        so that the small part of :math:`\\Phi_k` is not rounded against the identity
        (as in forward mode through the integration).
        """
        def params(s, positions=idx):
            p, _, by, _, _ = self._setup(_placed(full, positions, s), t, u)
            return p, by

        p, _ = params(sub)
        sub_m, idx_m = _columns(sub, moving), _columns_of(idx, moving)
        if self._stores_carried:
            carried = stored = self._later_states(p, x, t, u, z, dt)
        else:
            carried, stored = self._later_states(p, x, t, u, z, dt, carried=True)
        before = jnp.concatenate([x[None, :], carried[:-1]], axis=0)

        increment = self.integrator != "exact"

        def step_jacobians(xk, step):  # (∂ carried, ∂ stored) after step k by (x_k, sub)
            def advance(xx, s):
                return self._advance(params(s, idx_m)[0], t, u, z, dt,
                                     increment=increment)(xx, step)

            if moved is None:
                return jax.jacfwd(advance, argnums=(0, 1))(xk, sub_m)
            return jax.jacfwd(lambda a, s: advance(xk.at[moved].add(a, mode="drop"), s),
                              argnums=(0, 1))(jnp.zeros(moved.shape[0]), sub_m)

        rows, placed = _moved_rows(moved, x.shape[0])
        (Phi, Gam), (Phi_s, Gam_s) = jax.tree.map(
            rows, jax.vmap(step_jacobians)(before, _steps(t, u)))

        def linearised(A, Sk, B):  # the step's (or its increment's) A S_k + B, broadcast
            out = jnp.sum(A[..., :, :, None] * Sk[..., None, :, :], axis=-2) + B
            return Sk + out if increment else out

        def propagate(Sk, step):  # a broadcast product: a dot per step costs more
            Sn = linearised(step[0], Sk, step[1])
            return Sn, Sn

        S_end, S_carried = jax.lax.scan(propagate, rows(S), (Phi, Gam))
        if self._stores_carried:
            S_stored = S_carried
        else:
            S_before = jnp.concatenate([rows(S)[None], S_carried[:-1]], axis=0)
            S_stored = linearised(Phi_s, S_before, Gam_s)
        S_end, S_stored = placed(S_end), placed(S_stored)

        def observe(s, xs):
            p, by = params(s)
            return self._observe(p, by, t[:-1], xs, u[:-1])

        seen = jnp.concatenate([x_seen[None, :], stored[:-1]], axis=0)
        S_seen_all = jnp.concatenate([S_seen[None], S_stored[:-1]], axis=0)
        if len(moving) == sub.shape[0]:
            y, J = _tangents(observe, sub, seen, S_seen_all)
        else:  # the other columns move the outputs alone: no state tangents come with them
            rest = tuple(a for a in range(sub.shape[0]) if a not in moving)
            sub_r = _columns(sub, rest)
            y, J_m = _tangents(lambda s, xs: observe(_interleaved(s, moving, sub_r), xs), sub_m,
                               seen, S_seen_all)
            J_r = jax.jacfwd(lambda s: observe(_interleaved(sub_m, moving, s), seen))(sub_r)
            J = _interleaved(J_m, moving, J_r)
        return (y, (carried[-1], S_end, stored[-1], S_stored[-1])), J

    def _moving_columns(self, idx, n_sub: int) -> tuple[int, ...]:
        """The columns of ``sub`` (at positions ``idx`` of ``full``) whose entries can move the
        states: all but the output biases, which enter the outputs alone (not the dynamics,
        the initial state or the stabilisation's correction, which compares the measurements
        with ``h``). All columns where the positions are data (an array), or where none
        would move the states."""
        if not isinstance(idx, tuple):
            return tuple(range(n_sub))
        lay = self.layout
        first = len(lay.parameters) + len(lay.states)
        biases = range(first, first + len(lay.outputs))
        moving = tuple(a for a, i in enumerate(idx) if i not in biases)
        return moving or tuple(range(n_sub))

    def _moments_joint(self, theta, index, full, t, u, z, positions, moved=None):
        """Per-output moments of M maneuvers of equal length (leading axis), summed into the
        free-parameter vector: maneuver m's entries at ``positions`` are ``theta[index[m]]``
        (static, or an array where a position of ``full.shape[1]`` and an index of -1 are
        padding: placed nowhere, summed nowhere); ``moved``: as :meth:`_moments`."""
        def one(*a):
            return self._moments(*a, _NO_WEIGHT, positions, _per_output, moved)

        sub = theta[index]
        if index.shape[0] == 1:  # one maneuver: the plain pass is faster than a vmap of one
            y, J, (A, b) = jax.tree.map(lambda v: v[None],
                                        one(sub[0], full[0], t[0], u[0], z[0]))
        else:
            y, J, (A, b) = jax.vmap(one)(sub, full, t, u, z)
        # P[m, s, a] = 1 where entry s of maneuver m is free parameter a
        P = (index[:, :, None] == jnp.arange(theta.shape[0])[None, None, :]).astype(A.dtype)
        return (y, J, jnp.einsum("msa,mist,mtb->iab", P, A, P),
                jnp.einsum("msa,mis->ia", P, b))

    # ---------------------------------------------------------------- public API
    def jacobian(self, sub, full, t, u, z, positions, *, method: str = "exact", step=1e-6):
        """Outputs ``y`` (N, ny) and sensitivities ``dy/dsub`` (N, ny, n_sub).

        ``positions`` are the indices of ``sub`` inside ``full``. ``method='fd'``
        uses central finite differences with relative step ``step`` through the
        compiled simulation instead of forward-mode differentiation (for
        comparison with the peers).
        """
        positions = tuple(int(i) for i in positions)
        sub = jnp.asarray(sub, dtype=jnp.float64)
        full = jnp.asarray(full, dtype=jnp.float64)
        if method == "exact":
            return self._jac(sub, full, t, u, z, positions=positions)
        if method != "fd":
            raise ModelError(f"sensitivity method must be 'exact' or 'fd', got {method!r}")
        inert = [a for a, i in enumerate(positions) if i in self._inert_entries]
        return _central_differences(lambda f: np.asarray(self.outputs(f, t, u, z)),
                                    np.asarray(sub), np.asarray(full), positions, step, inert)

    @property
    def inert_parameters(self) -> frozenset[str]:
        """Model parameters that no output can depend on (see :attr:`_inert_entries`)."""
        return frozenset(self.layout.parameters[i] for i in self._inert_entries)

    @functools.cached_property
    def _inert_entries(self) -> frozenset[int]:
        """Entries of ``full``, parameters, that no output can depend on
        (:func:`aerosid.models.dependence.output_parameters`; none with a stabilisation
        gain, which feeds the outputs back into the states, or the exact discretisation)."""
        from aerosid.models.dependence import output_parameters

        if self.stabilization is not None or self.integrator == "exact":
            return frozenset()
        used = output_parameters(self.model)
        return frozenset(i for i, n in enumerate(self.layout.parameters) if n not in used)

    def output_moments(self, sub, full, t, u, z, positions):
        """Outputs and, per output i, ``Σ_k J_kiᵀ J_ki`` (ny, n, n) and ``Σ_k J_kiᵀ e_ki`` (ny, n).

        With a diagonal weight W these give the Gauss–Newton normal equations
        for any W after one pass: ``M = Σ_i W_ii (JᵀJ)_i``, ``g = Σ_i W_ii (Jᵀe)_i``.
        The moments are summed inside the compiled pass; long records in
        stretches (see :attr:`chunked`), so memory does not grow with the
        record length beyond the outputs. Host-side numpy arrays.
        """
        y, _, (JtJ, Jte) = self._mom(*_device(sub, full, t, u, z), _NO_WEIGHT,
                                  positions=tuple(int(i) for i in positions),
                                  contract=_per_output)
        return np.asarray(y), np.asarray(JtJ), np.asarray(Jte)

    def output_moments_batch(self, theta, index, full, t, u, z, positions):
        """:meth:`output_moments` of M maneuvers of equal length, summed, in one vectorised pass.

        ``theta`` (n,) is the free-parameter vector and ``index`` (M, n_sub) says
        which of its entries maneuver m's ``positions`` take; ``full`` (M, n_full),
        ``t`` (M, N), ``u`` (M, N, nu), ``z`` (M, N, ny) have a leading maneuver
        axis. Returns ``y`` (M, N, ny) and the moments summed over the maneuvers
        into ``theta``'s entries, ``(JᵀJ)_i`` (ny, n, n) and ``(Jᵀe)_i`` (ny, n),
        all formed inside the compiled pass (numpy arrays). Arrays kept on the
        device (:meth:`on_device`) across calls save their transfer.
        """
        y, _, JtJ, Jte = self._moments_batch(theta, index, full, t, u, z, positions)
        return y, JtJ, Jte

    def sensitivities_batch(self, theta, index, full, t, u, z, positions):
        """:meth:`output_moments_batch` with the sensitivities ``J`` (M, N, ny, n_sub) of M
        maneuvers of equal length, ``J[m]`` by maneuver m's entries at ``positions``
        (arguments as :meth:`output_moments_batch`): ``(y, J, (JᵀJ)_i, (Jᵀe)_i)``, numpy
        arrays.

        They come from the moments pass of :meth:`output_moments_batch` itself, the kernel the
        estimate compiled, where it keeps a record's sensitivities (a record of one stretch,
        or whose J takes at most :data:`KEPT_SENSITIVITIES` entries: :meth:`_moments`); a
        longer record's come from a pass of their own, maneuver by maneuver
        (:meth:`jacobian`).
        """
        y, J, JtJ, Jte = self._moments_batch(theta, index, full, t, u, z, positions)
        if J is not None:  # the small sets' kernel has padded entries past the maneuver's
            return y, np.asarray(J)[..., :len(positions)], JtJ, Jte
        theta = np.asarray(theta, dtype=np.float64)
        Js = [np.asarray(self.jacobian(theta[ix], full[m], t[m], u[m], z[m], positions)[1])
              for m, ix in enumerate(np.asarray(index))]
        return y, np.stack(Js), JtJ, Jte

    def _moments_batch(self, theta, index, full, t, u, z, positions):
        """(y, J, (JᵀJ)_i, (Jᵀe)_i) of the joint moments pass: the kernel with static free
        entries for large free sets, the padded one for small sets. ``J`` as the kernel gives
        it (None for a record in several stretches; the small sets' with padded entries), the
        others numpy arrays."""
        theta = np.asarray(theta, dtype=np.float64)
        n = theta.shape[0]
        if len(positions) > FREE_BUCKET:
            y, J, JtJ, Jte = self._mom_joint(*_device(theta, index, full, t, u, z),
                                             positions=tuple(int(i) for i in positions))
            return np.asarray(y), J, np.asarray(JtJ), np.asarray(Jte)
        positions, index = _padded(positions, index, self.layout.size)
        theta = np.concatenate([theta, np.zeros(max(0, FREE_BUCKET - n))])
        y, J, JtJ, Jte = self._mom_small(*_device(theta, index, full, t, u, z, positions))
        return np.asarray(y), J, np.asarray(JtJ)[:, :n, :n], np.asarray(Jte)[:, :n]

    @staticmethod
    def on_device(*arrays):
        """The arrays (float64; integer arrays int32) to keep across calls: on an accelerator
        put on it as JAX arrays; on the CPU numpy arrays, which the calls take as they are."""
        args = _device(*arrays)
        return args if jax.default_backend() == "cpu" else tuple(jax.device_put(args))

    def information(self, sub, full, t, u, z, weight, positions):
        """Outputs, information matrix ``Σ Jᵀ W J`` and gradient ``Σ Jᵀ W (z − y)`` (numpy).

        Summed inside the compiled pass, long records in stretches as
        :meth:`output_moments`.
        """
        y, _, (M, g) = self._mom(*_device(sub, full, t, u, z), np.asarray(weight, np.float64),
                              positions=tuple(int(i) for i in positions), contract=_weighted)
        return np.asarray(y), np.asarray(M), np.asarray(g)


class _Lift:
    """A sub-model's simulator served by the kernels of the model it was made from
    (:func:`aerosid.models.transform.measured_form`): its arguments are placed into those of
    that model with every state measurable, whose one simulator serves all its sub-models.

    The parameter vector ``full`` of the sub-model's layout becomes the measurable model's
    (the states not integrated at zero, the data entries saying which are measured and
    which outputs are given), the inputs gain a column per state (its measured value; zero
    for a state integrated), the free positions move with their entries; the outputs,
    sensitivities and moments are the sub-model's as they are, the states those it keeps.
    A moments pass whose free positions are data carries the sensitivities of the states
    these entries can move alone (:meth:`moved`; the measured states' and those of states no
    free entry reaches, a servo's, are zero), at most :data:`STATE_BUCKET` of them, padded.

    Attributes
    ----------
    inner : Simulator
        The measurable model's simulator.
    """

    def __init__(self, inner: Simulator, full, constants, entry, columns, states, reach):
        # full: the index of each measurable entry in [full..., constants...]; entry: the
        # measurable position of each of the sub-model's (and of its padding, the last);
        # columns: the sub-model's input of each measurable one (its last + 1: zero);
        # states: the measurable state of each of the sub-model's; reach: the sub-model's
        # states (rows) each of its entries can move (columns; the padding's, the last: none)
        self.inner = inner
        self._full, self._constants = full, constants
        self._entry, self._columns, self._states = entry, columns, states
        self._reach = reach

    @classmethod
    def of(cls, sim: Simulator):
        """The lift of ``sim``'s sub-model, or None where it has kernels of its own: not a
        sub-model, or a stabilisation gain, estimable delays, the exact discretisation or
        a layout other than its parameters, states and outputs."""
        from aerosid.models.transform import measured_form

        lay, model = sim.layout, sim.model
        if sim.stabilization is not None or lay.input_delays or lay.output_delays \
                or sim.integrator == "exact" or (lay.parameters, lay.states, lay.outputs) \
                != (model.parameter_names, model.states, model.outputs):
            return None
        form = measured_form(model)
        if form is None:
            return None
        wide = form.model
        layout = Layout(wide.parameter_names, wide.states, wide.outputs)
        own = {name: i for i, name in enumerate(lay.names)}
        kept = set(model.states)
        source = [*(own.get(n, form.values.get(n)) for n in wide.parameter_names),
                  *(own[f"x0_{s}"] if s in kept else 0.0 for s in wide.states),
                  *(own[f"bias_{o}"] for o in lay.outputs)]
        constants = [c for c in source if isinstance(c, float)]
        at = iter(range(lay.size, lay.size + len(constants)))
        full = np.asarray([c if isinstance(c, int) else next(at) for c in source], np.int32)
        entry = np.full(lay.size + 1, layout.size, np.int32)  # the last: padding, placed nowhere
        for e, c in enumerate(source):
            if isinstance(c, int):
                entry[c] = e
        columns = [model.n_inputs if i is None else i for i in form.inputs]
        inner = get_simulator(wide, layout, integrator=sim.integrator, chunk=sim.chunk)
        return cls(inner, full, np.asarray(constants), entry, np.asarray(columns, np.int32),
                   np.asarray(form.states, np.int32), _state_reach(model, lay))

    def full(self, full):
        """The measurable model's ``full`` (..., n) from the sub-model's."""
        return _gathered(full, self._constants, self._full)

    def inputs(self, u):
        """The measurable model's inputs (..., N, m) from the sub-model's."""
        return _gathered(u, np.zeros(1), self._columns)

    def positions(self, positions):
        """The measurable model's free positions: a tuple as a tuple, an array as an array."""
        if isinstance(positions, tuple):
            return tuple(int(self._entry[i]) for i in positions)
        return _xp(positions).take(self._entry, positions)

    def moved(self, positions):
        """The measurable model's states whose sensitivities the free entries at
        ``positions`` (the sub-model's, an array) can move, padded to :data:`STATE_BUCKET`
        with ``n_states`` (int32); None (all states) where they are more."""
        moved = self._states[self._reach[:, np.asarray(positions)].any(axis=1)]
        if moved.shape[0] > STATE_BUCKET:
            return None
        pad = STATE_BUCKET - moved.shape[0]
        return np.concatenate([moved, np.full(pad, self.inner.model.n_states, np.int32)])

    def kernel(self, name: str, fn):
        """The measurable model's kernel ``name`` called with the sub-model's arguments:
        those named ``full``, ``u`` and ``positions`` in ``fn``'s signature placed, the
        states (kernel ``"states"``) cut to those the sub-model keeps; a kernel taking
        ``moved`` after free positions passed as data is given :meth:`moved`."""
        kernel = self.inner._kernels[name]
        names = tuple(inspect.signature(fn).parameters)
        place = {"full": self.full, "u": self.inputs, "positions": self.positions}
        given = names.index("moved") if "moved" in names else None

        def call(*args, **static):
            if given is not None and len(args) == given:  # positions among the arrays
                moved = self.moved(args[names.index("positions")])
                args = args if moved is None else (*args, moved)
            args = [place[n](a) if n in place else a for n, a in zip(names, args, strict=False)]
            static = {n: place[n](a) if n in place else a for n, a in static.items()}
            out = kernel(*args, **static)
            return _xp(out).take(out, self._states, axis=-1) if name == "states" else out

        return call


def _state_reach(model, layout: Layout):
    """The states of ``model`` (rows, bool) each entry of ``layout`` can move in a simulation
    (columns, and a last for the padding of free positions: none): those its parameters
    reach (:func:`aerosid.models.dependence.state_parameters`), every state for an initial
    state, none for an output bias."""
    from aerosid.models.dependence import state_parameters

    n_p, n_x = len(layout.parameters), len(layout.states)
    reach = np.zeros((model.n_states, layout.size + 1), dtype=bool)
    reach[:, :n_p] = state_parameters(model)
    reach[:, n_p:n_p + n_x] = True
    return reach


def _xp(a):
    """The array module of ``a``: jax.numpy for a JAX array, else numpy."""
    return jnp if isinstance(a, jax.Array) else np


def _gathered(a, constants, index):
    """``[a..., constants...][..., index]`` along the last axis (numpy, or JAX for a JAX
    array), an exact copy of the entries."""
    xp = _xp(a)
    a = xp.asarray(a, dtype=np.float64)
    extended = xp.concatenate([a, xp.broadcast_to(xp.asarray(constants, dtype=np.float64),
                                                  (*a.shape[:-1], len(constants)))], axis=-1)
    return xp.take(extended, index, axis=-1)


def _central_differences(outputs, sub, full, positions, step, inert=()):
    """``outputs(full)`` with ``sub`` at ``positions`` and its central differences by ``sub``,
    relative step ``step`` (at least ``step`` absolute): host-side numpy, one compiled
    simulation per evaluation and no other kernel. Entries ``inert`` (indices of ``sub``)
    reach no output: their outputs are those at ``sub`` to the last bit, so their
    differences are formed from those without simulating."""
    def at(s):
        f = full.copy()
        f[list(positions)] = s
        return outputs(f)

    y = at(sub)
    cols = []
    for a in range(sub.shape[0]):
        h = step * max(1.0, abs(float(sub[a])))
        if a in inert:
            cols.append((y - y) * (1.0 / (2.0 * h)))
            continue
        up, dn = sub.copy(), sub.copy()
        up[a] += h
        dn[a] += -h
        cols.append((at(up) - at(dn)) * (1.0 / (2.0 * h)))  # as XLA divides by a scalar
    return y, np.stack(cols, axis=-1)


def _steps(t, u):
    """Per-step arrays of a stretch, (k, t_k, Δt_k, u_k, u_{k+1}) for k = 0..len(t)-2."""
    return jnp.arange(t.shape[0] - 1), t[:-1], jnp.diff(t), u[:-1], u[1:]


def _moved_rows(moved, n_states: int):
    """``(rows, placed)``: ``rows(a)`` the rows (axis -2) of ``a`` (..., n_states, n) of the
    states ``moved`` (padding n_states: zero rows), ``placed(b)`` the (..., n_states, n) array
    with ``b``'s rows at those states and zero elsewhere; both the identity where ``moved`` is
    None (all states)."""
    if moved is None:
        return (lambda a: a), (lambda b: b)

    def rows(a):
        return jnp.take(a, moved, axis=-2, mode="fill", fill_value=0.0)

    def placed(b):
        zero = jnp.zeros((*b.shape[:-2], n_states, b.shape[-1]), b.dtype)
        return zero.at[..., moved, :].set(b, mode="drop")

    return rows, placed


def _tangents(fn, sub, primal, carried):
    """``fn(sub, primal)`` and its sensitivities to ``sub`` (last axis), where ``primal``
    depends on ``sub`` by ``carried`` (``primal``'s shape plus the last axis, n_sub)."""
    def along(ds, dx):
        return jax.jvp(fn, (sub, primal), (ds, dx))

    return jax.vmap(along, in_axes=(0, -1), out_axes=(None, -1))(jnp.eye(sub.shape[0]),
                                                                   carried)


_NO_WEIGHT = np.zeros(0)

#: the largest sensitivities of a record, N · n_outputs · n_sub entries (32 MiB of float64),
#: that the moments pass keeps across its stretches and hands out (:meth:`Simulator._moments`)
KEPT_SENSITIVITIES = 2**22

#: free sets of at most this many entries go through the joint moments pass whose free
#: entries are data, padded to this many (a maneuver's at most to the layout's size): the
#: small sets of a case's stages and validation steps (ATTAS cross-validation: 8 and 4)
#: share one compiled kernel
FREE_BUCKET = 8

#: the states whose sensitivities a sub-model's moments pass carries (:meth:`_Lift.moved`),
#: padded to this many: the tail-sitter's stages integrate at most 4 of the airframe's
#: states (its servo and motor states do not move with the aerodynamic coefficients),
#: so that one kernel serves them all
STATE_BUCKET = 4


def _positions(positions):
    """Free entries as :func:`_placed` takes them: a tuple of ints (static), else an array."""
    if isinstance(positions, jax.Array):
        return positions.astype(jnp.int32)
    return tuple(int(i) for i in positions)


def _placed(full, positions, s):
    """``full`` with ``s`` at ``positions``; a position ``len(full)`` places nothing.

    Static positions (a tuple) are placed by slices joined end to end, where a scatter
    would become loops on the CPU (and its tangent more of them); positions passed as
    data (an array) by a scatter.
    """
    if not isinstance(positions, tuple):
        return jnp.concatenate([full, jnp.zeros(1, full.dtype)]).at[positions].set(s)[:-1]
    source = {p: k for k, p in enumerate(positions)}
    pieces, i, n = [], 0, full.shape[0]
    while i < n:  # runs of consecutive entries from s, or from full
        j = i + 1
        if i in source:
            while j < n and source.get(j) == source[i] + j - i:
                j += 1
            pieces.append(s[source[i]:source[i] + j - i])
        else:
            while j < n and j not in source:
                j += 1
            pieces.append(full[i:j])
        i = j
    return jnp.concatenate(pieces)


def _runs(columns):
    """Runs of consecutive entries of the increasing ``columns``: [(first, past last), ...]."""
    runs = []
    for c in columns:
        if runs and runs[-1][1] == c:
            runs[-1][1] = c + 1
        else:
            runs.append([c, c + 1])
    return runs


def _columns(a, columns):
    """``a[..., columns]`` (static, increasing) by slices joined end to end: ``a`` itself
    where they are all of its columns."""
    if len(columns) == a.shape[-1]:
        return a
    return jnp.concatenate([a[..., i:j] for i, j in _runs(columns)], axis=-1)


def _columns_of(positions, columns):
    """The ``columns`` (increasing) of static ``positions`` (a tuple); array positions as
    they are (they come with all columns: :meth:`Simulator._moving_columns`)."""
    if not isinstance(positions, tuple):
        return positions
    return tuple(positions[a] for a in columns)


def _interleaved(a, columns, b):
    """The (..., n_a + n_b) array with ``a``'s columns at ``columns`` (increasing) and ``b``'s
    at the others, in order (slices joined end to end)."""
    n = a.shape[-1] + b.shape[-1]
    pieces, at_a, at_b, done = [], 0, 0, 0
    for i, j in _runs(columns):
        if i > done:
            pieces.append(b[..., at_b:at_b + i - done])
            at_b += i - done
        pieces.append(a[..., at_a:at_a + j - i])
        at_a, done = at_a + j - i, j
    if done < n:
        pieces.append(b[..., at_b:])
    return jnp.concatenate(pieces, axis=-1)


def _padded(positions, index, size):
    """``positions`` (n_sub,) and ``index`` (M, n_sub) padded to ``FREE_BUCKET`` columns
    (at most ``size``): the padding places nowhere (position ``size``), sums nowhere (-1)."""
    positions = np.asarray(positions, dtype=np.int32)
    index = np.asarray(index, dtype=np.int32)
    pad = max(0, min(FREE_BUCKET, size) - positions.shape[0])
    return (np.concatenate([positions, np.full(pad, size, np.int32)]),
            np.concatenate([index, np.full((index.shape[0], pad), -1, np.int32)], axis=1))


def _device(*arrays):
    """The arguments of a compiled call: JAX arrays as they are, the others as numpy float64
    or (integer arrays) int32 arrays, which the call transfers itself (a few µs, where
    ``jnp.asarray`` spends about 100 µs per array in Python)."""
    return tuple(a if isinstance(a, jax.Array) else np.asarray(
        a, dtype=np.int32 if np.issubdtype(np.asarray(a).dtype, np.integer) else np.float64)
        for a in arrays)


def _masked(J, e, keep):
    """``J`` and ``e`` zero at the samples not kept (``keep``: static numpy all True: as
    they are)."""
    if isinstance(keep, np.ndarray) and keep.all():
        return J, e
    return jnp.where(keep[:, None, None], J, 0.0), jnp.where(keep[:, None], e, 0.0)


def _per_output(J, e, weight, keep):
    """Per-output moments ``(JᵀJ)_i`` (ny, n, n) and ``(Jᵀe)_i`` (ny, n) of the kept samples."""
    J, e = _masked(J, e, keep)
    return jnp.einsum("kia,kib->iab", J, J), jnp.einsum("kia,ki->ia", J, e)


def _weighted(J, e, weight, keep):
    """``Σ Jᵀ W J`` (n, n) and ``Σ Jᵀ W e`` (n,) of the kept samples."""
    J, e = _masked(J, e, keep)
    WJ = jnp.einsum("ij,kja->kia", weight, J)
    return jnp.einsum("kia,kib->ab", J, WJ), jnp.einsum("kia,ki->a", WJ, e)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: model -> {(layout, integrator): :meth:`Simulator._equations`}
_EQUATIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def get_simulator(model, layout: Layout, *, integrator: str = "rk4", stabilization=None,
                  stabilization_convention: str = "aerosid",
                  delay_convention: str = "interpolate", chunk: int | None = CHUNK) -> Simulator:
    """The cached :class:`Simulator` for ``model`` with this layout and options."""
    per_model = _CACHE.setdefault(model, {})
    key = (layout, integrator,
           None if stabilization is None else np.asarray(stabilization, dtype=float).tobytes(),
           stabilization_convention, delay_convention, chunk)
    sim = per_model.get(key)
    if sim is None:
        sim = Simulator(model, layout, integrator=integrator, stabilization=stabilization,
                        stabilization_convention=stabilization_convention,
                        delay_convention=delay_convention, chunk=chunk)
        per_model[key] = sim
    return sim


def simulate(model, time, inputs, *, parameters=None, x0=None, integrator: str = "rk4"):
    """Simulate ``model`` on the grid ``time`` for the input history ``inputs``.

    Parameters
    ----------
    model : Model
    time : array_like, shape (N,)
        Sample times [s], strictly increasing with a uniform step (no gap, jitter at
        most 0.1 %: :func:`aerosid.data.check_uniform_time`).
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
    sim, args = _simulation(model, time, inputs, parameters, x0, integrator)
    return np.asarray(sim.states(*args)), np.asarray(sim.outputs(*args))


def simulate_outputs(model, time, inputs, *, parameters=None, x0=None,
                     integrator: str = "rk4") -> np.ndarray:
    """The outputs ``y`` (N, n_outputs) of :func:`simulate` alone (its states are not formed:
    no kernel beyond the outputs one, which the estimators' finite differences share)."""
    sim, args = _simulation(model, time, inputs, parameters, x0, integrator)
    return np.asarray(sim.outputs(*args))


def _simulation(model, time, inputs, parameters, x0, integrator):
    """(simulator, (full, t, u, z)) of a :func:`simulate` call, its arguments checked."""
    t = np.asarray(time, dtype=np.float64)
    check_uniform_time(t, f"{model.name}: simulate")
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
    return sim, (full, t, u, z)
