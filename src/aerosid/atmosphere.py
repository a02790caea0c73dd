"""International Standard Atmosphere (ISO 2533 / ICAO), 0–32 km geopotential altitude.

Layers: troposphere to 11 km (lapse rate −6.5 K/km), isothermal tropopause to 20 km,
and the lower stratosphere to 32 km (+1 K/km). Works on scalars and arrays; the
kernel uses only ``where``/``clip``/``exp``/powers, so a jax array (also inside
``jit`` or ``grad``) is computed with ``jax.numpy`` and models may call it inside
simulations.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from aerosid.errors import AerosidError

__all__ = ["ISA", "isa", "geopotential_altitude", "R_AIR", "GAMMA", "G0", "T0", "P0", "RHO0"]

G0 = 9.80665  # m/s^2
R_AIR = 287.05287  # J/(kg K)
GAMMA = 1.4
T0 = 288.15  # K
P0 = 101325.0  # Pa
RHO0 = P0 / (R_AIR * T0)  # 1.225 kg/m^3

# base geopotential altitude [m], base temperature [K], lapse rate [K/m]
_LAYERS = ((0.0, 288.15, -0.0065), (11000.0, 216.65, 0.0), (20000.0, 216.65, 0.001))
_H_MAX = 32000.0
_R_EARTH = 6356766.0  # m, U.S. Standard Atmosphere 1976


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


def _is_jax(x) -> bool:
    return type(x).__module__.split(".")[0] in ("jax", "jaxlib")


def _isa_kernel(h, xp):
    """Piecewise ISA with ``xp.where`` only (works for numpy and jax.numpy arrays).

    Each layer's formula is evaluated on ``h`` clipped into that layer, so no branch
    produces inf/NaN (which would also poison jax gradients through ``where``).
    """
    temperature = None
    pressure = None
    for i in range(len(_LAYERS) - 1, -1, -1):
        h0, t0, a = _LAYERS[i]
        top = _LAYERS[i + 1][0] if i + 1 < len(_LAYERS) else _H_MAX
        lo = -np.inf if i == 0 else h0
        dh = xp.clip(h, lo, top) - h0
        t = t0 + a * dh
        if a == 0.0:
            p = _P_BASE[i] * xp.exp(-G0 * dh / (R_AIR * t0))
        else:
            p = _P_BASE[i] * (t / t0) ** (-G0 / (a * R_AIR))
        if temperature is None:
            temperature, pressure = t, p
        else:
            temperature = xp.where(h < top, t, temperature)
            pressure = xp.where(h < top, p, pressure)
    density = pressure / (R_AIR * temperature)
    sound = xp.sqrt(GAMMA * R_AIR * temperature)
    return temperature, pressure, density, sound


def isa(h):
    """Standard atmosphere at geopotential altitude ``h``.

    Troposphere (lapse rate −6.5 K/km) to 11 km, isothermal layer to 20 km, +1 K/km
    to 32 km:

    .. math::

        T = T_b + a (H - H_b), \\quad
        p = p_b (T / T_b)^{-g_0 / (a R)} \\; (a \\ne 0), \\quad
        p = p_b \\exp(-g_0 (H - H_b) / (R T_b)) \\; (a = 0),

    :math:`\\rho = p / (R T)`, :math:`a_s = \\sqrt{\\gamma R T}`.

    Parameters
    ----------
    h : float or array_like
        Geopotential altitude [m], from −1000 m to 32 000 m. A jax array (also a
        traced one, inside ``jit``/``grad``) is computed with ``jax.numpy`` and not
        range-checked; a complex one (a complex-step derivative) as it is, its real
        part range-checked.

    Returns
    -------
    ISA
        temperature [K], pressure [Pa], density [kg/m^3], speed of sound [m/s];
        floats for a scalar ``h``, arrays of the shape of ``h`` otherwise.

    Raises
    ------
    AerosidError
        If a (numpy) altitude is not finite or outside −1000..32 000 m.

    References
    ----------
    ISO 2533:1975, Standard Atmosphere; U.S. Standard Atmosphere, 1976.

    Examples
    --------
    >>> round(float(isa(11000.0).temperature), 2)
    216.65
    """
    if _is_jax(h):
        import jax.numpy as jnp

        return ISA(*_isa_kernel(h, jnp))
    h = np.asarray(h)
    scalar = complex if np.iscomplexobj(h) else float
    h = h.astype(np.complex128 if scalar is complex else np.float64)
    real = h.real
    if np.any(~np.isfinite(real)) or np.any(real < -1000.0) or np.any(real > _H_MAX):
        raise AerosidError(
            f"ISA altitude must be finite and within -1000..{_H_MAX:.0f} m, got "
            f"{real.min() if h.size else real!r}..{real.max() if h.size else real!r}"
        )
    out = _isa_kernel(h, np)
    if h.ndim == 0:
        return ISA(*(scalar(v) for v in out))
    return ISA(*out)


def geopotential_altitude(z):
    """Geopotential altitude [m] of geometric altitude ``z`` [m]: H = r0 z / (r0 + z).

    Uses the Earth radius r0 = 6 356 766 m of the U.S. Standard Atmosphere 1976.
    """
    z = np.asarray(z, dtype=np.float64)
    out = _R_EARTH * z / (_R_EARTH + z)
    return float(out) if out.ndim == 0 else out
