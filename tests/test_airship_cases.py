"""Chapter 6 of the airship study as case files: every identified derivative against the
model that generated the data (the linearisation of the nonlinear Lotte model at the trim
the simulated flights start in)."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from aerosid.analysis.airship import lotte_a_priori, study_derivatives
from aerosid.cases import load_case, run_case
from aerosid.cases.schema import MethodSpec
from conftest import airship_flight_module

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "airship"
CASES = ("lon_output_error", "lon_reduced_sin_theta", "lon_filter_error",
         "lateral_output_error")
FIR_CUTOFF, DT = 1.69, 0.05


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The example folder's case files and model.py next to freshly generated flights."""
    root = tmp_path_factory.mktemp("airship")
    airship_flight_module().write_flights(root / "data")
    for f in [*(f"{c}.toml" for c in CASES), "model.py"]:
        shutil.copy(EXAMPLE / f, root / f)
    return root


@pytest.fixture(scope="module")
def runs(folder):
    return {c: run_case(load_case(folder / f"{c}.toml"), colored_bounds=False) for c in CASES}


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_case_recovers_every_derivative_within_3_cramer_rao_bounds(runs, name):
    """Each case's free derivatives lie within 3 prefilter-corrected Cramér–Rao bounds of
    the linearised nonlinear model at the flights' trim (B/G 0.98; 1.0 for the reduced
    model, where the surge decouples)."""
    run = runs[name]
    r = run.result
    assert r.converged, r.message
    if name == "lon_filter_error":
        # the prefiltered data push the Kalman gain onto the KC <= 1 constraint of the
        # study: the search ends on that boundary, feasible, with under 0.1 std of step left
        assert r.extras["active_constraints"] > 0, r.message
        assert np.max(r.extras["KC_diagonal"]) <= 1.0 + 1e-6
        assert r.extras["step_in_std"][-1] < 0.1, r.message
    options = run.case.model.options
    truth = study_derivatives(lotte_a_priori(options["u0"], options["heaviness"]), 0,
                              "lateral" if name.startswith("lat") else "longitudinal")
    free = [n for n in r.free_names if n in truth]
    assert len(free) == {"lon_reduced_sin_theta": 6, "lateral_output_error": 17}.get(name, 13)
    z = {n: (r.values[n] - truth[n]) / r.std[n] for n in free}
    assert max(abs(v) for v in z.values()) < 3.0, z
    # the bounds are the estimator's times 1/(2 f_c dt) (eq. 4.38), the values untouched
    assert r.extras["bound_factor"] == pytest.approx(1.0 / (2.0 * FIR_CUTOFF * DT))


@pytest.mark.slow
def test_cross_validation_re_estimates_only_biases_and_initial_state(runs):
    """The doublet is predicted with the identified derivatives frozen (sect. 6.4.1)."""
    run = runs["lon_output_error"]
    (val,) = run.validation.values()
    derivs = [n for n in run.result.free_names if not n.startswith("bias")]
    for n in derivs:
        assert val.values[n] == run.result.values[n]
    assert set(val.free_names) <= {*(f"bias_{o}" for o in run.model.outputs),
                                   *(f"x0_{s}" for s in run.model.states)}
    # the frozen model still predicts the pitch attitude of the doublet to within 10 %
    fit = run.fit_table()["lon_doublet.csv"]
    assert fit["theta"]["fit_percent"] > 90.0
    assert np.isfinite(fit["q"]["tic"])


def _without_prefilter(case):
    """The case on the raw flights: no FIR step, conventional Cramér–Rao bounds."""
    options = {k: v for k, v in case.method.options.items()
               if k not in ("prefilter_bounds", "multistart")}
    return dataclasses.replace(case, pipeline=tuple(s for s in case.pipeline
                                                    if s.name != "filter"),
                               method=MethodSpec(case.method.name, options), validation=())


PLAIN = ("lon_output_error", "lateral_output_error")


@pytest.fixture(scope="module")
def plain_runs(folder):
    """The cases of PLAIN without the prefilter on the noisy flights and on their noise-free
    twins (same inputs and sensor offsets)."""
    quiet = folder / "noise_free"
    airship_flight_module().write_flights(quiet / "data", ["lon_3211_a", "lon_3211_b", "lat_3211"],
                                   noise_free=True)
    for c in PLAIN:
        shutil.copy(EXAMPLE / f"{c}.toml", quiet / f"{c}.toml")
    shutil.copy(EXAMPLE / "model.py", quiet / "model.py")
    return {c: tuple(run_case(_without_prefilter(load_case(f / f"{c}.toml")),
                              colored_bounds=False).result for f in (folder, quiet))
            for c in PLAIN}


@pytest.mark.slow
@pytest.mark.parametrize("name", PLAIN)
def test_without_prefilter_derivatives_within_3_conventional_bounds_of_the_maneuver_linearisation(
        plain_runs, name):
    """On the unfiltered flights with the conventional bounds, every free derivative lies
    within 3 bounds of the linear model fitted to the same flight without sensor noise (the
    linearisation a maneuver of this amplitude sees). The tangent linearisation at the trim
    is further off: the cross-flow drag of hull and fins, v|v| and w|w|, has no slope at
    v = 0 but a maneuver feels it (noise-free lateral fit: N_dr 7.6 % off the tangent at 3°,
    3.8 % at 1.5°; README)."""
    noisy, quiet = plain_runs[name]
    assert noisy.converged and quiet.converged, (noisy.message, quiet.message)
    assert "bound_factor" not in noisy.extras
    free = [n for n in noisy.free_names if not n.startswith(("bias_", "x0_"))]
    assert len(free) == {"lateral_output_error": 17}.get(name, 13)
    z = {n: (noisy.values[n] - quiet.values[n]) / noisy.std[n] for n in free}
    assert max(abs(v) for v in z.values()) < 3.0, z


@pytest.mark.slow
def test_filter_error_without_prefilter_within_3_bounds_with_process_noise_on_u(folder):
    """Filter error on the unfiltered turbulent flight: with process noise on w and q only
    (eq. 6.7) the X row lies 3.9 conventional bounds off, because the gusts also drive the
    surge through the drag terms quadratic in w_a (fin induced drag, hull cross-flow), which
    the linear model has not; with process noise on u as well every free derivative lies
    within 3 bounds of the tangent linearisation and F_u is positive, F_q insignificant
    (README)."""
    case = _without_prefilter(load_case(folder / "lon_filter_error.toml"))
    noise = {"u": 0.005, **case.method.options["process_noise"]}
    case = dataclasses.replace(case, method=MethodSpec(case.method.name, {
        **case.method.options, "process_noise": noise}))
    from aerosid.errors import ProcessNoiseWarning

    with pytest.warns(ProcessNoiseWarning, match="F_q"):   # the gusts act through w
        r = run_case(case, colored_bounds=False).result
    assert r.converged, r.message
    truth = study_derivatives(lotte_a_priori(9.5, 0.98))
    free = [n for n in r.free_names if n in truth]
    assert len(free) == 13
    z = {n: (r.values[n] - truth[n]) / r.std[n] for n in free}
    assert max(abs(v) for v in z.values()) < 3.0, z
    assert r.values["F_u"] > 2.0 * r.std["F_u"]


@pytest.mark.slow
def test_full_model_multistart_reaches_the_same_optimum(runs):
    """lon_output_error.toml's [method] multistart (6.5.3): the estimate and four runs from
    the a priori derivatives scattered by 30 % end at one optimum."""
    ms = runs["lon_output_error"].result.extras["multistart"]
    assert ms["n_runs"] == 5 and ms["n_converged"] == 5 and ms["n_reached"] == 5
    assert ms["same_optimum"] and ms["max_deviation_std"] < 0.1 and ms["cost_spread"] < 1e-6


def _short_period_case(folder, method_extra, validation=True):
    """A small short-period case on seeded data (for the case-layer options)."""
    import aerosid
    from aerosid.models.library import short_period

    model = short_period()
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 20.0, 0.05)
    for name, shift in (("ident", 1.0), ("check", 4.0)):
        de = aerosid.doublet(1.0, amplitude=0.02, t_start=shift)(t)
        _, y = aerosid.simulate(model, t, de[:, None], x0=[0.01, 0.0])
        channels = {o: y[:, k] + 1e-4 * rng.standard_normal(t.size)
                    for k, o in enumerate(model.outputs)}
        aerosid.write_csv(folder / f"{name}.csv",
                          aerosid.FlightData.from_arrays(t, {**channels, "de": de}))
    text = f'''
[data]
files = ["ident.csv"]
{'[validation]' if validation else ''}
{'files = ["check.csv"]' if validation else ''}
[model]
source = "aerosid.models.library:short_period"
[initial_state]
values = [0.01, 0.0]
free = false
[method]
name = "output_error"
{method_extra}
'''
    (folder / "case.toml").write_text(text)
    return load_case(folder / "case.toml")


def test_prefilter_bounds_option_scales_the_bounds_and_validation_starts_at_the_given_x0(
        tmp_path):
    """[method] prefilter_bounds multiplies every std by 1/(2 f_c dt), values unchanged; the
    validation prediction starts from the case's explicit initial state."""
    from aerosid.errors import CaseFileError

    plain = run_case(_short_period_case(tmp_path, ""), colored_bounds=False)
    wide = run_case(_short_period_case(tmp_path, "prefilter_bounds = { cutoff_hz = 2.0 }"),
                    colored_bounds=False)
    assert wide.result.extras["bound_factor"] == pytest.approx(5.0)
    for n in plain.result.free_names:
        assert wide.result.values[n] == pytest.approx(plain.result.values[n], rel=1e-12)
        assert wide.result.std[n] == pytest.approx(5.0 * plain.result.std[n], rel=1e-9)
    (val,) = wide.validation.values()
    assert val.values["Z_alpha"] == wide.result.values["Z_alpha"]
    assert wide.fit_table()["check.csv"]["alpha"]["fit_percent"] > 99.0
    for bad, match in (("prefilter_bounds = { cutof_hz = 2.0 }", "cutof_hz"),
                       ("prefilter_bounds = { cutoff_hz = -1.0 }", "cutoff_hz"),
                       ("prefilter_bounds = 2.0", "prefilter_bounds")):
        with pytest.raises(CaseFileError, match=match):
            run_case(_short_period_case(tmp_path, bad, validation=False),
                     colored_bounds=False)


def test_multistart_option_reports_the_same_optimum_in_result_summary_and_report(tmp_path):
    """[method] multistart runs n more estimates from scattered starts after the estimate
    (6.5.3): on the short-period case all reach the estimate's optimum, the estimate itself
    is unchanged, and the outcome stands in result.json, the summary and the HTML report."""
    import json

    from aerosid.report.html import render_report

    plain = run_case(_short_period_case(tmp_path, ""), colored_bounds=False)
    run = run_case(_short_period_case(tmp_path, "multistart = { n = 3, spread = 0.3, seed = 1 }"),
                   colored_bounds=False)
    for n in plain.result.free_names:
        assert run.result.values[n] == plain.result.values[n]
    ms = run.result.extras["multistart"]
    assert ms["n_runs"] == 4 and ms["n_reached"] == 4 and ms["same_optimum"] is True
    assert ms["costs"][0] == plain.result.cost and ms["best"] in range(4)
    assert ms["max_deviation_std"] < 0.1 and ms["cost_spread"] < 1e-6
    assert set(ms["deviation_std"]) == set(plain.result.free_names)
    starts = {s["M_alpha"] for s in ms["starts"]}
    assert len(starts) == 4                         # the starts really differ
    assert json.loads(json.dumps(run.to_dict()))["extras"]["multistart"]["n_reached"] == 4
    assert "4 at the best optimum: same optimum" in run.summary()
    page = render_report(run.result)
    assert "<h2>Multi-start</h2>" in page and "4 of 4 runs at the best optimum" in page
