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

from dataclasses import dataclass

import numpy as np

__all__ = ["GaussNewton", "LevenbergMarquardt", "OPTIMIZERS", "solve_step"]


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
