"""Safe arithmetic expressions of names: matrix entries of models, derived channels of cases.

An expression such as ``"1 + Z_q"``, ``"-g/V0 * cos(theta0)"`` or
``"p * b / (2 * V)"`` is parsed once with :mod:`ast` into a small tree of allowed
nodes — numbers, names, ``+ - * / **``, unary minus and the functions
``sin cos tan atan2 sqrt abs exp log`` — and evaluated on a mapping of values;
nothing is ever passed to :func:`eval`. Named constants (``pi`` and those given
to :func:`parse_expression`) are substituted at parse time. Functions work on
numbers, NumPy arrays (derived channels) and JAX arrays and tracers (model
matrices): each call uses ``jax.numpy`` when an argument is a JAX value and
NumPy otherwise, so this module imports no JAX.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from aerosid.errors import AerosidError, ModelError

__all__ = ["CONSTANTS", "FUNCTIONS", "Expression", "parse_expression"]

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
#: function name -> (NumPy/JAX attribute, number of arguments)
FUNCTIONS = {"sin": ("sin", 1), "cos": ("cos", 1), "tan": ("tan", 1), "exp": ("exp", 1),
             "sqrt": ("sqrt", 1), "abs": ("abs", 1), "log": ("log", 1),
             "atan2": ("arctan2", 2)}
#: constants every expression knows
CONSTANTS = {"pi": math.pi}


def _namespace(args):
    for a in args:
        if type(a).__module__.startswith(("jax", "jaxlib")):
            import jax.numpy as jnp

            return jnp
    return np


def _function(name: str):
    attr = FUNCTIONS[name][0]

    def call(*args):
        return getattr(_namespace(args), attr)(*args)

    return call


@dataclass(frozen=True)
class Expression:
    """A parsed expression: ``evaluate(values)`` returns its value; ``names`` the names it uses."""

    text: str
    names: frozenset[str]
    _fn: Callable[[Mapping], object]

    def evaluate(self, values: Mapping):
        """Value for ``values`` (name -> number or array; every name in :attr:`names`)."""
        return self._fn(values)


def _compile(node, text: str, names: set[str], constants: Mapping[str, float], fail):
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float) \
            and not isinstance(node.value, bool):
        value = float(node.value)
        return lambda p: value
    if isinstance(node, ast.Name):
        if node.id in constants:
            value = float(constants[node.id])
            return lambda p: value
        names.add(node.id)
        key = node.id
        return lambda p: p[key]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        inner = _compile(node.operand, text, names, constants, fail)
        sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
        return lambda p: sign * inner(p)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        op = _BINOPS[type(node.op)]
        left = _compile(node.left, text, names, constants, fail)
        right = _compile(node.right, text, names, constants, fail)
        return lambda p: op(left(p), right(p))
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in FUNCTIONS and not node.keywords
            and len(node.args) == FUNCTIONS[node.func.id][1]):
        fn = _function(node.func.id)
        args = [_compile(a, text, names, constants, fail) for a in node.args]
        if len(args) == 1:
            arg = args[0]
            return lambda p: fn(arg(p))
        a, b = args
        return lambda p: fn(a(p), b(p))
    raise fail(f"{text!r}: only numbers, names, + - * / **, unary minus and "
               f"{', '.join(sorted(FUNCTIONS))} (atan2 with two arguments) are allowed")


def parse_expression(entry, *, constants: Mapping[str, float] | None = None,
                     what: str = "matrix entry",
                     error: type[AerosidError] = ModelError) -> Expression:
    """Parse a number, name, expression string or callable ``values -> value``.

    Parameters
    ----------
    entry : float, str or callable
        The expression.
    constants : mapping, optional
        Named constants substituted at parse time (in addition to ``pi``).
    what : str
        What the expression is, for error messages (``"matrix entry"``,
        ``"derived channel phat"``).
    error : AerosidError subclass
        The error raised for a bad expression (default :class:`ModelError`).
    """
    def fail(message):
        return error(f"{what} {message}")

    if callable(entry):
        return Expression(getattr(entry, "__name__", "callable"), frozenset(), entry)
    if isinstance(entry, bool):
        raise fail(f"{entry!r} is a boolean, not a number or name")
    if isinstance(entry, int | float):
        value = float(entry)
        return Expression(repr(value), frozenset(), lambda p: value)
    if not isinstance(entry, str):
        raise fail(f"{entry!r} must be a number, a name or an expression")
    try:
        tree = ast.parse(entry.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise fail(f"{entry!r} is not a valid expression") from None
    names: set[str] = set()
    try:
        fn = _compile(tree.body, entry, names, {**CONSTANTS, **dict(constants or {})}, fail)
    except RecursionError:
        raise fail(f"{entry!r} is nested too deeply") from None
    return Expression(entry, frozenset(names), fn)
