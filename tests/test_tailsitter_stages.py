"""The UAV study's staged output error on simulated tail-sitter flights (examples/tailsitter):
seeded, every estimate within 3 Cramér–Rao bounds of the truth (with the uncertainty of the
held values propagated); the full 7 stages and Monte-Carlo checks of the bounds are slow."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from aerosid.models.tailsitter import COEFFICIENTS

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tailsitter"
sys.path.insert(0, str(EXAMPLE))

import simulate_flights as sf  # noqa: E402
import stages as st  # noqa: E402

#: 10 % off the truth: the 19 coefficients the stages estimate; the others (CD_alpha2 from
#: CFD in the study, the fixed zeros) are known
START = {n: 1.1 * COEFFICIENTS[n] for s in st.STAGES for n in s.free}


@pytest.fixture(scope="module")
def flight():
    return st.prepare(sf.simulate_flight(1))


@pytest.fixture(scope="module")
def models():
    return {}


def _model(models, stage):
    if stage.number not in models:
        models[stage.number] = st.stage_model(stage)
    return models[stage.number]


def test_simulated_flight_is_the_studys_setup(flight):
    assert flight.dt == pytest.approx(0.011)
    # the logged commands lead the servo inputs by tau_a = 33 ms (3 samples)
    np.testing.assert_allclose(flight["de_cmd"][3:], flight["de"][:-3], rtol=0, atol=1e-12)
    assert 14.5 < flight["V"].mean() < 15.5 and np.ptp(flight["q"]) > 0.3


@pytest.mark.parametrize("number", [1, pytest.param(4, marks=pytest.mark.slow)])
def test_longitudinal_stage_within_three_bounds(flight, models, number):
    """Stage 1 (CL from the α dynamics, output a_z) and stage 4 (Cm from the q dynamics)."""
    stage = st.STAGES[number - 1]
    values = dict(COEFFICIENTS, **{n: START[n] for n in stage.free})
    r = st.run_stage(stage, flight, values, model=_model(models, stage))
    assert r.status.name == "CONVERGED"
    for n in stage.free:
        assert abs(r.values[n] - COEFFICIENTS[n]) < 3 * r.std[n], n


@pytest.mark.slow
def test_seven_stages_within_three_bounds(flight, models):
    """Two passes from 10 % off: every coefficient within 3 bounds of the truth: each stage's
    coloured-residual bounds with the uncertainty of the estimates it held propagated (a
    stage's own Cramér–Rao bounds assume white residuals and exact held values)."""
    for s in st.STAGES:
        _model(models, s)
    staged = st.run_stages(flight, start=START, passes=2, models=models)
    std, own = staged.std(), staged.stage_std()
    assert set(std) >= set(own) and len(own) == 19
    z = {n: (staged.values[n] - COEFFICIENTS[n]) / std[n] for n in own}
    assert all(abs(v) < 3 for v in z.values()), z
    fits = st.stage_fits(staged, flight, models=models)
    assert all(f > 20 for f in fits.values()), fits


@pytest.mark.slow
def test_monte_carlo_bounds_of_stage_4(models):
    """The spread of stage-4 estimates over seeds matches the Cramér–Rao bounds."""
    stage = st.STAGES[3]
    model = _model(models, stage)
    est, bounds = [], []
    for seed in range(10, 20):
        data = st.prepare(sf.simulate_flight(seed))
        r = st.run_stage(stage, data, dict(COEFFICIENTS), model=model)
        est.append([r.values[n] for n in stage.free])
        bounds.append([r.std[n] for n in stage.free])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(bounds, axis=0)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), dict(zip(stage.free, ratio, strict=True))


@pytest.mark.slow
def test_monte_carlo_of_the_propagated_bounds(models):
    """Stage 5 (C_l from p, with β integrated) holds the C_Y of stage 3 (a_y): over seeds
    the spread of its estimates matches its coloured-residual bounds with that uncertainty
    propagated (its plain Cramér–Rao bounds are 2–3.4 times too small: the noise of the
    substituted q, r, φ, θ colours the residuals)."""
    third, fifth = st.STAGES[2], st.STAGES[4]
    m3, m5 = _model(models, third), _model(models, fifth)
    est, own, prop = [], [], []
    for seed in range(30, 38):
        data = st.prepare(sf.simulate_flight(seed))
        values = dict(COEFFICIENTS)
        r3 = st.run_stage(third, data, values, model=m3)
        values.update({n: float(r3.values[n]) for n in third.free})
        r5 = st.run_stage(fifth, data, values, model=m5)
        cov = st.stage_covariance(third, r3, m3, data, values, st.StagedCovariance())
        std = st.stage_covariance(fifth, r5, m5, data, values, cov).std()
        est.append([r5.values[n] for n in fifth.free])
        own.append([r5.std[n] for n in fifth.free])
        prop.append([std[n] for n in fifth.free])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(prop, axis=0)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), dict(zip(fifth.free, ratio, strict=True))
    assert np.all(np.mean(prop, axis=0) >= np.mean(own, axis=0))


@pytest.mark.slow
def test_nelder_mead_stage_agrees_with_gauss_newton(flight, models):
    """The study's optimiser (Nelder–Mead on the weighted squared errors) finds the
    Gauss–Newton maximum-likelihood point of a one-output stage."""
    stage = st.STAGES[0]
    values = dict(COEFFICIENTS, **{n: START[n] for n in stage.free})
    gn = st.run_stage(stage, flight, values, model=_model(models, stage))
    nm = st.run_stage(stage, flight, values, model=_model(models, stage),
                      optimizer="nelder-mead", max_iter=2000)
    for n in stage.free:
        assert abs(nm.values[n] - gn.values[n]) < 0.1 * gn.std[n], n
