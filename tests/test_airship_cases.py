"""Chapter 6 of the airship study as case files: every identified derivative against the
model that generated the data (the linearisation of the nonlinear Lotte model at the trim
the simulated flights start in)."""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from aerosid.analysis.airship import lotte_a_priori, study_derivatives
from aerosid.cases import load_case, run_case

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "airship"
CASES = ("lon_output_error", "lon_reduced_sin_theta", "lon_filter_error",
         "lateral_output_error")
FIR_CUTOFF, DT = 1.69, 0.05


def _flight_module():
    spec = importlib.util.spec_from_file_location("airship_flight", EXAMPLE / "flight.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod          # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The example folder's case files and model.py next to freshly generated flights."""
    root = tmp_path_factory.mktemp("airship")
    _flight_module().write_flights(root / "data")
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


@pytest.fixture(scope="module")
def compatibility(folder):
    """The compatibility case on the noisy sensor flight and on its noise-free twin."""
    fl = _flight_module()
    clean = folder / "clean"
    (clean / "data").mkdir(parents=True)
    for f in ("compatibility.toml", "model.py"):
        shutil.copy(EXAMPLE / f, clean / f)
    flight = fl.simulate_flight(**{**fl.FLIGHTS["sensors_3211"], "noise": False})
    import aerosid

    aerosid.write_csv(clean / "data" / "sensors_3211.csv", flight.data)
    truth = {"ax_bias": fl.OFFSETS["ax"], "az_bias": fl.OFFSETS["az"],
             "q_bias": fl.OFFSETS["q"], "theta_bias": fl.OFFSETS["theta"],
             "wA_bias": fl.OFFSETS["w_A"], "uA_scale": fl.SCALE["u_A"],
             "delay_vn": fl.GPS_DELAY, "delay_vd": fl.GPS_DELAY}
    shutil.copy(EXAMPLE / "compatibility.toml", folder / "compatibility.toml")
    return truth, {k: run_case(load_case(f / "compatibility.toml"), colored_bounds=False).result
                   for k, f in (("noisy", folder), ("clean", clean))}


@pytest.mark.slow
def test_compatibility_recovers_sensor_errors_and_gps_delay(compatibility):
    """Flight-path reconstruction of the IMU against the nose-boom anemometer and the GPS
    velocity (lever arms of eqs. 2.30-2.34): without sensor noise it recovers the simulated
    biases, the anemometer scale factor and the GPS delay exactly. With noise, the
    anemometer scale factor and the GPS delay on v_down lie within 3 Cramér–Rao bounds; the
    errors the kinematics integrate (accelerometer and gyro biases, attitude and w_A biases)
    do not, with signs that change with the seed: output error treats the noisy IMU inputs
    as exact, so its bounds for them are too small (README)."""
    truth, results = compatibility
    clean, noisy = results["clean"], results["noisy"]
    assert clean.converged and noisy.converged
    for n, v in truth.items():
        assert clean.values[n] == pytest.approx(v, rel=2e-4, abs=1e-7), n
    for n in ("uA_scale", "delay_vd"):
        assert abs(noisy.values[n] - truth[n]) < 3.0 * noisy.std[n], n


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
