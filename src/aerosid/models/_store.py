"""Where compiled JAX kernels are kept between processes: nowhere unless a caller sets a
store.

The numerical layers know no files: :func:`aerosid.models._jax.stored_jit` asks the
store set here (by the command line, :mod:`aerosid.cli._cache`) for a serialised
kernel by its key and hands it new ones. A store is any object with
``load(key) -> bytes | None`` and ``save(key, data)``. This module imports nothing,
so setting a store does not import JAX.
"""

from __future__ import annotations

_STORE = None


def set_store(store) -> None:
    """Use ``store`` for the kept kernels of this process (None: keep none)."""
    global _STORE
    _STORE = store


def get_store():
    """The store set by :func:`set_store`, or None."""
    return _STORE
