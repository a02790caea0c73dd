"""Which parameters a model's outputs can depend on, read from the traced equations.

A sub-model of a staged estimation keeps every parameter of the full model, but
its outputs often cannot depend on some of them (the pitching-moment
coefficients in a stage that integrates α only). :func:`output_parameters`
finds those the outputs can reach: it traces one evaluation of ``f`` and ``h``
(their jaxpr) and follows, entry by entry, which states and parameters each
value is computed from, then closes over the state equations

.. math::

    D_x \\leftarrow D_x \\lor (F_x D_x), \\qquad D_y = H_p \\lor (H_x D_x),

with :math:`F_x, F_p, H_x, H_p` the entries of :math:`f` and :math:`h` formed
from the states and parameters, :math:`D_x` (starting at :math:`F_p`) the
parameters each state can depend on and :math:`D_y` those of each output. The
reading is conservative: an operation it does not follow entry by entry makes
each of its results depend on every entry of its operands, so a parameter it
calls unreachable is one no output is computed from — changing it leaves every
output unchanged to the last bit. A sub-model (measured states, selected outputs)
takes its rows and columns of :math:`F, H` from the model it was made from, whose
equations are traced once for all its sub-models.
"""

from __future__ import annotations

import weakref

import numpy as np
from jax.extend.core import Literal

from aerosid.models._jax import jax, jnp

__all__ = ["output_parameters", "state_parameters"]

#: operations whose result entry k is computed from entry k of each operand (or a scalar one)
_ELEMENTWISE = frozenset({
    "abs", "acos", "acosh", "add", "and", "asin", "asinh", "atan", "atan2", "atanh", "cbrt",
    "ceil", "clamp", "convert_element_type", "copy", "copy_p", "cos", "cosh", "div", "eq",
    "erf", "erfc", "exp", "exp2", "expm1", "floor", "ge", "gt", "integer_pow", "is_finite",
    "le", "log", "log1p", "logistic", "lt", "max", "min", "mul", "ne", "neg", "nextafter",
    "not", "or", "pow", "reduce_precision", "rem", "round", "rsqrt", "select_n", "sign", "sin",
    "sinh", "sqrt", "square", "stop_gradient", "sub", "tan", "tanh", "xor"})
#: model -> (D_x, D_y): the parameters each state and each output can depend on (read once
#: per model, for all its simulators)
_USED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: model -> (F, H) of one evaluation of its equations (:func:`_one_step`)
_STEP: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def output_parameters(model) -> frozenset[str]:
    """The parameters of ``model`` that some output can depend on.

    Parameters
    ----------
    model : Model
        A model with equations ``f`` (may be None without states) and ``h``.

    Returns
    -------
    frozenset of str
        Parameters reaching an output through ``h`` directly or through a state
        of ``f``; changing any other leaves the outputs of a simulation (its
        one-step integrators) unchanged to the last bit.
    """
    outputs = _dependence(model)[1]
    return frozenset(n for n, used in zip(model.parameter_names, outputs.any(axis=0),
                                          strict=True) if used)


def state_parameters(model) -> np.ndarray:
    """Which parameters each state of ``model`` can depend on (its initial state aside).

    Returns
    -------
    ndarray of bool, shape (n_states, n_parameters)
        ``D_x``: entry (i, j) False where state i of a simulation (its one-step integrators)
        from a fixed initial state is unchanged to the last bit by parameter j.
    """
    return _dependence(model)[0]


def _dependence(model) -> tuple[np.ndarray, np.ndarray]:
    """(D_x, D_y) of ``model``, read once."""
    found = _USED.get(model)
    if found is None:
        found = _USED[model] = _closed(*_one_step(model))
    return found


def _one_step(model) -> tuple[np.ndarray, np.ndarray]:
    """(F, H): the entries of one evaluation of ``f`` (n_states, n_states + n_parameters) and
    ``h`` (n_outputs, n_states + n_parameters) each computed from the states and parameters
    (columns: the states, then the parameters), read once per model. A sub-model made by
    :func:`~aerosid.models.transform.substitute_states` or
    :func:`~aerosid.models.transform.select_outputs` takes its rows and columns from those
    of the model it was made from (its measured states are inputs, computed from nothing), so
    that the seven stages of the UAV study trace the tail-sitter once, not seven times."""
    found = _STEP.get(model)
    if found is None:
        found = _STEP[model] = _made_from(model) or _traced(model)
    return found


def _made_from(model) -> tuple[np.ndarray, np.ndarray] | None:
    """(F, H) of a sub-model from those of the model it was made from (None for others)."""
    from aerosid.models.transform import made_from

    made = made_from(model)
    if made is None:
        return None
    origin, measured, outputs = made
    if tuple(origin.parameter_names) != tuple(model.parameter_names) or not origin.states:
        return None
    F, H = _one_step(origin)
    n_x = origin.n_states
    kept = [i for i, s in enumerate(origin.states) if s not in measured]
    columns = [*kept, *range(n_x, F.shape[1])]
    rows = [origin.outputs.index(o) for o in outputs]
    return F[np.ix_(kept, columns)], H[np.ix_(rows, columns)]


def _traced(model) -> tuple[np.ndarray, np.ndarray]:
    """(F, H) of :func:`_one_step` read from the traced equations."""
    names = tuple(model.parameter_names)
    n_x, n_p = model.n_states, len(names)

    def one_step(t, x, u, *values):  # traced as the kernels trace it: t, x, u abstract
        p = dict(zip(names, values, strict=True))
        dx = model.f(t, x, u, p) if model.states else jnp.zeros(0)
        return dx, model.h(t, x, u, p)

    closed = jax.make_jaxpr(one_step)(np.zeros(()), np.zeros(n_x), np.zeros(model.n_inputs),
                                      *np.zeros(n_p))
    n_s = n_x + n_p  # sources: the states, then the parameters
    eye = np.eye(n_s, dtype=bool)
    sources = [np.zeros(n_s, dtype=bool), eye[:n_x],
               np.zeros((model.n_inputs, n_s), dtype=bool), *eye[n_x:]]
    f_dep, h_dep = _read(closed.jaxpr, closed.consts, sources)
    return f_dep.reshape(n_x, n_s), h_dep.reshape(-1, n_s)


def _closed(f_dep, h_dep) -> tuple[np.ndarray, np.ndarray]:
    """(D_x, D_y), (n_states, n_parameters) and (n_outputs, n_parameters), closed over the
    state equations from one step's (F, H)."""
    n_x = f_dep.shape[0]
    states = f_dep[:, n_x:]                      # D_x: parameters each state depends on
    while True:
        grown = states | (f_dep[:, :n_x].astype(int) @ states.astype(int) > 0)
        if (grown == states).all():
            break
        states = grown
    outputs = h_dep[:, n_x:] | (h_dep[:, :n_x].astype(int) @ states.astype(int) > 0)
    return states, outputs


def _read(jaxpr, consts, deps) -> list[np.ndarray]:
    """Dependencies (bool, the value's shape plus one axis of sources) of ``jaxpr``'s outputs
    from those of its inputs ``deps``; ``consts`` its constants' values."""
    n_s = deps[0].shape[-1] if deps else 0
    dep, value = {}, {}
    for var, c in zip(jaxpr.constvars, consts, strict=True):
        dep[var] = np.zeros((*np.shape(c), n_s), dtype=bool)
        value[var] = c
    for var, d in zip(jaxpr.invars, deps, strict=True):
        dep[var] = np.asarray(d, dtype=bool)

    def get(v):
        if isinstance(v, Literal):
            return np.zeros((*np.shape(v.val), n_s), dtype=bool), v.val
        return dep[v], value.get(v)

    for eqn in jaxpr.eqns:
        ins = [get(v) for v in eqn.invars]
        outs = _equation(eqn, ins, n_s)
        for var, d in zip(eqn.outvars, outs, strict=True):
            dep[var] = d
        if ins and all(c is not None for _, c in ins):
            folded = _fold(eqn, [np.asarray(c) for _, c in ins])
            if folded is not None:  # a constant (an index array), so that a gather by it
                value[eqn.outvars[0]] = folded                      # is read exactly
    return [get(v)[0] for v in jaxpr.outvars]


def _equation(eqn, ins: list, n_s: int) -> list[np.ndarray]:
    """Dependencies of one equation's results from ``ins``, its operands' (dependencies,
    value or None)."""
    name, params = eqn.primitive.name, eqn.params
    deps = [d for d, _ in ins]
    shapes = [tuple(v.aval.shape) for v in eqn.outvars]
    try:
        if name in _ELEMENTWISE:
            return [np.logical_or.reduce([np.broadcast_to(d, (*shapes[0], n_s)) for d in deps])]
        if name in _STRUCTURAL:
            return [_structural(name, params, deps, shapes[0], (n_s,))]
        if name in ("pjit", "jit", "closed_call", "core_call"):
            inner = params.get("jaxpr") or params.get("call_jaxpr")
            return _read(inner.jaxpr, inner.consts, deps)
    except (KeyError, ValueError, TypeError, AttributeError):
        pass
    if name == "gather" and _by_index(params, deps[0], ins[1][1]):
        (operand, _), (_, index) = ins
        return [operand[np.clip(np.asarray(index)[..., 0], 0, operand.shape[0] - 1)]]
    every = np.logical_or.reduce([d.reshape(-1, n_s).any(axis=0) for d in deps]) if deps \
        else np.zeros(n_s, dtype=bool)
    return [np.broadcast_to(every, (*s, n_s)) for s in shapes]


#: operations that move entries (the same on values and, with a trailing axis, dependencies)
_STRUCTURAL = frozenset({"slice", "squeeze", "reshape", "broadcast_in_dim", "concatenate",
                         "stack"})
#: operations folded on constants (the index arithmetic of ``vector[index]``)
_FOLDED = {"lt": np.less, "gt": np.greater, "le": np.less_equal, "ge": np.greater_equal,
           "eq": np.equal, "ne": np.not_equal, "add": np.add, "sub": np.subtract,
           "mul": np.multiply, "neg": np.negative}


def _structural(name, params, arrays, shape, tail):
    """The result (shape ``shape`` plus ``tail``) of a structural operation on ``arrays``
    (each with the trailing axes ``tail``)."""
    if name == "slice":
        strides = params["strides"] or (1,) * len(params["start_indices"])
        return arrays[0][tuple(slice(a, b, s) for a, b, s in zip(
            params["start_indices"], params["limit_indices"], strides, strict=True))]
    if name == "squeeze":
        return np.squeeze(arrays[0], axis=tuple(params["dimensions"]))
    if name == "reshape":
        if params.get("dimensions") is not None:
            raise ValueError("a reshape with a transposition")
        return arrays[0].reshape((*shape, *tail))
    if name == "broadcast_in_dim":
        placed = [1] * len(shape)
        for k, d in zip(params["broadcast_dimensions"], arrays[0].shape[:arrays[0].ndim
                                                                      - len(tail)],
                        strict=True):
            placed[k] = d
        return np.broadcast_to(arrays[0].reshape((*placed, *tail)), (*shape, *tail))
    if name == "concatenate":
        return np.concatenate(arrays, axis=params["dimension"])
    return np.stack(arrays, axis=params["axis"])


def _fold(eqn, values: list[np.ndarray]) -> np.ndarray | None:
    """The value of an equation of constants, for the operations of index arithmetic
    (else None)."""
    name, params = eqn.primitive.name, eqn.params
    try:
        if name in _FOLDED:
            return _FOLDED[name](*values)
        if name == "select_n":
            return np.choose(values[0].astype(int), values[1:])
        if name == "convert_element_type":
            return values[0].astype(params["new_dtype"])
        if name in _STRUCTURAL:
            return _structural(name, params, values, tuple(eqn.outvars[0].aval.shape), ())
    except (KeyError, ValueError, TypeError, AttributeError):
        pass
    return None


def _by_index(params, operand: np.ndarray, index) -> bool:
    """True for a gather of single entries of a vector by a known index array
    (``vector[index]``); out-of-range indices are clipped, as XLA does or beyond what it
    reads."""
    dims = params["dimension_numbers"]
    return (index is not None and operand.ndim == 2 and np.ndim(index) >= 1
            and np.shape(index)[-1] == 1 and tuple(params["slice_sizes"]) == (1,)
            and tuple(dims.offset_dims) == () and tuple(dims.collapsed_slice_dims) == (0,)
            and tuple(dims.start_index_map) == (0,)
            and not tuple(getattr(dims, "operand_batching_dims", ())))
