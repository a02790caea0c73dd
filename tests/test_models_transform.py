"""Sub-models (measured states, some outputs) simulated by the kernels of the model they were
made from: the same numbers as their own kernels, one compiled pass for all of them."""

import numpy as np
import pytest

from aerosid.models import simulate
from aerosid.models.library import hfb320_longitudinal
from aerosid.models.model import Model
from aerosid.models.simulate import Layout, Simulator, _padded, get_simulator
from aerosid.models.tailsitter import tailsitter
from aerosid.models.transform import measured_form, select_outputs, substitute_states

MODEL = hfb320_longitudinal()
N = 240
TIME = np.arange(N) * 0.05
#: the record's measured signals: V, alpha, theta, q of a pitch doublet (made-up smooth data)
SIGNALS = {"V": 120.0 + 2.0 * np.sin(0.3 * TIME), "alpha": 0.1 + 0.02 * np.sin(1.1 * TIME),
           "theta": 0.1 + 0.03 * np.sin(0.9 * TIME), "q": 0.05 * np.cos(1.3 * TIME)}
X0 = {"V": 120.0, "alpha": 0.1, "theta": 0.1, "q": 0.0}


def _own(sub):
    """``sub`` as a model of its own (not known as a sub-model: its own kernels)."""
    return Model(states=sub.states, inputs=sub.inputs, outputs=sub.outputs,
                 parameters=dict(sub.parameters), f=sub.f, h=sub.h, name=sub.name)


def _arguments(model):
    """(layout, full, t, u, z) of ``model`` on the record, x0 at the measured start."""
    layout = Layout(model.parameter_names, model.states, model.outputs)
    full = np.concatenate([list(model.parameters.values()), [X0[s] for s in model.states],
                           0.01 * np.arange(1, model.n_outputs + 1)])
    de = -0.01 + 0.02 * (TIME % 4 < 1)
    columns = {"de": de, "thrust": np.full(N, 12000.0), **SIGNALS}
    u = np.column_stack([columns[i] for i in model.inputs])
    z = 0.1 * np.ones((N, model.n_outputs))
    return layout, full, TIME, u, z


def _free(model, layout, names):
    return [layout.names.index(n) for n in names]


SUBS = [(("V",), ("q", "az")), (("theta", "q"), ("alpha",)), ((), ("ax", "q"))]
FREE = ["Cm_alpha", "Cm_q", "CL_alpha", "x0_alpha", "bias_"]


def _close(a, b):
    """``a`` equals ``b`` to 1e-13 of ``b``'s largest magnitude (the compiled code differs)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= 1e-13 * max(np.max(np.abs(b)), 1e-300)


def _pair(measured, outputs, **options):
    """(sub-model, its simulator through the kernels it was made from, one of its own,
    (layout, full, t, u, z), the free positions of FREE)."""
    sub = select_outputs(substitute_states(MODEL, measured), outputs)
    args = _arguments(sub)
    names = [n if n != "bias_" else f"bias_{outputs[-1]}" for n in FREE]
    lifted, own = Simulator(sub, args[0], **options), Simulator(_own(sub), args[0], **options)
    assert lifted._lift is not None and own._lift is None
    assert measured_form(sub) is not None and measured_form(_own(sub)) is None
    return sub, lifted, own, args, _free(sub, args[0], names)


def _batch(full, t, u, z):
    """The arrays of two maneuvers of equal length (the second's inputs scaled)."""
    return (np.stack([full, full]), np.stack([t, t]), np.stack([u, 1.01 * u]),
            np.stack([z, z]))


def test_a_sub_model_gives_the_outputs_and_moments_of_its_own_kernels():
    sub, lifted, own, (layout, full, t, u, z), free = _pair(("V",), ("q", "az"))
    _close(lifted.outputs(full, t, u, z), own.outputs(full, t, u, z))
    index = np.tile(np.arange(len(free)), (2, 1))
    for a, b in zip(lifted.output_moments_batch(full[free], index, *_batch(full, t, u, z), free),
                    own.output_moments_batch(full[free], index, *_batch(full, t, u, z), free),
                    strict=True):
        _close(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("measured, outputs", SUBS)
def test_every_kernel_of_a_sub_model_gives_the_numbers_of_its_own(measured, outputs):
    sub, lifted, own, (layout, full, t, u, z), free = _pair(measured, outputs, chunk=100)
    for kernel in ("outputs", "states"):
        _close(getattr(lifted, kernel)(full, t, u, z), getattr(own, kernel)(full, t, u, z))
    for a, b in zip(lifted.jacobian(full[free], full, t, u, z, free),
                    own.jacobian(full[free], full, t, u, z, free), strict=True):
        _close(a, b)
    weight = np.diag(1.0 + np.arange(len(outputs)))
    for a, b in zip(lifted.information(full[free], full, t, u, z, weight, free),
                    own.information(full[free], full, t, u, z, weight, free), strict=True):
        _close(a, b)
    # small free sets (entries as data) and large ones (static), in stretches of 100 steps
    many = free + _free(sub, layout, ["CD0", "CD_alpha", "CL0", "Cm0", "Cm_de"])
    for positions in (free, many):
        index = np.tile(np.arange(len(positions)), (2, 1))
        batch = _batch(full, t, u, z)
        for a, b in zip(lifted.output_moments_batch(full[positions], index, *batch, positions),
                        own.output_moments_batch(full[positions], index, *batch, positions),
                        strict=True):
            _close(a, b)


def test_the_sub_models_of_a_model_compile_one_moments_pass():
    passes = []
    for measured, outputs in SUBS[:2]:
        sub = select_outputs(substitute_states(MODEL, measured), outputs[:1])
        layout, full, t, u, z = _arguments(sub)
        sim = get_simulator(sub, layout)
        free = _free(sub, layout, ["Cm_alpha", "CL_alpha"])
        sim.output_moments_batch(full[free], np.arange(2)[None], full[None], t[None],
                                 u[None], z[None], free)
        passes.append(sim._lift.inner._kernels["moments_joint_small"])
    assert passes[0] is passes[1]
    assert passes[0]._plain.jit._cache_size() == 1


#: the tail-sitter's α stage (Table 3 row 1): α integrated with the servo and motor states
ALPHA_MEASURED = ["V", "beta", "p", "q", "r", "phi", "theta"]


def _alpha_stage(n=160):
    """(sub-model, layout, full, t, u, z) of the tail-sitter's α stage, a made-up record."""
    sub = select_outputs(substitute_states(tailsitter(), ALPHA_MEASURED), ["az_i"])
    layout = Layout(sub.parameter_names, sub.states, sub.outputs)
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.01
    u = 0.05 * rng.standard_normal((n, sub.n_inputs))
    for name, value in (("V", 15.0), ("V_bat", 16.0), ("dt", 0.5)):
        u[:, sub.inputs.index(name)] += value
    x0 = [{"alpha": 0.05, "Omega": 900.0}.get(s, 0.0) for s in sub.states]
    full = np.concatenate([list(sub.parameters.values()), x0, [0.1]])
    return sub, layout, full, t, u, 9.0 + 0.1 * np.ones((n, 1))


def test_a_stage_pass_carries_the_states_its_free_entries_move():
    """The aerodynamic coefficients move α alone (not the servo and motor states, integrated
    too), a servo lag its servo and α, an initial state every state: more than the bucket."""
    sub, layout, *_ = _alpha_stage()
    lift = Simulator(sub, layout)._lift
    wide = lift.inner.model.states
    n = len(wide)

    def moved(names):
        positions = [layout.names.index(m) for m in names]
        return lift.moved(_padded(positions, np.zeros((1, len(positions))), layout.size)[0])

    np.testing.assert_array_equal(moved(["CL0", "CL_alpha", "bias_az_i"]),
                                  [wide.index("alpha"), n, n, n])
    np.testing.assert_array_equal(moved(["tau_de", "CD0"]),
                                  [wide.index("de"), wide.index("alpha"), n, n])
    assert moved(["CL0", "x0_alpha"]) is None


@pytest.mark.slow
def test_a_stage_pass_of_the_moved_states_gives_the_numbers_of_every_state(monkeypatch):
    """The moments of the α stage (2 stretches) carrying α alone: those of the pass carrying
    every state of the model to the last bit, and those of the sub-model's own kernels."""
    sub, layout, full, t, u, z = _alpha_stage()
    free = [layout.names.index(m) for m in ("CL0", "CL_alpha", "CD0", "tau_de")]
    index = np.arange(len(free))[None]
    batch = (full[None], t[None], u[None], z[None])
    lifted = Simulator(sub, layout, chunk=80)
    moved = lifted.output_moments_batch(full[free], index, *batch, free)
    for a, b in zip(moved, Simulator(_own(sub), layout, chunk=80).output_moments_batch(
            full[free], index, *batch, free), strict=True):
        _close(a, b)
    monkeypatch.setattr(simulate, "STATE_BUCKET", 0)  # more states than the bucket: all
    for a, b in zip(moved, lifted.output_moments_batch(full[free], index, *batch, free),
                    strict=True):
        np.testing.assert_array_equal(a, b)
