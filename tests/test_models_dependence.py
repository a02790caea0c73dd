"""Which parameters a model's outputs depend on (models/dependence.py), and the finite
differences that skip the others: the same bits as simulating them."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.models import Model
from aerosid.models._jax import jnp
from aerosid.models.dependence import output_parameters, state_parameters
from aerosid.models.simulate import (
    Layout,
    _central_differences,
    get_simulator,
    simulate,
    simulate_outputs,
)
from aerosid.models.tailsitter import tailsitter
from aerosid.models.transform import select_outputs, substitute_states

MEASURED = ["V", "beta", "p", "q", "r", "phi", "theta"]   # Table 3 row 1: α integrated
MOMENTS = {"Cl0", "Cl_beta", "Cl_p", "Cl_r", "Cl_da", "Cl_dr", "Cm0", "Cm_alpha", "Cm_q",
           "Cm_de", "Cn0", "Cn_beta", "Cn_p", "Cn_r", "Cn_da", "Cn_dr"}


@pytest.fixture(scope="module")
def alpha_stage():
    return select_outputs(substitute_states(tailsitter(), MEASURED), ["az_i"])


def _run(model, seed=0, n=300):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    u = 0.05 * rng.standard_normal((n, model.n_inputs))
    names = list(model.inputs)
    for name, value in (("V", 15.0), ("V_bat", 16.0), ("dt", 0.5)):
        if name in names:
            u[:, names.index(name)] += value
    x0 = np.zeros(model.n_states)
    for name, value in (("alpha", 0.05), ("Omega", 900.0)):
        if name in model.states:
            x0[model.states.index(name)] = value
    return t, u, x0


def test_alpha_stage_outputs_do_not_depend_on_the_moment_coefficients(alpha_stage):
    """a_z from the α equation: lift, drag, side force and thrust reach it; the moment
    coefficients (p, q, r are measured) and the propeller torque do not."""
    used = output_parameters(alpha_stage)
    assert set(alpha_stage.parameter_names) - used == MOMENTS | {"C_Q"}
    assert {"CL0", "CL_alpha", "CD0", "CY_beta", "C_T"} <= used


def test_the_servo_and_motor_states_depend_on_their_own_parameters_alone(alpha_stage):
    """A servo follows its command with its own lag, the motor its ESC; α takes them all
    (deflections, thrust) with the force coefficients, not the moment ones."""
    names = np.array(alpha_stage.parameter_names)
    reach = {s: set(names[row]) for s, row in zip(alpha_stage.states,
                                                 state_parameters(alpha_stage), strict=True)}
    assert reach["de"] == {"tau_de"}
    assert reach["Omega"] == reach["Omega_dot"] == {"a_esc", "b_esc", "omega0_motor",
                                                    "zeta_motor"}
    assert {"CL_alpha", "CD0", "CY_beta", "tau_de", "a_esc", "C_T"} <= reach["alpha"]
    assert not reach["alpha"] & (MOMENTS | {"C_Q"})


def test_a_parameter_called_unused_leaves_the_outputs_unchanged_to_the_bit(alpha_stage):
    t, u, x0 = _run(alpha_stage)
    base = dict(alpha_stage.parameters)
    _, y = simulate(alpha_stage, t, u, parameters=base, x0=x0)
    for name in ("Cm_alpha", "Cl_p", "Cn_r", "CL_alpha", "CD0"):
        _, y2 = simulate(alpha_stage, t, u, parameters={**base, name: base[name] + 0.1}, x0=x0)
        if name in output_parameters(alpha_stage):
            assert np.abs(y2 - y).max() > 1e-8, name
        else:
            np.testing.assert_array_equal(y2, y)


def test_full_model_and_a_pitch_stage_depend_on_every_coefficient():
    """With every state integrated each coefficient reaches some output; in the q stage the
    inertia matrix couples roll and yaw moments in (read conservatively through its
    product), so nothing is left out."""
    full = tailsitter()
    assert output_parameters(full) == set(full.parameter_names)
    pitch = select_outputs(substitute_states(full, ["beta", "p", "r", "phi", "theta"]), ["q"])
    assert MOMENTS <= output_parameters(pitch)


@pytest.mark.parametrize("measured, outputs", [
    (MEASURED, ["az_i"]),                                   # Table 3 row 1: α
    (["p", "q", "r", "phi", "theta"], ["ay_i", "beta"]),     # α, β and V integrated
    (["V", "alpha", "beta", "p", "r", "phi", "theta"], ["q"]),
    ([], ["ax_i", "r"]),                                     # outputs selected only
])
def test_a_sub_model_reads_its_dependence_from_the_model_it_was_made_from(
        measured, outputs, monkeypatch):
    """A sub-model's one-step dependence is its rows and columns of the full model's (its
    measured states are inputs): the same as tracing the sub-model itself, without the
    trace (the seven stages of the UAV study trace the tail-sitter once)."""
    from aerosid.models import dependence

    full = tailsitter()
    sub = select_outputs(substitute_states(full, measured), outputs)
    traced = dependence._traced(sub)
    dependence._one_step(full)                      # the full model read
    calls = []
    monkeypatch.setattr(dependence, "_traced", lambda m: calls.append(m) or traced)
    derived = dependence._one_step(sub)
    assert calls == []                              # nothing traced for the sub-model
    for a, b in zip(derived, traced, strict=True):
        np.testing.assert_array_equal(a, b)
    assert output_parameters(sub) == {
        n for n, used in zip(sub.parameter_names, dependence._closed(*traced)[1].any(axis=0),
                             strict=True) if used}


def test_unknown_operations_are_read_conservatively():
    """An operation not followed entry by entry (a cumulative sum) makes its result depend
    on all of its operand: a parameter reaching any entry reaches every output it feeds."""
    def h(t, x, u, p):
        v = jnp.stack([p["a"] * u[0], p["b"] * u[0]])
        return jnp.stack([jnp.cumsum(v)[0], p["c"] * u[0]])

    model = Model(states=[], inputs=["u"], outputs=["y1", "y2"],
                  parameters={"a": 1.0, "b": 2.0, "c": 3.0, "d": 4.0}, f=None, h=h,
                  name="cumsum")
    assert output_parameters(model) == {"a", "b", "c"}      # d is used nowhere


def test_finite_differences_skipping_unused_parameters_are_the_same_bits(alpha_stage):
    t, u, x0 = _run(alpha_stage, seed=1)
    lay = Layout(alpha_stage.parameter_names, alpha_stage.states, alpha_stage.outputs)
    sim = get_simulator(alpha_stage, lay)
    values = dict(alpha_stage.parameters)
    full = np.concatenate([[values[n] for n in lay.parameters], x0,
                           np.zeros(alpha_stage.n_outputs)])
    positions = list(range(len(lay.parameters)))
    sub = full[positions]
    z = np.zeros((t.size, alpha_stage.n_outputs))
    y, J = sim.jacobian(sub, full, t, u, z, positions, method="fd")
    y0, J0 = _central_differences(lambda f: np.asarray(sim.outputs(f, t, u, z)), sub, full,
                                  positions, 1e-6)
    np.testing.assert_array_equal(y, y0)
    np.testing.assert_array_equal(J, J0)
    unused = [lay.parameters.index(n) for n in MOMENTS]
    assert not J[..., unused].any() and np.abs(J).max() > 0
    np.testing.assert_array_equal(simulate_outputs(alpha_stage, t, u, parameters=values,
                                                   x0=x0), y)


def test_no_entry_is_skipped_with_a_stabilisation_gain(alpha_stage):
    """A gain feeds the outputs (every parameter of h) back into the states."""
    lay = Layout(alpha_stage.parameter_names, alpha_stage.states, alpha_stage.outputs)
    assert get_simulator(alpha_stage, lay)._inert_entries
    gain = np.zeros((alpha_stage.n_states, alpha_stage.n_outputs))
    assert get_simulator(alpha_stage, lay, stabilization=gain)._inert_entries == frozenset()
