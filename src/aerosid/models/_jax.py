"""JAX as aerosid uses it: every module that computes with JAX imports it from here.

Importing this module switches JAX to float64 (``jax_enable_x64``) before any
array is made, so that the rest of aerosid (and ``import aerosid.models``) can
stay free of the JAX import until a model is actually simulated.

:func:`stored_jit` compiles a kernel through a serialised :mod:`jax.export`
module kept in the store of :mod:`aerosid.models._store` (when one is set), so
that a later process neither traces nor, with JAX's persistent compilation
cache, compiles it again. :class:`StoredJit` does so for every argument shape a
kernel meets, and :func:`structure_digest` keys a stored kernel on what it traces.
"""

from __future__ import annotations

import functools
import threading

import jax
import jax.numpy as jnp
import numpy as np

from aerosid.models._store import get_store

jax.config.update("jax_enable_x64", True)

__all__ = ["StoredJit", "cpu_options", "jax", "jnp", "stored_jit", "structure_digest"]

#: what a kernel that could not be exported is stored as (so that it is not tried again)
_NOT_EXPORTABLE = b""


def stored_jit(fn, args, key, **jit_options):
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
    **jit_options
        Passed on to :func:`jax.jit` (``compiler_options``).

    Returns
    -------
    callable
        The jitted kernel; ``jax.jit(fn)`` itself when no store is set or the
        kernel cannot be exported (flatbuffers missing, a custom call JAX does not
        export: remembered in the store, so a later process does not try again).
        The exported module is the one ``jax.jit(fn)`` compiles, so the numbers
        are the same.
    """
    store = get_store()
    if store is None:
        return jax.jit(fn, **jit_options)
    name = key()
    data = store.load(name)
    if data == _NOT_EXPORTABLE:
        return jax.jit(fn, **jit_options)
    exported = None
    if data is not None:
        try:
            exported = jax.export.deserialize(bytearray(data))
        except Exception:  # written by another JAX version or damaged: trace again
            exported = None
    if exported is None:
        try:
            exported = jax.export.export(jax.jit(fn))(*args)
            data = bytes(exported.serialize())
        except Exception:  # flatbuffers missing, or a kernel JAX cannot export
            store.save(name, _NOT_EXPORTABLE)
            return jax.jit(fn, **jit_options)
        store.save(name, data)
    kernel = jax.jit(exported.call, **jit_options)
    if b"custom_call" in data:
        return kernel
    return functools.partial(_without_lapack, kernel)


# Lowering an exported module on CPU first initialises JAX's LAPACK kernels, which imports
# scipy.linalg (about 0.3 s CPU) whether the module calls LAPACK or not. A kernel whose
# serialised module has no custom call at all (no LAPACK either) is called with that
# initialisation skipped; any other lowering initialises as before.
_LOWERING = threading.local()


def _without_lapack(kernel, *args):
    """``kernel(*args)``, its lowering (if it happens now) not initialising LAPACK."""
    _LOWERING.lapack_free = True
    try:
        return kernel(*args)
    finally:
        _LOWERING.lapack_free = False


def _skip_lapack_when_free() -> None:
    """Wrap jax.export's backend initialisation so that :func:`_without_lapack` can skip it."""
    try:
        from jax._src.export import _export

        initialise = _export._ensure_backends_initialized
    except (ImportError, AttributeError):  # another JAX: the initialisation stays as it is
        return

    def ensure(platforms):
        if not getattr(_LOWERING, "lapack_free", False):
            initialise(platforms)

    _export._ensure_backends_initialized = ensure


_skip_lapack_when_free()


def cpu_options(options: dict) -> dict | None:
    """XLA's ``options`` where the backend is the CPU and this jax/XLA knows them, else None.

    Parameters
    ----------
    options : dict
        ``compiler_options`` for :func:`jax.jit` (XLA flag names to values).

    Returns
    -------
    dict or None
        ``options`` itself, or None on another backend or where compiling a trivial
        kernel with them fails (an XLA that lacks one of them).
    """
    return _known_cpu_options(tuple(sorted(options.items())))


@functools.cache
def _known_cpu_options(items: tuple) -> dict | None:
    if jax.default_backend() != "cpu":
        return None
    options = dict(items)
    try:
        jax.jit(lambda v: v + 1, compiler_options=options).lower(0.0).compile()
    except (TypeError, jax.errors.JaxRuntimeError):
        return None
    return options


class StoredJit:
    """``jax.jit(fn, static_argnames=...)`` whose compiled kernels go through the kernel store.

    Called as ``kernel(*arrays, **static)``: with a store set (:mod:`aerosid.models._store`)
    each combination of argument shapes, dtypes and static values gets its own
    :func:`stored_jit` kernel, keyed ``key(signature, static)`` (``signature``: the
    arguments' ``(shape, dtype)``); without one, or when called with tracers
    (inside another transformation, which an exported module does not support),
    it is plain ``jax.jit``. The numbers are the same either way.

    Parameters
    ----------
    fn : callable
        ``fn(*arrays, **static)``.
    key : callable
        ``key(signature, static) -> str``: a digest of everything the traced kernel
        depends on beyond the arguments' shapes (see :func:`structure_digest`).
    static_argnames : tuple of str
        The keyword arguments that are static (hashable), passed on to ``key``.
    **jit_options
        Passed on to :func:`jax.jit` (``compiler_options``).
    """

    def __init__(self, fn, key, static_argnames: tuple[str, ...] = (), **jit_options):
        self._fn, self._key, self._options = fn, key, jit_options
        self._plain = jax.jit(fn, static_argnames=static_argnames, **jit_options)
        self._kernels: dict = {}

    def __call__(self, *args, **static):
        if get_store() is None or any(isinstance(a, jax.core.Tracer) for a in args):
            return self._plain(*args, **static)
        signature = tuple((np.shape(a), str(_dtype(a))) for a in args)
        sig = (signature, tuple(sorted(static.items())))
        kern = self._kernels.get(sig)
        if kern is None:
            specs = [jax.ShapeDtypeStruct(s, d) for s, d in signature]
            kern = self._kernels[sig] = stored_jit(
                functools.partial(self._fn, **static), specs,
                lambda: self._key(signature, sig[1]), **self._options)
        return kern(*args)


def _dtype(a):
    """The dtype JAX gives the array ``a`` (float64 and int64 kept: x64 is on)."""
    return a.dtype if hasattr(a, "dtype") else jnp.asarray(a).dtype


def structure_digest(parts, traced=(), modules=()) -> str:
    """A digest of everything a traced kernel depends on, to key it in the kernel store.

    Parameters
    ----------
    parts : iterable of str
        Descriptions of the kernel (its name, layout, options, argument shapes).
    traced : iterable of (callable, args)
        Functions the kernel calls (a model's ``f`` and ``h``): their jaxprs at
        ``args``, with the values of the array constants they close over.
    modules : iterable of str
        Modules whose code the kernel traces (their source enters the digest).

    Returns
    -------
    str
        SHA-256 hex digest, also over the JAX, jaxlib and aerosid versions and the backend.
    """
    import hashlib
    import importlib
    import inspect

    import jaxlib

    from aerosid import __version__

    digest = hashlib.sha256()
    for part in (*parts, jax.__version__, jaxlib.__version__, __version__,
                 jax.default_backend()):
        digest.update(str(part).encode() + b"\0")
    for fn, args in traced:
        closed = jax.make_jaxpr(fn)(*args)
        digest.update(str(closed.jaxpr).encode() + b"\0")
        for const in closed.consts:
            digest.update(np.asarray(const).tobytes() + b"\0")
    for module in modules:
        digest.update(inspect.getsource(importlib.import_module(module)).encode() + b"\0")
    return digest.hexdigest()
