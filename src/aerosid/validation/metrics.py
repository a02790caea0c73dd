"""Fit and residual metrics of a model against measured outputs, per output.

For measured outputs :math:`z` and model outputs :math:`y` (arrays of shape
(N, n_outputs), residuals :math:`e = z - y`):

.. math::

    \\mathrm{TIC} = \\frac{\\sqrt{\\overline{e^2}}}{\\sqrt{\\overline{y^2}} +
                    \\sqrt{\\overline{z^2}}}, \\qquad
    \\mathrm{fit} = 100\\Big(1 - \\frac{\\lVert e\\rVert}{\\lVert z - \\bar z\\rVert}\\Big),
    \\qquad
    R^2 = 1 - \\frac{\\sum e^2}{\\sum (z - \\bar z)^2},

    \\mathrm{RMS} = \\sqrt{\\overline{e^2}}, \\qquad \\mathrm{bias} = \\bar e .

TIC and fit % are the definitions of :mod:`aerosid.estimation.metrics` (TIC
below 0.25–0.3 is usually judged adequate, Jategaonkar 2015 sec. 11.3; fit % is
MATLAB's ``compare`` measure reported by the UAV study). R² is the coefficient
of determination of Klein & Morelli (2006) eq. 5.62 applied to the model output.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerosid.errors import EstimationError
from aerosid.estimation.metrics import fit_percent, theil_inequality

__all__ = [
    "METRIC_NAMES",
    "fit_metrics",
    "fit_percent",
    "r_squared",
    "residual_bias",
    "residual_rms",
    "result_metrics",
    "theil_inequality",
]

#: the keys of :func:`fit_metrics`, in table order
METRIC_NAMES = ("tic", "fit_percent", "r_squared", "rms", "bias")


def _pair(y_model, y_measured, where: str) -> tuple[np.ndarray, np.ndarray]:
    ys = np.asarray(y_model, dtype=np.float64)
    ym = np.asarray(y_measured, dtype=np.float64)
    ys = ys[:, None] if ys.ndim == 1 else ys
    ym = ym[:, None] if ym.ndim == 1 else ym
    if ys.ndim != 2 or ys.shape != ym.shape:
        raise EstimationError(f"{where}: model outputs {ys.shape} and measured outputs "
                              f"{ym.shape} must have the same shape (N, n_outputs)")
    if ys.shape[0] < 2:
        raise EstimationError(f"{where}: need at least 2 samples, got {ys.shape[0]}")
    if not (np.all(np.isfinite(ys)) and np.all(np.isfinite(ym))):
        raise EstimationError(f"{where}: outputs contain NaN or inf")
    return ys, ym


def r_squared(y_model, y_measured) -> np.ndarray:
    """Coefficient of determination ``1 − Σe² / Σ(z − z̄)²`` per column (NaN for constant z)."""
    ys, ym = _pair(y_model, y_measured, "r_squared")
    den = np.sum((ym - ym.mean(axis=0)) ** 2, axis=0)
    num = np.sum((ym - ys) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, 1.0 - num / den, np.nan)


def residual_rms(y_model, y_measured) -> np.ndarray:
    """Root mean square of the residuals ``z − y`` per column [output unit]."""
    ys, ym = _pair(y_model, y_measured, "residual_rms")
    return np.sqrt(np.mean((ym - ys) ** 2, axis=0))


def residual_bias(y_model, y_measured) -> np.ndarray:
    """Mean of the residuals ``z − y`` per column [output unit]."""
    ys, ym = _pair(y_model, y_measured, "residual_bias")
    return np.mean(ym - ys, axis=0)


def fit_metrics(y_model, y_measured, names: Sequence[str] | None = None
                ) -> dict[str, dict[str, float]]:
    """All metrics of :data:`METRIC_NAMES` per output.

    Parameters
    ----------
    y_model, y_measured : array_like, shape (N, n_outputs)
        Model and measured outputs (SI units).
    names : sequence of str, optional
        Output names (default ``y1, y2, ...``).

    Returns
    -------
    dict
        ``{output: {'tic', 'fit_percent', 'r_squared', 'rms', 'bias'}}``.

    Examples
    --------
    >>> m = fit_metrics([1.0, 2.0, 3.0], [1.0, 2.0, 4.0], ["q"])
    >>> round(m["q"]["r_squared"], 4)
    0.8571
    """
    ys, ym = _pair(y_model, y_measured, "fit_metrics")
    names = tuple(names) if names is not None else tuple(f"y{i + 1}" for i in range(ys.shape[1]))
    if len(names) != ys.shape[1]:
        raise EstimationError(f"fit_metrics: {len(names)} names for {ys.shape[1]} outputs")
    cols = (theil_inequality(ys, ym), fit_percent(ys, ym), r_squared(ys, ym),
            residual_rms(ys, ym), residual_bias(ys, ym))
    return {n: {k: float(c[i]) for k, c in zip(METRIC_NAMES, cols, strict=True)}
            for i, n in enumerate(names)}


def result_metrics(result) -> dict[str, dict[str, float]]:
    """:func:`fit_metrics` of an :class:`~aerosid.estimation.EstimationResult`, all maneuvers."""
    ym = np.concatenate([m.measured for m in result.maneuvers])
    ys = np.concatenate([m.simulated for m in result.maneuvers])
    return fit_metrics(ys, ym, result.outputs)
