"""Conventions where the peers differ from aerosid, each selectable and checked against an
independent numpy re-implementation of the peer's convention:

* output error with artificial stabilisation as FVSysID (test case 9: outputs from the predicted
  state, correction at every sample including the first);
* negative time delays as FVSysID's ``timeDelay`` (test case 33: extrapolate from the past);
* SIDPAC's second-order Runge–Kutta integrator (``lsims``).
"""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData, output_error, simulate
from aerosid.errors import ModelError
from aerosid.models import LinearModel
from aerosid.models.simulate import Layout, get_simulator
from aerosid.testing import short_period_problem

U0 = 44.5695  # trim speed of FVSysID's unstable-aircraft test cases 8/9 [m/s]
TRUTH = {"Zw": -1.4, "Zq": -1.5, "Zde": -5.0, "Mw": 0.15, "Mq": -3.0, "Mde": -20.0}
NAMES = list(TRUTH)
K = np.array([[0.0, 0.05, 0.0], [0.0, 0.0, 0.0]])  # FVSysID TC9 stabilisation matrix


def unstable_model(start=None):
    """States w, q; outputs az, w, q; input de: the structure of FVSysID test cases 8/9."""
    return LinearModel(
        states=["w", "q"], inputs=["de"], outputs=["az", "w", "q"],
        A=[["Zw", f"{U0!r} + Zq"], ["Mw", "Mq"]], B=[["Zde"], ["Mde"]],
        C=[["Zw", "Zq"], [1, 0], [0, 1]], D=[["Zde"], [0], [0]],
        parameters=dict(start or TRUTH), name="unstable_short_period")


def _matrices(p):
    A = np.array([[p["Zw"], U0 + p["Zq"]], [p["Mw"], p["Mq"]]])
    B = np.array([p["Zde"], p["Mde"]])
    C = np.array([[p["Zw"], p["Zq"]], [1.0, 0.0], [0.0, 1.0]])
    D = np.array([p["Zde"], 0.0, 0.0])
    return A, B, C, D


def fvsysid_stabilized_outputs(p, t, u, z, x0, gain):
    """Numpy re-implementation of FVSysID's ``costfun_oem`` loop with artificial stabilisation:
    output from the predicted state, then x += K (z - y), then one RK4 step (ruku4: u_k, the
    mean of u_k and u_k+1 at the middle stages, u_k+1)."""
    A, B, C, D = _matrices(p)
    x, y = np.array(x0, dtype=float), np.zeros((t.size, C.shape[0]))
    for k in range(t.size):
        y[k] = C @ x + D * u[k]
        x = x + gain @ (z[k] - y[k])
        if k + 1 < t.size:
            dt, um = t[k + 1] - t[k], 0.5 * (u[k] + u[k + 1])
            s1 = A @ x + B * u[k]
            s2 = A @ (x + 0.5 * dt * s1) + B * um
            s3 = A @ (x + 0.5 * dt * s2) + B * um
            s4 = A @ (x + dt * s3) + B * u[k + 1]
            x = x + dt / 6.0 * (s1 + 2 * s2 + 2 * s3 + s4)
    return y


@pytest.fixture(scope="module")
def flight():
    """A statically unstable aircraft (Mw > 0) flown under a pitch damper, seeded noise."""
    t = np.arange(0.0, 20.0, 0.05)
    A, B, C, D = _matrices(TRUTH)
    gain = np.array([0.02, 0.3])  # de = pilot + gain @ x
    pilot = np.deg2rad(1.0) * np.sign(np.sin(2 * np.pi * t / 5.0)) * (t > 1)
    # the closed loop, RK4 on a 10x finer grid with the pilot input linear between samples
    fine = np.linspace(t[0], t[-1], 10 * (t.size - 1) + 1)
    closed = LinearModel(states=["w", "q"], inputs=["pilot"], outputs=["w", "q"],
                         A=(A + np.outer(B, gain)).tolist(), B=B[:, None].tolist(),
                         C=[[1, 0], [0, 1]], parameters={})
    xs, _ = simulate(closed, fine, np.interp(fine, t, pilot)[:, None], x0=[0.0, 0.0])
    xs = xs[::10]
    de = pilot + xs @ gain
    y = xs @ C.T + np.outer(de, D)
    rng = np.random.default_rng(9)
    y = y + rng.standard_normal(y.shape) * np.array([0.05, 0.02, 0.002])
    data = FlightData.from_arrays(t, {"de": de, "az": y[:, 0], "w": y[:, 1], "q": y[:, 2]})
    start = {"Zw": -1.2, "Zq": TRUTH["Zq"], "Zde": -4.2, "Mw": 0.12, "Mq": -2.7, "Mde": -18.8}
    return data, start


def _outputs(model, data, p, *, convention):
    layout = Layout(model.parameter_names, model.states, model.outputs)
    sim = get_simulator(model, layout, stabilization=K, stabilization_convention=convention)
    full = np.array([*(p[n] for n in model.parameter_names), 0.0, 0.0, 0.0, 0.0, 0.0])
    z = data.matrix(["az", "w", "q"])
    return np.asarray(sim.outputs(full, data.time, data["de"][:, None], z)), z


def test_fvsysid_stabilization_reproduces_the_peer_loop_exactly(flight):
    data, start = flight
    model = unstable_model(start)
    y, z = _outputs(model, data, start, convention="fvsysid")
    ref = fvsysid_stabilized_outputs(start, data.time, data["de"], z, [0.0, 0.0], K)
    np.testing.assert_allclose(y, ref, rtol=1e-11, atol=1e-12)
    det = np.linalg.det(np.diag(np.mean((z - y) ** 2, axis=0)))
    det_ref = np.linalg.det(np.diag(np.mean((z - ref) ** 2, axis=0)))
    assert det == pytest.approx(det_ref, rel=1e-10)
    # aerosid's own convention (outputs from the corrected state, from sample 1 on) differs
    y_own, _ = _outputs(model, data, start, convention="aerosid")
    assert np.max(np.abs(y_own - ref)) > 1e-3


def _numpy_gauss_newton(data, start, free, iterations=30):
    """FVSysID-style relaxation (R from the residuals, Gauss–Newton step with central
    difference sensitivities) on the numpy re-implementation: the peer's estimate."""
    t, u = data.time, data["de"]
    z = data.matrix(["az", "w", "q"])
    theta = np.array([start[n] for n in free])

    def outputs(th):
        return fvsysid_stabilized_outputs({**start, **dict(zip(free, th, strict=True))}, t, u,
                                          z, [0.0, 0.0], K)

    cost = np.inf
    for _ in range(iterations):
        y = outputs(theta)
        e = z - y
        R = np.diag(np.mean(e**2, axis=0))
        new = np.linalg.det(R)
        if abs(cost - new) < 1e-12 * new:
            break
        cost = new
        S = np.zeros((t.size, 3, theta.size))
        for a in range(theta.size):
            h = 1e-6 * max(1.0, abs(theta[a]))
            d = np.zeros(theta.size)
            d[a] = h
            S[:, :, a] = (outputs(theta + d) - outputs(theta - d)) / (2 * h)
        W = np.linalg.inv(R)
        M = np.einsum("nia,ij,njb->ab", S, W, S)
        g = np.einsum("nia,ij,nj->a", S, W, e)
        theta = theta + np.linalg.solve(M, g)
    return dict(zip(free, theta, strict=True)), np.sqrt(np.diag(np.linalg.inv(M)))


def test_fvsysid_stabilized_output_error_matches_the_peer_estimate(flight):
    data, start = flight
    model = unstable_model(start)
    free = [n for n in NAMES if n != "Zq"]  # TC9 keeps Zq fixed
    kw = dict(fixed=("Zq",), x0=[0.0, 0.0], stabilization=K, tol_cost=1e-12, max_iter=50,
              progress=False)
    peer, peer_std = _numpy_gauss_newton(data, start, free)
    r = output_error(model, data, stabilization_convention="fvsysid", **kw)
    assert r.converged and r.options["stabilization_convention"] == "fvsysid"
    for n, s in zip(free, peer_std, strict=True):
        assert abs(r.values[n] - peer[n]) < 1e-3 * s, n
        assert r.std[n] == pytest.approx(s, rel=1e-3), n
    # the two conventions are different estimators on the same data (here, with a weak gain
    # and no turbulence, up to 0.03 std apart; 5.2 std on Zeta of FVSysID's TC9 flight data)
    own = output_error(model, data, **kw)
    assert max(abs(own.values[n] - r.values[n]) / r.std[n] for n in free) > 0.01
    # and both see the unstable truth within 4 std (process-noise-free data)
    for res in (r, own):
        assert all(abs(res.values[n] - TRUTH[n]) < 4 * res.std[n] for n in free)


def test_fvsysid_test_case_9_when_its_data_is_present():
    """FVSysID TC9 (unStabAC_sim.asc of the book's flt_data, if copied to ../shared/data)."""
    from conftest import shared_file

    raw = np.loadtxt(shared_file("fvsysid/unStabAC_sim.asc"))
    t = np.arange(raw.shape[0]) * 0.05  # mDefCase09: new time axis, dt = 0.05 s
    data = FlightData.from_arrays(t, {"de": raw[:, 4], "az": raw[:, 5], "w": raw[:, 2],
                                      "q": raw[:, 3]})
    start = dict(zip(NAMES, [-1.22871, -1.47680, -4.20491, 0.116197, -2.70670, -18.7718],
                     strict=True))
    model = unstable_model(start)
    kw = dict(fixed=("Zq",), x0=[0.0, 0.0], stabilization=K, tol_cost=1e-10, progress=False)
    fv = output_error(model, data, stabilization_convention="fvsysid", **kw)
    own = output_error(model, data, **kw)
    assert fv.converged and own.converged
    z = data.matrix(["az", "w", "q"])
    ref = fvsysid_stabilized_outputs(fv.values, t, data["de"], z, [0.0, 0.0], K)
    assert fv.cost == pytest.approx(np.prod(np.mean((z - ref) ** 2, axis=0)), rel=1e-9)
    # measured: the conventions differ by 5.2 std on Zde (Zeta), 1.2 on Zw, 1.0 on Mw
    assert abs(own.values["Zde"] - fv.values["Zde"]) > 5 * fv.std["Zde"]


def test_stabilization_convention_is_checked():
    model = unstable_model()
    layout = Layout(model.parameter_names, model.states, model.outputs)
    with pytest.raises(ModelError, match="stabilization_convention"):
        get_simulator(model, layout, stabilization=K, stabilization_convention="peer")
    with pytest.raises(ModelError, match="delay_convention"):
        get_simulator(model, layout, delay_convention="spline")


# ----------------------------------------------------------------------- time delays
def fvsysid_delayed(t, s, tau):
    """Numpy re-implementation of FVSysID's ``timeDelay`` on the sample grid: the line through
    the previous and the current sample (the first sample of a record is returned as it is)."""
    out = s.copy()
    for k in range(1, t.size):
        fak = 1.0 - tau / (t[k] - t[k - 1])
        out[k] = (1.0 - fak) * s[k - 1] + fak * s[k]
    return out


@pytest.fixture(scope="module")
def sp():
    return short_period_problem(21)


@pytest.mark.parametrize("tau", [-0.013, 0.011])
def test_fvsysid_output_delay_is_the_peer_two_point_line(sp, tau):
    model, d = sp.model, sp.data[0]
    layout = Layout(model.parameter_names, model.states, model.outputs, (), ("q",))
    p = [sp.truth[n] for n in model.parameter_names]
    full = np.array([*p, 0.0, 0.0, 0.0, 0.0, tau])
    u, z = d["de"][:, None], d.matrix(["alpha", "q"])
    fv = get_simulator(model, layout, delay_convention="fvsysid")
    own = get_simulator(model, layout)
    y_fv = np.asarray(fv.outputs(full, d.time, u, z))
    y_own = np.asarray(own.outputs(full, d.time, u, z))
    undelayed = np.asarray(own.outputs(np.r_[full[:-1], 0.0], d.time, u, z))
    np.testing.assert_allclose(y_fv[:, 1], fvsysid_delayed(d.time, undelayed[:, 1], tau),
                               rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(y_fv[:, 0], y_own[:, 0])
    if tau > 0:  # within one sample both interpolate between the same two samples
        np.testing.assert_allclose(y_fv[1:], y_own[1:], rtol=1e-12, atol=1e-14)
    else:  # a negative delay: aerosid looks at the next sample, FVSysID extrapolates
        assert np.max(np.abs(y_fv[:, 1] - y_own[:, 1])) > 1e-5


def test_negative_delay_is_estimated_with_either_convention(sp):
    d = sp.data[0]
    t_fine = np.arange(d.time[0], d.time[-1] + 1e-9, d.time[1] / 10)
    _, y = simulate(sp.model, t_fine, np.interp(t_fine, d.time, d["de"])[:, None],
                    parameters=sp.truth)
    q_early = np.interp(d.time + 0.03, t_fine, y[:, 1])  # the gyro leads by 30 ms
    rng = np.random.default_rng(4)
    data = FlightData.from_arrays(d.time, {
        "de": d["de"], "alpha": np.interp(d.time, t_fine, y[:, 0])
        + 0.002 * rng.standard_normal(d.n_samples),
        "q": q_early + 0.004 * rng.standard_normal(d.n_samples)})
    est = {}
    for convention in ("interpolate", "fvsysid"):
        r = output_error(sp.model, data, parameters=sp.start, fixed=("Z0", "M0"),
                         x0=[0.0, 0.0], output_delay={"q": 0.0}, delay_convention=convention,
                         progress=False)
        assert r.converged and r.options["delay_convention"] == convention
        assert abs(r.values["delay_q"] + 0.03) < 3 * r.std["delay_q"], convention
        est[convention] = r.values["delay_q"]
    assert est["interpolate"] != est["fvsysid"]


# ----------------------------------------------------------------------- SIDPAC's RK2
def sidpac_lsims(A, B, C, D, u, t, x0):
    """Numpy re-implementation of SIDPAC's linear simulation: midpoint RK2 with the input mean
    at the midpoint."""
    x = np.zeros((t.size, A.shape[0]))
    x[0] = x0
    for i in range(1, t.size):
        dt = t[i] - t[i - 1]
        xd1 = A @ x[i - 1] + B @ u[i - 1]
        xint = x[i - 1] + 0.5 * dt * xd1
        x[i] = x[i - 1] + dt * (A @ xint + B @ (0.5 * (u[i - 1] + u[i])))
    return x, x @ C.T + u @ D.T


def test_rk2_is_sidpac_lsims(sp):
    model, d = sp.model, sp.data[0]
    A, B, C, D = (np.asarray(m) for m in model.spec["matrices"](
        {n: sp.truth[n] for n in model.parameter_names}))
    bx, by = (np.asarray(b) for b in model.biases(sp.truth))
    u = d["de"][:, None]
    ub = np.column_stack([u, np.ones(d.n_samples)])
    x_ref, y_ref = sidpac_lsims(A, np.column_stack([B, bx]), C, np.column_stack([D, by]), ub,
                                d.time, [0.01, -0.02])
    x, y = simulate(model, d.time, u, parameters=sp.truth, x0=[0.01, -0.02], integrator="rk2")
    np.testing.assert_allclose(x, x_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(y, y_ref, rtol=1e-12, atol=1e-14)
