"""In-flight coefficients: Twin Otter stored CX..Cn columns, synthetic 6-DoF case."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io as sio
from scipy.optimize import least_squares as nls

from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError
from aerosid.estimation.inflight import Inertia, inflight_coefficients
from aerosid.units import FT, G0, LBF, SLUG
from conftest import shared_file

DTR = np.pi / 180.0


def twin_otter_si():
    """Twin Otter flight 017 in SI units (the README's 1-based columns), plus the stored
    coefficients (SIDPAC columns 61-69) and the geometry."""
    m = sio.loadmat(shared_file("sidpac/totter_f1_017_data.mat"), squeeze_me=True,
                    struct_as_record=False)
    f = m["fdata"]
    col = lambda k: f[:, k - 1]
    slugft2 = SLUG * FT ** 2
    data = FlightData.from_arrays(m["t"], {
        "ax": col(11) * G0, "ay": col(12) * G0, "az": col(13) * G0,
        "p": col(5) * DTR, "q": col(6) * DTR, "r": col(7) * DTR,
        "pdot": col(42) * DTR, "qdot": col(43) * DTR, "rdot": col(44) * DTR,
        "qbar": col(27) * LBF / FT ** 2, "alpha": col(4) * DTR, "beta": col(3) * DTR,
        "mass": col(48) * SLUG, "Ixx": col(49) * slugft2, "Iyy": col(50) * slugft2,
        "Izz": col(51) * slugft2, "Ixz": col(52) * slugft2,
        "T1": col(38) * LBF, "T2": col(39) * LBF})
    stored = {n: col(k) for n, k in (("CX", 61), ("CY", 62), ("CZ", 63), ("Cl", 64), ("Cm", 65),
                                     ("Cn", 66), ("CD", 67), ("CYw", 68), ("CL", 69),
                                     ("CT", 70))}
    geom = dict(sarea=float(m["sarea"]) * FT ** 2, span=float(m["bspan"]) * FT,
                chord=float(m["cbar"]) * FT)
    return data, stored, geom


def compute(data, geom, **kw):
    return inflight_coefficients(
        data, mass="mass", inertia=Inertia("Ixx", "Iyy", "Izz", "Ixz"), thrust=("T1", "T2"),
        angular_accelerations=("pdot", "qdot", "rdot"), **geom, **kw)


def rel(a, b):
    return float(np.max(np.abs(a - b)) / np.std(b))


def test_twin_otter_force_coefficients_match_stored_columns():
    data, stored, geom = twin_otter_si()
    out = compute(data, geom)
    # SIDPAC uses g = 32.174 ft/s^2; 9.80665 m/s^2 / 0.3048 differs by 1.5e-6 relative
    for name in ("CX", "CZ", "CD", "CL", "CT"):
        np.testing.assert_allclose(out[name], stored[name], rtol=5e-6, atol=1e-9)


def test_twin_otter_moments_match_after_instrument_bias_corrections():
    """The stored CY, Cl, Cm, Cn were computed from bias-corrected ay, p and r: with three
    constant rate biases (and one ay bias) our equations reproduce them to round-off."""
    data, stored, geom = twin_otter_si()
    raw = compute(data, geom)
    assert rel(raw["Cn"], stored["Cn"]) < 1e-4          # nearly equal without corrections
    assert rel(raw["Cm"], stored["Cm"]) > 0.1           # ...but Cm is sensitive to r bias

    def corrected(b):
        d = data.with_channels({"p": data["p"] + b[0], "q": data["q"] + b[1],
                                "r": data["r"] + b[2], "ay": data["ay"] + b[3]})
        return compute(d, geom)

    def residual(b):
        out = corrected(b)
        return np.concatenate([(out[n] - stored[n]) / np.std(stored[n])
                               for n in ("CY", "Cl", "Cm", "Cn")])

    fit = nls(residual, np.zeros(4), x_scale=[1e-3, 1e-3, 1e-3, 1.0])
    bp, bq, br, bay = fit.x
    assert bp / DTR == pytest.approx(-0.1109, abs=2e-4)       # deg/s
    assert abs(bq / DTR) < 1e-6
    assert br / DTR == pytest.approx(1.1079, abs=2e-4)
    assert bay / G0 == pytest.approx(0.11342, abs=1e-4)       # g
    out = corrected(fit.x)
    for name in ("CY", "Cl", "Cm", "Cn"):
        assert rel(out[name], stored[name]) < 2e-5, name
    # the stored wind-axis CYw used a slightly different sideslip (not reproduced): 2 % of std
    assert rel(out["CYw"], stored["CYw"]) < 0.03


def test_synthetic_rigid_body_with_differentiated_rates():
    n, dt = 1001, 0.01
    t = np.arange(n) * dt
    w = 2 * np.pi * 0.5
    p, q, r = 0.2 * np.sin(w * t), 0.1 * np.cos(w * t), 0.05 * np.sin(2 * w * t)
    pd, qd, rd = 0.2 * w * np.cos(w * t), -0.1 * w * np.sin(w * t), 0.1 * w * np.cos(2 * w * t)
    I = dict(Ixx=1200.0, Iyy=3000.0, Izz=3900.0, Ixz=150.0)
    qs, b, c = 5000.0 * 12.0, 10.0, 1.3
    Cl = (I["Ixx"] * pd - I["Ixz"] * (rd + p * q) + (I["Izz"] - I["Iyy"]) * q * r) / (qs * b)
    alpha = 0.05 + 0.01 * np.sin(w * t)
    data = FlightData.from_arrays(t, dict(
        ax=np.full(n, 0.5), ay=np.zeros(n), az=np.full(n, -9.0), p=p, q=q, r=r,
        qbar=np.full(n, 5000.0), alpha=alpha, beta=np.zeros(n)))
    out = inflight_coefficients(data, mass=900.0, inertia=Inertia(**I), sarea=12.0, span=b,
                                chord=c, thrust=300.0,
                                differentiation={"method": "savgol", "window_s": 0.2})
    inner = slice(20, -20)
    np.testing.assert_allclose(out["Cl"][inner], Cl[inner], atol=1e-4 * np.ptp(Cl))
    np.testing.assert_allclose(out["qdot"][inner], qd[inner], atol=1e-4)
    cx, cz = (900 * 0.5 - 300) / qs, 900 * -9.0 / qs
    np.testing.assert_allclose(out["CL"], cx * np.sin(alpha) - cz * np.cos(alpha), rtol=1e-12)
    assert out.channel("Cm").unit == ""


def test_front_door():
    data, _, geom = twin_otter_si()
    with pytest.raises(OptionError, match="Inertia"):
        inflight_coefficients(data, mass=1.0, inertia=(1, 2, 3), **geom)
    with pytest.raises(OptionError, match="span"):
        compute(data, {**geom, "span": -1.0})
    with pytest.raises(ChannelError, match="rdot"):
        inflight_coefficients(data, mass="mass", inertia=Inertia(1, 1, 1), **geom,
                              angular_accelerations=("pdot", "qdot", "rdot_x"))
    with pytest.raises(OptionError, match="mass"):
        inflight_coefficients(data, mass=np.ones(3), inertia=Inertia(1, 1, 1), **geom,
                              angular_accelerations=("pdot", "qdot", "rdot"))
