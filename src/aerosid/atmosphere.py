"""International Standard Atmosphere (ISO 2533 / ICAO), 0–32 km geopotential altitude.

Layers: troposphere to 11 km (lapse rate −6.5 K/km), isothermal tropopause to 20 km,
and the lower stratosphere to 32 km (+1 K/km). Works on scalars and arrays and is
written with ``jax.numpy``-compatible operations so models may call it inside
simulations (pass numpy arrays for plain use).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from aerosid.errors import AerosidError

__all__ = ["ISA", "isa", "R_AIR", "GAMMA", "G0", "T0", "P0", "RHO0"]

G0 = 9.80665  # m/s^2
R_AIR = 287.05287  # J/(kg K)
GAMMA = 1.4
T0 = 288.15  # K
P0 = 101325.0  # Pa
RHO0 = P0 / (R_AIR * T0)  # 1.225 kg/m^3

# base geopotential altitude [m], base temperature [K], lapse rate [K/m]
_LAYERS = ((0.0, 288.15, -0.0065), (11000.0, 216.65, 0.0), (20000.0, 216.65, 0.001))
_H_MAX = 32000.0


def _base_pressures():
    p = [P0]
    for (h0, t0, a), (h1, _, _) in zip(_LAYERS[:-1], _LAYERS[1:], strict=True):
        if a == 0.0:
            p.append(p[-1] * np.exp(-G0 * (h1 - h0) / (R_AIR * t0)))
        else:
            p.append(p[-1] * ((t0 + a * (h1 - h0)) / t0) ** (-G0 / (a * R_AIR)))
    return tuple(p)


_P_BASE = _base_pressures()


class ISA(NamedTuple):
    """ISA state at a geopotential altitude."""

    temperature: np.ndarray  #: static temperature [K]
    pressure: np.ndarray  #: static pressure [Pa]
    density: np.ndarray  #: air density [kg/m^3]
    speed_of_sound: np.ndarray  #: speed of sound [m/s]


def isa(h):
    """Standard atmosphere at geopotential altitude ``h``.

    Parameters
    ----------
    h : float or array_like
        Geopotential altitude [m], from −1000 m to 32 000 m.

    Returns
    -------
    ISA
        temperature [K], pressure [Pa], density [kg/m^3], speed of sound [m/s].

    Examples
    --------
    >>> round(float(isa(11000.0).temperature), 2)
    216.65
    """
    h = np.asarray(h, dtype=np.float64)
    if np.any(~np.isfinite(h)) or np.any(h < -1000.0) or np.any(h > _H_MAX):
        raise AerosidError(f"ISA altitude must be finite and within -1000..{_H_MAX:.0f} m")
    temperature = np.empty_like(h)
    pressure = np.empty_like(h)
    for i, (h0, t0, a) in enumerate(_LAYERS):
        top = _LAYERS[i + 1][0] if i + 1 < len(_LAYERS) else np.inf
        sel = (h < top) & ((h >= h0) if i else np.ones_like(h, dtype=bool))
        dh = h[sel] - h0
        t = t0 + a * dh
        temperature[sel] = t
        if a == 0.0:
            pressure[sel] = _P_BASE[i] * np.exp(-G0 * dh / (R_AIR * t0))
        else:
            pressure[sel] = _P_BASE[i] * (t / t0) ** (-G0 / (a * R_AIR))
    density = pressure / (R_AIR * temperature)
    sound = np.sqrt(GAMMA * R_AIR * temperature)
    if h.ndim == 0:
        return ISA(float(temperature), float(pressure), float(density), float(sound))
    return ISA(temperature, pressure, density, sound)
