"""Unit conversion: table values, round trips, unknown units."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aerosid.errors import UnitError
from aerosid.units import UNITS, from_si, lookup, si_unit, to_si

FINITE = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False, allow_infinity=False)


@pytest.mark.parametrize(
    ("value", "unit", "si", "expected"),
    [
        (1.0, "deg", "rad", math.pi / 180.0),
        (180.0, "deg/s", "rad/s", math.pi),
        (1.0, "deg/s^2", "rad/s^2", math.pi / 180.0),
        (1.0, "ft", "m", 0.3048),
        (1.0, "ft/s", "m/s", 0.3048),
        (100.0, "kt", "m/s", 51.44444444444444),
        (1.0, "g", "m/s^2", 9.80665),
        (1.0, "lbf", "N", 4.4482216152605),
        (1.0, "slug", "kg", 14.593902937206),
        (1.0, "slug*ft^2", "kg*m^2", 1.3558179483314),
        (1.0, "slug-ft2", "kg*m^2", 1.3558179483314),
        (12.0, "in", "m", 0.3048),
        (1013.25, "hPa", "Pa", 101325.0),
        (50.0, "%", "", 0.5),
        (1.0, "lbf/ft^2", "Pa", 47.880258980336),
        (1.0, "slug/ft^3", "kg/m^3", 515.378818),
        (15.0, "degC", "K", 288.15),
        (60.0, "rpm", "rad/s", 2.0 * math.pi),
    ],
)
def test_table_values(value, unit, si, expected):
    assert si_unit(unit) == si
    assert to_si(value, unit) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("spelling", ["DEG", " deg ", "(deg)", "[deg]", "Deg"])
def test_spellings_normalise(spelling):
    assert lookup(spelling) == lookup("deg")


@pytest.mark.parametrize(
    ("fvsysid", "si"),
    [("S", "s"), ("RAD", "rad"), ("PA", "Pa"), ("N", "N"), ("M/S", "m/s"),
     ("RAD/S", "rad/s"), ("RAD/S2", "rad/s^2"), ("M/S2", "m/s^2"), ("m/s²", "m/s^2")],
)
def test_fvsysid_header_units(fvsysid, si):
    assert si_unit(fvsysid) == si
    assert to_si(2.5, fvsysid) == 2.5


@given(FINITE, st.sampled_from(sorted(UNITS)))
def test_round_trip(value, unit):
    back = from_si(to_si(value, unit), unit)
    assert back == pytest.approx(value, rel=1e-12, abs=1e-9)


@given(st.lists(FINITE, min_size=1, max_size=20), st.sampled_from(["deg", "ft", "g", "degC"]))
def test_round_trip_arrays(values, unit):
    arr = np.array(values)
    out = to_si(arr, unit)
    assert out.dtype == np.float64 and out.shape == arr.shape
    np.testing.assert_allclose(from_si(out, unit), arr, rtol=1e-12, atol=1e-9)


def test_scalar_returns_float():
    assert isinstance(to_si(1, "deg"), float)


def test_unknown_unit_names_where():
    with pytest.raises(UnitError, match=r"furlong.*file\.asc, channel 'V'"):
        to_si(1.0, "furlong", where="file.asc, channel 'V'")
