"""Sub-models for staged estimation: measured signals in place of states, fewer outputs.

The UAV study estimates a large model in stages, each on a sub-model in which
some states are replaced by their measurements ("pseudo-inputs") and only some
outputs are fitted. :func:`substitute_states` turns states into inputs (the
state equations of the others see the measured values); :func:`select_outputs`
keeps a subset of the outputs. Both return an ordinary :class:`Model` with the
same parameters; the same arguments return the same object, so its compiled
simulation is reused.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.model import Model

__all__ = ["select_outputs", "substitute_states"]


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

    return Model(states=[model.states[i] for i in kept], inputs=[*model.inputs, *states],
                 outputs=model.outputs, parameters=dict(model.parameters), f=f, h=h,
                 name=f"{model.name} ({', '.join(states)} measured)",
                 description=f"{model.description}; states {', '.join(states)} replaced by "
                             "their measurements", metadata=dict(model.metadata))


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

    return Model(states=model.states, inputs=model.inputs, outputs=list(outputs),
                 parameters=dict(model.parameters), f=model.f, h=h,
                 name=f"{model.name} (outputs {', '.join(outputs)})",
                 description=model.description, metadata=dict(model.metadata))


def select_outputs(model: Model, outputs: Sequence[str]) -> Model:
    """``model`` with only ``outputs`` (in the given order)."""
    outputs = tuple(outputs)
    _unknown(outputs, model.outputs, "outputs", model)
    if not outputs:
        raise ModelError(f"{model.name}: select at least one output")
    if outputs == tuple(model.outputs):
        return model
    return _selected(model, outputs)
