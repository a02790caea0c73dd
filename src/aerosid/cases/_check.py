"""Small validators of case-file values: each error names the file, table and key.

Used by :mod:`aerosid.cases.schema` and by the method adapters for their own
tables. Nothing here imports numpy, JAX or SciPy.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aerosid.errors import CaseFileError

__all__ = ["Where", "check_registration", "check_signature_options", "did_you_mean",
           "resolve_target"]


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_registration(kind: str, name, target) -> None:
    """Registry entries: ``name`` an identifier, ``target`` a function or ``"module:function"``."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"{kind} name {name!r} must be an identifier")
    if not callable(target) and not (isinstance(target, str) and target.count(":") == 1):
        raise ValueError(f"{kind} {name!r}: {target!r} must be 'module:function' or a function")


def resolve_target(target: str | Callable) -> Callable:
    """The function ``target`` names (``"module:function"`` imported on first use)."""
    if callable(target):
        return target
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class Where:
    """A place in a case file: the file and the table (``"data"``, ``"stage 2"``, ...)."""

    path: Path
    table: str = ""

    def at(self, table: str) -> Where:
        """The same file, another table."""
        return Where(self.path, table)

    def error(self, key: str | None, message: str) -> CaseFileError:
        """A :class:`CaseFileError` ``"FILE: [table] key: message"``."""
        where = " ".join(w for w in (f"[{self.table}]" if self.table else "", key or "") if w)
        return CaseFileError(f"{self.path}: {where}: {message}" if where
                             else f"{self.path}: {message}")

    # ------------------------------------------------------------------ value checks
    def keys(self, table: Mapping, allowed: Iterable[str]) -> None:
        """Reject keys of ``table`` not in ``allowed`` (with the closest allowed one)."""
        allowed = sorted(allowed)
        for key in table:
            if key not in allowed:
                raise self.error(key, f"unknown key{did_you_mean(key, allowed)}; "
                                      f"allowed: {', '.join(allowed)}")

    def mapping(self, value, key: str) -> dict:
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a table, got {_show(value)}")
        return dict(value)

    def string(self, value, key: str, *, choices: Iterable[str] | None = None) -> str:
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {_show(value)}")
        if choices is not None:
            choices = sorted(choices)
            if value not in choices:
                raise self.error(key, f"{value!r} is not one of {', '.join(choices)}"
                                      f"{did_you_mean(value, choices)}")
        return value

    def boolean(self, value, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {_show(value)}")
        return value

    def number(self, value, key: str, *, finite: bool = True, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"must be a number, got {_show(value)}")
        value = float(value)
        if math.isnan(value) or (finite and math.isinf(value)):
            raise self.error(key, f"must be a finite number, got {value}")
        if positive and not value > 0:
            raise self.error(key, f"must be positive, got {value:g}")
        return value

    def integer(self, value, key: str, *, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {_show(value)}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"must be at least {minimum}, got {value}")
        return value

    def strings(self, value, key: str, *, allow_empty: bool = True) -> tuple[str, ...]:
        if isinstance(value, str) or not isinstance(value, list) or not all(
                isinstance(v, str) for v in value):
            raise self.error(key, f"must be a list of strings, got {_show(value)}")
        if not allow_empty and not value:
            raise self.error(key, "must not be empty")
        return tuple(value)

    def string_table(self, value, key: str) -> dict[str, str]:
        table = self.mapping(value, key)
        for k, v in table.items():
            if not isinstance(v, str):
                raise self.error(f"{key}.{k}", f"must be a string, got {_show(v)}")
        return table


def _show(value) -> str:
    """A short description of a TOML value for error messages."""
    kind = {bool: "boolean", int: "integer", float: "number", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)
    text = repr(value)
    return f"{kind} {text if len(text) <= 40 else text[:37] + '...'}"


_TYPES = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def _type_ok(default, value) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, int | float) and not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    return True


def check_signature_options(where: Where, key: str, function: Callable,
                            options: Mapping[str, Any], *, skip: Iterable[str] = ()) -> None:
    """Check keyword ``options`` against ``function``'s signature.

    Unknown names raise with the closest accepted one; a value whose type does
    not match a number/boolean/string default (``rho = "dense"`` for
    ``rho=0.792``) raises naming the expected type.
    """
    params = inspect.signature(function).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    accepted = [n for n, p in params.items() if n not in set(skip)
                and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)]
    for name, value in options.items():
        if name not in accepted:
            raise where.error(f"{key}.{name}" if key else name,
                              f"not an option of {getattr(function, '__name__', function)}"
                              f"{did_you_mean(name, accepted)}; accepted: {', '.join(accepted)}")
        default = params[name].default
        if default is not inspect.Parameter.empty and default is not None \
                and not _type_ok(default, value):
            raise where.error(f"{key}.{name}" if key else name,
                              f"must be {_TYPES[type(default)]} (default {default!r}), "
                              f"got {_show(value)}")
