"""ISA against U.S. Standard Atmosphere 1976 table values (geopotential altitude)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.atmosphere import RHO0, geopotential_altitude, isa
from aerosid.errors import AerosidError

# H [m], T [K], p [Pa], rho [kg/m^3], a [m/s]
TABLE = [
    (0.0, 288.15, 101325.0, 1.2250, 340.294),
    (5000.0, 255.65, 54019.9, 0.73612, 320.529),
    (11000.0, 216.65, 22632.1, 0.36392, 295.070),
    (15000.0, 216.65, 12044.6, 0.19367, 295.070),
    (20000.0, 216.65, 5474.89, 0.088035, 295.070),
    (32000.0, 228.65, 868.019, 0.013225, 303.131),
]


@pytest.mark.parametrize(("h", "T", "p", "rho", "a"), TABLE)
def test_table(h, T, p, rho, a):
    s = isa(h)
    assert s.temperature == pytest.approx(T, abs=1e-6)
    assert s.pressure == pytest.approx(p, rel=2e-5)
    assert s.density == pytest.approx(rho, rel=1e-4)
    assert s.speed_of_sound == pytest.approx(a, rel=1e-5)


def test_sea_level_density_constant():
    assert RHO0 == pytest.approx(1.225, rel=1e-7)


def test_array_matches_scalars():
    h = np.array([0.0, 5000.0, 11000.0, 15000.0, 20000.0, 32000.0])
    s = isa(h)
    assert s.pressure.shape == (6,)
    np.testing.assert_allclose(s.pressure, [isa(x).pressure for x in h], rtol=1e-14)


def test_continuous_at_layer_boundaries():
    for hb in (11000.0, 20000.0):
        below, above = isa(hb - 1e-6), isa(hb + 1e-6)
        assert below.pressure == pytest.approx(above.pressure, rel=1e-9)
        assert below.temperature == pytest.approx(above.temperature, abs=1e-6)


def test_hydrostatic_equation():
    # dp/dH = -rho g0
    h = np.array([1000.0, 8000.0, 14000.0, 25000.0])
    dh = 0.01
    dpdh = (isa(h + dh).pressure - isa(h - dh).pressure) / (2 * dh)
    np.testing.assert_allclose(dpdh, -isa(h).density * 9.80665, rtol=1e-7)


@pytest.mark.parametrize("h", [np.nan, -2000.0, 40000.0])
def test_out_of_range(h):
    with pytest.raises(AerosidError, match="ISA altitude"):
        isa(h)


def test_jax_jit_and_grad():
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    h = jnp.array([0.0, 5000.0, 25000.0])
    rho = jax.jit(lambda x: isa(x).density)(h)
    np.testing.assert_allclose(np.asarray(rho), isa(np.asarray(h)).density, rtol=1e-12)
    dp = jax.grad(lambda x: isa(x).pressure)(jnp.float64(5000.0))
    assert float(dp) == pytest.approx(-isa(5000.0).density * 9.80665, rel=1e-9)


def test_complex_step_gives_the_hydrostatic_derivative():
    """A complex altitude is computed as it is: Im p(H + ih)/h is dp/dH = -rho g0 to
    rounding in each layer, the real part the real pressure to rounding; an out-of-range
    real part is refused."""
    step = 1e-100
    for h in (1000.0, 14000.0, 25000.0):
        s = isa(complex(h, step))
        assert isinstance(s.pressure, complex)
        assert s.pressure.imag / step == pytest.approx(-isa(h).density * 9.80665, rel=1e-13)
        assert s.pressure.real == pytest.approx(isa(h).pressure, rel=1e-14)
    with pytest.raises(AerosidError, match="ISA altitude"):
        isa(np.array([40000.0 + 1e-100j]))


def test_geopotential_altitude():
    assert geopotential_altitude(0.0) == 0.0
    assert geopotential_altitude(5000.0) == pytest.approx(4996.07, abs=0.01)
