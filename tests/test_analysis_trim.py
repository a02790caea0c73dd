"""Trim, exact linearisation, subsystem split and HFB-320 modes at trim (issue 5)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.analysis.trim import linearise, split_subsystems, trim
from aerosid.errors import ModelError
from aerosid.models.library import hfb320_longitudinal

NAMES = ["CD0", "CD_V", "CD_alpha", "CL0", "CL_V", "CL_alpha", "Cm0", "Cm_V", "Cm_alpha",
         "Cm_q", "Cm_de"]
EST = [0.117758, -0.0517459, 0.234846, -0.204711, 0.363549, 3.21232, 0.134413, -0.0139045,
       -1.00241, -27.0570, -1.43707]
X0 = {"V": 106.023, "alpha": 0.111685, "theta": 0.104887, "q": 0.0}
GAMMA = 0.104887 - 0.111685  # flight-path angle of the recorded initial condition [rad]


@pytest.fixture(scope="module")
def trimmed():
    model = hfb320_longitudinal(parameters=dict(zip(NAMES, EST, strict=True)))
    tr = trim(model, X0, {"de": -0.008, "thrust": 12000.0},
              free=["alpha", "theta", "de", "thrust"], flight_path_angle=GAMMA)
    return model, tr


def _fd_jacobian(fun, z, h=1e-6):
    cols = []
    for i in range(z.size):
        dz = np.zeros_like(z)
        dz[i] = h * max(1.0, abs(z[i]))
        cols.append((np.asarray(fun(z + dz)) - np.asarray(fun(z - dz))) / (2 * dz[i]))
    return np.column_stack(cols)


def test_trim_steady_rectilinear(trimmed):
    model, tr = trimmed
    assert tr.success
    assert np.max(np.abs(tr.xdot)) < 1e-10
    assert tr.states["V"] == 106.023 and tr.states["q"] == 0.0
    assert tr.states["theta"] - tr.states["alpha"] == pytest.approx(GAMMA, abs=1e-12)
    # measured: alpha 0.11470 rad, de -0.012763 rad, thrust 12033 N
    assert tr.states["alpha"] == pytest.approx(0.11470, abs=1e-4)
    assert tr.inputs["de"] == pytest.approx(-0.012763, abs=1e-5)
    assert tr.inputs["thrust"] == pytest.approx(12032.6, rel=1e-4)
    assert "converged" in tr.summary() and tr.to_dict()["success"]


def test_linearisation_exact_vs_finite_differences(trimmed):
    model, tr = trimmed
    lin = linearise(model, tr, None)
    assert lin.A.shape == (4, 4) and lin.B.shape == (4, 2)
    assert lin.C.shape == (7, 4) and lin.D.shape == (7, 2)
    p = dict(model.parameters)
    fx = lambda x: model.f(0.0, x, tr.u, p)
    fu = lambda u: model.f(0.0, tr.x, u, p)
    hx = lambda x: model.h(0.0, x, tr.u, p)
    np.testing.assert_allclose(lin.A, _fd_jacobian(fx, tr.x), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(lin.B, _fd_jacobian(fu, tr.u), rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(lin.C, _fd_jacobian(hx, tr.x), rtol=1e-6, atol=1e-9)


def test_hfb320_modes_at_trim_against_independent_eigen_solution(trimmed):
    model, tr = trimmed
    ma = linearise(model, tr, None).modal_analysis(
        vehicle="aircraft", state_scale={"alpha": "deg", "theta": "deg", "q": "deg/s"})
    sp, ph = ma.mode("short period"), ma.mode("phugoid")
    # independent: finite-difference A and the roots of its characteristic polynomial
    p = dict(model.parameters)
    A_fd = _fd_jacobian(lambda x: model.f(0.0, x, tr.u, p), tr.x)
    roots = np.roots(np.poly(A_fd))
    roots = roots[roots.imag > 0]
    fast, slow = sorted(roots, key=abs)[::-1]
    for mode, lam in ((sp, fast), (ph, slow)):
        assert mode.omega_n == pytest.approx(abs(lam), rel=1e-6)
        assert mode.zeta == pytest.approx(-lam.real / abs(lam), rel=1e-5)
    # measured values of the identified HFB-320 at this trim
    assert sp.omega_n == pytest.approx(2.048, abs=2e-3)
    assert sp.zeta == pytest.approx(0.410, abs=2e-3)
    assert ph.omega_n == pytest.approx(0.1434, abs=5e-4)
    assert ph.zeta == pytest.approx(0.067, abs=2e-3)
    assert ph.magnitude[0] == pytest.approx(1.0, abs=1e-12)  # phugoid dominated by airspeed
    assert np.argmax(sp.magnitude) == 3  # short period dominated by pitch rate [deg/s]


def test_subsystem_split_and_validation(trimmed):
    model, tr = trimmed
    lin = linearise(model, tr.x, tr.u)
    parts = split_subsystems(lin, longitudinal_inputs=["de"])
    assert set(parts) == {"longitudinal"}
    lon = parts["longitudinal"]
    assert lon.states == ("V", "alpha", "theta", "q") and lon.inputs == ("de",)
    np.testing.assert_allclose(lon.B[:, 0], lin.B[:, 0])
    sub = lin.subsystem(["alpha", "q"], ["de"], ["alpha", "q"])
    np.testing.assert_allclose(sub.A, lin.A[np.ix_([1, 3], [1, 3])])
    with pytest.raises(ModelError, match="free"):
        trim(model, X0, [0.0, 1.0], free=["nope"])
    with pytest.raises(ModelError, match="x_guess"):
        trim(model, {"V": 1.0}, [0.0, 1.0], free=["alpha"])
    with pytest.raises(ModelError, match="unknown"):
        lin.subsystem(["w"])
