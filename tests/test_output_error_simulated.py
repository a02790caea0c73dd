"""Output error on seeded simulated maneuvers: truth within its Cramér–Rao bounds, honest std."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import ChannelError, EstimationError, FlightData, output_error, simulate
from aerosid.models.library import short_period
from aerosid.testing import lateral_directional_problem, short_period_problem

SP_FREE = ["Z_alpha", "Z_q", "Z_de", "M_alpha", "M_q", "M_de"]


def _sp(problem, **kw):
    opts = dict(parameters=problem.start, fixed=("Z0", "M0"), x0=[0.0, 0.0])
    opts.update(kw)
    return output_error(problem.model, list(problem.data), **opts)


def _within(result, truth, k=3.0):
    std = result.std
    return {n: abs(result.values[n] - truth[n]) / std[n] for n in std
            if n in truth and abs(result.values[n] - truth[n]) > k * std[n]}


def test_short_period_truth_within_3_std():
    p = short_period_problem(11)
    r = _sp(p)
    assert r.converged and not _within(r, p.truth)


def test_lateral_directional_with_beta_pseudo_input_truth_within_3_std():
    p = lateral_directional_problem(5)
    r = output_error(p.model, list(p.data), parameters=p.start, x0=[0.0, 0.0])
    assert r.converged and not _within(r, p.truth)


def test_several_maneuvers_with_per_maneuver_biases():
    biases = [(0.01, -0.02), (-0.01, 0.03), (0.005, 0.0)]
    p = short_period_problem(2, n_maneuvers=3, biases=biases)
    r = output_error(p.model, list(p.data), parameters=p.start, per_maneuver=("Z0", "M0"),
                     x0=[0.0, 0.0])
    assert r.converged
    assert {"Z0@m1", "M0@m3"} <= set(r.free_names)
    assert not _within(r, p.truth)


def _monte_carlo(n_seeds):
    est, std = [], []
    for seed in range(100, 100 + n_seeds):
        r = _sp(short_period_problem(seed))
        est.append([r.values[n] for n in SP_FREE])
        std.append([r.std[n] for n in SP_FREE])
    return np.array(est), np.array(std)


def test_spread_over_50_seeds_agrees_with_reported_std():
    est, std = _monte_carlo(50)
    ratio = est.std(axis=0, ddof=1) / std.mean(axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), dict(zip(SP_FREE, ratio, strict=True))
    truth = np.array([short_period_problem(0).truth[n] for n in SP_FREE])
    # the mean of 50 estimates is within 3 standard errors of the truth (unbiased)
    assert np.all(np.abs(est.mean(axis=0) - truth) < 3 * std.mean(axis=0) / np.sqrt(50))


def test_levenberg_marquardt_reaches_the_gauss_newton_optimum():
    p = short_period_problem(4)
    gn, lm = _sp(p), _sp(p, optimizer="levenberg-marquardt")
    assert lm.converged
    for n in SP_FREE:
        assert lm.values[n] == pytest.approx(gn.values[n], abs=0.02 * gn.std[n])


def test_nelder_mead_on_weighted_squared_errors():
    p = short_period_problem(4)
    gn = _sp(p)
    nm = _sp(p, optimizer="nelder-mead",
             parameters={**p.start, **{n: gn.values[n] * 1.05 for n in SP_FREE}},
             max_iter=4000, weights=[1.0, 0.25])
    for n in SP_FREE:  # a different (weighted LS) criterion: same optimum within 1 std
        assert nm.values[n] == pytest.approx(gn.values[n], abs=1.0 * gn.std[n])
    assert nm.options["weights"] == [1.0, 0.25]


def test_bounded_gauss_newton_reports_active_bound():
    p = short_period_problem(4)
    r = _sp(p, bounds={"M_q": (-2.0, 0.0)})  # truth -2.2 lies outside
    assert r.values["M_q"] == pytest.approx(-2.0)
    assert r.at_bound == ("M_q",)
    assert r.to_dict()["parameters"]["M_q"]["at_bound"]


def test_input_time_delay_is_estimated():
    p = short_period_problem(6)
    d = p.data[0]
    de = np.interp(d.time - 0.07, d.time, d["de"])  # the elevator acts 70 ms late
    _, y = simulate(p.model, d.time, de[:, None], parameters=p.truth)
    rng = np.random.default_rng(6)
    y = y + rng.standard_normal(y.shape) * p.noise_std
    data = FlightData.from_arrays(d.time, {"de": d["de"], "alpha": y[:, 0], "q": y[:, 1]})
    r = output_error(p.model, data, parameters=p.start, fixed=("Z0", "M0"), x0=[0.0, 0.0],
                     input_delay={"de": 0.02})
    assert abs(r.values["delay_de"] - 0.07) < 3 * r.std["delay_de"]
    assert r.std["delay_de"] < 0.01


def test_unstable_aircraft_needs_artificial_stabilisation():
    truth = {"Z_alpha": -0.8, "Z_q": 0.0, "Z_de": -0.1, "M_alpha": 4.0, "M_q": -1.5,
             "M_de": -6.0, "Z0": 0.0, "M0": 0.0}  # statically unstable (M_alpha > 0)
    model = short_period()
    t = np.arange(0, 20.0, 0.02)
    # flown under a pitch damper/stabiliser: de = pilot doublets - k * alpha - kq * q
    A = np.array([[-0.8, 1.0], [4.0, -1.5]])
    B = np.array([-0.1, -6.0])
    pilot = 0.02 * np.sign(np.sin(2 * np.pi * t / 4.0)) * (t > 1)
    x, de = np.zeros(2), np.zeros(t.size)
    for k in range(t.size):  # closed loop, forward Euler on a fine grid is enough to make data
        de[k] = pilot[k] + 1.0 * x[0] + 0.3 * x[1]
        x = x + 0.02 * (A @ x + B * de[k])
    start = {k: 0.8 * v for k, v in truth.items()}
    _, y = simulate(model, t, de[:, None], parameters=start)
    assert np.max(np.abs(y)) > 1e3  # the open-loop model diverges on the flown input
    rng = np.random.default_rng(1)
    # measured outputs come from the closed-loop flight
    xs = np.zeros((t.size, 2))
    x = np.zeros(2)
    for k in range(t.size):
        xs[k] = x
        x = x + 0.02 * (A @ x + B * de[k])
    data = FlightData.from_arrays(t, {"de": de, "alpha": xs[:, 0] + 1e-4 * rng.standard_normal(
        t.size), "q": xs[:, 1] + 1e-4 * rng.standard_normal(t.size)})
    plain = output_error(model, data, parameters=start, fixed=("Z0", "M0", "Z_q"), x0=[0.0, 0.0],
                         start_phase="none")
    assert plain.fit["alpha"]["fit_percent"] < 50  # plain output error ends in a poor local fit
    r = output_error(model, data, parameters=start, fixed=("Z0", "M0", "Z_q"), x0=[0.0, 0.0],
                     stabilization=np.eye(2) * 0.5)
    assert r.converged and r.options["stabilized"]
    assert r.fit["alpha"]["fit_percent"] > 95
    # (data made by forward Euler, model integrated by RK4: a small model error remains)
    for n in ("M_alpha", "M_q", "M_de", "Z_alpha"):
        assert r.values[n] == pytest.approx(truth[n], rel=0.1), n


def test_front_door_errors_name_what_is_wrong():
    p = short_period_problem(0)
    with pytest.raises(EstimationError, match="Mq"):
        output_error(p.model, list(p.data), fixed=("Mq",))
    with pytest.raises(EstimationError, match="optimizer"):
        output_error(p.model, list(p.data), optimizer="newton")
    with pytest.raises(EstimationError, match="x0 has 3 values"):
        output_error(p.model, list(p.data), x0=[0.0, 0.0, 0.0])
    renamed = p.data[0].rename({"de": "elevator"})
    with pytest.raises(ChannelError, match="de"):
        output_error(p.model, renamed)
    gap = p.data[0].values.copy()
    gap[100, p.data[0].names.index("q")] = np.nan
    holed = FlightData(p.data[0].time, gap, p.data[0].channels, allow_nonfinite=True)
    with pytest.raises(ChannelError, match="'q' has 1 non-finite"):
        output_error(p.model, holed, x0=[0.0, 0.0])
    r = output_error(p.model, renamed, inputs={"de": "elevator"}, fixed=("Z0", "M0"),
                     x0=[0.0, 0.0], max_iter=2)
    assert r.status.name in ("CONVERGED", "MAX_ITERATIONS") and r.iterations <= 2
