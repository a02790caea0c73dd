"""Declaring a function a model factory: the only functions a case file may call.

A case file's ``[model] source`` names a function that builds the model; aerosid
calls it only when it carries the :func:`model_factory` mark, so a case file
cannot call an arbitrary function (``os:system``) by naming it. Every factory
of :mod:`aerosid.models.library` and :mod:`aerosid.models.kinematics` is marked;
a user's ``model.py`` next to a case file marks its own::

    from aerosid import model_factory

    @model_factory
    def build(*, scale: float = 1.0):
        ...
        return LinearModel(...)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

__all__ = ["is_model_factory", "model_factory"]

_MARK = "__aerosid_model_factory__"
F = TypeVar("F", bound=Callable)


def model_factory(function: F) -> F:
    """Mark ``function`` (keyword options -> :class:`~aerosid.models.Model`) as a model factory.

    The function is returned unchanged apart from the mark; case files may name it
    in ``[model] source`` and give its keyword arguments in ``[model] options``.
    """
    if not callable(function):
        raise TypeError(f"model_factory expects a function, got {function!r}")
    setattr(function, _MARK, True)
    return function


def is_model_factory(obj) -> bool:
    """True when ``obj`` was declared with :func:`model_factory`."""
    return callable(obj) and getattr(obj, _MARK, False) is True
