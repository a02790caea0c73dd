"""Parameters: name, value, free/fixed flag, bounds and role.

System parameters, initial conditions, biases, time delays and noise
parameters are all just :class:`Parameter` objects with a ``role``; an
estimator works on the vector of the free ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from aerosid.errors import EstimationError

__all__ = ["ROLES", "Parameter"]

ROLES = ("system", "initial_state", "output_bias", "delay", "noise")


@dataclass(frozen=True)
class Parameter:
    """One estimable quantity.

    Attributes
    ----------
    name : str
        Unique name (``'Cm_alpha'``, ``'x0_alpha@m2'``, ``'bias_az'``).
    value : float
        Start value (SI units).
    free : bool
        Estimated when True, held at ``value`` when False.
    lower, upper : float
        Bounds (``-inf``/``inf`` when unbounded).
    role : str
        One of :data:`ROLES`.
    maneuver : int or None
        Index of the maneuver it belongs to, None when shared by all.
    unit : str or None
        SI unit of the value (``'1/s^2'``, ``''`` dimensionless; None: not known).
    """

    name: str
    value: float
    free: bool = True
    lower: float = -math.inf
    upper: float = math.inf
    role: str = "system"
    maneuver: int | None = None
    unit: str | None = None

    def __post_init__(self):
        if not math.isfinite(self.value):
            raise EstimationError(
                f"parameter {self.name!r}: start value {self.value!r} is not finite")
        if self.lower > self.upper:
            raise EstimationError(
                f"parameter {self.name!r}: lower bound {self.lower} exceeds upper bound "
                f"{self.upper}"
            )
        if self.free and not (self.lower <= self.value <= self.upper):
            raise EstimationError(
                f"parameter {self.name!r}: start value {self.value} lies outside its bounds "
                f"[{self.lower}, {self.upper}]"
            )
        if self.role not in ROLES:
            raise EstimationError(f"parameter {self.name!r}: role must be one of {ROLES}")

    @property
    def bounded(self) -> bool:
        return math.isfinite(self.lower) or math.isfinite(self.upper)

    def with_value(self, value: float) -> Parameter:
        return replace(self, value=float(value))
