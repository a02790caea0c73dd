"""Lazy re-exports for package ``__init__`` modules (PEP 562 ``__getattr__``).

Importing a package then stays cheap: a heavy sub-module (JAX, scipy) is loaded
only when one of its names is first used.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping


def lazy_exports(namespace: dict, lazy: Mapping[str, str]) -> tuple[Callable, Callable]:
    """``(__getattr__, __dir__)`` for a package whose names ``lazy`` map to modules.

    ``namespace`` is the package's ``globals()``; a resolved name is cached there.
    """
    package = namespace["__name__"]

    def __getattr__(name: str):
        module = lazy.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(namespace["__all__"])

    return __getattr__, __dir__
