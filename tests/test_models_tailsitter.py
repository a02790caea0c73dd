"""Blocks (servo, ESC, Hammerstein motor, propeller) against closed forms, and the
tail-sitter airframe against independent physics: eqs. 7-9 vs body-axis Newton,
torque-free rigid body invariants, mirror symmetry, trimmed force balance."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from aerosid import Model, simulate
from aerosid.analysis.trim import trim
from aerosid.atmosphere import G0
from aerosid.errors import ModelError
from aerosid.models.blocks import compose, esc, hammerstein_motor, propeller, servo
from aerosid.models.tailsitter import COEFFICIENTS, TABLE2, tailsitter, tailsitter_airframe

jax.config.update("jax_enable_x64", True)


def _probe(inputs, outputs):
    """A stateless model that just outputs its inputs."""
    return Model(states=[], inputs=inputs, outputs=outputs, parameters={}, f=None,
                 h=lambda t, x, u, p: u)


def test_servo_step_is_first_order():
    m = compose(_probe(["de"], ["de"]), [servo("de", "de_cmd", tau=0.013, delay=0.033)])
    assert m.inputs == ("de_cmd",) and m.metadata["input_delay"] == {"de_cmd": 0.033}
    t = np.arange(0, 0.1, 1e-4)
    _, y = simulate(m, t, np.full((t.size, 1), 0.2))
    np.testing.assert_allclose(y[:, 0], 0.2 * (1 - np.exp(-t / 0.013)), atol=1e-9)


def test_motor_step_is_overdamped_second_order_and_thrust():
    m = compose(_probe(["Omega", "T"], ["Omega", "T"]),
                [esc(voltage=None, V_bat=16.0), hammerstein_motor(), propeller()])
    assert m.inputs == ("dt",)
    t = np.arange(0, 1.5, 2.5e-4)        # RK4 error ~ (61.5 rad/s * dt)^4: 5e-8
    _, y = simulate(m, t, np.full((t.size, 1), 0.6))
    um = 16.0 * 0.6
    w_ss = -14.35 * um**2 + 287.85 * um
    w0, z = 17.94, 1.86
    s1, s2 = w0 * (-z + np.sqrt(z * z - 1)), w0 * (-z - np.sqrt(z * z - 1))
    closed = w_ss * (1 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2))
    np.testing.assert_allclose(y[:, 0], closed, rtol=1e-7, atol=1e-7 * w_ss)
    thrust = 1.225 * 0.2032**4 * (y[:, 0] / (2 * np.pi)) ** 2 * 0.146
    np.testing.assert_allclose(y[:, 1], thrust, rtol=1e-12)


def test_compose_errors():
    with pytest.raises(ModelError, match="drive nothing"):
        compose(_probe(["x"], ["x"]), [servo("de", "de_cmd")])


def _state(dynamic):
    rng = np.random.default_rng(3)
    z = dict(V=14.0, alpha=0.12, beta=0.05, p=0.3, q=-0.2, r=0.15, phi=0.2, theta=0.1)
    u = dict(da=0.1, de=-0.05, dr=0.02, T=3.0, Q_prop=0.02, Omega=800.0, Omega_dot=5.0)
    return z, u, rng


def _eval(model, z, u):
    x = [z[s] for s in model.states]
    uu = [u[n] if n in u else z[n] for n in model.inputs]
    return model.evaluate(0.0, x, uu)


def test_wind_axis_equations_match_body_axis_newton():
    """Eqs. 7-9 are eq. 5 rewritten: differentiate V, alpha, beta of u, v, w."""
    m = tailsitter_airframe()
    z, u, _ = _state(m.states)
    xdot, y = _eval(m, z, u)
    d = dict(zip(m.states, xdot, strict=True))
    V, a, b = z["V"], z["alpha"], z["beta"]
    uvw = V * np.array([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])
    omega = np.array([z["p"], z["q"], z["r"]])
    F_over_m = np.array([y[m.outputs.index(n)] for n in ("ax_i", "ay_i", "az_i")])
    uvw_dot = F_over_m - np.cross(omega, uvw)                       # eq. 5
    Vdot = uvw @ uvw_dot / V
    alpha_dot = (uvw[0] * uvw_dot[2] - uvw[2] * uvw_dot[0]) / (uvw[0] ** 2 + uvw[2] ** 2)
    beta_dot = (uvw_dot[1] * V - uvw[1] * Vdot) / (V**2 * np.cos(b))
    np.testing.assert_allclose([d["V"], d["alpha"], d["beta"]], [Vdot, alpha_dot, beta_dot],
                               rtol=1e-12, atol=1e-12)
    # eq. 14 rotated to body axes independently: C_bw (-CD, CY, -CL) q S + thrust + gravity
    c = COEFFICIENTS
    ph, qh, rh = (z["p"] * 0.8 / (2 * V), z["q"] * 0.25 / (2 * V), z["r"] * 0.8 / (2 * V))
    CD = c["CD0"] + c["CD_alpha2"] * a**2 + c["CD_q"] * qh + c["CD_de"] * u["de"]
    CL = c["CL0"] + c["CL_alpha"] * a + c["CL_q"] * qh + c["CL_de"] * u["de"]
    CY = c["CY_beta"] * b + c["CY_p"] * ph + c["CY_r"] * rh + c["CY_da"] * u["da"] \
        + c["CY_dr"] * u["dr"]
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    C_bw = np.array([[ca * cb, -ca * sb, -sa], [sb, cb, 0.0], [sa * cb, -sa * sb, ca]])
    g_body = G0 * np.array([-np.sin(z["theta"]), np.sin(z["phi"]) * np.cos(z["theta"]),
                            np.cos(z["phi"]) * np.cos(z["theta"])])
    qbar_S = 0.5 * 1.225 * V**2 * TABLE2["S"]
    F = C_bw @ (qbar_S * np.array([-CD, CY, -CL])) + [u["T"], 0, 0]
    np.testing.assert_allclose(F_over_m, F / TABLE2["m"] + g_body, rtol=1e-6)


def test_torque_free_rigid_body_conserves_energy_and_momentum():
    zero = {k: 0.0 for k in COEFFICIENTS}
    m = tailsitter_airframe(dynamic=["p", "q", "r"], outputs=["p", "q", "r"], parameters=zero)
    t = np.arange(0, 3, 1e-3)
    inputs = np.zeros((t.size, m.n_inputs))
    inputs[:, m.inputs.index("V")] = 12.0                  # aero moments vanish: zero coefs
    x, _ = simulate(m, t, inputs, x0=[1.0, -2.0, 0.5])
    inertia = np.array([[TABLE2["I11"], 0, TABLE2["I13"]], [0, TABLE2["I22"], 0],
                        [TABLE2["I13"], 0, TABLE2["I33"]]])
    H = x @ inertia
    E = np.einsum("ij,ij->i", x, H)
    np.testing.assert_allclose(np.linalg.norm(H, axis=1), np.linalg.norm(H[0]), rtol=1e-9)
    np.testing.assert_allclose(E, E[0], rtol=1e-9)
    assert np.ptp(x[:, 1]) > 0.1        # it does tumble (intermediate axis)


def test_mirror_symmetry():
    p = dict(COEFFICIENTS, Cl0=0.0, Cn0=0.0)
    m = tailsitter_airframe(parameters=p)
    z, u, _ = _state(m.states)
    u = dict(u, Omega=0.0, Omega_dot=0.0, Q_prop=0.0)
    mirror = dict(z, beta=-z["beta"], p=-z["p"], r=-z["r"], phi=-z["phi"])
    um = dict(u, da=-u["da"], dr=-u["dr"])
    d1, y1 = _eval(m, z, u)
    d2, y2 = _eval(m, mirror, um)
    sign = np.array([1, 1, -1, -1, 1, -1, -1, 1])          # V a b p q r phi theta
    np.testing.assert_allclose(d2, sign * d1, rtol=1e-12, atol=1e-14)
    assert abs(d1[2]) > 1e-3 and abs(d1[3]) > 1e-3      # the lateral terms are not trivial


def test_trimmed_level_flight_balances_forces():
    m = tailsitter_airframe(dynamic=["V", "alpha", "q", "theta"])
    x = dict(V=15.0, alpha=0.2, q=0.0, theta=0.2)
    u = {n: 0.0 for n in m.inputs}
    u.update(T=2.0, de=0.0)
    res = trim(m, x, u, free=["alpha", "theta", "de", "T"], flight_path_angle=0.0)
    assert res.success
    a, de, T = res.states["alpha"], res.inputs["de"], res.inputs["T"]
    c = COEFFICIENTS
    qbar_S = 0.5 * m.metadata["constants"]["rho"] * 15.0**2 * TABLE2["S"]
    L = qbar_S * (c["CL0"] + c["CL_alpha"] * a + c["CL_de"] * de)
    D = qbar_S * (c["CD0"] + c["CD_alpha2"] * a**2 + c["CD_de"] * de)
    W = TABLE2["m"] * G0
    assert T * np.cos(a) - D == pytest.approx(0.0, abs=1e-8)        # along the flight path
    assert L + T * np.sin(a) - W == pytest.approx(0.0, abs=1e-8)    # normal to it
    assert c["Cm0"] + c["Cm_alpha"] * a + c["Cm_de"] * de == pytest.approx(0.0, abs=1e-10)
    assert 0.0 < a < 0.35 and 0.0 < T < W      # wing-borne: lift carries the weight


def test_composed_tailsitter_layout():
    m = tailsitter(dynamic=["V", "alpha", "q"], outputs=["q", "az_i"])
    assert m.states[:5] == ("da", "de", "dr", "Omega", "Omega_dot")
    assert m.inputs[:5] == ("da_cmd", "de_cmd", "dr_cmd", "dt", "V_bat")
    assert set(m.inputs[5:]) == {"beta", "p", "r", "phi", "theta"}
    with pytest.raises(ModelError, match="unknown dynamic"):
        tailsitter_airframe(dynamic=["u"])
