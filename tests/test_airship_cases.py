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
    biases, the anemometer scale factor and the GPS delay exactly. With noise, the x
    accelerometer bias, the anemometer scale factor and the GPS delay on v_down lie within
    3 Cramér–Rao bounds; the errors the kinematics integrate (gyro and z accelerometer
    biases, attitude and w_A biases, the delay on v_north) do not: output error treats the
    noisy IMU inputs as exact, so its bounds for them are too small (README)."""
    truth, results = compatibility
    clean, noisy = results["clean"], results["noisy"]
    assert clean.converged and noisy.converged
    for n, v in truth.items():
        assert clean.values[n] == pytest.approx(v, rel=2e-4, abs=1e-7), n
    for n in ("ax_bias", "uA_scale", "delay_vd"):
        assert abs(noisy.values[n] - truth[n]) < 3.0 * noisy.std[n], n
