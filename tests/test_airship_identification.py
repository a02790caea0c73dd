"""Chapter 6 on simulated flights: the identified derivatives against the generating model."""

from __future__ import annotations

import numpy as np
import pytest

import aerosid
from aerosid.models.turbulence import dryden, dryden_scales
from aerosid.validation.transforms import prefilter_bounds
from conftest import airship_flight_module


@pytest.mark.slow
def test_identified_longitudinal_derivatives_within_3_sigma_of_the_linearised_model():
    """Two elevator 3-2-1-1s (4-s steps, as flown, sect. 5.2.4) of 1° flown with the nonlinear
    model, noise and sensor offsets; output error on the study's longitudinal model (u, w, q, θ;
    outputs u_A, w_A, q, θ, a_z; Zθ and Mθ fixed as in sect. 6.2) recovers every free
    derivative of the model's linearisation at the trim within 3 Cramér–Rao bounds."""
    fl = airship_flight_module()
    flights = [fl.simulate_flight(seed, amplitude=np.radians(1.0), step_time=4.0)
               for seed in (1, 2)]
    truth = flights[0].truth
    u0 = float(flights[0].trim.x[0][0])
    model = fl.longitudinal_model(truth, u0=u0)
    res = aerosid.output_error(model, [f.data for f in flights], x0=np.zeros(4),
                               output_bias=list(model.outputs), fixed=["Mth", "Zth"],
                               tol_cost=1e-10, max_iter=100)
    assert res.converged
    free = [n for n in res.free_names if n in truth]
    assert len(free) == 13
    z = {n: (res.values[n] - truth[n]) / res.std[n] for n in free}
    assert max(abs(v) for v in z.values()) < 3.0, z
    # the prefilter correction only widens the bounds, by 1/(2 f_c dt)
    wide = prefilter_bounds(res, cutoff_hz=2.0, dt=fl.DT)
    assert wide.std["Mq"] == pytest.approx(5.0 * res.std["Mq"])
    assert wide.values == res.values and wide.extras["bound_factor"] == 5.0


def test_dryden_gusts_have_the_specified_intensity_and_correlation():
    t = np.arange(0.0, 20000.0, 0.1)
    g = dryden(t, airspeed=10.0, sigma=(1.0, 0.8, 0.5), length_scales=(60.0, 60.0, 30.0),
               seed=3)
    # 3 % on σ: the record holds about 20000·10/60 ≈ 3300 correlation lengths
    assert g.std(axis=0) == pytest.approx([1.0, 0.8, 0.5], rel=0.03)
    lag = 60   # 6 s: first-order u-filter, correlation exp(-V τ / L_u)
    rho = np.corrcoef(g[:-lag, 0], g[lag:, 0])[0, 1]
    assert rho == pytest.approx(np.exp(-10.0 * 6.0 / 60.0), abs=0.03)
    again = dryden(t[:100], airspeed=10.0, sigma=1.0, length_scales=60.0, seed=3)
    assert np.array_equal(again, dryden(t[:100], airspeed=10.0, sigma=1.0,
                                        length_scales=60.0, seed=3))


def test_dryden_low_altitude_scales_follow_mil_f_8785c():
    (Lu, Lv, Lw), (su, sv, sw) = dryden_scales(200.0, 0.5)
    h = 200.0 / 0.3048
    assert Lw == pytest.approx(200.0)
    assert Lu == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * 0.3048)
    assert su == pytest.approx(0.5 / (0.177 + 0.000823 * h) ** 0.4) and sv == su and sw == 0.5
    with pytest.raises(aerosid.AerosidError, match="altitude"):
        dryden_scales(2000.0, 0.5)
