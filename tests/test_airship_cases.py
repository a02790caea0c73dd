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
