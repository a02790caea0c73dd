"""Linear state-space models with named, parameterised matrix entries.

.. math::

    \\dot x = A x + B u + b_x, \\qquad y = C x + D u + b_y

Entries of A, B, C, D and of the bias vectors may be numbers, parameter names,
simple expressions of parameters (``"1 + Z_q"``) or callables ``p -> value``.
A ``LinearModel`` is a :class:`~aerosid.models.model.Model` (its ``f`` and
``h`` are built from the matrices) and additionally exposes
:meth:`LinearModel.matrices` for exact discretisation, modal analysis and the
filter-error method.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from aerosid.errors import ModelError
from aerosid.expressions import parse_expression
from aerosid.models._jax import jnp
from aerosid.models.model import Model, check_names

__all__ = ["LinearModel"]


def _grid(spec, rows: Sequence[str], cols: Sequence[str], label: str, model: str):
    """Parse a matrix spec (nested lists, or mapping ``(row, col) -> entry``) into expressions."""
    n, m = len(rows), len(cols)
    grid = [[parse_expression(0.0) for _ in range(m)] for _ in range(n)]
    if spec is None:
        return grid
    if isinstance(spec, Mapping):
        for key, entry in spec.items():
            if not (isinstance(key, tuple) and len(key) == 2):
                raise ModelError(
                    f"{model}: {label} keys must be (row, column) name pairs, got {key!r}")
            r, c = key
            if r not in rows or c not in cols:
                raise ModelError(
                    f"{model}: {label}[{r!r}, {c!r}] names an unknown row/column "
                    f"(rows {list(rows)}, columns {list(cols)})"
                )
            grid[rows.index(r)][cols.index(c)] = parse_expression(entry)
        return grid
    rows_spec = list(spec)
    if len(rows_spec) != n or any(len(list(r)) != m for r in rows_spec):
        raise ModelError(
            f"{model}: {label} must be {n} x {m} (rows {list(rows)}, columns {list(cols)})")
    return [[parse_expression(e) for e in r] for r in rows_spec]


def _vector(spec, rows: Sequence[str], label: str, model: str):
    if spec is None:
        return None
    if isinstance(spec, Mapping):
        return [row[0] for row in _grid({(k, "_"): v for k, v in spec.items()}, rows, ["_"],
                                        label, model)]
    vals = list(spec)
    if len(vals) != len(rows):
        raise ModelError(f"{model}: {label} must have {len(rows)} entries ({list(rows)})")
    return [parse_expression(v) for v in vals]


def _bias(entries, p, n: int):
    """Bias vector of parsed ``entries`` at ``p`` (zeros of length ``n`` when absent)."""
    if not entries:
        return jnp.zeros(n)
    return jnp.stack([jnp.asarray(e.evaluate(p), dtype=jnp.float64) for e in entries])


def mat_vec(M, v):
    """``M @ v`` as an elementwise product and sum: inside the simulation loops (with
    sensitivities and over maneuvers at once) XLA runs this far faster than a small dot.
    Also the stabilised simulation's correction ``K (z - y)``
    (:mod:`aerosid.models.simulate`)."""
    return (M * v[None, :]).sum(axis=1)


def _evaluate(grid, p):
    if not grid or not grid[0]:
        return jnp.zeros((len(grid), 0))
    return jnp.stack([jnp.stack([jnp.asarray(e.evaluate(p), dtype=jnp.float64) for e in row])
                      for row in grid])


def _lone_parameter(entry) -> str | None:
    """The parameter of an entry that is ``p`` or ``c ± p`` (unit of p = unit of the entry)."""
    if len(entry.names) != 1:
        return None
    (name,) = entry.names
    try:
        v = [float(entry.evaluate({name: x})) for x in (0.0, 1.0, 2.0)]
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    slope = v[1] - v[0]
    return name if abs(abs(slope) - 1.0) < 1e-12 and abs(v[2] - v[1] - slope) < 1e-12 else None


def _derived_units(grids, bx, by, states, inputs, outputs, units, model) -> dict[str, str]:
    """Parameter units from the units of the signals each entry connects (see LinearModel)."""
    from aerosid.units import unit_quotient

    def rate(s):
        return unit_quotient(units[s], "s") if s in units else None

    rows = {"A": [rate(s) for s in states], "B": [rate(s) for s in states],
            "C": [units.get(o) for o in outputs], "D": [units.get(o) for o in outputs]}
    cols = {"A": states, "B": inputs, "C": states, "D": inputs}
    found: dict[str, set] = {}

    def note(entry, unit):
        name = _lone_parameter(entry)
        if name is not None:
            found.setdefault(name, set()).add(unit)

    for key, grid in grids.items():
        for i, row in enumerate(grid):
            for j, entry in enumerate(row):
                col = cols[key][j]
                if rows[key][i] is None or col not in units:
                    note(entry, None)
                else:
                    note(entry, unit_quotient(rows[key][i], units[col]))
    for entries, row_units in ((bx, rows["A"]), (by, rows["C"])):
        for entry, unit in zip(entries or (), row_units, strict=False):
            note(entry, unit)
    return {n: next(iter(u)) for n, u in found.items() if len(u) == 1 and None not in u}


@dataclass(frozen=True, eq=False, init=False)
class LinearModel(Model):
    """Linear state-space model with named parameterised entries.

    Parameters
    ----------
    states, inputs, outputs : sequence of str
        Names in array order.
    A, B, C, D : nested lists or mapping ``(row_name, col_name) -> entry``, optional
        Matrix entries; missing matrices / entries are zero. An entry is a number,
        a parameter name, an expression such as ``"1 + Z_q"``, or ``callable(p)``.
    parameters : mapping of str to float
        Start values of every parameter named in the entries.
    state_bias, output_bias : list or mapping ``name -> entry``, optional
        Bias vectors ``b_x`` and ``b_y``.
    name, description : str, optional
    units : mapping of str to str, optional
        SI units of states, inputs, outputs (and of parameters, to override the
        derived ones). A parameter standing alone in an entry (or as ``c ± p``)
        gets the entry's unit: A[i, j] is [ẋ_i]/[x_j], B[i, j] [ẋ_i]/[u_j],
        C[i, j] [y_i]/[x_j], D[i, j] [y_i]/[u_j], b_x[i] [ẋ_i], b_y[i] [y_i]
        (``M_alpha``: (rad/s²)/rad = 1/s²). Parameters whose entries disagree or
        that enter scaled get no derived unit.

    Examples
    --------
    >>> m = LinearModel(states=["alpha", "q"], inputs=["de"], outputs=["alpha", "q"],
    ...                 A=[["Z_alpha", "1 + Z_q"], ["M_alpha", "M_q"]],
    ...                 B=[["Z_de"], ["M_de"]], C=[[1, 0], [0, 1]],
    ...                 parameters=dict(Z_alpha=-1.0, Z_q=0.0, M_alpha=-5.0, M_q=-2.0,
    ...                                 Z_de=-0.1, M_de=-8.0))
    >>> m.matrices()[0].shape
    (2, 2)
    """

    spec: Mapping[str, Any] = field(default_factory=dict)

    def __init__(self, *, states, inputs, outputs, parameters, A=None, B=None, C=None, D=None,
                 state_bias=None, output_bias=None, name="linear model", description="",
                 units=None):
        states = check_names("states", states, model=name)
        inputs = check_names("inputs", inputs, model=name)
        outputs = check_names("outputs", outputs, model=name)
        grids = {
            "A": _grid(A, states, states, "A", name),
            "B": _grid(B, states, inputs, "B", name),
            "C": _grid(C, outputs, states, "C", name),
            "D": _grid(D, outputs, inputs, "D", name),
        }
        bx = _vector(state_bias, states, "state_bias", name)
        by = _vector(output_bias, outputs, "output_bias", name)
        used = set()
        for g in [*grids.values(), [bx or []], [by or []]]:
            for row in g:
                for e in row:
                    used |= e.names
        missing = sorted(used - set(parameters))
        if missing:
            raise ModelError(f"{name}: entries use parameters without start values: {missing}")

        def matrices(p, keys="ABCD"):
            return tuple(_evaluate(grids[k], p) for k in keys)

        # f and h evaluate only the matrices they use: tracing the kernels' Runge-Kutta
        # stages costs one evaluation of the entries each
        def f(t, x, u, p):
            A_, B_ = matrices(p, "AB")
            return mat_vec(A_, x) + mat_vec(B_, u) + _bias(bx, p, len(states))

        def h(t, x, u, p):
            C_, D_ = matrices(p, "CD")
            return mat_vec(C_, x) + mat_vec(D_, u) + _bias(by, p, len(outputs))

        object.__setattr__(self, "spec", {"grids": grids, "state_bias": bx, "output_bias": by,
                                          "matrices": matrices})
        units = dict(units or {})
        derived = _derived_units(grids, bx, by, states, inputs, outputs, units, name)
        Model.__init__(self, states=states, inputs=inputs, outputs=outputs,
                       parameters=parameters, f=f, h=h, name=name, description=description,
                       units={**derived, **units})

    def matrices(self, p: Mapping[str, float] | None = None):
        """A, B, C, D evaluated at ``p`` (defaults: the start values), as JAX arrays."""
        pp = dict(self.parameters)
        pp.update(p or {})
        return self.spec["matrices"](pp)

    def biases(self, p: Mapping[str, float] | None = None):
        """State and output bias vectors ``(b_x, b_y)`` at ``p`` (zeros when absent)."""
        pp = dict(self.parameters)
        pp.update(p or {})
        return (_bias(self.spec["state_bias"], pp, self.n_states),
                _bias(self.spec["output_bias"], pp, self.n_outputs))
