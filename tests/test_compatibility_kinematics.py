"""Kinematics of the flight-path reconstruction against an independent rigid-body motion.

A body translates with constant inertial velocity and rotates about a fixed axis
with angular acceleration. Positions of sensor points in NED are differentiated
with JAX (exact), so the velocity of a nose-boom vane and the specific force of
an accelerometer away from the CG are known without the formulas under test.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerosid.models.kinematics import (
    body_from_ned,
    flight_path_reconstruction,
    sensor_acceleration,
    sensor_velocity,
)

G = 9.80665
AXIS = jnp.array([0.3, -0.5, 0.8]) / jnp.linalg.norm(jnp.array([0.3, -0.5, 0.8]))
V_NED = jnp.array([60.0, 8.0, -3.0])          # constant inertial velocity of the CG [m/s]
R_ACC = (1.2, -0.4, 0.3)                      # accelerometer from the CG [m]
R_VANE = (6.5, 0.2, -0.4)                     # nose-boom vane from the CG [m]


def _skew(n):
    return jnp.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])


def _angle(t):
    return 0.4 * t + 0.3 * t**2            # rotation angle about AXIS [rad]


def _C(t):
    """Body -> NED direction cosines: a fixed initial attitude times a rotation about AXIS."""
    phi0, th0, psi0 = 0.2, 0.1, 0.7
    cf, sf, ct, st, cp, sp = (jnp.cos(phi0), jnp.sin(phi0), jnp.cos(th0), jnp.sin(th0),
                              jnp.cos(psi0), jnp.sin(psi0))
    Rz = jnp.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1.0]])
    Ry = jnp.array([[ct, 0, st], [0, 1.0, 0], [-st, 0, ct]])
    Rx = jnp.array([[1.0, 0, 0], [0, cf, -sf], [0, sf, cf]])
    K = _skew(AXIS)
    a = _angle(t)
    rot = jnp.eye(3) + jnp.sin(a) * K + (1 - jnp.cos(a)) * K @ K   # body-fixed axis rotation
    return Rz @ Ry @ Rx @ rot


def _point(t, r):
    return V_NED * t + _C(t) @ jnp.asarray(r)


def _euler(t):
    C = _C(t)
    return jnp.array([jnp.arctan2(C[2, 1], C[2, 2]), -jnp.arcsin(C[2, 0]),
                      jnp.arctan2(C[1, 0], C[0, 0])])


def _omega(t):
    return AXIS * jax.grad(_angle)(t)   # body components of the angular velocity


def _omega_dot(t):
    return jax.jacfwd(_omega)(t)


T = 0.9
_velocity = jax.jit(jax.jacfwd(_point), static_argnums=1)          # d/dt of a point [NED]
_acceleration = jax.jit(jax.jacfwd(jax.jacfwd(_point)), static_argnums=1)


def test_vane_velocity_is_cg_velocity_plus_omega_cross_r():
    v_point = _C(T).T @ _velocity(T, R_VANE)          # body axes
    v_cg = _C(T).T @ V_NED
    got = sensor_velocity(tuple(v_cg), tuple(_omega(T)), R_VANE)
    np.testing.assert_allclose(np.array(got), np.array(v_point), rtol=0, atol=1e-12)


def test_accelerometer_away_from_cg():
    a_point = _C(T).T @ _acceleration(T, R_ACC)
    got = sensor_acceleration((0.0, 0.0, 0.0), tuple(_omega(T)), tuple(_omega_dot(T)), R_ACC)
    np.testing.assert_allclose(np.array(got), np.array(a_point), rtol=0, atol=1e-12)
    assert np.linalg.norm(np.array(got)) > 0.5   # the terms matter in this case


def test_body_from_ned_matches_direction_cosines():
    phi, th, psi = _euler(T)
    w = (3.0, -2.0, 1.0)
    np.testing.assert_allclose(np.array(body_from_ned(phi, th, psi, w)),
                               np.array(_C(T).T @ jnp.array(w)), atol=1e-13)


@pytest.fixture(scope="module")
def model():
    return flight_path_reconstruction(longitudinal=False, positions={"acc": R_ACC,
                                      "alpha": R_VANE, "beta": R_VANE, "V": R_VANE}, g=G)


def _measurements(t):
    """Specific force at the accelerometer, rates, their derivative (body axes)."""
    g_ned = jnp.array([0.0, 0.0, G])
    f_acc = _C(t).T @ (_acceleration(t, R_ACC) - g_ned)
    return jnp.concatenate([f_acc, _omega(t), _omega_dot(t)])


def test_state_equations_match_rigid_body_motion(model):
    assert model.inputs == ("ax", "ay", "az", "p", "q", "r", "pdot", "qdot", "rdot")
    x = jnp.concatenate([_C(T).T @ V_NED, _euler(T)])
    xdot_true = jax.jacfwd(lambda t: jnp.concatenate([_C(t).T @ V_NED, _euler(t)]))(T)
    xdot, _ = model.evaluate(T, np.asarray(x), np.asarray(_measurements(T)))
    np.testing.assert_allclose(xdot, np.asarray(xdot_true), rtol=0, atol=1e-10)


def test_output_equations_give_airdata_at_the_vane(model):
    x = jnp.concatenate([_C(T).T @ V_NED, _euler(T)])
    _, y = model.evaluate(T, np.asarray(x), np.asarray(_measurements(T)))
    u, v, w = np.asarray(_C(T).T @ _velocity(T, R_VANE))
    V = np.sqrt(u * u + v * v + w * w)
    np.testing.assert_allclose(y[:3], [V, np.arctan2(w, u), np.arcsin(v / V)], atol=1e-12)
    np.testing.assert_allclose(y[3:], np.asarray(_euler(T)), atol=1e-14)
    # the boom matters: alpha at the vane differs from alpha at the CG by > 0.1 deg
    uc, _, wc = np.asarray(_C(T).T @ V_NED)
    assert abs(y[1] - np.arctan2(wc, uc)) > np.deg2rad(0.1)


def test_wind_enters_as_air_relative_velocity():
    m = flight_path_reconstruction(longitudinal=False, wind=True)
    x = np.array([60.0, 1.0, 4.0, 0.1, 0.05, 0.3])
    p = {"wind_N": 5.0, "wind_E": -3.0, "wind_D": 0.5}
    _, y = m.evaluate(0.0, x, np.zeros(6), p)
    wb = np.array(body_from_ned(*x[3:], (5.0, -3.0, 0.5)))
    ua, va, wa = x[:3] - wb
    np.testing.assert_allclose(y[0], np.sqrt(ua**2 + va**2 + wa**2), rtol=1e-14)
    np.testing.assert_allclose(y[1], np.arctan2(wa, ua), rtol=1e-14)
