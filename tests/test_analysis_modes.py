"""Modal analysis, root loci and derivative conversion (issue 5)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerosid.analysis.derivatives import (
    AirshipMass,
    FlightCondition,
    MassProperties,
    Reference,
    airship_force_derivatives,
    airship_stability_derivatives,
    coefficient_scale,
    to_dimensional,
    to_nondimensional,
)
from aerosid.analysis.modes import modal_analysis, root_locus
from aerosid.errors import ModelError

# airship study Table C.2, model values (B/G = 0.98, u0 = 9.5 m/s): reduced alpha-q-theta model
A_AIRSHIP = np.array([[-0.390, 3.937, 0.0], [0.108, -0.620, -0.137], [0.0, 1.0, 0.0]])
B_AIRSHIP = np.array([[-1.242], [-0.430], [0.0]])


def test_airship_reduced_longitudinal_modes_named():
    ma = modal_analysis(A_AIRSHIP, B_AIRSHIP, states=["w", "q", "theta"], inputs=["de"],
                        state_scale={"w": "m/s", "q": "deg/s", "theta": "deg"}, vehicle="airship")
    heave = ma.mode("heave/pitch subsidence")
    pend = ma.mode("longitudinal pendulum")
    assert heave.eigenvalue.real == pytest.approx(-1.0967, abs=1e-3)  # study: -1.15 (full model)
    assert heave.eigenvalue.imag == 0.0
    assert pend.eigenvalue.real == pytest.approx(0.04336, abs=1e-4)  # study: 0.042 +/- 0.2i
    assert pend.eigenvalue.imag == pytest.approx(0.21642, abs=1e-4)
    assert not pend.is_stable and heave.is_stable and not ma.is_stable
    assert pend.omega_n == pytest.approx(np.hypot(0.04336, 0.21642), rel=1e-3)
    assert pend.zeta == pytest.approx(-0.04336 / pend.omega_n, rel=1e-3)
    assert pend.period == pytest.approx(2 * np.pi / 0.21642, rel=1e-3)
    assert heave.time_constant == pytest.approx(1 / 1.0967, rel=1e-3)
    # pendulum dominated by theta (in deg) - the study's eigenvector diagram
    assert np.argmax(pend.magnitude) == 2 and pend.magnitude.max() == 1.0
    # modal control matrix: the elevator excites both modes
    assert ma.control_of("longitudinal pendulum")[0] > 1.0
    s = ma.summary()
    assert "longitudinal pendulum (unstable)" in s and "heave/pitch subsidence" in s
    d = json.loads(json.dumps(ma.to_dict()))
    assert d["modes"][0]["name"] == "heave/pitch subsidence"


def test_eigenvector_scaling_is_similarity():
    ma0 = modal_analysis(A_AIRSHIP, states=["w", "q", "theta"])
    ma1 = modal_analysis(A_AIRSHIP, states=["w", "q", "theta"],
                         state_scale={"q": "deg/s", "theta": "deg"})
    np.testing.assert_allclose(np.sort_complex(ma0.eigenvalues), np.sort_complex(ma1.eigenvalues),
                               atol=1e-12)
    for m0, m1 in zip(ma0.modes, ma1.modes, strict=True):
        v0 = m0.eigenvector * np.array([1, 180 / np.pi, 180 / np.pi])
        v0 = v0 / v0[np.argmax(np.abs(v0))]
        np.testing.assert_allclose(v0, m1.eigenvector, atol=1e-10)
    assert ma0.names == ("mode 1", "mode 2")


def _aircraft_lon():
    # states u [m/s], alpha [rad], q [rad/s], theta [rad]; a conventional transport aircraft
    return np.array([[-0.0453, 0.0363 * 100, 0.0, -9.81],
                     [-0.0037, -2.0354, 0.9723, 0.0],
                     [0.0034, -7.0301, -2.9767, 0.0],
                     [0.0, 0.0, 1.0, 0.0]])


def test_aircraft_longitudinal_and_lateral_names():
    ma = modal_analysis(_aircraft_lon(), states=["u", "alpha", "q", "theta"], vehicle="aircraft")
    assert set(ma.names) == {"short period", "phugoid"}
    sp, ph = ma.mode("short period"), ma.mode("phugoid")
    assert sp.omega_n > 10 * ph.omega_n
    lam = np.linalg.eigvals(_aircraft_lon())
    assert sp.omega_n == pytest.approx(np.abs(lam).max(), rel=1e-10)
    # lateral: beta, p, r, phi
    A = np.array([[-0.1, 0.0, -1.0, 0.05], [-4.0, -1.5, 0.5, 0.0], [2.0, -0.05, -0.2, 0.0],
                  [0.0, 1.0, 0.0, 0.0]])
    ml = modal_analysis(A, states=["beta", "p", "r", "phi"], vehicle="aircraft")
    assert set(ml.names) == {"dutch roll", "roll", "spiral"}
    assert abs(ml.mode("roll").eigenvalue) > abs(ml.mode("spiral").eigenvalue)
    with pytest.raises(ModelError, match="mix"):
        modal_analysis(np.eye(5), states=["u", "w", "q", "p", "r"], vehicle="aircraft")


def test_airship_lateral_names():
    # v, p, r, phi with an unstable sideslip subsidence (illustrative, Lotte-like)
    A = np.array([[0.05, 0.0, -1.0, 0.1], [0.02, -0.8, 0.1, -1.5], [0.02, 0.0, -0.9, 0.0],
                  [0.0, 1.0, 0.0, 0.0]])
    ma = modal_analysis(A, states=["v", "p", "r", "phi"], vehicle="airship",
                        state_scale={"p": "deg/s", "r": "deg/s", "phi": "deg"})
    assert set(ma.names) == {"roll pendulum", "sideslip subsidence", "yaw subsidence"}
    ss, ys = ma.mode("sideslip subsidence"), ma.mode("yaw subsidence")
    assert ss.magnitude[0] / ss.magnitude[2] > ys.magnitude[0] / ys.magnitude[2]
    assert not ss.is_stable and ys.is_stable


def test_root_locus_tracks_branches():
    # A(k) = [[0, 1], [-k, -0.5]]: eigenvalues -0.25 +/- sqrt(0.0625 - k)
    loc = root_locus(lambda k: [[0.0, 1.0], [-k, -0.5]], np.linspace(0.0, 1.0, 21))
    assert loc.eigenvalues.shape == (21, 2)
    for k, lam in zip(loc.values, loc.eigenvalues, strict=True):
        np.testing.assert_allclose(np.sort_complex(lam),
                                   np.sort_complex(np.roots([1.0, 0.5, k])), atol=1e-12)
    # continuity: consecutive points of a branch stay close
    jumps = np.abs(np.diff(loc.eigenvalues, axis=0))
    assert jumps.max() < 0.25
    assert len(loc.to_dict()["values"]) == 21


def test_modal_analysis_validation():
    with pytest.raises(ModelError, match="square"):
        modal_analysis(np.ones((2, 3)))
    with pytest.raises(ModelError, match="state_scale"):
        modal_analysis(np.eye(2), states=["a", "b"], state_scale={"c": 2.0})
    with pytest.raises(ModelError, match="vehicle"):
        modal_analysis(np.eye(2), vehicle="submarine")
    with pytest.raises(ModelError, match="B must"):
        modal_analysis(np.eye(2), np.ones((3, 1)))


# ------------------------------------------------------------------ derivative conversion
FC = FlightCondition(airspeed=104.67, density=0.792)
REF = Reference.aircraft(area=30.1, chord=2.43, span=14.45)
MP = MassProperties(mass=7472.0, Ixx=3.0e4, Iyy=6.5e4, Izz=9.0e4)


def test_aircraft_conversion_formulas_and_round_trip():
    qS = FC.dynamic_pressure * REF.area
    name, k = coefficient_scale("Zw", condition=FC, reference=REF, mass=MP)
    assert name == "CZ_alpha" and k == pytest.approx(qS / (MP.mass * FC.airspeed))
    name, k = coefficient_scale("Mq", condition=FC, reference=REF, mass=MP)
    assert name == "Cm_q" and k == pytest.approx(qS * 2.43**2 / (2 * MP.Iyy * FC.airspeed))
    name, k = coefficient_scale("Lp", condition=FC, reference=REF, mass=MP)
    assert name == "Cl_p" and k == pytest.approx(qS * 14.45**2 / (2 * MP.Ixx * FC.airspeed))
    name, k = coefficient_scale("Nbeta", condition=FC, reference=REF)
    assert name == "Cn_beta" and k == pytest.approx(qS * 14.45)
    dims = {"Zw": -1.2, "Mq": -2.0, "Malpha": -5.0, "Mde": -7.0, "Yv": -0.15, "Nr": -0.3,
            "Xu": -0.02, "Zde": -0.3}
    coefs = to_nondimensional(dims, condition=FC, reference=REF, mass=MP)
    assert set(coefs) >= {"CZ_alpha", "Cm_q", "Cm_alpha", "Cm_de", "CY_beta", "Cn_r", "CX_u"}
    back = to_dimensional(coefs, condition=FC, reference=REF, mass=MP, velocity_form=True)
    back["Malpha"] = to_dimensional({"Cm_alpha": coefs["Cm_alpha"]}, condition=FC,
                                    reference=REF, mass=MP, velocity_form=False)["Malpha"]
    back.pop("Mw")
    for n, v in dims.items():
        assert back[n] == pytest.approx(v, rel=1e-12)
    with pytest.raises(ModelError, match="twice"):
        to_nondimensional({"Zw": 1.0, "Zalpha": 1.0}, condition=FC, reference=REF)
    with pytest.raises(ModelError, match="variable"):
        coefficient_scale("Zfoo", condition=FC, reference=REF)
    with pytest.raises(ModelError, match="airspeed"):
        FlightCondition(airspeed=-1.0, density=1.0)


def test_airship_apparent_mass_table_b4():
    # Lotte-like mass properties; apparent masses negative (they add to the mass)
    am = AirshipMass(mass=120.0, Ixx=500.0, Iyy=2500.0, Izz=2600.0, Ixz=-10.0, z_cg=0.4,
                     X_udot=-12.0, Y_vdot=-90.0, Z_wdot=-95.0, L_pdot=-5.0, M_qdot=-900.0,
                     N_rdot=-950.0)
    u0, w0 = 9.5, 0.3
    # full stability-derivative matrix with Table C.2 model values (u, w, q, theta)
    A = np.array([[-0.099, -0.419, -0.023, -0.249], [-0.005, -0.390, 3.937, 0.015],
                  [-0.004, 0.108, -0.620, -0.137], [0.0, 0.0, 1.0, 0.0]])
    B = np.array([[0.172], [-1.242], [-0.430], [0.0]])
    F, G = airship_force_derivatives(A, B, mass=am, u0=u0, w0=w0)
    m, mz = am.mass, am.mass * am.z_cg
    # Table B.4 rows (the small terms the table drops are kept here)
    assert F[1, 1] == pytest.approx((m - am.Z_wdot) * A[1, 1])  # Z,w
    assert F[1, 2] == pytest.approx((m - am.Z_wdot) * A[1, 2] - m * u0)  # Z,q
    assert F[2, 2] == pytest.approx((am.Iyy - am.M_qdot) * A[2, 2] + mz * A[0, 2] + mz * w0)  # M,q
    assert F[0, 0] == pytest.approx((m - am.X_udot) * A[0, 0] + mz * A[2, 0])  # X,u
    assert F[2, 3] == pytest.approx((am.Iyy - am.M_qdot) * A[2, 3] + mz * A[0, 3])  # M,theta
    assert G[1, 0] == pytest.approx((m - am.Z_wdot) * B[1, 0])  # Z,eta
    A2, B2 = airship_stability_derivatives(F, G, mass=am, u0=u0, w0=w0)
    np.testing.assert_allclose(A2, A, atol=1e-12)
    np.testing.assert_allclose(B2, B, atol=1e-12)
    # lateral: Y,r = (m - Yvdot) Yr - m zcg Lr + m u0 ; L,p = Ixx' Lp - m zcg Yp + Ixz Np + m zcg w0
    Al = np.array([[-0.2, 0.1, -6.0, 0.3], [0.02, -0.9, 0.1, -1.4], [0.05, 0.01, -0.8, 0.0],
                   [0.0, 1.0, 0.0, 0.0]])
    Fl, _ = airship_force_derivatives(Al, mass=am, u0=u0, w0=w0, subsystem="lateral")
    assert Fl[0, 2] == pytest.approx((m - am.Y_vdot) * Al[0, 2] - mz * Al[1, 2] + m * u0)
    assert Fl[1, 1] == pytest.approx((am.Ixx - am.L_pdot) * Al[1, 1] - mz * Al[0, 1]
                                     + am.Ixz * Al[2, 1] + mz * w0)
    assert Fl[2, 0] == pytest.approx((am.Izz - am.N_rdot) * Al[2, 0] + am.Ixz * Al[1, 0])
    # coefficients with the airship reference (area V^(2/3), rates by l_R/u0), eq. B.62-B.63
    ref = Reference.airship(volume=110.0, length=16.0)
    fc = FlightCondition(airspeed=u0, density=1.2)
    c = to_nondimensional({"Zw": F[1, 1], "Mq": F[2, 2]}, condition=fc, reference=ref)
    assert c["CZ_alpha"] == pytest.approx(2 * F[1, 1] / (1.2 * u0 * 110.0 ** (2 / 3)))
    assert c["Cm_q"] == pytest.approx(2 * F[2, 2] / (1.2 * u0 * 110.0 ** (2 / 3) * 16.0**2))
    with pytest.raises(ModelError, match="subsystem"):
        airship_force_derivatives(A, mass=am, u0=u0, subsystem="vertical")


def test_lateral_modes_of_the_library_lateral_model_are_named():
    """Roll, spiral and Dutch roll of the β-as-state lateral model, against numpy's eigenvalues."""
    from aerosid.models.library import lateral_directional

    model = lateral_directional(beta_as="state", V0=100.0, parameters={"N_beta": 3.0})
    A, B, _, _ = (np.asarray(m) for m in model.matrices())
    ma = modal_analysis(A, B, states=model.states, inputs=model.inputs, vehicle="aircraft")
    lam = np.linalg.eigvals(A)
    dutch = ma.mode("dutch roll")
    osc = lam[np.abs(lam.imag) > 1e-9]
    assert dutch.omega_n == pytest.approx(abs(osc[0]), rel=1e-10)
    real = np.sort(lam[np.abs(lam.imag) <= 1e-9].real)
    assert ma.mode("roll").eigenvalue.real == pytest.approx(real[0], rel=1e-10)  # fastest
    assert ma.mode("spiral").eigenvalue.real == pytest.approx(real[-1], rel=1e-10)  # slowest
