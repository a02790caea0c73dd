"""Step strategies for the Gauss–Newton family, sharing one iteration loop.

Each strategy is a small immutable object that proposes a parameter step from
the information matrix ``M`` and gradient ``g`` (the Gauss–Newton normal
equations ``M Δ = g``) and says how to retry after a rejected step:

* :class:`GaussNewton` — full step, halved after each rejection (step halving).
* :class:`LevenbergMarquardt` — ``(M + λ diag M) Δ = g`` with λ ×10 after a
  rejection and ÷10 after an accepted step.

Bounds are handled by the loop for either strategy (active set: a parameter on
a bound whose gradient points outward is held there, the reduced system is
solved for the others and the step is projected onto the box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerosid.errors import OptionError

__all__ = ["OPTIMIZERS", "TOL_STEP", "GaussNewton", "LevenbergMarquardt", "check_tolerances",
           "solve_step", "step_in_std"]

#: Default of ``tol_step``: convergence needs the remaining Gauss–Newton step below this
#: many Cramér–Rao standard deviations in every parameter (with the cost criterion).
TOL_STEP = 0.1


def solve_step(M: np.ndarray, g: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Solve ``M Δ = g`` for the inactive parameters (active ones get Δ = 0)."""
    delta = np.zeros_like(g)
    free = ~active
    if not free.any():
        return delta
    Mf = M[np.ix_(free, free)]
    try:
        delta[free] = np.linalg.solve(Mf, g[free])
    except np.linalg.LinAlgError:
        delta[free] = np.linalg.lstsq(Mf, g[free], rcond=None)[0]
    return delta


def check_count(name: str, value, *, error: type = OptionError, where: str = "") -> None:
    """Raise ``error`` (naming ``where``, e.g. ``"multistart: "``) unless ``value`` is a
    non-negative integer (not a bool)."""
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        raise error(f"{where}{name} must be a non-negative integer, got {value!r}")


def check_tolerances(**tolerances) -> None:
    """Raise :class:`~aerosid.errors.OptionError` unless every tolerance is finite and > 0."""
    for name, value in tolerances.items():
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not (ok and math.isfinite(value) and value > 0):
            raise OptionError(f"{name} must be a finite positive number, got {value!r}")


def step_in_std(M: np.ndarray, delta: np.ndarray, active: np.ndarray, among=None) -> float:
    """Largest step relative to the Cramér–Rao std, ``max |Δ_i| / sqrt((M_f⁻¹)_ii)``.

    The Gauss–Newton decrement criterion of convergence: the step ``Δ`` that
    remains at the current point (from ``M Δ = g``), measured in standard
    deviations of the parameters not held on a bound (``active``, whose rows of M
    are left out); only over the mask ``among`` when given. inf when that
    information matrix is singular.
    """
    active = np.asarray(active, bool)
    free = ~active
    if among is not None:
        delta = np.where(np.asarray(among, bool), delta, 0.0)
    if not free.any():
        return 0.0
    try:
        var = np.diag(np.linalg.inv(M[np.ix_(free, free)]))
    except np.linalg.LinAlgError:
        return math.inf
    if not np.all(np.isfinite(var) & (var > 0)):
        return math.inf
    ratio = np.abs(np.asarray(delta)[free]) / np.sqrt(var)
    return float(np.max(ratio)) if np.all(np.isfinite(ratio)) else math.inf


@dataclass(frozen=True)
class GaussNewton:
    """Gauss–Newton with step halving when the cost rises."""

    max_halvings: int = 10

    name = "gauss-newton"

    def init(self) -> float:
        return 0.0

    @property
    def max_tries(self) -> int:
        return self.max_halvings + 1

    def step(self, M, g, active, state, attempt):
        return solve_step(M, g, active) * 0.5**attempt

    def update(self, state, attempts: int) -> float:
        return state


@dataclass(frozen=True)
class LevenbergMarquardt:
    """Levenberg–Marquardt: damping λ·diag(M) raised ×10 on rejection, lowered ÷10 on success."""

    lambda0: float = 1e-3
    max_increases: int = 12

    name = "levenberg-marquardt"

    def init(self) -> float:
        return self.lambda0

    @property
    def max_tries(self) -> int:
        return self.max_increases + 1

    def step(self, M, g, active, state, attempt):
        lam = state * 10.0**attempt
        return solve_step(M + lam * np.diag(np.diag(M)), g, active)

    def update(self, state, attempts: int) -> float:
        return max(state * 10.0 ** (attempts - 1), 1e-12)


OPTIMIZERS = {"gauss-newton": GaussNewton, "levenberg-marquardt": LevenbergMarquardt}
