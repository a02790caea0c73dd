"""Stepwise regression: SIDPAC swr demo, autopilot-held glider with clipping, rules, records."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io as sio
from scipy import signal

from aerosid.data import FlightData
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.collinearity import clip, collinearity_diagnostics
from aerosid.estimation.regression import least_squares
from aerosid.estimation.regressors import family_pool
from aerosid.estimation.stepwise import (
    DEFAULT_MODELS,
    StepwiseOptions,
    StepwiseResult,
    stepwise,
    stepwise_data,
)
from conftest import shared_file


def test_swr_demo_selects_x1_x2_x4():
    m = sio.loadmat(shared_file("sidpac/swr_demo_data.mat"), squeeze_me=True)
    res = stepwise(m["x"], m["z"])
    assert res.selected == ("x1", "x2", "x4")
    assert res.fit.names == ("x1", "x2", "x4", "const")
    # ../shared/data/README.md: OLS on the selected terms (SIDPAC under Octave)
    np.testing.assert_allclose(res.fit.estimates, [-1.001238, 2.001737, 3.003929, -0.516601],
                               rtol=2e-6)
    np.testing.assert_allclose(res.fit.std, [0.005402, 0.005623, 0.026973, 0.015463],
                               rtol=1e-4)
    assert round(100 * res.fit.r2, 3) == 99.745
    assert res.fit.fit_error == pytest.approx(0.170054, rel=5e-6)
    assert not res.used_default_model and res.identified
    actions = [(s.action, s.term) for s in res.steps]
    assert actions[0] == ("start", "")
    assert {t for a, t in actions if a == "enter"} == {"x1", "x2", "x4"}
    assert "x3" in res.stop_reason


def test_recorded_entry_statistics_match_refits():
    """The rank-one-updated F, R^2 and PSE equal those of a full least-squares refit."""
    rng = np.random.default_rng(11)
    n = 600
    X = rng.normal(size=(n, 12))
    X[:, 5] = 0.7 * X[:, 1] + 0.3 * rng.normal(size=n)
    z = X[:, 1] - 0.5 * X[:, 5] + 0.2 * X[:, 7] + 0.3 * rng.normal(size=n) + 4.0
    res = stepwise(X, z, exclusion_limit=None, pse=False, adjusted_r2=False)
    for s in res.steps:
        if s.action != "enter":
            continue
        cols = [int(t[1:]) - 1 for t in s.model]
        fit = least_squares(np.column_stack([X[:, cols], np.ones(n)]), z)
        assert s.r2 == pytest.approx(fit.r2, rel=1e-10)
        assert s.pse == pytest.approx(fit.pse, rel=1e-10)
        assert s.f == pytest.approx(fit.f_partial[s.model.index(s.term)], rel=1e-8)
    assert set(res.selected) >= {"x2", "x6", "x8"}


def test_exclusion_rule_drops_the_correlated_newcomer():
    rng = np.random.default_rng(12)
    n = 800
    a = rng.normal(size=n)
    b = a + 0.05 * rng.normal(size=n)     # nearly the same regressor
    c = rng.normal(size=n)
    z = 1.0 * a + 1.0 * b + 0.5 * c + 0.1 * rng.normal(size=n)
    res = stepwise(np.column_stack([a, b, c]), z, ["a", "b", "c"])
    assert res.excluded and res.excluded[0] in ("a", "b")
    assert len(set(res.selected) & {"a", "b"}) == 1 and "c" in res.selected
    assert any(s.action == "exclude" and s.max_correlation > 0.9 for s in res.steps)
    free = stepwise(np.column_stack([a, b, c]), z, ["a", "b", "c"], exclusion_limit=None,
                    pse=False)
    assert set(free.selected) == {"a", "b", "c"}


def test_default_model_when_nothing_correlates():
    rng = np.random.default_rng(13)
    n = 500
    d = FlightData.from_arrays(np.arange(n) * 0.02, {
        k: rng.normal(size=n) for k in ("alpha", "de", "qhat", "beta", "Cm")})
    res = stepwise_data(d, "Cm", ["beta", "alpha^2", "beta*de"], default_model="Cm")
    assert res.used_default_model and not res.identified
    assert res.selected == DEFAULT_MODELS["Cm"] == ("alpha", "de", "qhat")
    assert res.fit.names == ("alpha", "de", "qhat", "const")
    assert "default model" in res.message and "min_correlation" in res.message
    assert res.steps[-1].action == "default"
    none = stepwise_data(d, "Cm", ["beta", "alpha^2"])
    assert none.fit is None and none.selected == () and "no default model" in none.message


def test_result_round_trip_and_tables():
    m = sio.loadmat(shared_file("sidpac/swr_demo_data.mat"), squeeze_me=True)
    res = stepwise(m["x"], m["z"], output="z")
    back = StepwiseResult.from_json(res.to_json())
    assert back.summary() == res.summary()
    assert "enter" in res.steps_table() and "PSE" in res.steps_table()


def test_option_validation():
    X, z = np.random.default_rng(0).normal(size=(20, 2)), np.arange(20.0)
    with pytest.raises(OptionError, match="unknown option"):
        stepwise(X, z, f_enter=4.0)
    with pytest.raises(OptionError, match="f_out"):
        stepwise(X, z, f_in=2.0, f_out=5.0)
    with pytest.raises(OptionError, match="not both"):
        stepwise(X, z, options=StepwiseOptions(), f_in=5.0)
    with pytest.raises(OptionError, match="default_model"):
        stepwise(X, z, default_model="Cx")
    with pytest.raises(OptionError, match="not candidates"):
        stepwise(X, z, default_model="Cm")
    with pytest.raises(EstimationError, match="names"):
        stepwise(X, z, ["a"])


# ------------------------------------------------------------------ autopilot-held glider
TRUE_CM = {"alpha": -0.6, "de": -1.2, "qhat": -12.0, "const": 0.02}


def glider_under_autopilot(seed: int = 0, dt: float = 0.02, duration: float = 120.0):
    """Pitch axis of a glider whose autopilot holds a slowly changing trim.

    Short-period dynamics q' = K Cm with Cm = Cm0 + Cm_alpha alpha + Cm_q qhat + Cm_de de;
    the autopilot schedules trim elevator for a commanded alpha (so alpha and de move
    together over the whole record) and damps three bursts of turbulence, which are the
    only portions with independent dynamic content. Cm is measured with white noise
    (from noisy angular acceleration); alpha with a little sensor noise; the lateral
    channels are sensor noise only.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    V, cbar, K, z_alpha, z_de, tau = 200.0, 1.0, 60.0, -1.5, -0.15, 0.08
    a_cmd = 0.05 + 0.06 * np.sin(2 * np.pi * t / duration) + 0.03 * t / duration
    gust = np.zeros(n)
    for t0 in (20.0, 55.0, 90.0):
        sel = (t >= t0) & (t < t0 + 8.0)
        gust[sel] = rng.normal(size=sel.sum())
    gust = signal.lfilter([0.3], [1.0, -0.7], gust) * 0.01          # gust angle [rad]
    gust_rate = np.append(np.diff(gust) / dt, 0.0)

    def de_trim(a):
        return -(TRUE_CM["const"] + TRUE_CM["alpha"] * a) / TRUE_CM["de"]

    alpha, q, de, cm = (np.empty(n) for _ in range(4))
    a_k, q_k, de_k = a_cmd[0], 0.0, de_trim(a_cmd[0])
    for k in range(n):
        alpha[k], q[k], de[k] = a_k, q_k, de_k
        cm[k] = (TRUE_CM["const"] + TRUE_CM["alpha"] * a_k + TRUE_CM["de"] * de_k
                 + TRUE_CM["qhat"] * q_k * cbar / (2 * V))
        de_cmd = de_trim(a_cmd[k]) + 1.5 * (a_k - a_cmd[k]) + 0.3 * q_k
        a_dot = z_alpha * (a_k - a_cmd[k]) + q_k + z_de * (de_k - de_trim(a_cmd[k])) + gust_rate[k]
        a_k, q_k = a_k + dt * a_dot, q_k + dt * K * cm[k]
        de_k = de_k + dt * (de_cmd - de_k) / tau
    noise = lambda s: s * rng.normal(size=n)
    return FlightData.from_arrays(t, {
        "alpha": alpha + noise(5e-4), "qhat": q * cbar / (2 * V), "de": de,
        "Cm": cm + noise(1.5e-3), "beta": noise(2e-3), "p": noise(2e-3), "r": noise(2e-3),
        "da": noise(1e-3), "dr": noise(1e-3)})


GLIDER_SEEDS = range(8)


def test_glider_clipping_and_exclusion_recover_the_true_model():
    """Plain stepwise on the whole record is wrong for every seed; clipping + exclusion
    recovers exactly the true terms, estimates within 3 std, for at least 7 of 8 seeds
    (the path-dependent entry of alpha^2 before alpha can still defeat it: seed 0)."""
    pool = family_pool(["alpha", "delta", "rates"], variables={"q": "qhat"})
    assert len(pool) >= 50
    terms = ["alpha", "de", "qhat"]
    recovered = []
    for seed in GLIDER_SEEDS:
        data = glider_under_autopilot(seed=seed)
        whole_diag = collinearity_diagnostics(data.matrix(terms), terms)
        assert ("alpha", "de") in {(a, b) for a, b, _ in whole_diag.high_pairs}

        # plain stepwise regression on the whole record: a physically wrong model
        plain = stepwise_data(data, "Cm", pool, default_model="Cm")
        assert plain.used_default_model or set(plain.selected) != set(terms), seed

        # clipping: keep the portions with dynamic content, concatenate, then stepwise
        clipped = clip(data, channels=["qhat"], threshold=1.0, window=2.0)
        assert clipped.fraction < 0.3 and clipped.power_gain["qhat"] > 4.0
        seg_diag = collinearity_diagnostics(
            np.vstack([s.matrix(terms) for s in clipped.segments]), terms)
        assert seg_diag.condition_number < whole_diag.condition_number
        res = stepwise_data(list(clipped.segments), "Cm", pool, default_model="Cm")
        assert res.fit.segments == tuple(s.n_samples for s in clipped.segments)
        if res.selected != ("alpha", "de", "qhat") or not res.identified:
            continue
        for name in (*terms, "const"):
            k = res.fit.names.index(name)
            sigma = max(res.fit.std[k], res.fit.std_colored[k])
            assert abs(res.fit.estimates[k] - TRUE_CM[name]) < 3 * sigma, (seed, name)
        recovered.append(seed)
    assert len(recovered) >= 7, recovered


def test_automatic_f_limits_follow_the_f_distribution():
    """f_in = f_out = 'auto': F_0.95(1, N - p) at every step; a number overrides it."""
    from scipy import stats

    from aerosid.estimation.stepwise import f_limit

    # the study's "automatically decided" 19.25 is the 95 % point of F(4, 2)
    assert stats.f.ppf(0.95, 4, 2) == pytest.approx(19.25, abs=0.005)
    assert f_limit("auto", 0.95, 10) == pytest.approx(4.9646, abs=1e-4)
    assert f_limit(19.25, 0.95, 10) == 19.25
    m = sio.loadmat(shared_file("sidpac/swr_demo_data.mat"), squeeze_me=True)
    res = stepwise(m["x"], m["z"])
    n = m["z"].size
    for s in res.steps:
        if s.action == "enter":          # model before entry held n_terms - 1 terms
            assert s.f_limit == pytest.approx(stats.f.ppf(0.95, 1, n - s.n_terms - 1))
            assert s.f > s.f_limit
    # a short record: x3 (F between 4 and the 99.9 % point) enters only with a fixed limit 4
    rng = np.random.default_rng(5)
    X = rng.normal(size=(14, 2))
    z = 1.0 * X[:, 0] + 0.35 * X[:, 1] + 0.5 * rng.normal(size=14)
    strict = stepwise(X, z, f_confidence=0.999, pse=False, adjusted_r2=False)
    loose = stepwise(X, z, f_in=4.0, f_out=4.0, pse=False, adjusted_r2=False)
    f_x2 = [s.f for s in loose.steps if s.action == "enter" and s.term == "x2"]
    assert f_x2 and 4.0 < f_x2[0] < stats.f.ppf(0.999, 1, 11)
    assert "x2" in loose.selected and "x2" not in strict.selected
    with pytest.raises(OptionError, match="'auto'"):
        StepwiseOptions(f_in="automatic")
    with pytest.raises(OptionError, match="f_confidence"):
        StepwiseOptions(f_confidence=1.0)
    assert StepwiseResult.from_json(res.to_json()).options.f_in == "auto"
