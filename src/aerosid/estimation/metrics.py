"""Per-output fit metrics used in every estimation result.

.. math::

    \\mathrm{TIC} = \\frac{\\sqrt{\\tfrac1N\\sum (y_s - y_m)^2}}
                      {\\sqrt{\\tfrac1N\\sum y_s^2} + \\sqrt{\\tfrac1N\\sum y_m^2}}, \\qquad
    \\mathrm{fit} = 100\\left(1 - \\frac{\\lVert y_s - y_m\\rVert}
                      {\\lVert y_m - \\bar y_m\\rVert}\\right)\\ [\\%]

TIC = 0 is a perfect fit, TIC < 0.25–0.3 is usually judged adequate
(Jategaonkar 2015, sec. 11.3); fit % is MATLAB's ``compare`` measure (the UAV
study's Table 4). Both work column-wise on arrays of shape (N, n_outputs).
"""

from __future__ import annotations

import numpy as np

__all__ = ["fit_percent", "theil_inequality"]


def theil_inequality(y_model, y_measured) -> np.ndarray:
    """Theil inequality coefficient per column (0 perfect, 1 worst)."""
    ys = np.atleast_2d(np.asarray(y_model, dtype=float).T).T
    ym = np.atleast_2d(np.asarray(y_measured, dtype=float).T).T
    num = np.sqrt(np.mean((ys - ym) ** 2, axis=0))
    den = np.sqrt(np.mean(ys**2, axis=0)) + np.sqrt(np.mean(ym**2, axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, 0.0)


def fit_percent(y_model, y_measured) -> np.ndarray:
    """Normalised-RMS fit in percent per column, 100 (1 − ‖y_s − y_m‖ / ‖y_m − mean(y_m)‖)."""
    ys = np.atleast_2d(np.asarray(y_model, dtype=float).T).T
    ym = np.atleast_2d(np.asarray(y_measured, dtype=float).T).T
    num = np.linalg.norm(ys - ym, axis=0)
    den = np.linalg.norm(ym - ym.mean(axis=0), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, 100.0 * (1.0 - num / den), np.nan)
