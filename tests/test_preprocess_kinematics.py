"""Kinematics on channels: round trips (hypothesis), closed-form cases, air data eqs. 2-4."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aerosid import FlightData
from aerosid.atmosphere import G0
from aerosid.preprocess import kinematics as k

angle = st.floats(-np.pi + 1e-6, np.pi - 1e-6)
pitch = st.floats(-1.5, 1.5)
quat = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)
vec = st.lists(st.floats(-100, 100), min_size=3, max_size=3)


@settings(max_examples=200, deadline=None)
@given(angle, pitch, angle)
def test_euler_quaternion_dcm_round_trips(phi, theta, psi):
    q = k.euler_to_quaternion(phi, theta, psi)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(k.quaternion_to_euler(q), (phi, theta, psi), atol=1e-9)
    C = k.euler_to_dcm(phi, theta, psi)
    np.testing.assert_allclose(C, k.quaternion_to_dcm(q), atol=1e-12)
    np.testing.assert_allclose(k.dcm_to_euler(C), (phi, theta, psi), atol=1e-9)
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(C) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(quat, vec)
def test_quaternion_dcm_and_frames(q, v):
    q = k.normalize_quaternion(q)
    back = k.dcm_to_quaternion(k.quaternion_to_dcm(q))
    assert back[0] >= 0
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9   # q and -q: one attitude
    np.testing.assert_allclose(k.ned_to_body(k.body_to_ned(v, q), q), v, atol=1e-9)
    # -q is the same rotation
    np.testing.assert_allclose(k.quaternion_to_dcm(-q), k.quaternion_to_dcm(q), atol=1e-15)


def test_gravity_and_inertial_acceleration():
    level = k.euler_to_quaternion(0.0, 0.0, 0.7)
    np.testing.assert_allclose(k.gravity_body(level), [0, 0, G0], atol=1e-12)
    nose_up = k.euler_to_quaternion(0.0, np.pi / 2, 0.0)       # tail-sitter hover
    np.testing.assert_allclose(k.gravity_body(nose_up), [-G0, 0, 0], atol=1e-12)
    banked = k.euler_to_quaternion(np.pi / 6, 0.0, 0.0)
    np.testing.assert_allclose(k.gravity_body(banked), [0, G0 / 2, G0 * np.sqrt(3) / 2],
                               atol=1e-12)
    # at rest the accelerometer reads -g_body: inertial acceleration zero
    np.testing.assert_allclose(k.inertial_acceleration(-k.gravity_body(banked), banked), 0,
                               atol=1e-12)


def test_air_data_eqs_2_to_4():
    psi = 0.4
    q = k.euler_to_quaternion(0.0, 0.0, psi)
    u, v, w = 20.0, 1.0, 2.0
    v_ned = k.body_to_ned([u, v, w], q)
    wind = np.array([3.0, -2.0, 0.0])
    V, alpha, beta, uvw = k.air_data(v_ned + wind, q, wind)
    np.testing.assert_allclose(uvw, [u, v, w], atol=1e-12)
    assert V == pytest.approx(np.sqrt(u**2 + v**2 + w**2))
    assert alpha == pytest.approx(np.arctan(w / u))
    assert beta == pytest.approx(np.arcsin(v / V))
    assert k.air_data(wind, q, wind)[0] == pytest.approx(0.0)   # drifting with the wind


def test_hemisphere_and_interpolation():
    t = np.linspace(0, 2, 21)
    truth = k.euler_to_quaternion(0.1, 0.2, 1.5 * t)
    flipped = truth * np.where(np.arange(t.size) % 3 == 1, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(k.align_hemisphere(flipped), truth, atol=1e-15)
    tn = np.linspace(0, 2, 101)
    qi = k.interpolate_quaternion(tn, t, flipped)
    _, _, psi = k.quaternion_to_euler(qi)
    np.testing.assert_allclose(np.unwrap(psi), 1.5 * tn, atol=2e-4)   # nlerp ~ slerp
    np.testing.assert_allclose(np.linalg.norm(qi, axis=1), 1.0, atol=1e-12)


def test_add_kinematics_step():
    t = np.arange(50) * 0.1
    q = k.euler_to_quaternion(0.05, 0.1 + 0.0 * t, 0.3)
    v_ned = k.body_to_ned(np.tile([15.0, 0.5, 1.0], (50, 1)), q)
    chans = {f"q{i}": q[:, i] for i in range(4)}
    chans.update(vn=v_ned[:, 0], ve=v_ned[:, 1], vd=v_ned[:, 2])
    d = k.add_kinematics(FlightData.from_arrays(t, chans))
    np.testing.assert_allclose(d["theta"], 0.1, atol=1e-12)
    np.testing.assert_allclose(d["alpha"], np.arctan(1 / 15), atol=1e-12)
    assert d.metadata["kinematics"]["wind"].startswith("zero")
    assert "ax_i" not in d          # no accelerations given
