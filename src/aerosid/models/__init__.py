"""Models layer: model definitions, the vehicle library, simulation and sensitivities.

JAX runs in float64 throughout aerosid (:mod:`aerosid.models._jax` switches it
on). The names below are imported on first use, so that the pure-Python parts
(:mod:`aerosid.models.parameters`) do not pull in JAX. The simulation function
is ``aerosid.simulate`` (here ``aerosid.models.simulate`` is its module).
"""

from __future__ import annotations

from aerosid._lazy import lazy_exports

_LAZY = {
    "LinearModel": "aerosid.models.linear",
    "Model": "aerosid.models.model",
    "Simulator": "aerosid.models.simulate",
}

__all__ = ["LinearModel", "Model", "Simulator"]

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
