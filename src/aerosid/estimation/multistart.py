"""Multi-start check for the global optimum (airship study sect. 6.5.3).

A Gauss–Newton estimate is a local optimum. :func:`multistart` repeats an
estimate from start values scattered about the nominal ones (relative normal
perturbations of size ``spread``, seeded) and reports whether every converged run
reached the same optimum: the same cost to ``rtol_cost`` and every free parameter
within ``tol_std`` Cramér–Rao standard deviations of the best run.

The scattered starts are poor by design: a Gauss–Newton run from one of them that
*creeps* (its step halved at least three times in each of several iterations in a
row; :func:`aerosid.output_error`'s ``creep_iterations``) is handed to the stabilised
restart after :data:`PERTURBED_CREEP_ITERATIONS` such iterations instead of the
estimator's default ten. The restart starts from the stabilised start phase of the
run's own start values, not from where the creeping run stopped, so a restart that
converges gives the same estimate either way; in the tests and example cases no run
that converged ever took two creeping iterations in a row. The nominal start keeps the
estimator's options as they are.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from aerosid.errors import EstimationError
from aerosid.estimation.optimizers import check_count

__all__ = ["PERTURBED_CREEP_ITERATIONS", "MultistartResult", "multistart"]

#: ``creep_iterations`` of the scattered starts' estimates, where the estimator takes it (the
#: airship multi-start, sect. 6.5.3: its three creeping runs stop
#: at iterations 12, 4 and 10 instead of 19, 24 and 17, the estimate the same to the last bit;
#: 175 -> 139 moments passes and 300 -> 107 plain simulations)
PERTURBED_CREEP_ITERATIONS = 3


@dataclass(frozen=True, eq=False)
class MultistartResult:
    """Outcome of :func:`multistart`.

    Attributes
    ----------
    best : EstimationResult
        The run with the lowest cost.
    results : tuple of EstimationResult
        All runs, the nominal start first.
    starts : tuple of dict
        The start values of each run.
    same_optimum : bool
        All converged runs agree with ``best`` (cost and parameters).
    max_deviation_std : float
        Largest |θ_run − θ_best| / σ_best over converged runs and parameters.
    reached : tuple of bool
        Per run: converged to the optimum of ``best`` (cost within ``rtol_cost``,
        every free parameter within ``tol_std`` std).
    deviation_std : dict
        Per free parameter of ``best``: the largest |θ_run − θ_best| / σ_best over the
        converged runs (the spread of the parameters in std).
    creep_iterations : int or None
        ``creep_iterations`` of the scattered starts' estimates (None: the estimator takes none).
    """

    best: object
    results: tuple
    starts: tuple
    same_optimum: bool
    max_deviation_std: float
    rtol_cost: float
    tol_std: float
    reached: tuple = ()
    deviation_std: dict = field(default_factory=dict)
    creep_iterations: int | None = None

    @property
    def costs(self) -> np.ndarray:
        return np.array([r.cost for r in self.results])

    @property
    def n_reached(self) -> int:
        """Number of runs (the nominal one included) that reached the optimum of ``best``."""
        return int(sum(self.reached))

    @property
    def cost_spread(self) -> float:
        """(max − min) / min of the converged runs' costs (0 when one converged)."""
        c = np.array([r.cost for r in self.results if r.converged and np.isfinite(r.cost)])
        return float((c.max() - c.min()) / abs(c.min())) if c.size and c.min() != 0 else 0.0

    def summary(self) -> str:
        lines = [f"multi-start: {len(self.results)} runs, "
                 f"{sum(r.converged for r in self.results)} converged, {self.n_reached} at "
                 f"the best optimum: {'same optimum' if self.same_optimum else 'DIFFERENT optima'}"
                 f" (cost spread {self.cost_spread:.3g}, max deviation "
                 f"{self.max_deviation_std:.3g} std, tolerance {self.tol_std:g})",
                 f"{'run':>4} {'converged':>10} {'iterations':>10} {'cost':>14} {'at best':>8}"]
        for i, r in enumerate(self.results):
            lines.append(f"{i:>4} {str(r.converged):>10} {r.iterations:>10} {r.cost:>14.6e} "
                         f"{str(self.reached[i]):>8}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready outcome (without the runs' own results; ``best`` is the run index)."""
        return {"n_runs": len(self.results), "n_converged": sum(r.converged for r in self.results),
                "n_reached": self.n_reached, "same_optimum": self.same_optimum,
                "max_deviation_std": self.max_deviation_std, "cost_spread": self.cost_spread,
                "deviation_std": dict(self.deviation_std), "rtol_cost": self.rtol_cost,
                "tol_std": self.tol_std, "best": self.results.index(self.best),
                "costs": self.costs.tolist(), "iterations": [r.iterations for r in self.results],
                "converged": [r.converged for r in self.results], "reached": list(self.reached),
                "starts": [dict(s) for s in self.starts],
                "creep_iterations": self.creep_iterations}


def multistart(estimator: Callable, model, data, *, n: int = 8, spread: float = 0.3,
               seed=0, parameters: Mapping[str, float] | None = None,
               perturb: Sequence[str] | None = None, rtol_cost: float = 1e-6,
               tol_std: float = 0.1, nominal_result=None,
               creep_iterations: int = PERTURBED_CREEP_ITERATIONS,
               **options) -> MultistartResult:
    """Repeat ``estimator(model, data, parameters=start, **options)`` from varied starts.

    Parameters
    ----------
    estimator : callable
        :func:`aerosid.output_error`, :func:`aerosid.estimation.filter_error.filter_error`
        or any estimator with that signature returning an ``EstimationResult``.
    model, data
        As for the estimator.
    n : int
        Number of perturbed starts (the nominal start is run in addition).
    spread : float
        Relative standard deviation of the start perturbation: θ₀(1 + spread·N(0, 1))
        (absolute ``spread`` for a zero nominal value).
    seed : int or numpy.random.Generator
    parameters : mapping, optional
        Nominal start values (default: the model's).
    perturb : sequence of str, optional
        Parameters to perturb (default: every model parameter not in ``options['fixed']``).
    rtol_cost, tol_std : float
        Agreement criteria (relative cost difference; parameter difference in std).
    nominal_result : EstimationResult, optional
        The estimate from the nominal start when it is already known (it is then not
        run again).
    creep_iterations : int, default :data:`PERTURBED_CREEP_ITERATIONS` = 3
        ``creep_iterations`` of the scattered starts' estimates, where the estimator takes
        that keyword (see the module notes); the nominal start's is the estimator's own.
    **options
        Passed to the estimator: unchanged for the nominal start.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise EstimationError(f"multistart: n must be a positive integer, got {n!r}")
    if not (np.isfinite(spread) and spread > 0):
        raise EstimationError(f"multistart: spread must be positive, got {spread!r}")
    if "parameters" in options:
        raise EstimationError("multistart: pass the nominal start values as parameters=")
    check_count("creep_iterations", creep_iterations, error=EstimationError,
                where="multistart: ")
    nominal = dict(model.parameters)
    unknown = set(parameters or {}) - set(nominal)
    if unknown:
        raise EstimationError(f"multistart: unknown parameter(s) {sorted(unknown)}")
    nominal.update({k: float(v) for k, v in (parameters or {}).items()})
    fixed = set(options.get("fixed", ()))
    names = [p for p in (perturb if perturb is not None else nominal) if p not in fixed]
    bad = [p for p in names if p not in nominal]
    if bad:
        raise EstimationError(f"multistart: perturb names unknown parameter(s) {bad}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    starts = [dict(nominal)]
    for _ in range(n):
        s = dict(nominal)
        for p in names:
            v = nominal[p]
            s[p] = v * (1.0 + spread * rng.standard_normal()) if v != 0 else (
                spread * rng.standard_normal())
        starts.append(s)
    first = (nominal_result if nominal_result is not None
             else estimator(model, data, parameters=starts[0], **options))
    scattered = _scattered_options(estimator, options, creep_iterations)
    results = (first, *(estimator(model, data, parameters=s, **scattered) for s in starts[1:]))
    best = min(results, key=lambda r: r.cost if np.isfinite(r.cost) else np.inf)
    std, vb = best.std, best.values
    deviation = {p: 0.0 for p in best.free_names if std[p] > 0}
    reached = []
    for r in results:
        dev = {p: abs(r.values[p] - vb[p]) / std[p] for p in deviation}
        if r.converged:
            deviation = {p: max(deviation[p], d) for p, d in dev.items()}
        reached.append(bool(r.converged and abs(r.cost - best.cost) <= rtol_cost * abs(best.cost)
                            and max(dev.values(), default=0.0) <= tol_std))
    ok = all(a for a, r in zip(reached, results, strict=True) if r.converged) and any(reached)
    return MultistartResult(best, results, tuple(starts), bool(ok),
                            float(max(deviation.values(), default=0.0)), float(rtol_cost),
                            float(tol_std), tuple(reached), deviation,
                            scattered.get("creep_iterations"))


def _scattered_options(estimator: Callable, options: dict, creep_iterations: int) -> dict:
    """The options of the scattered starts' estimates: ``options`` with ``creep_iterations``
    where the estimator takes that keyword."""
    import inspect

    if "creep_iterations" not in inspect.signature(estimator).parameters:
        return options
    return {**options, "creep_iterations": creep_iterations}
