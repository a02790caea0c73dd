"""The gliding-vehicle study's case on simulated data: fig. 8 chain, six coefficients, truth.

A seeded glide under the attitude-hold AFCS (models.glider) is run through the
study's chain (Fourier differentiation and smoothing, in-flight coefficients,
12 Hz resampling, clipping) and stepwise regression over the full Table 1 pool
with the Table 2 default models and the study's settings. Every selected term's
estimate must lie within 3 coloured-residual std of what least squares on the
selected model estimates in expectation: the true value plus the omitted-variable
shift of true terms left out for collinearity (which the result's notes name as
"stands in for").

The simulation compiles a 10-state closed-loop model (about 20 s on a loaded
2-core machine), so these tests are marked slow.
"""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.errors import OptionError
from aerosid.estimation.coefficients import (
    expected_estimates,
    prepare_equation_error_data,
    regress_coefficients,
)
from aerosid.estimation.collinearity import collinearity_diagnostics
from aerosid.estimation.inflight import Inertia
from aerosid.estimation.regressors import RegressorPool
from aerosid.models.glider import GLIDER_TRUTH, glider, simulate_glider, true_terms

COEFFICIENTS = ("CD", "CY", "CL", "Cl", "Cm", "Cn")
#: the Table 1 pool with nondimensional rates
POOL = {"families": ["alpha", "beta", "alpha_beta", "rates", "delta", "mach"],
        "variables": {"p": "phat", "q": "qhat", "r": "rhat"}}
#: the study's stepwise settings (F limit 19.25 as the study's run; PSE rule off)
STUDY = {"pool": POOL, "default_model": True, "partial_correlation_limit": 0.1,
         "min_correlation": 0.2, "r2_improvement": 1e-5, "f_in": 19.25, "f_out": 19.25,
         "pse": False}


@pytest.fixture(scope="module")
def model():
    return glider()


@pytest.fixture(scope="module")
def prepared(model):
    g = model.metadata["geometry"]
    data = simulate_glider(seed=2, model=model)
    return prepare_equation_error_data(
        data, mass=g.mass, inertia=Inertia(g.Ixx, g.Iyy, g.Izz, g.Ixz), sarea=g.S, span=g.b,
        chord=g.cbar, cutoff_hz=6.0, endpoint_cutoff_hz=None, rate_hz=12.0,
        clip_channels=("phat", "qhat", "rhat", "alpha", "beta"),
        clip_options={"threshold": 1.0, "window": 3.0})


@pytest.fixture(scope="module")
def result(prepared):
    truth = prepared.data.metadata["truth"]
    specs = {c: {"reference": truth[c]} for c in COEFFICIENTS}
    return regress_coefficients(list(prepared.segments), specs, defaults=STUDY)


@pytest.mark.slow
def test_trim_is_steady_and_the_afcs_holds_attitude(model):
    x0 = model.metadata["x0"]
    xdot, y = model.evaluate(0.0, x0, [model.metadata["theta_trim"], 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(xdot[:9], 0.0, atol=1e-9)
    assert xdot[9] < 0                                      # gliding down
    assert y[model.outputs.index("de")] == pytest.approx(model.metadata["de_trim"])
    truth = true_terms()
    assert truth["Cm"]["de"] == GLIDER_TRUTH["Cm_de"] and truth["CY"]["const"] == 0.0


@pytest.mark.slow
def test_clipping_boosts_the_power_and_collinearity_is_diagnosed(prepared):
    """Study figs. 3 and 5: the clipped data carry more power per sample."""
    gain = prepared.clip.power_gain
    assert min(gain[c] for c in ("phat", "qhat", "rhat")) > 1.5
    whole = prepared.data
    cols = ["alpha", "de", "qhat"]
    d_all = collinearity_diagnostics(whole.matrix(cols), cols)
    clipped = np.vstack([s.matrix(cols) for s in prepared.segments])
    d_clip = collinearity_diagnostics(clipped, cols)
    # under the AFCS alpha and de move together; clipping does not make them independent
    assert abs(d_all.correlation[0, 1]) > 0.5
    assert d_clip.condition_number < 10


@pytest.mark.slow
def test_every_selected_term_within_3_std_of_its_expectation(prepared, result):
    truth = prepared.data.metadata["truth"]
    segments = list(prepared.segments)
    for coef in COEFFICIENTS:
        fit = result[coef]
        assert fit is not None, coef
        expected = expected_estimates(segments, fit, truth[coef])
        z = np.abs(fit.estimates - expected) / fit.std_colored
        assert np.all(z < 3.0), (coef, dict(zip(fit.names, np.round(z, 2), strict=True)))


@pytest.mark.slow
def test_true_terms_found_or_their_stand_ins_named(prepared, result):
    """A true term is selected, or a selected collinear term stands in for it (named in
    the notes, as the study's Cn model alpha*dr, alpha^2*da), or its effect is below
    the fit error."""
    truth = prepared.data.metadata["truth"]
    segments = list(prepared.segments)
    stood_in = 0
    for coef in COEFFICIENTS:
        fit = result[coef]
        assert not result.searches[coef].used_default_model
        for term, value in truth[coef].items():
            if term == "const" or term in fit.names:
                continue
            x = RegressorPool.from_names([term]).matrix(segments)[:, 0]
            named = any(f"reference term {term!r} is not in the model" in n
                        for n in result.notes.get(coef, ()))
            stood_in += named
            assert named or np.std(value * x) < 2 * fit.fit_error, (coef, term)
        for s in result.searches[coef].steps:
            if s.action == "exclude":
                assert any(f"exclusion rule: {s.term!r}" in n for n in result.notes[coef])
    assert stood_in >= 1          # the AFCS makes alpha nearly constant: alpha*x ~ x
    table = result.summary()
    assert "static term" in table and "error %" in table
    rows = [r for r in result.rows() if r.coefficient == "Cm" and r.term == "de"]
    assert rows[0].error_percent == pytest.approx(
        100 * abs(rows[0].estimate - GLIDER_TRUTH["Cm_de"]) / abs(GLIDER_TRUTH["Cm_de"]))


def test_regress_coefficients_front_door():
    rng = np.random.default_rng(4)
    n = 400
    t = 0.05 * np.arange(n)
    a = 0.05 * rng.normal(size=n)
    de = 0.02 * rng.normal(size=n)
    d = FlightData.from_arrays(t, {"alpha": a, "de": de,
                                   "CL": 0.2 + 5 * a + 0.4 * de + 1e-3 * rng.normal(size=n),
                                   "Cm": 0.02 - 0.8 * a - 1.5 * de + 1e-3 * rng.normal(size=n)})
    res = regress_coefficients(
        d, {"CL": {"terms": ["alpha", "de"]},
            "Cm": {"pool": {"families": ["alpha", "mach"], "extra": ["de"]}}},
        defaults={"f_in": 10.0, "method": "ols"})
    assert res["CL"].names == ("alpha", "de", "const")
    assert set(res["Cm"].names) == {"alpha", "de", "const"}
    assert "mach" in res.searches["Cm"].skipped
    assert any("skipped" in n for n in res.notes["Cm"])
    assert res.to_dict()["table"][0]["term"] == "alpha"
    with pytest.raises(OptionError, match="either 'terms'"):
        regress_coefficients(d, {"CL": {}})
    with pytest.raises(OptionError, match="do not apply to least squares"):
        regress_coefficients(d, {"CL": {"terms": ["alpha"], "f_in": 4.0}})
    with pytest.raises(OptionError, match="unknown default"):
        regress_coefficients(d, {"CL": {"terms": ["alpha"]}}, defaults={"f_inn": 4.0})


def _prepare(model, seed: int, noise: bool = True):
    g = model.metadata["geometry"]
    data = simulate_glider(seed=seed, model=model, noise=noise)
    return list(prepare_equation_error_data(
        data, mass=g.mass, inertia=Inertia(g.Ixx, g.Iyy, g.Izz, g.Ixz), sarea=g.S, span=g.b,
        chord=g.cbar, cutoff_hz=6.0, endpoint_cutoff_hz=None, rate_hz=12.0,
        clip_channels=("phat", "qhat", "rhat", "alpha", "beta"),
        clip_options={"threshold": 1.0, "window": 3.0}).segments)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_other_seeds_within_3_std_or_explained(model, seed):
    """Seeds 0 and 1 as seed 2: every selected term within 3 coloured std of its
    expectation, except seed 1's CY dr (-3.8 std) with exactly the true model selected:
    no omitted-variable or exclusion effect, and the result's notes say so where it
    happens. A noise-free twin of the same seed (same disturbances) shows it is sensor
    noise: force coefficients need no differentiated rates, the twin's estimate is exact."""
    from aerosid.estimation.regression import least_squares_data

    truth = true_terms()
    noisy, clean = _prepare(model, seed), _prepare(model, seed, noise=False)
    res = regress_coefficients(noisy, {c: {"reference": truth[c]} for c in COEFFICIENTS},
                               defaults=STUDY)
    beyond = []
    for coef in COEFFICIENTS:
        fit = res[coef]
        z = (fit.estimates - expected_estimates(noisy, fit, truth[coef])) / fit.std_colored
        for name, zj in zip(fit.names, z, strict=True):
            if abs(zj) > 3.0:
                beyond.append((coef, name))
                assert set(fit.names) == set(truth[coef]), coef       # the true model
                assert any(n.startswith(f"{name!r} = ") and "not a collinearity or "
                           "exclusion effect" in n for n in res.notes[coef]), (coef, name)
    assert beyond == {0: [], 1: [("CY", "dr")]}[seed]
    for coef, name in beyond:
        fit = res[coef]
        twin = least_squares_data(clean, coef, [n for n in fit.names if n != "const"])
        j = fit.names.index(name)
        assert abs(twin.estimates[j] - truth[coef][name]) < 0.05 * fit.std_colored[j]


@pytest.mark.slow
def test_simulating_on_the_sample_grid_biases_the_moment_coefficients(model):
    """Inputs held linear between 50 Hz samples low-pass the surfaces that drive the
    moments (sinc^2(f dt)); the moment coefficients from Fourier-differentiated rates
    then miss the truth by ~0.25 % on noise-free data. Integrating 4 times finer, as
    simulate_glider does by default, removes it (< 0.05 %)."""
    from aerosid.estimation.regression import least_squares_data

    truth = true_terms()["Cl"]
    errors = {}
    for oversample in (1, 4):
        g = model.metadata["geometry"]
        data = simulate_glider(seed=100, model=model, noise=False, oversample=oversample)
        prep = prepare_equation_error_data(
            data, mass=g.mass, inertia=Inertia(g.Ixx, g.Iyy, g.Izz, g.Ixz), sarea=g.S,
            span=g.b, chord=g.cbar, cutoff_hz=6.0, endpoint_cutoff_hz=None)
        fit = least_squares_data(prep.data.slice(5.0, 145.0), "Cl",
                                 [t for t in truth if t != "const"])
        errors[oversample] = abs(fit["phat"] / truth["phat"] - 1)
    assert errors[1] > 1.5e-3 and errors[4] < 5e-4, errors


def test_every_signal_and_parameter_of_the_glider_has_a_unit():
    """`aerosid models glider` shows units (was '?'): coefficients per rad of the angle
    they multiply, nondimensional for rates, Mach and the static terms."""
    model = glider()
    names = [*model.states, *model.inputs, *model.outputs, *model.parameter_names]
    assert [n for n in names if model.unit(n) is None] == []
    assert (model.unit("CL_alpha"), model.unit("CD_alpha2"), model.unit("Cm_q"),
            model.unit("Cn_dr"), model.unit("qbar")) == ("1/rad", "1/rad^2", "", "1/rad", "Pa")
