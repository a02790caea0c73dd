"""The case files' models: the airship study's linear models started at the a priori model.

``[model] source = "model.py:longitudinal"`` (options ``reduced``, ``sin_theta``, ``u0``,
``heaviness``) or ``"model.py:lateral"``: the linear models of
:mod:`aerosid.models.airship` with every derivative starting at the linearisation of the
nominal nonlinear Lotte model at that trim (the study's a priori model, Table C.2).
"""

from __future__ import annotations

from aerosid import model_factory
from aerosid.analysis.airship import lotte_a_priori, study_derivatives
from aerosid.models.airship import airship_lateral, airship_longitudinal


@model_factory
def longitudinal(*, u0: float = 9.5, heaviness: float = 0.98, reduced: bool = False,
                 sin_theta: bool = False):
    """Longitudinal model (full, or ``reduced`` with surge decoupled; ``sin_theta``: eq. 6.5)."""
    trim = lotte_a_priori(float(u0), float(heaviness))
    return airship_longitudinal(study_derivatives(trim), u0=float(trim.x[0][0]),
                                reduced=reduced, sin_theta=sin_theta,
                                name="Lotte longitudinal" + (" (reduced)" if reduced else ""))


@model_factory
def lateral(*, u0: float = 9.5, heaviness: float = 0.98):
    """Lateral-directional model (eqs. 3.13-3.16)."""
    trim = lotte_a_priori(float(u0), float(heaviness))
    return airship_lateral(study_derivatives(trim, 0, "lateral"),
                           name="Lotte lateral-directional")
