"""Result transforms: Cramér–Rao bounds scaled for prefiltered data.

When the data were low-pass (e.g. the airship FIR) filtered with cut-off
:math:`f_c` before the estimation, neighbouring residuals are correlated and the
conventional bounds are too small; the airship study (eq. 4.38) multiplies them by
:math:`k = 1/(2 f_c\\Delta t)`. :func:`prefilter_bounds` returns a copy of the
result whose covariance is scaled by :math:`k^2` (so ``std`` grows by k), with the
factor recorded in ``extras``.
"""

from __future__ import annotations

import dataclasses
import math

from aerosid.errors import EstimationError
from aerosid.validation.bounds import bandwidth_factor

__all__ = ["prefilter_bounds", "scale_bounds"]


def scale_bounds(result, factor: float, *, reason: str):
    """Copy of ``result`` with every Cramér–Rao std multiplied by ``factor`` (≥ 1)."""
    if isinstance(factor, bool) or not isinstance(factor, int | float) or not (
            math.isfinite(factor) and factor > 0):
        raise EstimationError(f"scale_bounds: factor must be a positive number, got {factor!r}")
    extras = dict(result.extras)
    extras["bound_factor"] = float(factor) * float(extras.get("bound_factor", 1.0))
    extras["bound_correction"] = reason
    return dataclasses.replace(result, covariance=result.covariance * float(factor) ** 2,
                               extras=extras)


def prefilter_bounds(result, *, cutoff_hz: float, dt: float):
    """Bounds corrected for prefiltered data, std × 1/(2 f_c Δt) (airship study eq. 4.38).

    Parameters
    ----------
    result : EstimationResult
    cutoff_hz : float
        Cut-off frequency of the prefilter [Hz].
    dt : float
        Sample interval [s].

    Examples
    --------
    The airship FIR at 2.5 Hz on 50-Hz data multiplies the bounds by 4.
    """
    k = bandwidth_factor(cutoff_hz, dt)
    return scale_bounds(result, k, reason=f"prefilter: 1/(2 f_c dt), f_c = {cutoff_hz:g} Hz, "
                                          f"dt = {dt:g} s")
