"""Maximum-likelihood output-error method.

For measured outputs :math:`z_k` and model outputs :math:`y_k(\\theta)`
(simulated without process noise) the negative log-likelihood with unknown
measurement-noise covariance R is minimised by *relaxation* (Jategaonkar 2015,
ch. 4; Klein & Morelli 2006, ch. 6):

1. at the current θ, :math:`R = \\frac1N \\sum_k e_k e_k^T` with
   :math:`e_k = z_k - y_k(\\theta)` (diagonal by default); the cost is
   :math:`J = \\det R`;
2. with R fixed, one Gauss–Newton (or Levenberg–Marquardt) step on
   :math:`\\tfrac12 \\sum_k e_k^T R^{-1} e_k`:
   :math:`M \\Delta\\theta = g` with :math:`M = \\sum_k S_k^T R^{-1} S_k`,
   :math:`g = \\sum_k S_k^T R^{-1} e_k` and the exact sensitivities
   :math:`S_k = \\partial y_k / \\partial\\theta` (JAX forward mode);
3. if det R rises (or the simulation diverges) the step is halved (up to 10
   times); the result is CONVERGED when *both* the relative change of det R
   falls below ``tol_cost`` (the peers' criterion; or the largest relative
   parameter change below ``tol_param``) *and* the Gauss–Newton step that remains
   at the new point, :math:`M^{-1} g`, is below ``tol_step`` = 0.1 Cramér–Rao
   standard deviations in every parameter (det R alone stops early along flat
   directions of the likelihood). A fit worse than a constant model is never
   CONVERGED (status POOR_FIT).

A run from the given start values that does not converge is restarted from a
stabilised start phase (``start_phase``); one that *creeps*, its step halved at
least :data:`CREEP_HALVINGS` times in each of ``creep_iterations`` iterations in a
row, is restarted so at once instead of after ``max_iter`` iterations.

The Cramér–Rao bounds are :math:`\\sqrt{\\operatorname{diag} M^{-1}}` at the
optimum. Nelder–Mead instead minimises a weighted sum of squared errors
:math:`\\sum_i w_i \\sum_k e_{ik}^2` (the staged UAV method) and reports the
Cramér–Rao bounds at its end point with R from its residuals.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.optimizers import (
    OPTIMIZERS,
    TOL_STEP,
    check_count,
    check_tolerances,
    solve_step,
    step_in_std,
)
from aerosid.estimation.problem import Problem, build_problem
from aerosid.estimation.progress import iteration_progress
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status, poor_fit_verdict

__all__ = ["CREEP_HALVINGS", "CREEP_ITERATIONS", "START_GAINS", "output_error",
           "residual_covariance"]


def residual_covariance(residuals: Sequence[np.ndarray], *, full: bool = False) -> np.ndarray:
    """R = (1/N) Σ e eᵀ over all maneuvers; diagonal unless ``full``."""
    E = np.concatenate(residuals)
    R = E.T @ E / E.shape[0]
    return R if full else np.diag(np.diag(R))


def _evaluate(problem: Problem, theta, full_R: bool, ys=None):
    """(outputs, R, det R) at theta; det R = inf when the simulation is not finite."""
    ys = problem.simulate(theta) if ys is None else ys
    if not all(np.all(np.isfinite(y)) for y in ys):
        return ys, None, math.inf
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged trial step: cost = inf
        R = residual_covariance([m.measured - y
                                 for m, y in zip(problem.maneuvers, ys, strict=True)],
                                full=full_R)
        det = float(np.linalg.det(R))
    return ys, R, det if np.isfinite(det) else math.inf


@dataclass(frozen=True)
class _Point:
    """Outputs, R, cost and the Gauss–Newton normal equations (M, g) at one θ.

    ``finite``: the simulation and det R are finite (the cost is inf also when
    only the sensitivities overflow).
    """

    ys: list
    R: np.ndarray | None
    cost: float
    M: np.ndarray | None
    g: np.ndarray | None
    finite: bool = True


def _point(problem: Problem, theta, *, full_R: bool, sensitivities: str) -> _Point:
    """Evaluate θ; M and g use W = R(θ)⁻¹ (relaxation: R from the residuals at θ).

    With diagonal R and exact sensitivities one compiled pass gives everything
    (per-output moments, contracted with the weights afterwards); otherwise the
    outputs come first and the information matrix in a second pass.
    """
    if not full_R and sensitivities == "exact":
        ys, JtJ, Jte = problem.output_moments(theta)
        ys, R, cost = _evaluate(problem, theta, full_R, ys)
        if R is None or not math.isfinite(cost):
            return _Point(ys, R, math.inf, None, None, finite=False)
        w = 1.0 / np.diag(R)
        with np.errstate(all="ignore"):
            return _usable(_Point(ys, R, cost, np.einsum("i,iab->ab", w, JtJ), w @ Jte))
    ys, R, cost = _evaluate(problem, theta, full_R)
    if R is None or not math.isfinite(cost):
        return _Point(ys, R, math.inf, None, None, finite=False)
    _, M, g = problem.information(theta, np.linalg.inv(R), sensitivities=sensitivities)
    return _usable(_Point(ys, R, cost, M, g))


def _usable(pt: _Point) -> _Point:
    """The point, with cost inf when its sensitivities overflow (no step can be solved)."""
    if np.all(np.isfinite(pt.M)) and np.all(np.isfinite(pt.g)):
        return pt
    return _Point(pt.ys, pt.R, math.inf, None, None)


def _active_set(theta, g, lo, hi) -> np.ndarray:
    return ((theta <= lo) & (g < 0)) | ((theta >= hi) & (g > 0))


def _covariance(M: np.ndarray):
    try:
        cov = np.linalg.inv(M)
        ok = np.all(np.isfinite(cov)) and np.all(np.diag(cov) > 0)
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        return np.linalg.pinv(M), False
    return cov, True


def _result(problem, theta, ys, R, cost, costs, thetas, iterations, status, message, method,
            options, extras=None, M=None) -> EstimationResult:
    if M is None:
        _, M, _ = problem.information(theta, np.linalg.inv(R),
                                      sensitivities=options.get("sensitivities", "exact"))
    cov, ok = _covariance(M)
    if not ok and status is Status.CONVERGED:
        status = Status.SINGULAR
        message = "information matrix singular: parameters not identifiable"
    lo, hi = problem.lower, problem.upper
    at_bound = tuple(p.name for p, t, a, b in zip(problem.free, theta, lo, hi, strict=True)
                     if t <= a or t >= b)
    fits = tuple(ManeuverFit(m.time, m.measured, y, m.inputs, m.source)
                 for m, y in zip(problem.maneuvers, ys, strict=True))
    status, message = poor_fit_verdict(status, message, fits, problem.model.outputs)
    return EstimationResult(
        method=method, model=problem.model.name, parameters=problem.with_values(theta),
        covariance=cov, R=R, cost=cost, cost_history=np.array(costs),
        parameter_history=np.array(thetas).reshape(len(thetas), -1), iterations=iterations,
        status=status, message=message, outputs=problem.model.outputs,
        inputs=problem.model.inputs, maneuvers=fits, at_bound=at_bound, options=options,
        extras=extras or {})


#: Gains κ of the stabilised start phase (see ``start_phase`` of :func:`output_error`).
START_GAINS = (1.0, 0.2)

#: A Gauss–Newton iteration *creeps* when its step had to be halved at least this many
#: times: the step taken is at most 1/8 of the Gauss–Newton step, whose quadratic model of
#: the cost fails. In the 470 runs of the tests and example cases that converge (2162
#: iterations, none over 25), 9 iterations took three or more halvings, never two in a row.
CREEP_HALVINGS = 3

#: Default of ``creep_iterations`` of :func:`output_error`: a run whose last this many
#: iterations all crept is handed to the stabilised restart (the runs of the airship
#: multi-start that crept until ``max_iter`` did so from their 10th to 14th iteration on).
CREEP_ITERATIONS = 10


def _creep_message(creep_iterations: int, iteration: int) -> str:
    return (f"creeping: the step was halved {CREEP_HALVINGS} or more times (to at most "
            f"1/{2 ** CREEP_HALVINGS} of the Gauss-Newton step) in each of the last "
            f"{creep_iterations} iterations; stopped at iteration {iteration} for the "
            "stabilised restart")


def _finite(problem: Problem, theta) -> bool:
    """True when the simulation at ``theta`` and its cost det R are finite."""
    with np.errstate(all="ignore"):
        return math.isfinite(_evaluate(problem, theta, False)[2])


def _stabilized_start(model, data, parameters, setup, problem) -> dict | None:
    """Estimates of output error with artificial stabilisation of decreasing gain.

    K corrects each state measured as a model output by κ (z − y) after each step
    (κ in :data:`START_GAINS`); each stage starts from the last one's estimates of
    the system parameters. None when no state is an output or a stage fails.
    """
    K = np.zeros((len(model.states), len(model.outputs)))
    for i, s in enumerate(model.states):
        if s in model.outputs:
            K[i, model.outputs.index(s)] = 1.0
    if not K.any():
        return None
    values, stages = dict(parameters or {}), []
    for kappa in START_GAINS:
        try:
            p = build_problem(model, data, parameters=values, stabilization=kappa * K, **setup)
            res = _gauss_newton_family(
                p, OPTIMIZERS["gauss-newton"](), max_iter=15, tol_cost=1e-3, tol_param=1e-9,
                tol_step=1.0, full_R=False, progress=False,
                options={"sensitivities": "exact"}, screen=False)
        except EstimationError:
            return None
        values.update({q.name: q.value for q in res.parameters
                       if q.role == "system" and q.name in model.parameters})
        stages.append({"gain": kappa, "iterations": res.iterations, "cost": res.cost})
    return {"gains": list(START_GAINS), "stages": stages, "parameters": values}


def _culprits(problem: Problem, theta) -> list[int]:
    """Free system parameters that, set to zero alone, make the simulated outputs finite."""
    out = []
    for i, p in enumerate(problem.free):
        if p.role == "system" and theta[i] != 0.0:
            trial = theta.copy()
            trial[i] = 0.0
            with np.errstate(all="ignore"):
                if all(np.all(np.isfinite(y)) for y in problem.simulate(trial)):
                    out.append(i)
    return out


def _divergence_message(problem: Problem, phase) -> str:
    """Why the start simulation is not finite: when, and which parameters cause it."""
    theta = problem.theta0
    with np.errstate(all="ignore"):
        ys = problem.simulate(theta)
    when = next((f" (outputs not finite from t = {m.time[np.flatnonzero(bad)[0]]:g} s"
                 f"{' in ' + m.source if m.source else ''})"
                 for m, y in zip(problem.maneuvers, ys, strict=True)
                 if (bad := ~np.all(np.isfinite(y), axis=1)).any()),
                " (the outputs are too large for a finite det R)")
    culprits = [f"{problem.free[i].name} = {theta[i]:.6g}" for i in _culprits(problem, theta)]
    start = ", ".join(f"{p.name} = {v:.6g}" for p, v in zip(problem.free, theta, strict=True)
                      if p.role == "system")
    why = (f"it becomes finite with any one of {', '.join(culprits)} set to 0" if culprits
           else "no single parameter set to 0 makes it finite")
    tried = ("" if phase is None else
             f" after a stabilised start phase (gains {phase['gains']})")
    return (f"the simulation with the start values is not finite{tried}{when}: {why}; start "
            f"values {start}. Check the start values, or use output error with artificial "
            "stabilisation (option 'stabilization')")


#: Trial steps from the ``_SCREEN_FROM``-th retry of an iteration on are first simulated
#: alone (no sensitivities, ~1/25 of a moments pass) and rejected when their cost exceeds
#: the current one by more than ``_SCREEN_MARGIN`` relative: far beyond the rounding by
#: which the plain simulation and the moments pass may differ, so every decision, and
#: every number, is the one of the full evaluation (the first try and the last are
#: evaluated in full, so that a run with few rejections compiles no extra kernel; the
#: first is screened too after an iteration that was retried, as in a run that creeps).
_SCREEN_FROM, _SCREEN_MARGIN = 1, 1e-8


def _clearly_higher(problem: Problem, trial, cost: float, full_R: bool, attempt: int,
                    tries: int, retried: bool) -> bool:
    """True when the trial step's cost, simulated alone, is clearly above ``cost``
    (``retried``: the last iteration took more than one try)."""
    if not (0 if retried else _SCREEN_FROM) <= attempt < tries - 1:
        return False
    with np.errstate(all="ignore"):
        trial_cost = _evaluate(problem, trial, full_R)[2]
    return trial_cost > cost * (1.0 + _SCREEN_MARGIN)


def _gauss_newton_family(problem: Problem, optimizer, *, max_iter, tol_cost, tol_param, tol_step,
                         full_R, progress, options, start: _Point | None = None,
                         creep_iterations: int = 0, screen: bool = True) -> EstimationResult:
    """Gauss–Newton or Levenberg–Marquardt iterations from ``problem.theta0``
    (``start``: its already evaluated :func:`_point`; ``screen``: trial steps screened by
    :func:`_clearly_higher`).

    ``creep_iterations`` > 0: stop (status STALLED, ``extras['creeping']`` the
    iteration) before ``max_iter`` once that many iterations in a row took at least
    :data:`CREEP_HALVINGS` retries (for Gauss–Newton, halvings of the step).
    """
    theta = problem.theta0
    lo, hi = problem.lower, problem.upper
    evaluate = partial(_point, problem, full_R=full_R, sensitivities=options["sensitivities"])
    pt = evaluate(theta) if start is None else start
    costs, thetas, steps = [pt.cost], [theta.copy()], []
    if not math.isfinite(pt.cost):
        raise EstimationError(_divergence_message(problem, None))
    state = optimizer.init()
    status, message, it = Status.MAX_ITERATIONS, f"stopped after max_iter = {max_iter}", 0
    retried, creeping, extras = False, 0, {}
    with iteration_progress("output error", progress) as report:
        report(0, pt.cost)
        while it < max_iter:
            active = _active_set(theta, pt.g, lo, hi)
            accepted = False
            for attempt in range(optimizer.max_tries):
                delta = optimizer.step(pt.M, pt.g, active, state, attempt)
                trial = np.clip(theta + delta, lo, hi)
                if screen and _clearly_higher(problem, trial, pt.cost, full_R, attempt,
                                              optimizer.max_tries, retried):
                    continue
                pt_t = evaluate(trial)
                if pt_t.cost <= pt.cost:
                    accepted = True
                    state = optimizer.update(state, attempt)
                    break
            retried = attempt > 0
            if not accepted:
                status = Status.STALLED if math.isfinite(pt_t.cost) else Status.DIVERGED
                message = (f"no decrease of the cost after {optimizer.max_tries} trial steps "
                           f"in iteration {it + 1}")
                break
            it += 1
            creeping = creeping + 1 if attempt >= CREEP_HALVINGS else 0
            rel_cost = abs(pt.cost - pt_t.cost) / abs(pt_t.cost) if pt_t.cost else 0.0
            rel_param = float(np.max(np.abs(trial - theta) / np.maximum(np.abs(trial), 1e-12)))
            theta, pt = trial, pt_t
            costs.append(pt.cost)
            thetas.append(theta.copy())
            report(it, pt.cost)
            held = _active_set(theta, pt.g, lo, hi)
            remaining = step_in_std(pt.M, solve_step(pt.M, pt.g, held), held)
            steps.append(remaining)
            if (rel_cost < tol_cost or rel_param < tol_param) and remaining < tol_step:
                status = Status.CONVERGED
                message = ((f"relative cost change {rel_cost:.2e} < {tol_cost:g}"
                            if rel_cost < tol_cost else
                            f"relative parameter change {rel_param:.2e} < {tol_param:g}")
                           + f" and remaining Gauss-Newton step {remaining:.2e} std < "
                             f"{tol_step:g}")
                break
            if 0 < creep_iterations <= creeping and it < max_iter:
                status, message = Status.STALLED, _creep_message(creep_iterations, it)
                extras["creeping"] = it
                break
    return _result(problem, theta, pt.ys, pt.R, pt.cost, costs, thetas, it, status, message,
                   "output_error", options, M=pt.M,
                   extras={"step_in_std": np.array(steps), **extras})


def _nelder_mead(problem: Problem, weights, *, max_iter, tol_cost, full_R, progress, options):
    from scipy.optimize import minimize

    z = np.concatenate([m.measured for m in problem.maneuvers])
    w = (1.0 / np.maximum(np.var(z, axis=0), 1e-300) if weights is None
         else np.asarray(weights, dtype=float))
    if w.shape != (z.shape[1],) or np.any(w < 0):
        raise EstimationError(f"weights must be {z.shape[1]} non-negative numbers, one per output")
    costs, thetas = [], []
    lo, hi = problem.lower, problem.upper

    def objective(theta):
        ys = problem.simulate(np.clip(theta, lo, hi))
        e = np.concatenate([m.measured - y for m, y in zip(problem.maneuvers, ys, strict=True)])
        val = float(np.sum(w * np.mean(e**2, axis=0)))
        return val if np.isfinite(val) else 1e300

    scale = objective(problem.theta0)  # simplex tolerances act on the cost relative to its start
    if scale >= 1e300:
        raise EstimationError("the simulation with the start values is not finite")

    with iteration_progress("output error (Nelder-Mead)", progress) as report:
        def callback(xk):
            thetas.append(np.array(xk))
            costs.append(objective(xk))
            report(len(costs), costs[-1])

        costs.append(scale)
        thetas.append(problem.theta0.copy())
        bounds = list(zip(lo, hi, strict=True)) if np.isfinite(np.r_[lo, hi]).any() else None
        res = minimize(lambda th: objective(th) / scale, problem.theta0, method="Nelder-Mead",
                       bounds=bounds,
                       callback=callback,
                       options={"maxiter": max_iter, "xatol": 1e-10, "fatol": tol_cost * 1e-3,
                                "adaptive": len(problem.theta0) > 5})
    theta = np.clip(res.x, lo, hi)
    ys, R, det = _evaluate(problem, theta, full_R)
    status = Status.CONVERGED if res.success else Status.MAX_ITERATIONS
    opts = dict(options, weights=w.tolist())
    return _result(problem, theta, ys, R, det, costs, thetas, int(res.nit), status,
                   str(res.message), "output_error", opts,
                   extras={"weighted_cost": float(res.fun) * scale})


def output_error(
    model,
    data,
    *,
    inputs=None,
    outputs=None,
    parameters=None,
    fixed: Sequence[str] = (),
    bounds=None,
    x0="measured",
    x0_free: bool | Sequence[str] = False,
    per_maneuver: Sequence[str] = (),
    output_bias: Sequence[str] = (),
    input_delay=None,
    output_delay=None,
    optimizer: str = "gauss-newton",
    noise: str = "diagonal",
    weights=None,
    max_iter: int = 50,
    tol_cost: float = 1e-4,
    tol_param: float = 1e-9,
    tol_step: float = TOL_STEP,
    start_phase: str = "auto",
    creep_iterations: int = CREEP_ITERATIONS,
    integrator: str = "rk4",
    sensitivities: str = "exact",
    stabilization=None,
    stabilization_convention: str = "aerosid",
    delay_convention: str = "interpolate",
    progress: bool | None = None,
) -> EstimationResult:
    """Estimate model parameters by maximum-likelihood output error.

    Parameters
    ----------
    model : Model or LinearModel
    data : FlightData or list of FlightData
        One or several maneuvers (each with its own initial state).
    inputs, outputs : mapping, optional
        Model input/output name -> data channel name (default: same names).
        Measured signals can be used as pseudo-inputs simply by declaring them
        as model inputs.
    parameters : mapping, optional
        Start values overriding the model's.
    fixed : sequence of str
        Model parameters held at their start value.
    bounds : mapping name -> (lower, upper), optional
        Parameter bounds; the bounded Gauss–Newton active-set step is used and
        parameters ending on a bound are reported in ``result.at_bound``.
    x0 : 'measured', array, dict or list of those (one per maneuver)
        Initial states; 'measured' takes the first sample of the output (or
        channel) named like each state.
    x0_free : bool or sequence of str
        Initial states estimated per maneuver.
    per_maneuver : sequence of str
        Model parameters (typically biases) estimated separately for each maneuver.
    output_bias : sequence of str
        Outputs given a free additive bias per maneuver (``bias_<output>``).
    input_delay, output_delay : mapping name -> start delay [s], optional
        Estimable time delays of inputs / outputs (see ``delay_convention``).
    optimizer : {'gauss-newton', 'levenberg-marquardt', 'nelder-mead'}
    noise : {'diagonal', 'full'}
        Structure of the estimated measurement-noise covariance R.
    weights : array_like, shape (n_outputs,), optional
        Per-output weights of the Nelder–Mead cost (default 1/var(z)).
    max_iter : int
    tol_cost : float
        Convergence on the relative change of det R.
    tol_param : float
        Alternative to ``tol_cost``: the largest relative parameter change.
    tol_step : float, default 0.1
        Convergence also needs the remaining Gauss–Newton step below this many
        Cramér–Rao standard deviations in every free parameter (all three
        tolerances must be finite and positive).
    integrator : {'rk4', 'exact', 'rk2', 'ab3'}
        See :mod:`aerosid.models.simulate` (``'rk2'``, ``'ab3'``: SIDPAC's schemes).
    sensitivities : {'exact', 'fd'}
        Exact forward-mode sensitivities (default) or central finite differences
        (as the peers use; for comparison only).
    stabilization : array_like, shape (n_states, n_outputs), optional
        Fixed gain K of output error with artificial stabilisation for open-loop
        unstable models: the state is corrected by ``K (z − y)`` after each step.
    stabilization_convention : {'aerosid', 'fvsysid'}
        ``'aerosid'`` corrects the state after each integration step (from
        sample 1 on) and computes the outputs from the corrected state;
        ``'fvsysid'`` computes each output from the predicted state and then
        corrects it, at every sample including the first: FVSysID's convention,
        with which its test case 9 (unstable aircraft, K = [0 0.05 0; 0 0 0])
        is reproduced. The two give different estimates on the same data.
    delay_convention : {'interpolate', 'fvsysid'}
        ``'interpolate'``: a delayed signal is s(t − τ) interpolated linearly on
        the record (a negative delay interpolates towards the next sample);
        ``'fvsysid'``: the line through the current and the previous sample,
        s_k + (τ/Δt)(s_{k−1} − s_k), so a negative delay extrapolates from the
        past (FVSysID's ``timeDelay``, test case 33). Equal for 0 ≤ τ ≤ Δt.
    start_phase : {'auto', 'stabilized', 'none'}
        'auto' (default): when the simulation with the start values is not
        finite, first estimate with artificial stabilisation of decreasing gain
        (:data:`START_GAINS`: each state measured as an output corrected by
        κ (z − y), 15 iterations per stage) and start from its estimates
        (recorded in ``result.options['start_phase']``). When a run from the
        given start values does not converge, restart it so and keep the better
        of the two; 'stabilized': always start so; 'none': never. Not used with
        an explicit ``stabilization`` (nor by Nelder–Mead's restart). Why the
        phase was run is in ``result.options['start_phase']['reason']``.
    creep_iterations : int, default :data:`CREEP_ITERATIONS` = 10
        Gauss–Newton with ``start_phase='auto'``: a run from the given start
        values whose step had to be halved :data:`CREEP_HALVINGS` = 3 or more
        times (a step of at most 1/8 of the Gauss–Newton step) in each of this
        many iterations in a row *creeps*: it is not going to converge within
        ``max_iter``, and it is restarted from the stabilised start phase at once
        (the reason names the iteration) instead of after ``max_iter``
        iterations. A restart that converges is returned, as it would be after
        ``max_iter``; otherwise the run is continued to ``max_iter`` and the
        better of the two kept, so the result is the one without the test
        unless a creeping run would still have converged. 0: never.
    progress : bool or None
        Rich progress on stderr (None: only when stderr is a terminal).

    Returns
    -------
    EstimationResult

    Raises
    ------
    EstimationError
        Inconsistent options, unknown names, or a start point whose simulation
        is not finite even after the start phase; the message names the time of
        divergence and the parameters that, set to zero alone, make it finite.
        Non-convergence is reported in the result's status.

    References
    ----------
    Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 4.
    Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA, 2006, ch. 6.
    """
    if noise not in ("diagonal", "full"):
        raise EstimationError(f"noise must be 'diagonal' or 'full', got {noise!r}")
    if optimizer not in (*OPTIMIZERS, "nelder-mead"):
        raise EstimationError(f"optimizer must be one of {[*OPTIMIZERS, 'nelder-mead']}, "
                              f"got {optimizer!r}")
    if sensitivities not in ("exact", "fd"):
        raise EstimationError(f"sensitivities must be 'exact' or 'fd', got {sensitivities!r}")
    if not (isinstance(max_iter, int) and max_iter >= 0):
        raise EstimationError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    check_tolerances(tol_cost=tol_cost, tol_param=tol_param, tol_step=tol_step)
    check_count("creep_iterations", creep_iterations)
    if start_phase not in ("auto", "stabilized", "none"):
        raise OptionError(f"start_phase must be 'auto', 'stabilized' or 'none', "
                          f"got {start_phase!r}")
    setup = dict(inputs=inputs, outputs=outputs, fixed=fixed, bounds=bounds, x0=x0,
                 x0_free=x0_free, per_maneuver=per_maneuver, output_bias=output_bias,
                 input_delay=input_delay, output_delay=output_delay, integrator=integrator,
                 stabilization_convention=stabilization_convention,
                 delay_convention=delay_convention)
    problem = build_problem(model, data, parameters=parameters, stabilization=stabilization,
                            **setup)
    options = {"optimizer": optimizer, "noise": noise, "max_iter": max_iter,
               "tol_cost": tol_cost, "tol_param": tol_param, "tol_step": tol_step,
               "creep_iterations": creep_iterations, "integrator": integrator,
               "sensitivities": sensitivities,
               "stabilized": stabilization is not None,
               "stabilization_convention": stabilization_convention,
               "delay_convention": delay_convention}
    full_R = noise == "full"

    def first(p):  # (start simulation finite, the Gauss-Newton family's first point)
        if optimizer == "nelder-mead":
            return _finite(p, p.theta0), None
        pt = _point(p, p.theta0, full_R=full_R, sensitivities=sensitivities)
        return pt.finite, pt

    phase, finite, start = None, True, None
    staged = stabilization is None and start_phase != "none"
    if not (staged and start_phase == "stabilized"):
        finite, start = first(problem)
    if staged and (start_phase == "stabilized" or not finite):
        phase = _stabilized_start(model, data, parameters, setup, problem)
        if phase is not None:
            problem = build_problem(model, data, parameters=phase["parameters"], **setup)
            options["start_phase"] = {**phase, "reason": (
                "start_phase = 'stabilized'" if finite
                else "the simulation with the given start values is not finite")}
        finite, start = first(problem)
    if not finite:
        raise EstimationError(_divergence_message(problem, phase))
    if optimizer == "nelder-mead":
        return _nelder_mead(problem, weights, max_iter=max_iter, tol_cost=tol_cost,
                            full_R=full_R, progress=progress, options=options)
    run = partial(_gauss_newton_family, optimizer=OPTIMIZERS[optimizer](), max_iter=max_iter,
                  tol_cost=tol_cost, tol_param=tol_param, tol_step=tol_step, full_R=full_R,
                  progress=progress)
    restarted = phase is None and stabilization is None and start_phase == "auto"
    creep = creep_iterations if restarted and optimizer == "gauss-newton" else 0
    result = run(problem, options=options, start=start, creep_iterations=creep)
    if result.converged or not restarted:
        return result

    def completed(res):  # a run stopped for creeping, run on to max_iter (the same steps)
        return run(problem, options=options, start=start) if "creeping" in res.extras else res

    # not converged from the given start: restart from the stabilised estimates
    phase = _stabilized_start(model, data, parameters, setup, problem)
    if phase is None:
        return completed(result)
    retry = build_problem(model, data, parameters=phase["parameters"], **setup)
    if not _finite(retry, retry.theta0):
        return completed(result)
    reason = f"not converged from the given start values: {result.message}"
    second = run(retry, options={**options, "start_phase": {**phase, "reason": reason}})
    if second.converged:
        return second
    result = completed(result)
    return second if second.cost < result.cost else result
