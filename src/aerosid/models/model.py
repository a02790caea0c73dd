"""The nonlinear model: named states, inputs, outputs and parameters around two JAX functions.

A model is continuous time,

.. math::

    \\dot x = f(t, x, u, p), \\qquad y = h(t, x, u, p),

with ``x`` and ``u`` arrays in the declared order and ``p`` a mapping from
parameter names to (JAX) scalars. ``f`` and ``h`` must be written with
``jax.numpy`` so that aerosid can compile and differentiate them; constants may
be closed over. A model with no states (pure output equations, as in
regression through the output-error method) is allowed: ``f`` is then never
called.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.errors import ModelError

__all__ = ["Model", "check_names"]


def check_names(kind: str, names: Sequence[str], *, model: str = "model") -> tuple[str, ...]:
    """Validate a list of unique, non-empty string names; return it as a tuple."""
    if isinstance(names, str):
        raise ModelError(f"{model}: {kind} must be a list of names, not the string {names!r}")
    out = tuple(names)
    for n in out:
        if not isinstance(n, str) or not n:
            raise ModelError(f"{model}: {kind} contains an invalid name {n!r}")
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise ModelError(f"{model}: duplicate {kind} {dup}")
    return out


@dataclass(frozen=True, eq=False)
class Model:
    """A continuous-time (nonlinear) model.

    Parameters
    ----------
    states, inputs, outputs : sequence of str
        Names in array order. ``states`` may be empty.
    parameters : mapping of str to float
        Parameter names and their nominal (start) values.
    f : callable ``f(t, x, u, p) -> xdot``
        State equations in ``jax.numpy``; ``xdot`` has shape ``(n_states,)``.
    h : callable ``h(t, x, u, p) -> y``
        Output equations in ``jax.numpy``; ``y`` has shape ``(n_outputs,)``.
    name : str, optional
        A label used in messages and reports.
    description : str, optional
        Free text (equations, provenance).
    units : mapping of str to str, optional
        SI unit of states, inputs, outputs and parameters by name (``'rad/s'``,
        ``'1/s^2'``, ``''`` for dimensionless; see :func:`aerosid.units.unit_powers`).
        Shown next to the values in tables and reports; names without a unit
        are shown without one.

    Notes
    -----
    Models compare by identity: the compiled simulation of a model is cached on
    the object and reused for every call with the same data shapes.
    """

    states: Sequence[str]
    inputs: Sequence[str]
    outputs: Sequence[str]
    parameters: Mapping[str, float]
    f: Callable[..., Any] | None
    h: Callable[..., Any]
    name: str = "model"
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "states", check_names("states", self.states, model=self.name))
        set_(self, "inputs", check_names("inputs", self.inputs, model=self.name))
        set_(self, "outputs", check_names("outputs", self.outputs, model=self.name))
        if not self.outputs:
            raise ModelError(f"{self.name}: a model needs at least one output")
        params = {}
        for k, v in dict(self.parameters).items():
            try:
                params[str(k)] = float(v)
            except (TypeError, ValueError):
                raise ModelError(
                    f"{self.name}: parameter {k!r} has non-numeric value {v!r}") from None
        clash = set(params) & (set(self.states) | set(self.inputs))
        if clash:
            raise ModelError(f"{self.name}: names used both as parameter and state/input: {clash}")
        set_(self, "parameters", MappingProxyType(params))
        set_(self, "metadata", MappingProxyType(dict(self.metadata)))
        set_(self, "units", MappingProxyType(self._checked_units(dict(self.units or {}))))
        if self.states and not callable(self.f):
            raise ModelError(f"{self.name}: a model with states needs a callable f(t, x, u, p)")
        if not callable(self.h):
            raise ModelError(f"{self.name}: h(t, x, u, p) must be callable")

    def _checked_units(self, units: dict) -> dict[str, str]:
        from aerosid.units import format_unit, unit_powers

        known = {*self.states, *self.inputs, *self.outputs, *self.parameters}
        unknown = sorted(set(units) - known)
        if unknown:
            raise ModelError(f"{self.name}: units given for unknown name(s) {unknown}")
        out = {}
        for k, v in units.items():
            if not isinstance(v, str):
                raise ModelError(f"{self.name}: unit of {k!r} must be a string, got {v!r}")
            out[k] = format_unit(unit_powers(v, where=f"{self.name}, {k}"))
        return out

    def unit(self, name: str) -> str | None:
        """SI unit of a state, input, output or parameter (None when not declared)."""
        return self.units.get(name)

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(self.parameters)

    def evaluate(self, t, x, u, p=None):
        """Return ``(xdot, y)`` at one point (numpy in, numpy out), for checks and trim."""
        pp = dict(self.parameters)
        pp.update(p or {})
        x = np.asarray(x, dtype=np.float64)
        u = np.asarray(u, dtype=np.float64)
        xdot = np.asarray(self.f(t, x, u, pp)) if self.states else np.zeros(0)
        return xdot, np.asarray(self.h(t, x, u, pp))

    def __repr__(self) -> str:
        return (
            f"Model({self.name!r}: states={list(self.states)}, inputs={list(self.inputs)}, "
            f"outputs={list(self.outputs)}, {len(self.parameters)} parameters)"
        )
