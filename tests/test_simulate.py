"""Simulation and sensitivities: integrator order, exact discretisation, exact vs FD derivatives."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm

from aerosid import LinearModel, Model, ModelError, simulate
from aerosid.models.library import hfb320_longitudinal, lateral_directional, short_period
from aerosid.models.simulate import Layout, get_simulator

A_TRUE = np.array([[-1.2, 0.95], [-6.0, -2.2]])


def _free_response(dt, integrator="rk4", t_end=3.0):
    m = short_period(biases=False, parameters={"Z_alpha": -1.2, "Z_q": -0.05, "M_alpha": -6.0,
                                                "M_q": -2.2})
    t = np.arange(0.0, t_end + dt / 2, dt)
    x, _ = simulate(m, t, np.zeros((t.size, 1)), x0=[0.1, 0.0], integrator=integrator)
    return x[-1], expm(A_TRUE * t[-1]) @ np.array([0.1, 0.0])


def test_rk4_converges_at_fourth_order_against_expm():
    errors = [np.linalg.norm(np.subtract(*_free_response(dt))) for dt in (0.1, 0.05, 0.025)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 4.0) < 0.25), orders


def test_exact_discretisation_matches_expm():
    x_end, ref = _free_response(0.1, integrator="exact")
    assert np.allclose(x_end, ref, rtol=0, atol=1e-13)


def test_exact_discretisation_is_exact_for_piecewise_linear_inputs():
    m = short_period()
    t = np.arange(0, 4.0001, 0.05)
    u = np.interp(t, [0, 1, 2, 4], [0, 0.03, -0.02, 0.0])[:, None]
    x_exact, _ = simulate(m, t, u, integrator="exact")
    t_fine = np.arange(0, 4.0001, 0.05 / 16)
    u_fine = np.interp(t_fine, [0, 1, 2, 4], [0, 0.03, -0.02, 0.0])[:, None]
    x_fine, _ = simulate(m, t_fine, u_fine)
    assert np.allclose(x_exact, x_fine[::16], atol=1e-10)


@pytest.mark.parametrize("factory", [hfb320_longitudinal, short_period,
                                     lambda: lateral_directional(beta_as="state")])
def test_exact_sensitivities_agree_with_central_differences(factory):
    model = factory()
    rng = np.random.default_rng(3)
    t = np.arange(0, 6.0, 0.05)
    u = 0.02 * np.sin(np.outer(t, np.arange(1, model.n_inputs + 1)))
    if model.name.startswith("hfb320"):
        u[:, 1] = 11500.0 + 500 * np.sin(t)
        x0 = np.array([106.0, 0.11, 0.10, 0.0])
    else:
        x0 = 0.01 * rng.standard_normal(model.n_states)
    layout = Layout(model.parameter_names, model.states, model.outputs)
    sim = get_simulator(model, layout)
    full = jnp.concatenate([jnp.array(list(model.parameters.values())), jnp.asarray(x0),
                            jnp.zeros(model.n_outputs)])
    positions = tuple(range(layout.size - model.n_outputs))  # parameters and x0
    z = jnp.zeros((t.size, model.n_outputs))
    _, J = sim.jacobian(full[jnp.array(positions)], full, t, u, z, positions)
    _, J_fd = sim.jacobian(full[jnp.array(positions)], full, t, u, z, positions, method="fd")
    scale = np.max(np.abs(J), axis=(0, 1)) + 1e-12
    assert np.max(np.abs(J - J_fd) / scale) < 1e-6


def test_compiled_simulator_is_cached_per_model_and_layout():
    m = short_period()
    layout = Layout(m.parameter_names, m.states, m.outputs)
    assert get_simulator(m, layout) is get_simulator(m, layout)
    assert get_simulator(m, layout) is not get_simulator(short_period(), layout)


def test_model_without_states_is_pure_output_equations():
    m = Model(states=[], inputs=["alpha", "de"], outputs=["Cm"],
              parameters={"Cm0": 0.0, "Cm_alpha": 0.0, "Cm_de": 0.0}, f=None,
              h=lambda t, x, u, p: jnp.stack([p["Cm0"] + p["Cm_alpha"] * u[0]
                                              + p["Cm_de"] * u[1]]))
    t = np.arange(5) * 0.1
    u = np.column_stack([np.linspace(0, 0.1, 5), np.linspace(0.02, -0.02, 5)])
    _, y = simulate(m, t, u, parameters={"Cm0": 0.05, "Cm_alpha": -1.0, "Cm_de": -1.5})
    assert np.allclose(y[:, 0], 0.05 - u[:, 0] - 1.5 * u[:, 1])


def test_linear_model_entries_reject_code():
    with pytest.raises(ModelError, match="only numbers"):
        LinearModel(states=["x"], inputs=["u"], outputs=["x"], A=[["__import__('os')"]],
                    B=[[1.0]], C=[[1.0]], parameters={})


def test_linear_model_needs_start_values_for_named_entries():
    with pytest.raises(ModelError, match="Z_w"):
        LinearModel(states=["w"], inputs=["u"], outputs=["w"], A=[["Z_w"]], B=[[1.0]],
                    C=[[1.0]], parameters={})


def test_linear_model_expression_entries():
    m = short_period(parameters={"Z_q": 0.25})
    A, B, C, D = m.matrices()
    assert float(A[0, 1]) == pytest.approx(1.25)
    assert C.shape == (2, 2) and D.shape == (2, 1)


def test_simulate_rejects_wrong_input_shape_and_unknown_parameter():
    m = short_period()
    with pytest.raises(ModelError, match="inputs must have shape"):
        simulate(m, np.arange(4) * 0.1, np.zeros((4, 3)))
    with pytest.raises(ModelError, match="unknown parameter"):
        simulate(m, np.arange(4) * 0.1, np.zeros((4, 1)), parameters={"Mq": 1.0})


def test_ab3_integrator_is_third_order_and_close_to_rk4():
    errors = [np.linalg.norm(np.subtract(*_free_response(dt, integrator="ab3")))
              for dt in (0.02, 0.01, 0.005)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 3.0) < 0.3), orders
    with pytest.raises(ModelError, match="integrator"):
        _free_response(0.1, integrator="euler")
