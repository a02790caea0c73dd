"""Dynamic analysis: trim, linearisation, modal analysis and derivative conversion.

- :mod:`aerosid.analysis.modes` — eigenvalues, ωn, ζ, time constants, periods, scaled
  eigenvectors (magnitude/phase), modal control matrix S⁻¹B, named modes for aircraft
  and airships, root loci.
- :mod:`aerosid.analysis.derivatives` — dimensional ↔ nondimensional derivatives, airship
  apparent-mass relations (airship study Tables B.3-B.4).
- :mod:`aerosid.analysis.trim` — trim of nonlinear models, exact JAX linearisation into
  A, B, C, D, longitudinal/lateral split (imported lazily: it needs JAX).
"""

from aerosid._lazy import lazy_exports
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

_LAZY = {
    "Linearisation": "aerosid.analysis.trim",
    "TrimResult": "aerosid.analysis.trim",
    "linearise": "aerosid.analysis.trim",
    "split_subsystems": "aerosid.analysis.trim",
    "trim": "aerosid.analysis.trim",
}

__all__ = [
    *_LAZY,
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

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
