"""Filter error: Riccati kernels, the constrained step, HFB-320 reference, airship turbulence.

Verification ladder: Riccati solution against scipy and its derivative against
central differences; the active-set step against a general QP solver; the exact
Gauss–Newton gradient against finite differences of the cost; output error as
the F = 0 special case; FVSysID's HFB-320 filter-error reference through the
example case file; and the airship study's finding (turbulence biases output
error, filter error recovers the truth) on seeded simulation of its Lotte model.
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import minimize

from aerosid.cli import main
from aerosid.data import FlightData
from aerosid.design.signals import three_two_one_one
from aerosid.errors import EstimationError, OptionError, ProcessNoiseWarning, SamplingError
from aerosid.estimation.filter_error import (
    _evaluate,
    _information,
    build_filter_problem,
    compensate_F,
    constrained_step,
    filter_error,
    innovation_whiteness,
)
from aerosid.estimation.kalman import discrete_noise, gain_tangents, riccati, steady_state_gain
from aerosid.estimation.optimizers import TOL_STEP
from aerosid.estimation.output_error import output_error
from aerosid.estimation.results import Status
from aerosid.models.linear import LinearModel
from aerosid.models.simulate import rk4_step
from conftest import ROOT, shared_file

# ------------------------------------------------------------------ FVSysID reference (README)
FE_NAMES = ["CD0", "CD_V", "CD_alpha", "CL0", "CL_V", "CL_alpha", "Cm0", "Cm_V", "Cm_alpha",
            "Cm_q", "Cm_de", "F_V", "F_alpha", "F_theta", "F_q"]
FE_EST = [0.122688, -0.0644969, 0.320055, -0.0929113, 0.148726, 4.32785, 0.111905, 0.00395154,
          -0.967854, -34.7098, -1.52913, 0.358553, 2.42099e-3, 4.47607e-4, 1.73778e-3]
FE_STD = [3.012e-3, 2.548e-3, 7.232e-3, 1.952e-2, 1.652e-2, 4.674e-2, 3.660e-3, 3.245e-3,
          1.086e-2, 0.7863, 1.941e-2, 1.684e-2, 7.435e-5, 4.663e-5, 9.979e-5]
FE_DET_R, FE_ITERATIONS = 3.1256e-31, 12

# ------------------------------------------------------------------ airship Lotte (eq. 3.31)
TRUTH = {"Zw": -0.390, "Zq": 3.937, "Mw": 0.108, "Mq": -0.620, "Mtheta": -0.137,
         "Zeta": -1.242, "Meta": -0.430}  # Table C.2, "model value" column, U0 = 9.5 m/s
SENSOR_STD = np.array([0.2, np.deg2rad(0.003), np.deg2rad(0.2)])  # Table 5.3: w, q, theta
TURBULENCE = {"w": 0.3, "q": 0.03}  # F on the w and q equations
DT = 0.1


def lotte():
    """Airship Lotte α–q–θ approximate longitudinal model, states (w, q, θ), input η."""
    return LinearModel(
        states=["w", "q", "theta"], inputs=["eta"], outputs=["w", "q", "theta"],
        A=[["Zw", "Zq", 0], ["Mw", "Mq", "Mtheta"], [0, 1, 0]], B=[["Zeta"], ["Meta"], [0]],
        C=np.eye(3).tolist(), parameters=TRUTH, name="lotte_alpha_q_theta")


def lotte_data(model, seed, turbulence, *, t_end=40.0):
    """3-2-1-1 elevator (4 s steps, ±41°), turbulence on w and q, Table 5.3 sensor noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end + DT / 2, DT)
    eta = three_two_one_one(4.0, amplitude=np.deg2rad(41.0), t_start=1.0).sample(t)
    A = np.asarray(model.matrices()[0])
    F = np.diag([turbulence.get("w", 0.0), turbulence.get("q", 0.0), 0.0])
    _, Qd = discrete_noise(jnp.asarray(A), jnp.asarray(F @ F.T), DT)
    w = rng.standard_normal((t.size, 3)) @ np.linalg.cholesky(np.asarray(Qd) + 1e-30 * np.eye(3)).T
    p = {k: jnp.asarray(v) for k, v in TRUTH.items()}
    u = eta[:, None]

    def step(x, k):
        tk, uk, uk1, wk = k
        xn = rk4_step(model.f, tk, DT, x, uk, uk1, p) + wk
        return xn, xn

    _, xs = jax.lax.scan(step, jnp.zeros(3), (t[:-1], u[:-1], u[1:], w[:-1]))
    x = np.vstack([np.zeros(3), np.asarray(xs)])
    z = x + rng.standard_normal(x.shape) * SENSOR_STD
    return FlightData.from_arrays(t, {"eta": eta, "w": z[:, 0], "q": z[:, 1], "theta": z[:, 2]},
                                  units={"eta": "rad", "w": "m/s", "q": "rad/s",
                                         "theta": "rad"})


START = {k: 1.2 * v for k, v in TRUTH.items()}


@pytest.fixture(scope="module")
def model():
    return lotte()


# ------------------------------------------------------------------ Riccati kernels
@pytest.fixture(scope="module")
def system():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    A[0, 0] += 1.0  # unstable open loop
    C = rng.normal(size=(3, 4))
    R = np.diag(rng.uniform(0.5, 2.0, 3))
    F = np.diag(rng.uniform(0.1, 1.0, 4))
    return A, C, R, F @ F.T, 0.1


def test_continuous_riccati_matches_scipy(system):
    A, C, R, Q, dt = system
    P = np.asarray(riccati(A, C, R, Q, dt))
    expected = sla.solve_continuous_are(A.T, C.T, Q, R * dt)
    np.testing.assert_allclose(P, expected, atol=1e-12 * np.abs(expected).max())
    K, _ = steady_state_gain(A, C, R, Q, dt)
    assert np.max(np.linalg.eigvals(A - np.asarray(K) @ C / dt).real) < 0  # stabilising


def test_discrete_riccati_solves_its_equation(system):
    A, C, R, Q, dt = system
    P = np.asarray(riccati(A, C, R, Q, dt, form="discrete"))
    Phi, Qd = (np.asarray(x) for x in discrete_noise(A, Q, dt))
    np.testing.assert_allclose(Phi, sla.expm(A * dt), atol=1e-14)
    res = Phi @ (P - P @ C.T @ np.linalg.solve(R, C @ P)) @ Phi.T + Qd - P
    assert np.abs(res).max() < 1e-14 * max(1.0, np.abs(P).max())
    assert np.all(np.linalg.eigvalsh(P) > 0)


@pytest.mark.parametrize("form", ["continuous", "discrete"])
def test_riccati_derivative_is_exact(system, form):
    A, C, R, Q, dt = system
    dA, dC, dQ = np.zeros_like(A), C, 2 * Q  # the tangents of the path below at a = 0
    dA[0, 1] = 1.0

    def matrices(a):
        Aa, Qa = A + a * dA, Q + a * dQ
        disc = dict(zip(("Phi", "Qd"), (np.asarray(x) for x in discrete_noise(Aa, Qa, dt)),
                        strict=True)) if form == "discrete" else {}
        return Aa, C * (1 + a), Qa, disc

    def gain(a):
        Aa, Ca, Qa, disc = matrices(a)
        return steady_state_gain(Aa, Ca, R, Qa, dt, form=form, **disc)

    K, P = gain(0.0)
    more = {}
    if form == "discrete":  # tangents of Φ and Q_d along the path, by JAX
        Phi, Qd = discrete_noise(A, Q, dt)
        _, (dPhi, dQd) = jax.jvp(lambda a: discrete_noise(A + a * dA, Q + a * dQ, dt),
                                 (0.0,), (1.0,))
        more = dict(Phi=np.asarray(Phi), Qd=np.asarray(Qd), dPhi=np.asarray(dPhi)[None],
                    dQd=np.asarray(dQd)[None])
    dP, dK = gain_tangents(P, A, C, R, Q, dt, dA[None], dC[None], dQ[None], form=form, **more)
    h = 1e-6
    (Kp, Pp), (Km, Pm) = gain(h), gain(-h)
    np.testing.assert_allclose(dP[0], (Pp - Pm) / (2 * h), atol=1e-8 * np.abs(dP).max())
    np.testing.assert_allclose(dK[0], (Kp - Km) / (2 * h), atol=1e-8 * np.abs(dK).max())


def test_constrained_step_solves_the_qp():
    rng = np.random.default_rng(0)
    n, m = 6, 3
    L = rng.normal(size=(n, n))
    M = L @ L.T + n * np.eye(n)
    delta = rng.normal(size=n)
    G = rng.normal(size=(m, n))
    b = G @ delta - np.array([0.5, -0.3, 0.2])  # constraints 1 and 3 violated
    step, active = constrained_step(M, delta, delta, G, b)
    ref = minimize(lambda d: 0.5 * (d - delta) @ M @ (d - delta), np.zeros(n),
                   jac=lambda d: M @ (d - delta), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda d: b - G @ d,
                                 "jac": lambda d: -G}], options={"ftol": 1e-14})
    np.testing.assert_allclose(step, ref.x, atol=1e-7)
    assert np.all(G @ step <= b + 1e-10) and active


def test_constrained_step_leaves_feasible_steps_alone():
    M = np.eye(2)
    step, active = constrained_step(M, np.zeros(2), np.array([1.0, 2.0]), np.eye(2),
                                    np.array([5.0, 5.0]))
    np.testing.assert_array_equal(step, [1.0, 2.0])
    assert active == ()


def test_F_compensation_formula():
    # one state seen by two outputs: factor = Σ c² sqrt(rn/ro)/ro / Σ c²/ro
    C = np.array([[1.0], [2.0]])
    Ro, Rn = np.diag([1.0, 4.0]), np.diag([4.0, 1.0])
    F = compensate_F(np.array([[0.5]]), C, Ro, Rn)
    expected = 0.5 * (1 * 2.0 / 1 + 4 * 0.5 / 4) / (1 / 1 + 4 / 4)
    assert F[0, 0] == pytest.approx(expected)
    np.testing.assert_array_equal(compensate_F(np.eye(1), C, Ro, Ro), np.eye(1))


def test_whiteness_of_white_and_coloured_sequences():
    rng = np.random.default_rng(1)
    e = rng.standard_normal((2000, 1))
    coloured = np.convolve(e[:, 0], np.ones(10) / 10, mode="same")[:, None]
    w, c = innovation_whiteness(e), innovation_whiteness(coloured, max_lag=8)
    assert w["inside_band"][0] >= 0.85 and w["p_value"][0] > 0.01
    assert c["inside_band"][0] == 0.0 and c["p_value"][0] < 1e-6


# ------------------------------------------------------------------ front door
def test_front_door_errors(model):
    d = lotte_data(model, 0, {})
    with pytest.raises(OptionError, match="form"):
        filter_error(model, d, form="implicit")
    with pytest.raises(OptionError, match="gain"):
        filter_error(model, d, gain="adaptive")
    with pytest.raises(EstimationError, match="unknown state"):
        filter_error(model, d, process_noise={"u": 0.1})
    with pytest.raises(EstimationError, match="noise_fixed"):
        filter_error(model, d, process_noise={"w": 0.1}, noise_fixed=["F_q"])
    with pytest.raises(OptionError, match="integrator"):
        filter_error(model, d, integrator="exact")
    t = d.time.copy()
    t[5:] += 0.05
    bad = FlightData.from_arrays(t, {n: d[n] for n in d.names})
    with pytest.raises(SamplingError, match="not uniform.* at t = 0.4 s .*50 %"):
        filter_error(model, bad, process_noise={"w": 0.1})


# ------------------------------------------------------------------ exactness and special case
def test_gauss_newton_gradient_is_exact(model):
    """Gradient and diag(KC) Jacobian (through the gain's tangents) against central differences."""
    d = lotte_data(model, 1, TURBULENCE)
    fp = build_filter_problem(model, d, process_noise={"w": 0.2, "q": 0.02},
                              parameters=START, x0=[0.0, 0.0, 0.0])
    theta = fp.theta0
    m = fp.base.maneuvers[0]
    R = np.diag(np.mean((m.measured - fp.base.simulate(theta[:fp.n_base])[0]) ** 2, axis=0))
    M, g, _, Jkc = _information(fp, theta, R)

    def half_cost_and_kc(th):
        (e, _, _, _, kc), = _evaluate(fp, th, R, False)[0]
        return 0.5 * np.sum(e * np.linalg.solve(R, e.T).T), kc

    h = 1e-6
    pairs = [(half_cost_and_kc(theta + s), half_cost_and_kc(theta - s))
             for s in np.eye(theta.size) * h]
    fd = np.array([(p[0] - q[0]) / (2 * h) for p, q in pairs])
    fd_kc = np.array([(p[1] - q[1]) / (2 * h) for p, q in pairs]).T
    np.testing.assert_allclose(-np.asarray(g), fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    assert np.all(np.linalg.eigvalsh(np.asarray(M)) > 0)
    assert Jkc.shape == (3, theta.size) and np.abs(Jkc).max() > 0
    np.testing.assert_allclose(Jkc, fd_kc, rtol=1e-5, atol=1e-6 * np.abs(fd_kc).max())


def test_output_error_is_the_special_case_F_zero(model):
    d = lotte_data(model, 2, {})
    oe = output_error(model, d, parameters=START, x0=[0.0, 0.0, 0.0], progress=False)
    fe = filter_error(model, d, parameters=START, x0=[0.0, 0.0, 0.0], progress=False)
    assert fe.iterations == oe.iterations and fe.converged
    for n in TRUTH:
        assert fe.values[n] == pytest.approx(oe.values[n], rel=1e-9, abs=1e-12)
        assert fe.std[n] == pytest.approx(oe.std[n], rel=1e-6)
        assert abs(fe.values[n] - TRUTH[n]) < 3 * fe.std[n]
    assert fe.cost == pytest.approx(oe.cost, rel=1e-9)
    np.testing.assert_array_equal(fe.extras["K"], 0.0)


def test_search_converges_on_the_kc_constraint(model):
    """Smoothed measurements (as after a prefilter) drive diag(KC) onto its limit of 1.

    The revision of R pushes the iterate outside the constraint; the constrained step
    restores it (at some cost in det R) and the search converges on the boundary, where
    it used to stall outside it (diag(KC) 1.19, "no decrease of det R").
    """
    d = lotte_data(model, 2, TURBULENCE)
    window = np.ones(5) / 5
    smooth = FlightData.from_arrays(d.time, {
        n: d[n] if n == "eta" else np.convolve(d[n], window, mode="same") for n in d.names})
    res = filter_error(model, smooth, parameters=START, x0=[0.0, 0.0, 0.0],
                       process_noise={"w": 0.1, "q": 0.01}, progress=False)
    assert res.converged, res.message
    assert res.extras["active_constraints"] > 0
    kc = np.asarray(res.extras["KC_diagonal"])
    assert np.max(kc) <= 1.0 + 1e-6 and np.sum(kc > 1.0 - 1e-6) == res.extras["active_constraints"]
    assert res.extras["step_in_std"][-1] < TOL_STEP


# ------------------------------------------------------------------ the airship study's finding
@pytest.fixture(scope="module")
def monte_carlo(model):
    """20 seeds with turbulence: normalised errors (estimate − truth)/std of OE and FE."""
    names = list(TRUTH)
    z_oe, z_fe, conv = [], [], []
    for seed in range(20):
        d = lotte_data(model, seed, TURBULENCE)
        oe = output_error(model, d, parameters=START, x0=[0.0, 0.0, 0.0], progress=False)
        fe = filter_error(model, d, parameters=START, x0=[0.0, 0.0, 0.0],
                          process_noise={"w": 0.1, "q": 0.01}, progress=False)
        z_oe.append([(oe.values[n] - TRUTH[n]) / oe.std[n] for n in names])
        z_fe.append([(fe.values[n] - TRUTH[n]) / fe.std[n] for n in names])
        conv.append(fe.converged)
    return np.array(z_oe), np.array(z_fe), np.array(conv)


def test_turbulence_biases_output_error(monte_carlo):
    z_oe, _, _ = monte_carlo
    outside = np.mean(np.abs(z_oe) > 3, axis=0)
    assert outside.max() >= 0.5  # some derivatives: truth outside 3 std in most seeds
    assert np.mean(np.abs(z_oe) > 3) > 0.3


def test_filter_error_recovers_truth_under_turbulence(monte_carlo):
    _, z_fe, conv = monte_carlo
    assert conv.all()
    assert np.mean(np.abs(z_fe) > 3) <= 0.03  # within 3 std (2 of 140 allowed by chance)
    assert np.all(np.abs(z_fe.mean(axis=0)) < 1.0)  # no bias
    assert np.all(np.abs(z_fe).max(axis=0) < 4.0)


@pytest.mark.slow
def test_discrete_and_time_varying_gains_agree_with_continuous(model):
    d = lotte_data(model, 5, TURBULENCE)
    kw = dict(parameters=START, x0=[0.0, 0.0, 0.0], process_noise={"w": 0.1, "q": 0.01},
              progress=False)
    cont = filter_error(model, d, **kw)
    disc = filter_error(model, d, form="discrete", **kw)
    tv = filter_error(model, d, gain="time-varying", **kw)
    for r in (disc, tv):
        assert r.converged
        for n in TRUTH:
            assert abs(r.values[n] - cont.values[n]) < 1.0 * cont.std[n]
            assert abs(r.values[n] - TRUTH[n]) < 3 * r.std[n]


@pytest.mark.slow
def test_several_maneuvers_with_output_biases(model):
    data = [lotte_data(model, s, TURBULENCE, t_end=30.0) for s in (11, 12)]
    shifted = FlightData.from_arrays(data[1].time, {
        n: data[1][n] + (0.05 if n == "theta" else 0.0) for n in data[1].names})
    res = filter_error(model, [data[0], shifted], parameters=START, x0=[0.0, 0.0, 0.0],
                       output_bias=["theta"], process_noise={"w": 0.1, "q": 0.01},
                       progress=False)
    assert res.converged and len(res.maneuvers) == 2
    assert abs(res.values["bias_theta@m2"] - 0.05) < 3 * res.std["bias_theta@m2"]
    for n in TRUTH:
        assert abs(res.values[n] - TRUTH[n]) < 3 * res.std[n]


# ------------------------------------------------------------------ HFB-320 reference (FVSysID)
@pytest.fixture(scope="module")
def hfb320_cli(tmp_path_factory):
    shared_file("fvsysid/hfb320_1_10.asc")
    out = tmp_path_factory.mktemp("fe")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["run", str(ROOT / "examples" / "hfb320_filter_error.toml"), "--json",
                   "--output", str(out)])
    assert rc == 0
    return json.loads(buf.getvalue())


def test_hfb320_filter_error_reproduces_fvsysid(hfb320_cli):
    out = hfb320_cli
    assert out["method"] == "filter_error" and out["converged"]
    assert abs(out["iterations"] - FE_ITERATIONS) <= 3
    assert out["cost"] == pytest.approx(FE_DET_R, rel=0.02)
    params = out["parameters"]
    for name, est, std in zip(FE_NAMES, FE_EST, FE_STD, strict=True):
        assert abs(params[name]["value"] - est) < 0.2 * std, name
        assert params[name]["std"] == pytest.approx(std, rel=0.05), name
    assert {params[n]["role"] for n in FE_NAMES[11:]} == {"noise"}


def test_hfb320_filter_error_extras(hfb320_cli):
    extras = hfb320_cli["extras"]
    F = np.asarray(extras["F"])
    np.testing.assert_allclose(np.diag(F), FE_EST[11:], rtol=1e-3)
    assert np.all(np.asarray(extras["KC_diagonal"]) <= 1.0 + 1e-9)
    assert np.asarray(extras["K"]).shape == (4, 7)
    white = extras["whiteness"]
    assert len(white["inside_band"]) == 7 and 0 <= min(white["inside_band"]) <= 1


def test_full_process_noise_matrix(model):
    """A full F (here with a w–q cross entry) on data whose turbulence is uncorrelated."""
    d = lotte_data(model, 7, TURBULENCE)
    F0 = [[0.1, 0.01, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.0]]
    with pytest.warns(ProcessNoiseWarning, match="process noise F_w_q not significant"):
        res = filter_error(model, d, parameters=START, x0=[0.0, 0.0, 0.0], process_noise=F0,
                           noise_fixed=("F_theta",), progress=False)
    assert res.converged and res.extras["insignificant_noise"] == ["F_w_q"]
    v, s = res.values, res.std
    assert {"F_w", "F_w_q", "F_q"} <= set(res.free_names)
    assert abs(abs(v["F_w"]) - TURBULENCE["w"]) < 3 * s["F_w"]  # Q = F Fᵀ: sign is free
    assert abs(abs(v["F_q"]) - TURBULENCE["q"]) < 3 * s["F_q"]
    assert abs(v["F_w_q"]) < 3 * s["F_w_q"]  # no correlated turbulence in the data
    for n in TRUTH:
        assert abs(v[n] - TRUTH[n]) < 3 * s[n], n
    assert np.asarray(res.extras["F"]).shape == (3, 3)


def test_no_process_noise_in_the_data_is_reported(model):
    """Without turbulence F has nothing to fit: never a silent CONVERGED with F."""
    d = lotte_data(model, 5, {"w": 0.0, "q": 0.0})
    with pytest.warns(ProcessNoiseWarning, match="process noise F_w not significant"):
        res = filter_error(model, d, parameters=START, x0=[0.0, 0.0, 0.0],
                           process_noise={"w": 0.1, "q": 0.01}, progress=False)
    assert "F_w" in res.extras["insignificant_noise"]
    assert res.status is Status.STALLED and res.iterations > 4
