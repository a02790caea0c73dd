"""Physical checks of the nonlinear airship model (airship study ch. 2, app. B)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerosid import simulate
from aerosid.atmosphere import G0, isa
from aerosid.errors import ModelError
from aerosid.models.airship import lamb_factors, lotte

# Lamb, Hydrodynamics §373: (a/b, k1, k2, k') for prolate spheroids
LAMB_TABLE = [(1.50, 0.305, 0.621, 0.094), (2.99, 0.122, 0.803, 0.465),
              (3.99, 0.082, 0.860, 0.608), (4.99, 0.059, 0.895, 0.701),
              (6.01, 0.045, 0.918, 0.764), (8.01, 0.029, 0.945, 0.840),
              (9.97, 0.021, 0.960, 0.883)]


@pytest.mark.parametrize(("ratio", "k1", "k2", "kp"), LAMB_TABLE)
def test_lamb_factors_match_lambs_table(ratio, k1, k2, kp):
    """Within 0.002 of the printed 3-digit table (its own rounding: the closed form gives
    k' = 0.699 at a/b = 4.99 where the table prints 0.701, k1 = 0.304 at 1.50 for 0.305)."""
    assert lamb_factors(ratio, 1.0) == pytest.approx((k1, k2, kp), abs=2.0e-3)


def test_lamb_factors_reject_oblate_hull():
    with pytest.raises(ModelError, match="length > diameter"):
        lamb_factors(1.0, 2.0)


@pytest.fixture(scope="module")
def model():
    return lotte()


def _rest(model, **states):
    x = np.zeros(model.n_states)
    x[model.states.index("z")] = -200.0
    for k, v in states.items():
        x[model.states.index(k)] = v
    return x


def test_neutral_buoyancy_at_rest_gives_no_acceleration(model):
    xdot, y = model.evaluate(0.0, _rest(model), np.zeros(model.n_inputs), {"heaviness": 1.0})
    assert np.max(np.abs(xdot)) < 1e-12
    i = model.outputs.index
    assert y[i("az")] == pytest.approx(-G0, abs=1e-12)   # accelerometer: specific force
    assert y[i("H")] == pytest.approx(200.0)


def test_heavy_airship_sinks_with_the_net_weight(model):
    """At rest, B/G = 0.9: ẇ = (G - B)/(m + k2 ρ V) (apparent mass in the heave direction)."""
    xdot, _ = model.evaluate(0.0, _rest(model), np.zeros(model.n_inputs), {"heaviness": 0.9})
    rho = float(isa(200.0).density)
    vol = model.metadata["geometry"]["volume"]
    m = rho * vol / 0.9
    expected = (m - rho * vol) * G0 / (m + model.parameters["k2"] * rho * vol)
    # the CG below CR couples w only through q, which is zero at rest
    assert xdot[model.states.index("w")] == pytest.approx(expected, rel=1e-12)


def test_pendulum_frequency_matches_closed_form(model):
    """Pitch pendulum of the CG below CB at rest, coupled with surge through m z_CG (B.16).

    With :math:`m_{11} = m + k_1\\rho V` and :math:`I' = I_{yy} + k'\\rho I_V` the
    (u, θ) system :math:`m_{11}\\dot u + m z\\ddot\\theta = 0`,
    :math:`m z\\dot u + I'\\ddot\\theta = -m g z\\theta` oscillates at
    :math:`\\omega^2 = m g z\\, m_{11}/(m_{11} I' - m^2 z^2)`.
    """
    from aerosid.analysis.trim import linearise

    p = {"heaviness": 1.0, "z_cg": 0.6}
    lin = linearise(model, _rest(model), np.zeros(model.n_inputs), parameters=p)
    lon = lin.subsystem(["u", "w", "q", "theta"])
    lam = np.linalg.eigvals(lon.A)
    rho = float(isa(200.0).density)
    vol = model.metadata["geometry"]["volume"]
    m = rho * vol
    m11 = m + model.parameters["k1"] * rho * vol
    Ip = model.parameters["Iyy"] + model.parameters["k_prime"] * rho * model.metadata[
        "apparent_volume_inertia"]
    omega = np.sqrt(m * G0 * 0.6 * m11 / (m11 * Ip - (m * 0.6) ** 2))
    osc = lam[np.abs(lam.imag) > 0]
    # no damping at rest but that of the 1e-6 m/s regularisation of the cross-flow speed
    assert np.max(np.abs(osc.real)) < 1e-6
    assert np.max(np.abs(osc.imag)) == pytest.approx(omega, rel=1e-10)


def test_longitudinal_and_lateral_decouple_in_symmetric_flight(model):
    x = _rest(model, u=8.0, w=0.2, theta=0.03)
    u = np.zeros(model.n_inputs)
    u[model.inputs.index("de")], u[model.inputs.index("thrust")] = 0.05, 30.0
    from aerosid.analysis.trim import linearise

    lin = linearise(model, x, u)
    lon = [lin.states.index(s) for s in ("u", "w", "q", "theta")]
    lat = [lin.states.index(s) for s in ("v", "p", "r", "phi")]
    assert np.max(np.abs(lin.A[np.ix_(lon, lat)])) < 1e-12
    assert np.max(np.abs(lin.A[np.ix_(lat, lon)])) < 1e-12
    # mirror symmetry: negating the lateral variables negates their rates
    xm = x.copy()
    xm[lat] = [0.3, 0.05, -0.02, 0.1]
    um = u.copy()
    um[model.inputs.index("dr")], um[model.inputs.index("da")] = 0.1, -0.05
    x2, u2 = xm.copy(), um.copy()
    x2[lat] = -x2[lat]
    u2[[model.inputs.index("dr"), model.inputs.index("da")]] *= -1
    f1, _ = model.evaluate(0.0, xm, um)
    f2, _ = model.evaluate(0.0, x2, u2)
    assert f2[lat] == pytest.approx(-f1[lat], abs=1e-12)
    assert f2[lon] == pytest.approx(f1[lon], abs=1e-12)


def test_energy_is_conserved_without_aerodynamic_damping():
    """Rigid body + apparent masses + gravity/buoyancy: ½νᵀ𝓜ν + potential energy is constant."""
    model = lotte(ballonets=False)
    p = dict(model.parameters)
    p.update(eta_k=0.0, Cdc_hull=0.0, CD0_hull=0.0, eta_f=0.0, CD0_fin=0.0, CLa_fin=0.0,
             heaviness=0.97, x_cg=0.1, z_cg=0.45)
    x0 = _rest(model, u=3.0, v=0.4, w=0.5, p=0.2, q=0.1, r=0.05, phi=0.2, theta=0.1)
    t = np.arange(0.0, 20.0, 0.01)
    x, _ = simulate(model, t, np.zeros((t.size, model.n_inputs)), parameters=p, x0=x0)
    M_of = model.metadata["generalised_mass"]
    M, m, r_cg, _, rho = (np.asarray(a) for a in M_of(200.0, {k: jnp.asarray(v)
                                                               for k, v in p.items()}))
    B = float(rho) * model.metadata["geometry"]["volume"] * G0
    from aerosid.models.airship import _t_fg

    def energy(s):
        nu = s[:6]
        Tgf = np.asarray(_t_fg(s[6], s[7], s[8])).T
        z_cg = s[11] + (Tgf @ r_cg)[2]
        return 0.5 * nu @ M @ nu - float(m) * G0 * z_cg + B * s[11]

    e = np.array([energy(s) for s in x[::100]])
    assert np.ptp(e) / abs(e[0]) < 1e-7
    assert np.ptp(x[:, 0]) > 0.1           # the motion is not trivial


def test_sensor_positions_enter_the_observations(model):
    x = _rest(model, u=8.0, q=0.1, r=-0.05, theta=0.2)
    _, y = model.evaluate(0.0, x, np.zeros(model.n_inputs))
    i = model.outputs.index
    x_cs, _, z_cs = model.metadata["r_CS"]
    assert y[i("w_A")] == pytest.approx(-0.1 * x_cs, abs=1e-12)       # w - q x_CS
    assert y[i("u_A")] == pytest.approx(8.0 + 0.1 * z_cs, abs=1e-12)  # u + q z_CS
    assert y[i("v_A")] == pytest.approx(-0.05 * x_cs, abs=1e-12)      # v + r x_CS
    # GPS: NED velocity of the antenna, T_gf (V + Ω × r_GPS)
    r_g = np.array(model.metadata["r_GPS"])
    vb = np.array([8.0, 0, 0]) + np.cross([0, 0.1, -0.05], r_g)
    c, s = np.cos(0.2), np.sin(0.2)
    vn = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ vb
    assert [y[i("vn")], y[i("ve")], y[i("vd")]] == pytest.approx(vn, abs=1e-12)


def test_mass_follows_ballonet_air_with_altitude(model):
    M_of = model.metadata["generalised_mass"]
    p = {k: jnp.asarray(v) for k, v in model.parameters.items()}
    _, m200, r200, _, rho200 = M_of(jnp.asarray(200.0), p)
    _, m600, r600, _, rho600 = M_of(jnp.asarray(600.0), p)
    assert float(m600) < float(m200)          # ballonets empty as the helium expands
    assert float(r600[2]) < float(r200[2])    # the (low) ballonet air leaves: CG rises
    # heaviness changes little: gas and air densities fall together
    vol = model.metadata["geometry"]["volume"]
    bg200, bg600 = float(rho200) * vol / float(m200), float(rho600) * vol / float(m600)
    assert bg200 == pytest.approx(0.98)
    assert abs(bg600 - bg200) < 0.01


def test_flap_servo_follows_the_command():
    model = lotte(actuators=True)
    t = np.arange(0.0, 3.0, 0.01)
    u = np.zeros((t.size, model.n_inputs))
    u[:, model.inputs.index("de_cmd")] = 0.1
    x0 = _rest(model, u=8.0)
    x, y = simulate(model, t, u, x0=x0)
    tau = model.parameters["T_servo"]
    k = np.searchsorted(t, tau)
    assert x[k, model.states.index("de")] == pytest.approx(0.1 * (1 - np.exp(-1)), rel=1e-3)
    assert y[-1, model.outputs.index("de")] == pytest.approx(0.1, rel=1e-6)


def test_unknown_options_name_the_culprit():
    with pytest.raises(ModelError, match="fin_chord"):
        lotte(geometry={"fin_chord": 1.0})
    with pytest.raises(ModelError, match="CL_fin"):
        lotte(parameters={"CL_fin": 1.0})
    with pytest.raises(ModelError, match="r_CI"):
        lotte(r_CI=(1.0, 2.0))


def test_jacobians_are_finite_at_rest(model):
    J = jax.jacfwd(lambda x: model.f(0.0, x, jnp.zeros(model.n_inputs),
                                     dict(model.parameters)))(jnp.asarray(_rest(model)))
    assert np.all(np.isfinite(np.asarray(J)))


def test_every_signal_and_parameter_of_the_airship_models_has_a_unit():
    """`aerosid models lotte` shows units (was '?'); the linear models derive theirs."""
    from aerosid.models.airship import airship_lateral, airship_longitudinal

    for model in (lotte(), lotte(actuators=True)):
        names = [*model.states, *model.inputs, *model.outputs, *model.parameter_names]
        assert [n for n in names if model.unit(n) is None] == []
    assert lotte().unit("Iyy") == "kg*m^2" and lotte().unit("thrust") == "N"
    lon = airship_longitudinal(u0=9.5, reduced=True, sin_theta=True)
    assert (lon.unit("Zw"), lon.unit("Zq"), lon.unit("Mw"), lon.unit("M_de"), lon.unit("Zth"),
            lon.unit("bx_q")) == ("1/s", "m/s/rad", "rad/m/s", "1/s^2", "m/s^2", "rad/s^2")
    lat = airship_lateral()
    assert [n for n in lat.parameter_names if lat.unit(n) is None] == []
    assert lat.unit("Lv") == "rad/m/s" and lat.unit("phi_r") == ""
