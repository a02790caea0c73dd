"""Air-data helpers and derived channels on FlightData (pipeline steps usable from Python)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.atmosphere import R_AIR, isa
from aerosid.errors import ChannelError, OptionError
from aerosid.preprocess import air_data, derive_channels, flow_conditions
from aerosid.preprocess.airdata import body_from_ned

T = np.linspace(0.0, 10.0, 101)
RNG = np.random.default_rng(4)
UVW = np.column_stack([60 + RNG.normal(0, 2, T.size), RNG.normal(0, 3, T.size),
                       5 + RNG.normal(0, 2, T.size)])
EUL = np.column_stack([RNG.normal(0, 0.3, T.size), RNG.normal(0.05, 0.1, T.size),
                       RNG.uniform(-np.pi, np.pi, T.size)])


def _ned_from_body(phi, theta, psi, x, y, z):
    """Inverse rotation, built column by column from body_from_ned (orthonormal)."""
    e = np.eye(3)
    cols = [np.stack(body_from_ned(phi, theta, psi, *e[i]), axis=-1) for i in range(3)]
    M = np.stack(cols, axis=-1)           # body_from_ned matrix per sample, (n, 3, 3)
    return np.einsum("nji,nj->ni", M, np.column_stack([x, y, z]))


def test_air_data_from_body_velocities():
    d = FlightData.from_arrays(T, dict(zip("uvw", UVW.T, strict=True)))
    out = air_data(d)
    u, v, w = UVW.T
    V = np.sqrt(u**2 + v**2 + w**2)
    np.testing.assert_allclose(out["V"], V, rtol=1e-15)
    np.testing.assert_allclose(out["alpha"], np.arctan(w / u), rtol=1e-13)
    np.testing.assert_allclose(out["beta"], np.arcsin(v / V), rtol=1e-13)
    assert out.channel("alpha").unit == "rad" and "air data" in out.metadata["preprocessing"][-1]


def test_air_data_from_ned_velocities_and_wind():
    wind = (4.0, -3.0, 0.5)
    ned = _ned_from_body(*EUL.T, *UVW.T) + np.array(wind)
    d = FlightData.from_arrays(T, {"vn": ned[:, 0], "ve": ned[:, 1], "vd": ned[:, 2],
                                   "phi": EUL[:, 0], "theta": EUL[:, 1], "psi": EUL[:, 2]})
    out = air_data(d, ned=("vn", "ve", "vd"), wind=wind)
    body = air_data(FlightData.from_arrays(T, dict(zip("uvw", UVW.T, strict=True))))
    for c in ("V", "alpha", "beta"):
        np.testing.assert_allclose(out[c], body[c], rtol=1e-12, atol=1e-12)
    with pytest.raises(OptionError, match="wind applies to NED"):
        air_data(FlightData.from_arrays(T, dict(zip("uvw", UVW.T, strict=True))), wind=wind)
    with pytest.raises(ChannelError, match=r"no channel\(s\) \['phi'"):
        air_data(d.select(["vn", "ve", "vd"]), ned=("vn", "ve", "vd"))


def test_flow_conditions_isa_and_measured():
    h = np.linspace(0.0, 3000.0, T.size)
    V = np.full(T.size, 80.0)
    out = flow_conditions(FlightData.from_arrays(T, {"V": V, "h": h}))
    atm = isa(h)
    assert out["rho"][0] == pytest.approx(1.225, rel=1e-4)
    np.testing.assert_allclose(out["Mach"], V / atm.speed_of_sound, rtol=1e-14)
    np.testing.assert_allclose(out["qbar"], 0.5 * atm.density * V**2, rtol=1e-14)
    p, temp = atm.pressure, atm.temperature
    meas = flow_conditions(FlightData.from_arrays(T, {"V": V, "p": p, "T": temp}),
                           pressure="p", temperature="T", altitude=None)
    np.testing.assert_allclose(meas["rho"], p / (R_AIR * temp), rtol=1e-14)
    np.testing.assert_allclose(meas["qbar"], out["qbar"], rtol=1e-12)
    with pytest.raises(OptionError, match="both pressure and temperature"):
        flow_conditions(FlightData.from_arrays(T, {"V": V, "p": p}), pressure="p")


def test_derive_channels_safe_expressions():
    d = FlightData.from_arrays(T, {"p": np.sin(T), "V": 50 + T, "q": np.cos(T)})
    out = derive_channels(d, {"phat": "p * b / (2 * V)",
                              "ang": {"expression": "atan2(-q, abs(p)) + sqrt(exp(log(V)))",
                                      "unit": "rad"},
                              "twice": "2 * phat"}, constants={"b": 10.0})
    np.testing.assert_allclose(out["phat"], np.sin(T) * 10 / (2 * (50 + T)), rtol=1e-15)
    np.testing.assert_allclose(out["ang"], np.arctan2(-np.cos(T), np.abs(np.sin(T)))
                               + np.sqrt(50 + T), rtol=1e-14)
    np.testing.assert_allclose(out["twice"], 2 * out["phat"], rtol=0)
    assert out.channel("ang").unit == "rad"
    for bad in ("p.__class__", "open('x')", "p if V else q", "[p]", "lambda: 1"):
        with pytest.raises(OptionError, match="only numbers, names|not a valid"):
            derive_channels(d, {"x": bad})
    with pytest.raises(ChannelError, match=r"no channel\(s\) \['r'\]"):
        derive_channels(d, {"x": "r * 2"})
    with pytest.raises(OptionError, match="not finite at t = 0 s"):
        derive_channels(d, {"x": "1 / (V - 50)"})
