"""JAX as aerosid uses it: every module that computes with JAX imports it from here.

Importing this module switches JAX to float64 (``jax_enable_x64``) before any
array is made, so that the rest of aerosid (and ``import aerosid.models``) can
stay free of the JAX import until a model is actually simulated.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

jax.config.update("jax_enable_x64", True)

__all__ = ["jax", "jnp"]
