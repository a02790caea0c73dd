"""JAX as aerosid uses it: every module that computes with JAX imports it from here.

Importing this module switches JAX to float64 (``jax_enable_x64``) before any
array is made, so that the rest of aerosid (and ``import aerosid.models``) can
stay free of the JAX import until a model is actually simulated.

:func:`stored_jit` compiles a kernel through a serialised :mod:`jax.export`
module kept in the store of :mod:`aerosid.models._store` (when one is set), so
that a later process neither traces nor, with JAX's persistent compilation
cache, compiles it again.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aerosid.models._store import get_store

jax.config.update("jax_enable_x64", True)

__all__ = ["jax", "jnp", "stored_jit"]


def stored_jit(fn, args, key):
    """``jax.jit(fn)`` for arguments shaped like ``args``, through the kernel store.

    Parameters
    ----------
    fn : callable
        The kernel (positional array arguments only).
    args : sequence of arrays
        Example arguments (their shapes and dtypes are the exported signature).
    key : callable
        ``key() -> str``: a digest of everything the traced kernel depends on
        (called only when a store is set).

    Returns
    -------
    callable
        The jitted kernel; ``jax.jit(fn)`` itself when no store is set or the
        kernel cannot be exported (flatbuffers missing, a custom call JAX does not
        export). The exported module is the one ``jax.jit(fn)`` compiles, so the
        numbers are the same.
    """
    store = get_store()
    if store is None:
        return jax.jit(fn)
    name = key()
    data = store.load(name)
    exported = None
    if data is not None:
        try:
            exported = jax.export.deserialize(bytearray(data))
        except Exception:  # written by another JAX version or damaged: trace again
            exported = None
    if exported is None:
        try:
            exported = jax.export.export(jax.jit(fn))(*args)
            store.save(name, bytes(exported.serialize()))
        except Exception:  # flatbuffers missing, or a kernel JAX cannot export
            return jax.jit(fn)
    return jax.jit(exported.call)
