"""The gliding-vehicle study's fig. 8 chain as one case file, on the simulated glide.

``examples/glider/glider_fig8.toml`` reads the flight data that
``examples/glider/run_glider.py`` writes (body velocities, no air data) and runs
air data, flow conditions, Fourier differentiation and smoothing, in-flight
coefficients, nondimensional rates, 12 Hz resampling, clipping and stepwise
regression of all six coefficients. Every selected term must lie within 3
coloured-residual std of what least squares on the selected terms estimates in
expectation when the simulation's truth holds (the truth plus the shift of the
true terms the model leaves out, :func:`~aerosid.estimation.coefficients.expected_estimates`).
The simulation compiles the closed-loop model (~20 s): slow.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerosid.cases import load_case, run_case
from aerosid.cli import main
from aerosid.estimation.coefficients import expected_estimates
from aerosid.io.writers import write_csv
from aerosid.models.glider import flight_record, simulate_glider, true_terms

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "glider" / "glider_fig8.toml"


@pytest.fixture(scope="module")
def case_file(tmp_path_factory):
    """The example case, reading a seed-2 glide written as the example script writes it."""
    folder = tmp_path_factory.mktemp("glider")
    write_csv(folder / "flight.csv", flight_record(simulate_glider(seed=2)))
    text = CASE.read_text().replace('"../../out/glider/flight.csv"', '"flight.csv"')
    assert '"flight.csv"' in text
    path = folder / "glider_fig8.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def outcome(case_file):
    return run_case(load_case(case_file))


@pytest.mark.slow
def test_case_references_are_the_simulation_truth(outcome):
    refs = outcome.result.references
    assert {c: dict(v) for c, v in refs.items()} == true_terms()


@pytest.mark.slow
def test_every_selected_term_within_3_std_of_truth(outcome):
    run = outcome
    segments = list(run.data)
    assert len(segments) > 1                       # clipped into portions
    assert all(abs(d.dt - 1 / 12) < 1e-9 for d in segments)
    truth = true_terms()
    for coef, fit in run.result.fits.items():
        assert fit is not None, coef
        assert not run.result.searches[coef].used_default_model, coef
        expected = expected_estimates(segments, fit, truth[coef])
        z = np.abs(fit.estimates - expected) / fit.std_colored
        assert np.all(z < 3.0), (coef, dict(zip(fit.names, np.round(z, 2), strict=True)))
    # the well-conditioned models hit the truth itself: Cl and Cm select exactly the true terms
    for coef in ("Cl", "Cm"):
        assert set(run.result.fits[coef].names) == set(truth[coef]), coef


@pytest.mark.slow
def test_report_explains_where_an_estimate_is_off_the_truth(outcome, case_file, tmp_path):
    """CD's alpha^2 absorbs the omitted delta2 (collinear under the AFCS): the note says so."""
    notes = outcome.result.notes["CD"]
    assert any("'alpha^2'" in n and "'delta2'" in n and "explained" in n for n in notes)
    rc = main(["run", str(case_file), "--quiet", "--output", str(tmp_path)])
    assert rc == 0
    html = (tmp_path / "report.html").read_text().replace("&#x27;", "'")
    for text in ("Tables 3–8", "error %", "PRESS", "stands in for it", "'delta2' shift",
                 'id="fig-fits"', 'id="fig-smooth3"', "Wiener filter", 'id="fig-clip7"',
                 "condition number", "power gain phat"):
        assert text in html, text


@pytest.mark.slow
def test_the_command_line_run_imports_neither_jax_nor_scipy_signal(outcome, case_file, tmp_path):
    """The case neither simulates nor filters with scipy.signal: its run does without them."""
    code = ("import sys\nfrom aerosid.cli import main\n"
            "rc = main(['run', sys.argv[1], '--no-report', '--quiet', '--output', sys.argv[2]])\n"
            "print(rc, sorted(m for m in ('jax', 'scipy.signal', 'scipy.ndimage', 'scipy.stats',"
            " 'matplotlib') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code, str(case_file), str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.stdout.strip().split("\n")[-1] == "0 []", proc.stdout + proc.stderr
    fits = json.loads((tmp_path / "result.json").read_text())["fits"]
    for coef, fit in outcome.result.fits.items():
        assert fits[coef]["names"] == list(fit.names), coef
        np.testing.assert_array_equal(fits[coef]["estimates"], fit.estimates)


@pytest.mark.slow
def test_the_report_draws_its_figures_as_svg_without_matplotlib(outcome, case_file, tmp_path):
    """Fits, smoothing (figs. 6, 7) and spectra (figs. 3, 5) are inline SVG: no matplotlib."""
    code = ("import sys\nfrom aerosid.cli import main\n"
            "rc = main(['run', sys.argv[1], '--quiet', '--output', sys.argv[2]])\n"
            "print(rc, 'matplotlib' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code, str(case_file), str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.stdout.strip().split("\n")[-1] == "0 False", proc.stdout + proc.stderr
    html = (tmp_path / "report.html").read_text()
    assert "data:image/png" not in html and html.count("<svg ") == 3
    smooth = html[html.index('id="fig-smooth3"'):html.index('id="fig-clip7"')]
    assert smooth.count(">Wiener filter</text>") == 2 * 14      # axis label and legend
    assert "V: frequency cut-off at 6 Hz (manual)" in smooth
