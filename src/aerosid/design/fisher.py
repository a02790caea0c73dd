"""Predicted Cramér–Rao bounds of a candidate input and Fisher-information input design.

For an output-error model with measurement noise covariance :math:`R`, the
Fisher information of the parameters :math:`\\theta` for an input history
:math:`u` is

.. math:: M(u) = \\sum_{k=1}^{N} \\Big(\\frac{\\partial y_k}{\\partial\\theta}\\Big)^{T}
          R^{-1} \\frac{\\partial y_k}{\\partial\\theta},

with the output sensitivities computed exactly (forward-mode JAX through the
integration, :mod:`aerosid.models.simulate`) at nominal parameter values; the
Cramér–Rao bounds :math:`\\sigma_i = \\sqrt{(M^{-1})_{ii}}` are what an output-error
estimate from that maneuver would report. Before flying, candidate inputs are
compared by these predicted bounds, and an input can be optimised for

* **D-optimality** — maximise :math:`\\log\\det M` (the volume of the confidence
  ellipsoid shrinks), or
* **A-optimality** — minimise :math:`\\operatorname{tr} M^{-1}` (the sum of the
  variances),

over a signal family's free variables (step times, multisine amplitudes, ...),
where the family keeps the input within its amplitude limit by construction.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015,
sect. 2.5 (optimal inputs) and 4.17 (Cramér–Rao bounds).
Morelli, E. A., Klein, V., "Optimal input design for aircraft parameter estimation
using dynamic programming principles", AIAA 90-2801, 1990.
Mehra, R. K., "Optimal input signals for parameter estimation in dynamic systems",
IEEE Trans. Autom. Control 19 (1974) 753-768.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from aerosid.design.signals import InputSignal, Multisine, Multistep, SignalError, schroeder_phases
from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.simulate import Layout, get_simulator

__all__ = [
    "MultisineFamily",
    "CRITERIA",
    "FisherPrediction",
    "InputDesign",
    "MultistepFamily",
    "optimise_input",
    "predicted_information",
]


# ---------------------------------------------------------------------------- criteria
def _d_criterion(M: np.ndarray) -> float:
    """Negative log-determinant (to be minimised)."""
    sign, logdet = np.linalg.slogdet(M)
    return -logdet if sign > 0 else math.inf


def _a_criterion(M: np.ndarray) -> float:
    """Trace of the covariance (to be minimised)."""
    try:
        c = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        return math.inf
    tr = float(np.trace(c))
    return tr if tr > 0 else math.inf


CRITERIA: dict[str, Callable[[np.ndarray], float]] = {"D": _d_criterion, "A": _a_criterion}
"""Design criteria, each a function of the information matrix to be minimised."""


# ---------------------------------------------------------------------------- prediction
@dataclass(frozen=True, eq=False)
class FisherPrediction:
    """Predicted information and Cramér–Rao bounds for one input.

    Attributes
    ----------
    names : tuple of str
        Parameters in the order of the matrices.
    values : ndarray
        Nominal values at which the sensitivities were evaluated.
    information : ndarray, shape (n_p, n_p)
        Fisher information :math:`M`.
    covariance : ndarray, shape (n_p, n_p)
        :math:`M^{-1}` (NaN when singular).
    std : ndarray, shape (n_p,)
        Predicted Cramér–Rao bounds.
    log_det : float
        :math:`\\log\\det M` (D-criterion, larger is better).
    trace_cov : float
        :math:`\\operatorname{tr} M^{-1}` (A-criterion, smaller is better).
    """

    names: tuple[str, ...]
    values: np.ndarray
    information: np.ndarray
    covariance: np.ndarray
    std: np.ndarray
    log_det: float
    trace_cov: float

    @property
    def correlation(self) -> np.ndarray:
        s = self.std
        return self.covariance / np.outer(s, s)

    def std_of(self, name: str) -> float:
        if name not in self.names:
            raise ModelError(f"no parameter {name!r}; parameters: {list(self.names)}")
        return float(self.std[self.names.index(name)])

    def summary(self) -> str:
        lines = [f"predicted Cramér–Rao bounds: log det M = {self.log_det:.6g}, "
                 f"tr M^-1 = {self.trace_cov:.4g}",
                 f"{'parameter':<14} {'value':>13} {'std':>12} {'std %':>8}"]
        for n, v, s in zip(self.names, self.values, self.std, strict=True):
            pct = 100 * s / abs(v) if v != 0 else math.inf
            lines.append(f"{n:<14} {v:13.6g} {s:12.4g} {pct:8.2f}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"names": list(self.names), "values": self.values.tolist(),
                "std": self.std.tolist(), "log_det": self.log_det, "trace_cov": self.trace_cov,
                "information": self.information.tolist()}


class _Predictor:
    """Compiled information-matrix evaluator for one model, grid and free set (reused)."""

    def __init__(self, model, time, *, noise_covariance, parameters, free, x0, integrator):
        t = np.asarray(time, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise SignalError("time must be a finite, strictly increasing 1-D grid [s]")
        pp = dict(model.parameters)
        unknown = set(parameters or {}) - set(pp)
        if unknown:
            raise ModelError(f"{model.name}: unknown parameter(s) {sorted(unknown)}")
        pp.update({k: float(v) for k, v in (parameters or {}).items()})
        free = tuple(model.parameter_names) if free is None else tuple(free)
        bad = [n for n in free if n not in pp]
        if bad or not free:
            raise ModelError(f"{model.name}: free must name parameters among "
                             f"{list(pp)}, got {list(free)}")
        R = np.asarray(noise_covariance, dtype=np.float64)
        if R.ndim == 1:
            R = np.diag(R)
        ny = model.n_outputs
        if R.shape != (ny, ny) or not np.all(np.isfinite(R)):
            raise ModelError(f"{model.name}: noise_covariance must be ({ny},) or ({ny}, {ny}) "
                             f"for outputs {list(model.outputs)}, got shape {R.shape}")
        try:
            np.linalg.cholesky(R)
        except np.linalg.LinAlgError:
            raise ModelError("noise_covariance must be symmetric positive definite") from None
        x0 = np.zeros(model.n_states) if x0 is None else np.asarray(x0, dtype=np.float64)
        if x0.shape != (model.n_states,):
            raise ModelError(f"{model.name}: x0 needs {model.n_states} values")
        layout = Layout(model.parameter_names, model.states, model.outputs)
        self.sim = get_simulator(model, layout, integrator=integrator)
        self.full = jnp.concatenate([jnp.array([pp[n] for n in layout.parameters]),
                                     jnp.asarray(x0), jnp.zeros(ny)])
        self.positions = tuple(layout.parameters.index(n) for n in free)
        self.sub = jnp.array([pp[n] for n in free])
        self.weight = jnp.asarray(np.linalg.inv(R))
        self.t = jnp.asarray(t)
        self.z = jnp.zeros((t.size, ny))
        self.model, self.free = model, free
        self.values = np.array([pp[n] for n in free])

    def inputs(self, u) -> jnp.ndarray:
        u = np.asarray(u, dtype=np.float64).reshape(self.t.shape[0], -1)
        if u.shape[1] != self.model.n_inputs or not np.all(np.isfinite(u)):
            raise ModelError(f"{self.model.name}: inputs must be finite with shape "
                             f"(N={self.t.shape[0]}, {self.model.n_inputs})")
        return jnp.asarray(u)

    def information(self, u) -> np.ndarray:
        _, M, _ = self.sim.information(self.sub, self.full, self.t, self.inputs(u), self.z,
                                       self.weight, self.positions)
        return np.asarray(M)

    def predict(self, u) -> FisherPrediction:
        M = self.information(u)
        try:
            C = np.linalg.inv(M)
            std = np.sqrt(np.diag(C))
        except np.linalg.LinAlgError:
            C = np.full_like(M, np.nan)
            std = np.full(M.shape[0], np.nan)
        sign, logdet = np.linalg.slogdet(M)
        return FisherPrediction(self.free, self.values, M, C, std,
                                float(logdet) if sign > 0 else -math.inf,
                                float(np.trace(C)))


def predicted_information(
    model,
    time,
    inputs,
    *,
    noise_covariance,
    parameters: Mapping[str, float] | None = None,
    free: Sequence[str] | None = None,
    x0=None,
    integrator: str = "rk4",
) -> FisherPrediction:
    """Fisher information and predicted Cramér–Rao bounds of ``model`` for an input history.

    Parameters
    ----------
    model : aerosid.Model
    time : array_like, shape (N,)
        Sample times [s].
    inputs : array_like, shape (N, n_inputs)
        Candidate input history in model input order (SI units), trim values included.
    noise_covariance : array_like, shape (n_y,) or (n_y, n_y)
        Output noise (residual) covariance :math:`R` (a vector is its diagonal).
    parameters : mapping, optional
        Nominal parameter values (a-priori model) overriding the model's.
    free : sequence of str, optional
        Parameters whose bounds are predicted (default: all model parameters).
    x0 : array_like, optional
        Initial state (default zeros).
    integrator : {'rk4', 'exact'}

    Returns
    -------
    FisherPrediction
    """
    pred = _Predictor(model, time, noise_covariance=noise_covariance, parameters=parameters,
                      free=free, x0=x0, integrator=integrator)
    return pred.predict(inputs)


# ---------------------------------------------------------------------------- families
def _check_positive(obj, names) -> None:
    for n in names:
        if not (math.isfinite(getattr(obj, n)) and getattr(obj, n) > 0):
            raise SignalError(f"{n} must be positive, got {getattr(obj, n)!r}")


@dataclass(frozen=True, kw_only=True)
class MultistepFamily:
    """Bang-bang multisteps with free switching times inside an amplitude limit.

    Free variables are the :math:`n` relative step widths :math:`w_j > 0`; the
    steps alternate between :math:`\\pm` ``amplitude`` and fill ``length`` seconds
    from ``t_start`` (widths normalised to sum to the length). A 3-2-1-1 is the
    point ``w = (3, 2, 1, 1)`` of the four-step family.

    Parameters
    ----------
    n_steps : int
        Number of steps.
    length : float
        Total duration of the multistep [s].
    amplitude : float
        Amplitude limit (e.g. [rad]); every member satisfies ``|u - bias| <= amplitude``.
    t_start : float
        Start [s].
    first_sign : float
        +1 or −1: sign of the first step.
    min_width : float
        Smallest relative width (bounds of the optimiser).
    """

    n_steps: int
    length: float
    amplitude: float
    t_start: float = 0.0
    first_sign: float = 1.0
    min_width: float = 0.05

    def __post_init__(self):
        if int(self.n_steps) < 1:
            raise SignalError(f"n_steps must be at least 1, got {self.n_steps!r}")
        _check_positive(self, ("length", "amplitude"))
        if self.first_sign not in (1.0, -1.0, 1, -1):
            raise SignalError(f"first_sign must be +1 or -1, got {self.first_sign!r}")

    @property
    def bounds(self) -> list[tuple[float, float]]:
        return [(self.min_width, 1.0)] * int(self.n_steps)

    def variables_of(self, widths) -> np.ndarray:
        """Free variables for relative ``widths`` (e.g. ``(3, 2, 1, 1)``), scaled into bounds."""
        w = np.asarray(widths, dtype=np.float64)
        if w.shape != (int(self.n_steps),) or np.any(~np.isfinite(w)) or np.any(w <= 0):
            raise SignalError(f"widths must be {self.n_steps} positive numbers")
        return np.maximum(w / w.max(), self.min_width)

    def signal(self, variables, *, bias: float = 0.0) -> Multistep:
        w = np.asarray(variables, dtype=np.float64)
        if w.shape != (int(self.n_steps),) or np.any(~np.isfinite(w)) or np.any(w <= 0):
            raise SignalError(f"variables must be {self.n_steps} positive widths")
        w = w / w.sum()
        levels = self.first_sign * (-1.0) ** np.arange(w.size)
        return Multistep(widths=tuple(w), levels=tuple(levels), step_time=self.length,
                         amplitude=float(self.amplitude), bias=bias, t_start=self.t_start)


@dataclass(frozen=True, kw_only=True)
class MultisineFamily:
    """Multisines on fixed harmonics with free relative amplitudes, scaled to an amplitude limit.

    Free variables are the relative amplitudes :math:`a_k \\ge` ``min_amplitude`` of the
    components :math:`k \\omega_0`, :math:`\\omega_0 = 2\\pi/T` (``harmonics``); the
    phases are Schroeder's for the resulting power spectrum (low peak factor), and
    every member is scaled so that its largest excursion equals ``amplitude``.
    Optimising the amplitudes distributes the input power over frequency
    (Morelli's multisine design with the amplitude limit as the constraint).

    Parameters
    ----------
    harmonics : sequence of int
        Harmonic numbers :math:`k` of the components.
    length : float
        Period :math:`T` [s] (the signal lasts one period).
    amplitude : float
        Amplitude limit (e.g. [rad]).
    t_start : float
        Start [s].
    min_amplitude : float
        Lower bound of each relative amplitude (upper bound 1).
    """

    harmonics: tuple[int, ...]
    length: float
    amplitude: float
    t_start: float = 0.0
    min_amplitude: float = 0.02

    def __post_init__(self):
        k = tuple(int(h) for h in self.harmonics)
        if not k or min(k) < 1 or len(set(k)) != len(k):
            raise SignalError(
                f"harmonics must be distinct positive integers, got {self.harmonics!r}")
        object.__setattr__(self, "harmonics", k)
        _check_positive(self, ("length", "amplitude"))

    @property
    def bounds(self) -> list[tuple[float, float]]:
        return [(self.min_amplitude, 1.0)] * len(self.harmonics)

    def signal(self, variables, *, bias: float = 0.0) -> Multisine:
        a = np.asarray(variables, dtype=np.float64)
        if a.shape != (len(self.harmonics),) or np.any(~np.isfinite(a)) or np.any(a <= 0):
            raise SignalError(f"variables must be {len(self.harmonics)} positive amplitudes")
        omega0 = 2.0 * math.pi / self.length
        power = a**2 / np.sum(a**2)
        ms = Multisine(omegas=tuple(omega0 * np.asarray(self.harmonics, dtype=float)),
                       component_amplitudes=tuple(a), phases=tuple(schroeder_phases(power)),
                       length=self.length, bias=bias, t_start=self.t_start)
        return ms.with_peak(self.amplitude)


@dataclass(frozen=True, eq=False)
class InputDesign:
    """Result of :func:`optimise_input`.

    Attributes
    ----------
    signal : InputSignal
        The optimised input (perturbation about ``base`` on its input channel).
    variables : ndarray
        Optimal free variables of the family.
    inputs : ndarray, shape (N, n_inputs)
        Full input history (base plus the designed signal on ``input``).
    prediction : FisherPrediction
        Predicted bounds for the optimised input.
    start : FisherPrediction
        Predicted bounds for the start point of the family.
    criterion : str
        ``'D'`` or ``'A'``.
    success : bool
    message : str
    n_evaluations : int
    """

    signal: InputSignal
    variables: np.ndarray
    inputs: np.ndarray
    prediction: FisherPrediction
    start: FisherPrediction
    criterion: str
    success: bool
    message: str
    n_evaluations: int

    def summary(self) -> str:
        return (f"{self.criterion}-optimal input ({'converged' if self.success else 'stopped'}: "
                f"{self.message}, {self.n_evaluations} evaluations)\n"
                f"  log det M: start {self.start.log_det:.6g} -> {self.prediction.log_det:.6g}\n"
                f"  tr M^-1  : start {self.start.trace_cov:.4g} -> "
                f"{self.prediction.trace_cov:.4g}\n  signal: {self.signal!r}")

    def to_dict(self) -> dict:
        return {"criterion": self.criterion, "variables": self.variables.tolist(),
                "success": self.success, "message": self.message,
                "n_evaluations": self.n_evaluations, "prediction": self.prediction.to_dict(),
                "start": self.start.to_dict()}


def optimise_input(
    model,
    time,
    family,
    start,
    *,
    input: str,
    base_inputs,
    noise_covariance,
    criterion: str = "D",
    parameters: Mapping[str, float] | None = None,
    free: Sequence[str] | None = None,
    x0=None,
    integrator: str = "rk4",
    max_evaluations: int = 400,
) -> InputDesign:
    """Optimise a signal family's free variables for D- or A-optimality.

    The designed signal is added, as a perturbation with bias zero, to column
    ``input`` of ``base_inputs`` (which holds the trim values and any other
    inputs); the family enforces the amplitude limit. The optimiser is
    derivative-free (Powell, within the family's bounds); each evaluation is one
    compiled simulation with exact sensitivities.

    Parameters
    ----------
    model : aerosid.Model
    time : array_like, shape (N,)
    family : object
        Has ``signal(variables) -> InputSignal`` and ``bounds`` (list of pairs),
        e.g. :class:`MultistepFamily`.
    start : array_like
        Start values of the free variables.
    input : str
        The model input the signal drives.
    base_inputs : array_like, shape (N, n_inputs)
        Input history without the designed perturbation.
    noise_covariance, parameters, free, x0, integrator
        As in :func:`predicted_information`.
    criterion : {'D', 'A'}
    max_evaluations : int

    Returns
    -------
    InputDesign
    """
    if criterion not in CRITERIA:
        raise SignalError(f"criterion must be one of {sorted(CRITERIA)}, got {criterion!r}")
    if input not in model.inputs:
        raise ModelError(f"{model.name}: input must be one of {list(model.inputs)}, got {input!r}")
    if not (callable(getattr(family, "signal", None)) and hasattr(family, "bounds")):
        raise SignalError("family must have a signal(variables) method and bounds")
    pred = _Predictor(model, time, noise_covariance=noise_covariance, parameters=parameters,
                      free=free, x0=x0, integrator=integrator)
    base = np.array(pred.inputs(base_inputs))
    col = model.inputs.index(input)
    t = np.asarray(time, dtype=np.float64)
    crit = CRITERIA[criterion]

    def history(v):
        u = base.copy()
        u[:, col] += family.signal(v).sample(t)
        return u

    def cost(v):
        M = pred.information(history(v))
        c = crit(M)
        return c if math.isfinite(c) else 1e300

    v0 = np.asarray(start, dtype=np.float64)
    lo, hi = np.array(family.bounds, dtype=np.float64).T
    if v0.shape != lo.shape or np.any(v0 < lo) or np.any(v0 > hi):
        raise SignalError(f"start must hold {lo.size} values within the family's bounds "
                          f"{family.bounds}, got {v0.tolist()}")
    start_pred = pred.predict(history(v0))
    res = minimize(cost, v0, method="Powell", bounds=family.bounds,
                   options={"maxfev": int(max_evaluations), "xtol": 1e-3, "ftol": 1e-6})
    best = res.x if res.fun <= cost(v0) else v0
    u = history(best)
    return InputDesign(
        signal=family.signal(best), variables=np.asarray(best), inputs=u,
        prediction=pred.predict(u), start=start_pred, criterion=criterion,
        success=bool(res.success), message=str(res.message), n_evaluations=int(res.nfev))
