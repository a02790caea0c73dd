"""Safe arithmetic expressions of parameter names for matrix entries.

``LinearModel`` entries may be numbers, parameter names or simple expressions
such as ``"1 + Z_q"`` or ``"-g/V0 * cos(theta0)"``. They are parsed once with
:mod:`ast` into a small tree of allowed nodes (numbers, names, ``+ - * / **``,
unary minus and a few elementary functions) and evaluated with ``jax.numpy``;
nothing from a model or case file is ever passed to :func:`eval`.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from aerosid.errors import ModelError
from aerosid.models._jax import jnp

__all__ = ["Expression", "parse_expression"]

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_FUNCS = {"sin": jnp.sin, "cos": jnp.cos, "tan": jnp.tan, "exp": jnp.exp, "sqrt": jnp.sqrt,
          "abs": jnp.abs, "log": jnp.log}


@dataclass(frozen=True)
class Expression:
    """A parsed entry: ``evaluate(p)`` returns its value; ``names`` the parameters it uses."""

    text: str
    names: frozenset[str]
    _fn: Callable[[Mapping], object]

    def evaluate(self, p: Mapping):
        return self._fn(p)


def _compile(node, text: str, names: set[str]):
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        value = float(node.value)
        return lambda p: value
    if isinstance(node, ast.Name):
        names.add(node.id)
        key = node.id
        return lambda p: p[key]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        inner = _compile(node.operand, text, names)
        sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
        return lambda p: sign * inner(p)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        op = _BINOPS[type(node.op)]
        left, right = _compile(node.left, text, names), _compile(node.right, text, names)
        return lambda p: op(left(p), right(p))
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in _FUNCS and len(node.args) == 1 and not node.keywords):
        fn = _FUNCS[node.func.id]
        arg = _compile(node.args[0], text, names)
        return lambda p: fn(arg(p))
    raise ModelError(
        f"matrix entry {text!r}: only numbers, parameter names, + - * / **, unary minus and "
        f"{', '.join(sorted(_FUNCS))} are allowed"
    )


def parse_expression(entry) -> Expression:
    """Parse a matrix entry (number, name, expression string or callable ``p -> value``)."""
    if callable(entry):
        return Expression(getattr(entry, "__name__", "callable"), frozenset(), entry)
    if isinstance(entry, bool):
        raise ModelError(f"matrix entry {entry!r} is a boolean, not a number or name")
    if isinstance(entry, int | float):
        value = float(entry)
        return Expression(repr(value), frozenset(), lambda p: value)
    if not isinstance(entry, str):
        raise ModelError(f"matrix entry {entry!r} must be a number, a name or an expression")
    try:
        tree = ast.parse(entry.strip(), mode="eval")
    except SyntaxError:
        raise ModelError(f"matrix entry {entry!r} is not a valid expression") from None
    names: set[str] = set()
    fn = _compile(tree.body, entry, names)
    return Expression(entry, frozenset(names), fn)
