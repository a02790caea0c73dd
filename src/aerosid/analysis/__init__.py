"""Dynamic analysis: trim, linearisation, modal analysis and derivative conversion.

- :mod:`aerosid.analysis.modes` — eigenvalues, ωn, ζ, time constants, periods, scaled
  eigenvectors (magnitude/phase), modal control matrix S⁻¹B, named modes for aircraft
  and airships, root loci.
- :mod:`aerosid.analysis.derivatives` — dimensional ↔ nondimensional derivatives, airship
  apparent-mass relations (airship study Tables B.3-B.4).
"""

from aerosid.analysis.derivatives import (
    AirshipMass,
    FlightCondition,
    MassProperties,
    Reference,
    airship_force_derivatives,
    airship_stability_derivatives,
    coefficient_scale,
    to_dimensional,
    to_nondimensional,
)
from aerosid.analysis.modes import (
    CLASSIFIERS,
    ModalAnalysis,
    Mode,
    ModeClassifier,
    RootLocus,
    modal_analysis,
    root_locus,
    state_role,
)

__all__ = [
    "CLASSIFIERS",
    "AirshipMass",
    "FlightCondition",
    "MassProperties",
    "ModalAnalysis",
    "Mode",
    "ModeClassifier",
    "Reference",
    "RootLocus",
    "airship_force_derivatives",
    "airship_stability_derivatives",
    "coefficient_scale",
    "modal_analysis",
    "root_locus",
    "state_role",
    "to_dimensional",
    "to_nondimensional",
]
