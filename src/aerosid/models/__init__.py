"""Models layer: model definitions, the vehicle library, simulation and sensitivities.

JAX runs in float64 throughout aerosid; importing this package enables it.
"""

from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)

from aerosid.models.linear import LinearModel  # noqa: E402
from aerosid.models.model import Model  # noqa: E402
from aerosid.models.simulate import Simulator, simulate  # noqa: E402

__all__ = ["LinearModel", "Model", "Simulator", "simulate"]
