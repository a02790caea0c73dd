"""Air data on channels: α, β, V from velocities and wind; Mach, q̄, ρ from ISA or p, T.

Axes: body FRD, earth NED, Euler angles ZYX (ψ, θ, φ). Velocities in m/s,
angles in rad, pressure in Pa, temperature in K.

* :func:`air_data` adds ``V`` [m/s], ``alpha`` [rad] and ``beta`` [rad] from body
  velocities (u, v, w) or from NED velocities with the Euler angles, minus an
  optional NED wind (constant numbers or channels):
  :math:`V = |v_a|`, :math:`\\alpha = \\operatorname{atan2}(w_a, u_a)`,
  :math:`\\beta = \\arcsin(v_a / V)`.
* :func:`flow_conditions` adds ``rho`` [kg/m³], ``Mach`` [-] and ``qbar`` [Pa]
  from the ISA at an altitude channel, or from measured static pressure and
  temperature (:math:`\\rho = p / (R T)`, :math:`a = \\sqrt{\\gamma R T}`,
  :math:`\\bar q = \\rho V^2 / 2`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerosid.atmosphere import GAMMA, R_AIR, isa
from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError

__all__ = ["air_data", "body_from_ned", "flow_conditions"]


def _columns(data: FlightData, names: Sequence[str], what: str) -> list[np.ndarray]:
    missing = [n for n in names if n not in data]
    if missing:
        raise ChannelError(f"{what}: no channel(s) {missing} in the data (channels: "
                           f"{', '.join(data.names)})")
    return [np.asarray(data[n], dtype=np.float64) for n in names]


def _noted(data: FlightData, note: str) -> FlightData:
    md = dict(data.metadata)
    md["preprocessing"] = (*md.get("preprocessing", ()), note)
    return FlightData(data.time, data.values, data.channels, md, data.allow_nonfinite)


def body_from_ned(phi, theta, psi, north, east, down):
    """Components in body axes of a NED vector (Euler angles ZYX, rad): ``C_nbᵀ v``."""
    from aerosid.preprocess.kinematics import euler_to_dcm

    v = np.stack(np.broadcast_arrays(*(np.asarray(c, dtype=np.float64)
                                       for c in (north, east, down))), -1)
    b = np.einsum("...ji,...j->...i", euler_to_dcm(phi, theta, psi), v)
    return b[..., 0], b[..., 1], b[..., 2]


def air_data(data: FlightData, *, body: Sequence[str] | None = ("u", "v", "w"),
             ned: Sequence[str] | None = None, euler: Sequence[str] = ("phi", "theta", "psi"),
             wind: Sequence[float | str] = (0.0, 0.0, 0.0),
             names: Sequence[str] = ("V", "alpha", "beta")) -> FlightData:
    """Add airspeed, angle of attack and sideslip computed from velocities.

    Parameters
    ----------
    data : FlightData
    body : 3 channel names, default ("u", "v", "w")
        Body-axis velocities [m/s] (used unless ``ned`` is given).
    ned : 3 channel names, optional
        NED velocities [m/s] (vn, ve, vd); rotated to body axes with ``euler``.
    euler : 3 channel names, default ("phi", "theta", "psi")
        Euler angles [rad] for ``ned``.
    wind : 3 numbers or channel names, default no wind
        NED wind velocity [m/s] subtracted from the NED velocity (``ned`` only).
    names : 3 str, default ("V", "alpha", "beta")
        Names of the new channels.

    Returns
    -------
    FlightData
        ``data`` with V [m/s], alpha [rad], beta [rad] added or replaced.
    """
    if ned is not None:
        vn, ve, vd = _columns(data, ned, "air_data ned")
        w = [np.asarray(data[c], dtype=np.float64) if isinstance(c, str) else float(c)
             for c in _wind(data, wind)]
        phi, theta, psi = _columns(data, euler, "air_data euler")
        u, v, wz = body_from_ned(phi, theta, psi, vn - w[0], ve - w[1], vd - w[2])
        source = f"NED velocities {', '.join(ned)} minus wind"
    else:
        if body is None or len(body) != 3:
            raise OptionError("air_data: give body = [u, v, w] or ned = [vn, ve, vd]")
        if any(isinstance(c, str) or c != 0.0 for c in wind):
            raise OptionError("air_data: wind applies to NED velocities (give ned = [...])")
        u, v, wz = _columns(data, body, "air_data body")
        source = f"body velocities {', '.join(body)}"
    from aerosid.preprocess.kinematics import wind_angles

    V, alpha, beta = wind_angles(np.stack(np.broadcast_arrays(u, v, wz), -1))
    out = data.with_channels(dict(zip(names, (V, alpha, beta), strict=True)),
                             units=dict(zip(names, ("m/s", "rad", "rad"), strict=True)))
    return _noted(out, f"air data {', '.join(names)} from {source}")


def _wind(data: FlightData, wind):
    if len(wind) != 3:
        raise OptionError(f"air_data: wind must be 3 numbers or channels (N, E, D), got {wind!r}")
    for c in wind:
        if isinstance(c, str) and c not in data:
            raise ChannelError(f"air_data wind: no channel {c!r} in the data")
    return wind


def flow_conditions(data: FlightData, *, airspeed: str = "V", altitude: str | None = "h",
                    pressure: str | None = None, temperature: str | None = None,
                    names: Sequence[str] = ("rho", "Mach", "qbar")) -> FlightData:
    """Add density, Mach number and dynamic pressure.

    Parameters
    ----------
    data : FlightData
    airspeed : str, default "V"
        True airspeed channel [m/s].
    altitude : str or None, default "h"
        Geopotential altitude channel [m] for the ISA (used when ``pressure`` and
        ``temperature`` are not both given).
    pressure, temperature : str, optional
        Measured static pressure [Pa] and static temperature [K]: ρ = p/(R T),
        a = √(γ R T) instead of the ISA.
    names : 3 str, default ("rho", "Mach", "qbar")

    Returns
    -------
    FlightData
        ``data`` with rho [kg/m³], Mach [-], qbar [Pa].
    """
    (V,) = _columns(data, [airspeed], "flow_conditions airspeed")
    if pressure is not None and temperature is not None:
        p, T = _columns(data, [pressure, temperature], "flow_conditions")
        rho, a = p / (R_AIR * T), np.sqrt(GAMMA * R_AIR * T)
        source = f"measured {pressure}, {temperature}"
    elif pressure is not None or temperature is not None:
        raise OptionError("flow_conditions: give both pressure and temperature, or neither")
    elif altitude is None:
        raise OptionError("flow_conditions: give altitude (ISA) or pressure and temperature")
    else:
        (h,) = _columns(data, [altitude], "flow_conditions altitude")
        atm = isa(h)
        rho, a = atm.density, atm.speed_of_sound
        source = f"ISA at {altitude}"
    out = data.with_channels(dict(zip(names, (rho, V / a, 0.5 * rho * V * V), strict=True)),
                             units=dict(zip(names, ("kg/m^3", "", "Pa"), strict=True)))
    return _noted(out, f"{', '.join(names)} from {source}")
