"""Unit conversion to SI and radians.

aerosid keeps every quantity in SI units and radians inside the library; readers
convert at load time with :func:`to_si` and keep the source unit in the channel
metadata. The table :data:`UNITS` is explicit: each entry maps a unit spelling
to ``(si_unit, factor, offset)`` so that ``value_si = value * factor + offset``.
Unknown units raise :class:`~aerosid.errors.UnitError` rather than passing
through silently.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aerosid.errors import UnitError

__all__ = ["UNITS", "UnitSpec", "angle_display", "format_unit", "from_si", "lookup", "si_unit",
           "to_si", "unit_powers", "unit_quotient"]

FT = 0.3048
LBF = 4.4482216152605
SLUG = 14.593902937206
G0 = 9.80665
DEG = math.pi / 180.0


@dataclass(frozen=True)
class UnitSpec:
    """One row of the conversion table: ``si = value * factor + offset``."""

    si: str
    factor: float
    offset: float = 0.0


_TABLE: dict[str, UnitSpec] = {
    # dimensionless
    "": UnitSpec("", 1.0),
    "-": UnitSpec("", 1.0),
    "1": UnitSpec("", 1.0),
    "nd": UnitSpec("", 1.0),
    "%": UnitSpec("", 0.01),
    "mach": UnitSpec("", 1.0),
    "percent": UnitSpec("", 0.01),
    # time
    "s": UnitSpec("s", 1.0),
    "sec": UnitSpec("s", 1.0),
    "ms": UnitSpec("s", 1e-3),
    "us": UnitSpec("s", 1e-6),
    "min": UnitSpec("s", 60.0),
    "h": UnitSpec("s", 3600.0),
    # angles
    "rad": UnitSpec("rad", 1.0),
    "deg": UnitSpec("rad", DEG),
    "rad/s": UnitSpec("rad/s", 1.0),
    "rad/sec": UnitSpec("rad/s", 1.0),
    "deg/sec": UnitSpec("rad/s", DEG),
    "deg/sec2": UnitSpec("rad/s^2", DEG),
    "deg/sec^2": UnitSpec("rad/s^2", DEG),
    "rad/sec2": UnitSpec("rad/s^2", 1.0),
    "°": UnitSpec("rad", DEG),
    "°/s": UnitSpec("rad/s", DEG),
    "°/s2": UnitSpec("rad/s^2", DEG),
    "deg/s": UnitSpec("rad/s", DEG),
    "dps": UnitSpec("rad/s", DEG),
    "rad/s2": UnitSpec("rad/s^2", 1.0),
    "rad/s^2": UnitSpec("rad/s^2", 1.0),
    "deg/s2": UnitSpec("rad/s^2", DEG),
    "deg/s^2": UnitSpec("rad/s^2", DEG),
    "dps2": UnitSpec("rad/s^2", DEG),
    "rpm": UnitSpec("rad/s", 2.0 * math.pi / 60.0),
    "hz": UnitSpec("Hz", 1.0),
    # length
    "m": UnitSpec("m", 1.0),
    "km": UnitSpec("m", 1e3),
    "ft": UnitSpec("m", FT),
    "in": UnitSpec("m", 0.0254),
    "nmi": UnitSpec("m", 1852.0),
    # area
    "m2": UnitSpec("m^2", 1.0),
    "m^2": UnitSpec("m^2", 1.0),
    "ft2": UnitSpec("m^2", FT**2),
    "ft^2": UnitSpec("m^2", FT**2),
    # speed
    "m/s": UnitSpec("m/s", 1.0),
    "km/h": UnitSpec("m/s", 1.0 / 3.6),
    "ft/s": UnitSpec("m/s", FT),
    "fps": UnitSpec("m/s", FT),
    "ft/sec": UnitSpec("m/s", FT),
    "kt": UnitSpec("m/s", 1852.0 / 3600.0),
    "kts": UnitSpec("m/s", 1852.0 / 3600.0),
    "knot": UnitSpec("m/s", 1852.0 / 3600.0),
    # acceleration
    "m/s2": UnitSpec("m/s^2", 1.0),
    "m/s^2": UnitSpec("m/s^2", 1.0),
    "ft/s2": UnitSpec("m/s^2", FT),
    "ft/s^2": UnitSpec("m/s^2", FT),
    "fps2": UnitSpec("m/s^2", FT),
    "ft/sec2": UnitSpec("m/s^2", FT),
    "g": UnitSpec("m/s^2", G0),
    "gs": UnitSpec("m/s^2", G0),
    # force, mass, inertia
    "n": UnitSpec("N", 1.0),
    "kn": UnitSpec("N", 1e3),
    "lbf": UnitSpec("N", LBF),
    "lb": UnitSpec("N", LBF),
    "kg": UnitSpec("kg", 1.0),
    "slug": UnitSpec("kg", SLUG),
    "lbm": UnitSpec("kg", 0.45359237),
    "kg*m2": UnitSpec("kg*m^2", 1.0),
    "kg*m^2": UnitSpec("kg*m^2", 1.0),
    "kgm2": UnitSpec("kg*m^2", 1.0),
    "slug*ft2": UnitSpec("kg*m^2", SLUG * FT**2),
    "slug*ft^2": UnitSpec("kg*m^2", SLUG * FT**2),
    "slugft2": UnitSpec("kg*m^2", SLUG * FT**2),
    "slug-ft2": UnitSpec("kg*m^2", SLUG * FT**2),
    "slug-ft^2": UnitSpec("kg*m^2", SLUG * FT**2),
    # pressure
    "pa": UnitSpec("Pa", 1.0),
    "hpa": UnitSpec("Pa", 100.0),
    "mbar": UnitSpec("Pa", 100.0),
    "kpa": UnitSpec("Pa", 1e3),
    "psf": UnitSpec("Pa", LBF / FT**2),
    "lbf/ft2": UnitSpec("Pa", LBF / FT**2),
    "lbf/ft^2": UnitSpec("Pa", LBF / FT**2),
    "psi": UnitSpec("Pa", LBF / 0.0254**2),
    # density
    "kg/m3": UnitSpec("kg/m^3", 1.0),
    "kg/m^3": UnitSpec("kg/m^3", 1.0),
    "slug/ft3": UnitSpec("kg/m^3", SLUG / FT**3),
    "slug/ft^3": UnitSpec("kg/m^3", SLUG / FT**3),
    # temperature
    "k": UnitSpec("K", 1.0),
    "degc": UnitSpec("K", 1.0, 273.15),
    "c": UnitSpec("K", 1.0, 273.15),
    # electrical, misc
    "v": UnitSpec("V", 1.0),
    "a": UnitSpec("A", 1.0),
    "w": UnitSpec("W", 1.0),
}

UNITS: dict[str, UnitSpec] = dict(_TABLE)
"""The conversion table, keyed by normalised unit spelling (see :func:`lookup`)."""


def _normalise(unit: str) -> str:
    u = unit.strip().strip("()[]").strip().lower().replace(" ", "").replace("·", "*")
    return u.replace("**", "^").replace("²", "2").replace("³", "3")


def lookup(unit: str, *, where: str = "") -> UnitSpec:
    """Return the table row of ``unit``; raise :class:`UnitError` naming ``where`` if unknown."""
    spec = UNITS.get(_normalise(unit))
    if spec is None:
        at = f" ({where})" if where else ""
        raise UnitError(
            f"unknown unit {unit!r}{at}; known units: {', '.join(sorted(k for k in UNITS if k))}"
        )
    return spec


def si_unit(unit: str, *, where: str = "") -> str:
    """SI unit that ``unit`` converts to (``'deg/s'`` -> ``'rad/s'``)."""
    return lookup(unit, where=where).si


def to_si(values, unit: str, *, where: str = ""):
    """Convert ``values`` given in ``unit`` to SI/radians; returns a float64 array or float."""
    spec = lookup(unit, where=where)
    out = np.asarray(values, dtype=np.float64) * spec.factor + spec.offset
    return float(out) if out.ndim == 0 else out


def from_si(values, unit: str, *, where: str = ""):
    """Convert SI/radian ``values`` back to ``unit`` (inverse of :func:`to_si`)."""
    spec = lookup(unit, where=where)
    out = (np.asarray(values, dtype=np.float64) - spec.offset) / spec.factor
    return float(out) if out.ndim == 0 else out


# ------------------------------------------------------------------ unit algebra
# Units of estimated parameters are quotients of signal units (M_alpha: (rad/s^2)/rad = 1/s^2);
# a unit is kept as {symbol: exponent} over the SI symbols of the table above.
_SYMBOLS = ("kg", "m", "N", "Pa", "W", "V", "A", "K", "Hz", "s", "rad")


def unit_powers(unit: str, *, where: str = "") -> dict[str, int]:
    """``{symbol: exponent}`` of an SI unit string such as ``'m/s^2'``, ``'1/s'``, ``''``.

    Products are written ``a*b``, quotients ``a/b`` (read left to right), powers ``a^n``.
    Raises :class:`UnitError` for anything that is not a product of SI symbols.
    """
    powers: dict[str, int] = {}
    text = unit.strip()
    if text in ("", "1", "-"):
        return powers
    for k, chunk in enumerate(text.split("/")):
        for factor in chunk.split("*"):
            sym, _, exp = factor.strip().partition("^")
            if sym == "1" and not exp:
                continue
            if sym not in _SYMBOLS or (exp and not exp.lstrip("-").isdigit()):
                at = f" ({where})" if where else ""
                raise UnitError(f"unit {unit!r}{at} is not a product of SI units "
                                f"{', '.join(_SYMBOLS)} (write e.g. 'm/s^2', '1/s', 'rad/s')")
            n = int(exp or 1) * (1 if k == 0 else -1)
            powers[sym] = powers.get(sym, 0) + n
    return {s: n for s, n in powers.items() if n}


def format_unit(powers: dict[str, int], *, symbols: Sequence[str] = _SYMBOLS) -> str:
    """The unit string of ``{symbol: exponent}`` (``{'m': 1, 's': -2}`` -> ``'m/s^2'``),
    the symbols in the order of ``symbols``."""
    def term(sym, n):
        return sym if n == 1 else f"{sym}^{n}"

    order = sorted(powers, key=symbols.index)
    num = "*".join(term(s, powers[s]) for s in order if powers[s] > 0)
    den = "/".join(term(s, -powers[s]) for s in order if powers[s] < 0)
    return f"{num or '1'}/{den}" if den else num


def unit_quotient(numerator: str, denominator: str) -> str:
    """SI unit of ``numerator / denominator`` (``('rad/s^2', 'rad')`` -> ``'1/s^2'``)."""
    a, b = unit_powers(numerator), unit_powers(denominator)
    return format_unit({s: a.get(s, 0) - b.get(s, 0) for s in {*a, *b}})


#: US customary display of SI symbols: symbol -> (SI size of the US unit, its US symbols)
_US_UNITS = {"m": (FT, {"ft": 1}), "kg": (SLUG, {"slug": 1}), "N": (LBF, {"lbf": 1}),
             "Pa": (LBF / FT ** 2, {"lbf": 1, "ft": -2})}
_DISPLAY_ORDER = ("slug", "kg", "ft", "m", "lbf", "N", "Pa", "W", "V", "A", "K", "Hz", "s",
                  "rad", "deg")


def angle_display(value, unit: str, angles: str = "rad", *, system: str = "si"):
    """``(value, unit)`` of an SI ``unit`` shown with angles in ``angles`` ('rad'/'deg')
    and lengths, masses, forces in ``system`` ('si', or 'us': ft, slug, lbf).

    ``angle_display(0.1, 'rad/s', 'deg')`` -> ``(5.73, 'deg/s')``;
    ``angle_display(-1.0, '1/rad', 'deg')`` -> ``(-0.01745, '1/deg')``;
    ``angle_display(0.05, 'm/s^2', system='us')`` -> ``(0.164, 'ft/s^2')``.
    """
    if angles not in ("rad", "deg"):
        raise UnitError(f"angles must be 'rad' or 'deg', got {angles!r}")
    if system not in ("si", "us"):
        raise UnitError(f"system must be 'si' or 'us', got {system!r}")
    powers = unit_powers(unit)
    scale, shown = 1.0, dict(powers)
    if system == "us" and any(sym in _US_UNITS for sym in powers):
        shown = {}
        for sym, n in powers.items():
            size, us = _US_UNITS.get(sym, (1.0, {sym: 1}))
            scale /= size ** n
            for u, m in us.items():
                shown[u] = shown.get(u, 0) + m * n
        shown = {u: n for u, n in shown.items() if n}
    n = shown.get("rad", 0)
    if angles == "deg" and n:
        scale *= (180.0 / math.pi) ** n
        shown["deg"] = shown.pop("rad")
    if shown == powers:
        return value, unit
    return (None if value is None else value * scale), format_unit(shown, symbols=_DISPLAY_ORDER)
