"""Estimation layer: output error, equation error, filter error, recursive estimators.

Every estimator validates its options at the front door and returns a frozen
result object with ``summary()`` and ``to_dict()``.
"""

from __future__ import annotations

from aerosid.estimation.output_error import output_error
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status

__all__ = ["EstimationResult", "ManeuverFit", "Status", "output_error"]
