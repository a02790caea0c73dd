"""JAX as aerosid uses it: every module that computes with JAX imports it from here.

Importing this module switches JAX to float64 (``jax_enable_x64``) before any
array is made, so that the rest of aerosid (and ``import aerosid.models``) can
stay free of the JAX import until a model is actually simulated.

:func:`stored_jit` keeps a compiled kernel in the store of
:mod:`aerosid.models._store` (when one is set), so that a later process neither
traces, lowers nor compiles it again. :class:`StoredJit` does so for every
argument shape a kernel meets, and :func:`structure_digest` keys a stored kernel
on what it traces.
"""

from __future__ import annotations

import contextlib
import functools
import math
import weakref

import jax
import jax.numpy as jnp
import numpy as np

from aerosid.models._store import get_store

jax.config.update("jax_enable_x64", True)

__all__ = ["Jit", "StoredJit", "cpu_options", "jax", "jnp", "known_options", "stored_jit",
           "structure_digest"]

#: what a kernel that could not be serialised is stored as (so that it is not tried again)
_NOT_EXPORTABLE = b""
#: the tags of a stored kernel, a compiled executable: without custom calls, or with
#: custom calls (LAPACK's, whose kernels are initialised before it is loaded)
_EXECUTABLE, _WITH_CUSTOM_CALLS = b"X", b"L"
#: the version of the stored form, part of every key (entries of another form are not read)
_FORM = "executable-3"


def stored_jit(fn, args, key, **jit_options):
    """``jax.jit(fn)`` for arguments shaped like ``args``, through the kernel store.

    Parameters
    ----------
    fn : callable
        The kernel (positional array arguments only).
    args : sequence of arrays
        Example arguments (their shapes and dtypes are the compiled signature).
    key : callable
        ``key() -> str``: a digest of everything the traced kernel depends on
        (called only when a store is set).
    **jit_options
        Passed on to :func:`jax.jit` (``compiler_options``: dropped where this XLA
        does not know one of them, :func:`known_options`).

    Returns
    -------
    callable
        The jitted kernel; ``jax.jit(fn)`` itself (:class:`Jit`) when no store is set or the
        compiled kernel cannot be serialised (remembered in the store, so a later
        process does not try again). The kernel is stored compiled
        (:mod:`jax.experimental.serialize_executable`), so that a later process
        neither traces, lowers nor compiles it; before one with custom calls is
        loaded, JAX's LAPACK kernels are initialised (as lowering it would). It is
        what ``jax.jit(fn)`` compiles, so the numbers are the same.
    """
    store = get_store()
    if store is None:
        return Jit(fn, **jit_options)
    name = _stored_name(key(), jit_options)
    kernel = _IN_USE.get((store, name))
    if kernel is None:
        kernel = _load(store.load(name), fn, jit_options)
    if kernel is None:
        kernel, data = _compile(fn, args, jit_options)
        store.save(name, data)
    _IN_USE[store, name] = kernel
    return kernel


#: the kernels of the store that live in this process, by (store, name): simulators of one
#: structure (the airship's stabilised ones of two gains) share one, loaded once
_IN_USE: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def _stored_name(key: str, jit_options) -> str:
    """The store's name of a kernel: ``key`` with what else its compiled code depends on
    (the options, XLA's flags, the host's processor)."""
    import hashlib
    import os
    import platform

    parts = (key, _FORM, repr(sorted(jit_options.get("compiler_options", {}).items())),
             os.environ.get("XLA_FLAGS", ""), platform.machine(), _cpu_flags())
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


@functools.cache
def _cpu_flags() -> str:
    """The processor's feature flags (Linux), else its name: a compiled kernel may use them."""
    import platform

    try:
        with open("/proc/cpuinfo") as f:
            return next((line for line in f if line.startswith("flags")), platform.processor())
    except OSError:
        return platform.processor()


def _load(data, fn, jit_options):
    """The kernel of a store entry, or None when there is none or it cannot be read."""
    if data is None:
        return None
    if data == _NOT_EXPORTABLE:
        return Jit(fn, **jit_options)
    tag, body = data[:1], data[1:]
    if tag not in (_EXECUTABLE, _WITH_CUSTOM_CALLS):
        return None
    try:
        import pickle

        from jax.experimental.serialize_executable import deserialize_and_load

        if tag == _WITH_CUSTOM_CALLS:
            from jax._src.lax.linalg import initialize_lapack

            initialize_lapack()
        return _Executable(deserialize_and_load(*pickle.loads(body)), fn, jit_options)
    except Exception:  # written by another JAX version, damaged, or LAPACK's set-up moved
        return None


def _compile(fn, args, jit_options):
    """(kernel, store entry) of ``fn`` traced and compiled for ``args``."""
    lowered = jax.jit(fn, **jit_options).trace(*args).lower()
    with _outside_jax_cache():
        try:
            compiled = lowered.compile()
        except jax.errors.JaxRuntimeError:
            known = known_options(jit_options)
            if known == jit_options:
                raise
            jit_options = known
            lowered = jax.jit(fn, **jit_options).trace(*args).lower()
            compiled = lowered.compile()
    kernel = _Executable(compiled, fn, jit_options)
    try:
        import pickle

        from jax.experimental.serialize_executable import serialize

        tag = _WITH_CUSTOM_CALLS if "custom_call" in lowered.as_text() else _EXECUTABLE
        return kernel, tag + pickle.dumps(serialize(compiled))
    except Exception:  # an executable that cannot be serialised
        return kernel, _NOT_EXPORTABLE


@contextlib.contextmanager
def _outside_jax_cache():
    """JAX's persistent compilation cache does not keep what is compiled inside (the store
    keeps it: a second copy would cost its writing, about 0.1 s for a moments pass)."""
    name = "jax_persistent_cache_min_compile_time_secs"
    before = getattr(jax.config, name)
    jax.config.update(name, math.inf)
    try:
        yield
    finally:
        jax.config.update(name, before)


class _Executable:
    """A compiled kernel; called with arguments of other types (a Python scalar, a weakly
    typed array) it is ``jax.jit(fn)``, which takes them as they are."""

    def __init__(self, compiled, fn, jit_options):
        self._compiled, self._fn, self._options = compiled, fn, jit_options
        self._jit = None

    def __call__(self, *args):
        try:
            return self._compiled(*args)
        except TypeError:  # the arguments' types differ from the compiled ones
            if self._jit is None:
                self._jit = Jit(self._fn, **self._options)
            return self._jit(*args)


class Jit:
    """``jax.jit(fn, **jit_options)``, less compiler options this XLA does not know.

    The options are tried on the kernel's own first compilation; only where it fails
    is a trivial kernel compiled with them (:func:`known_options`), and where that fails
    too (an XLA that lacks one of them) the kernel is ``jax.jit`` without them. So a
    process spends no compilation on trying options that work.

    Attributes
    ----------
    jit : jax.stages.Wrapped
        The ``jax.jit`` function in use.
    """

    def __init__(self, fn, **jit_options):
        self._fn, self._options = fn, jit_options
        self.jit = jax.jit(fn, **jit_options)

    def __call__(self, *args, **kwargs):
        try:
            return self.jit(*args, **kwargs)
        except jax.errors.JaxRuntimeError:
            known = known_options(self._options)
            if known == self._options:
                raise
            self._options, self.jit = known, jax.jit(self._fn, **known)
            return self.jit(*args, **kwargs)


def cpu_options(options: dict) -> dict | None:
    """XLA's ``options`` where the backend is the CPU, else None.

    Parameters
    ----------
    options : dict
        ``compiler_options`` for :func:`jax.jit` (XLA flag names to values).

    Returns
    -------
    dict or None
        ``options`` itself, or None on another backend. An XLA that lacks one of them
        compiles without them (:func:`stored_jit`, :class:`Jit`, :func:`known_options`).
    """
    return dict(options) if jax.default_backend() == "cpu" else None


def known_options(jit_options: dict) -> dict:
    """``jit_options`` without ``compiler_options`` where a trivial kernel does not compile
    with them (an XLA that lacks one of them), else as they are."""
    options = jit_options.get("compiler_options")
    if not options or _known(tuple(sorted(options.items()))):
        return jit_options
    return {k: v for k, v in jit_options.items() if k != "compiler_options"}


@functools.cache
def _known(items: tuple) -> bool:
    """True when a trivial kernel compiles with these XLA options."""
    try:
        jax.jit(lambda v: v + 1, compiler_options=dict(items)).lower(0.0).compile()
    except (TypeError, jax.errors.JaxRuntimeError):
        return False
    return True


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
        self._plain = Jit(fn, static_argnames=static_argnames, **jit_options)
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
