"""Sub-models for staged estimation: measured signals in place of states, fewer outputs.

The UAV study estimates a large model in stages, each on a sub-model in which
some states are replaced by their measurements ("pseudo-inputs") and only some
outputs are fitted. :func:`substitute_states` turns states into inputs (the
state equations of the others see the measured values); :func:`select_outputs`
keeps a subset of the outputs. Both return an ordinary :class:`Model` with the
same parameters; the same arguments return the same object, so its compiled
simulation is reused.

Every such sub-model of one model is simulated by one set of compiled kernels
(:func:`measured_form`): those of the model itself with each state measurable,
where which states are measured and which outputs are given are data (the
stages of the UAV study, seven sub-models of the tail-sitter, compile one
moments pass instead of seven). The measured values are selected
(``jnp.where``), not mixed, so the equations are the sub-model's own; the compiled
code is another, so the last bits of a result may differ (about 1e-16 relative).
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.model import Model

__all__ = ["MeasuredForm", "measured_form", "select_outputs", "substitute_states"]

#: sub-model -> (model, states measured, outputs given): what it was made from
_MADE_FROM: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _unknown(names, pool, what, model) -> None:
    bad = [n for n in names if n not in pool]
    if bad:
        raise ModelError(f"{model.name}: {bad} are not {what} of the model ({list(pool)})")


@functools.lru_cache(maxsize=64)
def _substituted(model: Model, states: tuple[str, ...]) -> Model:
    kept = [i for i, s in enumerate(model.states) if s not in states]
    n_in = model.n_inputs
    # where each original state comes from: the sub-model's state k or its input k
    source = [("x", kept.index(i)) if i in kept else ("u", n_in + states.index(model.states[i]))
              for i in range(model.n_states)]

    def full_state(x, u):
        return jnp.stack([x[k] if kind == "x" else u[k] for kind, k in source])

    def f(t, x, u, p):
        return model.f(t, full_state(x, u), u[:n_in], p)[jnp.asarray(kept, dtype=int)]

    def h(t, x, u, p):
        return model.h(t, full_state(x, u), u[:n_in], p)

    sub = Model(states=[model.states[i] for i in kept], inputs=[*model.inputs, *states],
                outputs=model.outputs, parameters=dict(model.parameters), f=f, h=h,
                name=f"{model.name} ({', '.join(states)} measured)",
                description=f"{model.description}; states {', '.join(states)} replaced by "
                            "their measurements", metadata=dict(model.metadata))
    origin, measured, outputs = _MADE_FROM.get(model, (model, (), model.outputs))
    _MADE_FROM[sub] = (origin, (*measured, *states), outputs)
    return sub


def substitute_states(model: Model, states: Sequence[str]) -> Model:
    """``model`` with ``states`` replaced by measured pseudo-inputs of the same names.

    Parameters
    ----------
    model : Model
    states : sequence of str
        States to take from the data; they become inputs appended after the
        model's own inputs, and their state equations are dropped.

    Returns
    -------
    Model
        States: the others, in order; inputs: ``model.inputs + states``; outputs and
        parameters unchanged.
    """
    states = tuple(states)
    _unknown(states, model.states, "states", model)
    if len(set(states)) != len(states):
        raise ModelError(f"{model.name}: pseudo-input states {list(states)} repeat a name")
    if not states:
        return model
    return _substituted(model, states)


@functools.lru_cache(maxsize=64)
def _selected(model: Model, outputs: tuple[str, ...]) -> Model:
    index = jnp.asarray([model.outputs.index(o) for o in outputs], dtype=int)

    def h(t, x, u, p):
        return model.h(t, x, u, p)[index]

    sub = Model(states=model.states, inputs=model.inputs, outputs=list(outputs),
                parameters=dict(model.parameters), f=model.f, h=h,
                name=f"{model.name} (outputs {', '.join(outputs)})",
                description=model.description, metadata=dict(model.metadata))
    origin, measured, _ = _MADE_FROM.get(model, (model, (), model.outputs))
    _MADE_FROM[sub] = (origin, measured, outputs)
    return sub


def select_outputs(model: Model, outputs: Sequence[str]) -> Model:
    """``model`` with only ``outputs`` (in the given order)."""
    outputs = tuple(outputs)
    _unknown(outputs, model.outputs, "outputs", model)
    if not outputs:
        raise ModelError(f"{model.name}: select at least one output")
    if outputs == tuple(model.outputs):
        return model
    return _selected(model, outputs)


@dataclass(frozen=True, eq=False)
class MeasuredForm:
    """How a sub-model is simulated: as the model it was made from, each of whose states may be
    measured, with its measured states and given outputs as data.

    Attributes
    ----------
    model : Model
        The model it was made from with every state measurable (:func:`_measurable`):
        inputs ``model.inputs`` plus the measured value of each state; its parameters
        plus the data entries (``values``); outputs the sub-model's, by number.
    values : dict of str to float
        The data entries of the sub-model: 1.0 for a measured state (0.0 for an
        integrated one), and each output's index among the model's outputs.
    states : tuple of int
        The state of ``model`` of each state of the sub-model.
    inputs : tuple of int or None
        The input of the sub-model of each input of ``model`` (None: a state integrated,
        whose measured value is not read).
    """

    model: Model
    values: dict
    states: tuple
    inputs: tuple


def made_from(model: Model) -> tuple[Model, tuple[str, ...], tuple[str, ...]] | None:
    """(the model, the states measured, the outputs given) a sub-model made by
    :func:`substitute_states` or :func:`select_outputs` was made from (None for any other)."""
    return _MADE_FROM.get(model)


def measured_form(model: Model) -> MeasuredForm | None:
    """The :class:`MeasuredForm` of a sub-model made by :func:`substitute_states` or
    :func:`select_outputs` from a model with states (None for any other model)."""
    made = made_from(model)
    if made is None or not made[0].states:
        return None
    origin, measured, outputs = made
    full = _measurable(origin, len(outputs))
    n_in = origin.n_inputs
    values = {**{name: float(s in measured) for name, s in zip(
        _measured_names(origin), origin.states, strict=True)},
        **{name: float(origin.outputs.index(o)) for name, o in zip(
            _output_names(len(outputs)), outputs, strict=True)}}
    inputs = (*range(n_in), *(n_in + measured.index(s) if s in measured else None
                               for s in origin.states))
    return MeasuredForm(full, values, tuple(origin.states.index(s) for s in model.states),
                        inputs)


def _measured_names(model: Model) -> tuple[str, ...]:
    """The data entries saying which states of ``model`` are measured (1.0) or integrated."""
    return tuple(f"[measured] {s}" for s in model.states)


def _output_names(n_outputs: int) -> tuple[str, ...]:
    """The data entries giving the index of each given output among the model's outputs."""
    return tuple(f"[index of output {k}]" for k in range(n_outputs))


@functools.lru_cache(maxsize=16)
def _measurable(model: Model, n_outputs: int) -> Model:
    """``model`` with each state measurable and ``n_outputs`` of its outputs given, both as
    data (parameters :func:`_measured_names`, :func:`_output_names`): the measured value of a
    state (its input after the model's own) replaces it in the equations (its derivative is
    zero), and output k is the model's output of index ``[output k]``."""
    n_in, own = model.n_inputs, tuple(model.parameters)
    measured, given = _measured_names(model), _output_names(n_outputs)

    def split(x, u, p):  # the state as the equations see it, the inputs, the parameters
        mask = jnp.stack([p[n] for n in measured]) != 0.0
        return jnp.where(mask, u[n_in:], x), u[:n_in], {n: p[n] for n in own}, mask

    def f(t, x, u, p):
        xm, um, pm, mask = split(x, u, p)
        return jnp.where(mask, 0.0, model.f(t, xm, um, pm))

    def h(t, x, u, p):
        xm, um, pm, _ = split(x, u, p)
        index = jnp.stack([p[n] for n in given]).astype(jnp.int32)
        return jnp.take(model.h(t, xm, um, pm), index, mode="clip")

    return Model(states=model.states, inputs=[*model.inputs, *(f"[value] {s}" for s in
                                                                 model.states)],
                 outputs=[f"[output {k}]" for k in range(n_outputs)],
                 parameters={**dict(model.parameters), **dict.fromkeys(measured + given, 0.0)},
                 f=f if model.states else None, h=h,
                 name=f"{model.name} (states measurable, {n_outputs} outputs given)",
                 description=model.description, metadata=dict(model.metadata))
