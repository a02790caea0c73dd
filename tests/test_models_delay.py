"""Padé output delays (:func:`aerosid.models.blocks.delay_outputs`) against the closed
forms: the realisation's transfer function is P(-sτ)/P(sτ) exactly, a delayed sine
lags by τ, a trim start stays put, and output error recovers a delay from noisy data
within its Cramér–Rao bound."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from aerosid import Model, output_error, simulate
from aerosid.data import FlightData
from aerosid.errors import ModelError
from aerosid.models.blocks import delay_outputs, pade_coefficients

jax.config.update("jax_enable_x64", True)


def _probe():
    """A stateless model whose outputs are its inputs."""
    return Model(states=[], inputs=["a", "b"], outputs=["a", "b"], parameters={}, f=None,
                 h=lambda t, x, u, p: u)


def test_pade_coefficients_closed_form():
    assert pade_coefficients(1) == pytest.approx((1.0, 0.5))
    assert pade_coefficients(2) == pytest.approx((1.0, 0.5, 1.0 / 12.0))
    assert pade_coefficients(3) == pytest.approx((1.0, 0.5, 0.1, 1.0 / 120.0))


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_realisation_is_the_pade_approximant(order):
    """C (sI - A)⁻¹ B + D of the Padé states equals P(-sτ)/P(sτ) on the imaginary axis,
    of unit magnitude and with a phase within (ωτ)^(2n+1) of -ωτ; the undelayed output
    passes unchanged."""
    tau = 0.3
    m = delay_outputs(_probe(), {"b": "tau"}, {"tau": tau}, order=order)
    assert m.states == tuple(f"b_pade{k}" for k in range(order))
    assert m.parameters["tau"] == tau and m.unit("tau") == "s"
    # the realisation is linear: its matrices are the responses to unit vectors
    unit_x, unit_u = np.eye(order), np.eye(2)
    A, C = (np.column_stack(c) for c in zip(*(m.evaluate(0.0, e, np.zeros(2)) for e in unit_x),
                                             strict=True))
    B, D = (np.column_stack(c) for c in zip(*(m.evaluate(0.0, np.zeros(order), e)
                                              for e in unit_u), strict=True))
    np.testing.assert_array_equal(C[0], 0.0)
    np.testing.assert_array_equal(D[0], [1.0, 0.0])
    c = pade_coefficients(order)
    for w in (0.1, 1.0, 3.0, 10.0):
        s = 1j * w
        G = C[1] @ np.linalg.solve(s * np.eye(order) - A, B[:, 1]) + D[1, 1]
        P = np.polyval(c[::-1], s * tau)
        Pm = np.polyval(c[::-1], -s * tau)
        assert G == pytest.approx(Pm / P, rel=1e-12)
        assert abs(G) == pytest.approx(1.0, rel=1e-12)
        if w * tau < 1.0:
            assert abs(np.angle(G) + w * tau) < (w * tau) ** (2 * order + 1)


def test_delayed_sine_lags_and_trim_start_stays():
    """A sine through the order-2 delay on a 20 Hz grid lags by τ to 1e-4 of its amplitude
    after the start transient; a constant started at ζ0 = y, ζ1 = 0 stays exact."""
    t = np.arange(0.0, 30.0, 0.05)
    w, tau = 0.8, 0.25
    m = delay_outputs(_probe(), {"a": "tau_a", "b": "tau_b"}, {"tau_a": tau, "tau_b": 0.5})
    u = np.column_stack([np.sin(w * t), np.full(t.size, 2.5)])
    _, y = simulate(m, t, u, x0=[0.0, 0.0, 2.5, 0.0])
    late = t > 5.0
    np.testing.assert_allclose(y[late, 0], np.sin(w * (t[late] - tau)), atol=1e-4)
    np.testing.assert_allclose(y[:, 1], 2.5, rtol=1e-14)
    assert m.metadata["output_delay"] == {"a": "tau_a", "b": "tau_b"}


def _lag(a):
    """The first-order lag ẋ = a x + v."""
    return Model(states=["x"], inputs=["v"], outputs=["x"], parameters={"a": a},
                 f=lambda t, x, u, p: p["a"] * x + u, h=lambda t, x, u, p: x)


def _delayed_record(d_sigma, z_sigma, seed, *, dt=0.05, tau=0.3, a=-1.5, duration=40.0):
    """A lag driven by a multisine below ωτ = 0.6 (inside the Padé band) and a white
    disturbance of std ``d_sigma`` per sample; the measured output lags by ``tau`` (an
    exact shift on the grid) with noise ``z_sigma``."""
    t = np.arange(0.0, duration, dt)
    rng = np.random.default_rng(seed)
    plant = Model(states=["x"], inputs=["v", "d"], outputs=["x"], parameters={"a": a},
                  f=lambda t, x, u, p: p["a"] * x + u[0] + u[1], h=lambda t, x, u, p: x)
    v = np.sin(0.5 * t) + np.sin(1.1 * t) + np.sin(1.9 * t)
    _, y = simulate(plant, t, np.column_stack([v, d_sigma * rng.standard_normal(t.size)]),
                    x0=[0.0])
    shift = round(tau / dt)
    z = np.concatenate([np.zeros(shift), y[:-shift, 0]]) + z_sigma * rng.standard_normal(t.size)
    return FlightData.from_arrays(t, {"v": v, "x": z})


def test_output_error_recovers_a_delay_within_its_bound():
    """A first-order lag whose measured output lags by 0.3 s, with noise: the Padé delay
    parameter is estimated with exact sensitivities and lands within 3 Cramér–Rao bounds
    of the truth (seeds 1-10: RMS z 1.0; a square-wave input instead, whose corners put
    information at ωτ > 1 where the approximant is no delay, biases it by +2σ)."""
    model = delay_outputs(_lag(-1.0), {"x": "tau"}, {"tau": 0.1})
    r = output_error(model, _delayed_record(0.0, 0.01, 1), x0=[0.0, 0.0, 0.0],
                     bounds={"tau": (0.1, 1.0)})
    assert r.converged, r.message
    assert abs(r.values["tau"] - 0.3) < 3.0 * r.std["tau"]
    assert abs(r.values["a"] + 1.5) < 3.0 * r.std["a"]
    assert r.std["tau"] < 0.002


@pytest.mark.parametrize("delays, values, order, match", [
    ({"c": "tau"}, {"tau": 0.1}, 2, "no output"),
    ({"a": "tau"}, {}, 2, "missing"),
    ({"a": "tau"}, {"tau": 0.1, "other": 0.2}, 2, "unused"),
    ({"a": "tau"}, {"tau": 0.0}, 2, "positive"),
    ({"a": "tau"}, {"tau": 0.1}, 0, "order"),
])
def test_delay_outputs_errors(delays, values, order, match):
    with pytest.raises(ModelError, match=match):
        delay_outputs(_probe(), delays, values, order=order)


def test_delay_parameter_clash():
    m = Model(states=[], inputs=["a"], outputs=["a"], parameters={"tau": 1.0}, f=None,
              h=lambda t, x, u, p: u)
    with pytest.raises(ModelError, match="clash"):
        delay_outputs(m, {"a": "tau"}, {"tau": 0.1})


def test_filter_error_recovers_a_delay_with_process_noise():
    """The same lag driven by a white disturbance as well (process noise): filter error,
    whose Kalman filter carries the Padé states, recovers the delay and the lag within 3
    Cramér–Rao bounds (seeds 1-10: τ RMS z 1.2, mean +0.35)."""
    from aerosid import filter_error

    model = delay_outputs(_lag(-1.0), {"x": "tau"}, {"tau": 0.1})
    r = filter_error(model, _delayed_record(0.05, 0.02, 1, duration=60.0), x0=[0.0, 0.0, 0.0],
                     process_noise={"x": 0.02}, bounds={"tau": (0.1, 1.0)})
    assert r.converged, r.message
    assert abs(r.values["tau"] - 0.3) < 3.0 * r.std["tau"], (r.values["tau"], r.std["tau"])
    assert abs(r.values["a"] + 1.5) < 3.0 * r.std["a"], (r.values["a"], r.std["a"])
