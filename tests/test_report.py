"""HTML report, result round trip and the report CLI (aerosid run / aerosid report)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from aerosid import __version__
from aerosid.cli import main
from aerosid.estimation import EstimationResult, output_error
from aerosid.report.html import render_report, report_warnings
from aerosid.testing import short_period_problem
from conftest import ROOT, shared_file

FIGURE_IDS = ("fig-time", "fig-res", "fig-corr", "fig-est", "fig-conv", "fig-eig", "fig-spec")


def test_hfb320_result_round_trips_losslessly(hfb320_cli_run):
    text = (hfb320_cli_run / "result.json").read_text()
    r = EstimationResult.from_json(text)
    again = EstimationResult.from_json(r.to_json())
    assert again.to_dict() == r.to_dict()
    record, d = json.loads(text), r.to_dict()
    # every stored field comes back bit for bit; 'fit' is derived (recomputed from the
    # arrays, whose memory layout may change the summation order in the last bit)
    assert {k: record[k] for k in d if k != "fit"} == {k: v for k, v in d.items() if k != "fit"}
    for o, m in d["fit"].items():
        assert m == pytest.approx(record["fit"][o], rel=1e-12)
    np.testing.assert_array_equal(again.covariance, r.covariance)
    for a, b in zip(again.maneuvers, r.maneuvers, strict=True):
        np.testing.assert_array_equal(a.simulated, b.simulated)
    assert again.values["Cm_q"] == pytest.approx(-27.057, abs=2e-3)


def test_hfb320_report_is_complete_and_self_contained(hfb320_cli_run):
    page = (hfb320_cli_run / "report.html").read_text()
    for section in ("Case summary", "Data provenance", "Settings", "Warnings", "Parameters",
                    "Correlations", "Fit metrics", "Figures"):
        assert f"<h2>{section}</h2>" in page
    for fid in FIGURE_IDS:
        assert f'id="{fid}"' in page
    # every figure an inline SVG element (vector, drawn by the browser), no images
    assert page.count("<svg ") == len(FIGURE_IDS) and "data:image" not in page
    assert "<script" not in page and not re.search(r"(src|href)=\"https?:", page)
    assert f"aerosid {__version__}" in page
    assert "hfb320_1_10.asc" in page
    assert "high correlation |ρ(Cm0, Cm_V)| = 0.985" in page
    assert "linearised at the initial state" in page  # the HFB-320 model is nonlinear


def test_report_cli_rebuilds_and_reports_bad_input(hfb320_cli_run, tmp_path, capsys):
    out = tmp_path / "again.html"
    assert main(["report", str(hfb320_cli_run / "result.json"), "-o", str(out)]) == 0
    assert out.read_text().count("<svg ") == len(FIGURE_IDS)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["report", str(bad)]) == 2
    assert "bad.json: not a JSON result file" in capsys.readouterr().err
    # a malformed validation record is reported as such, naming the file, no traceback
    record = json.loads((hfb320_cli_run / "result.json").read_text())
    record["validation"] = {"flight2.asc": {**record, "covariance": [[1.0, 2.0]]}}
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(record))
    assert main(["report", str(broken), "-o", str(tmp_path / "broken.html")]) == 2
    assert "broken.json: result record is incomplete or malformed" in capsys.readouterr().err
    assert not (tmp_path / "broken.html").exists()
    assert main(["report", str(tmp_path / "missing.json")]) == 2


def test_run_no_report(tmp_path):
    shared_file("fvsysid/fAttasElv1.mat")
    assert main(["run", str(ROOT / "examples/attas_short_period.toml"), "--quiet", "--no-report",
                 "--output", str(tmp_path)]) == 0
    assert (tmp_path / "result.json").is_file()
    assert not (tmp_path / "report.html").exists()


def test_attas_case_with_validation_data(tmp_path):
    shared_file("fvsysid/fAttasElv2.mat")
    assert main(["run", str(ROOT / "examples/attas_cross_validation.toml"), "--quiet",
                 "--output", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "result.json").read_text())
    pred = EstimationResult.from_dict(record["validation"]["fAttasElv2.mat"])
    assert pred.method == "prediction"
    assert pred.fit["alpha"]["fit_percent"] > 92
    page = (tmp_path / "report.html").read_text()
    assert "fit % validation: fAttasElv2.mat" in page
    assert 'id="fig-val0"' in page and 'id="fig-eig"' in page  # LinearModel: eigenvalues of A
    # coloured-residual bounds: stored with the run, shown as a column, rebuilt by `report`
    colored = record["colored_bounds"]
    free = EstimationResult.from_dict(record).free_names
    assert colored["names"] == list(free) and len(free) == 8
    factor = np.array(colored["std_corrected"]) / np.array(colored["std"])
    assert np.all(factor > 1.0)  # coloured residuals: the conventional bounds are optimistic
    assert "std (coloured)" in page
    assert main(["report", str(tmp_path / "result.json"), "-o", str(tmp_path / "again.html")]) == 0
    assert "std (coloured)" in (tmp_path / "again.html").read_text()


def test_report_warnings_and_missing_model():
    prob = short_period_problem(1)
    r = output_error(prob.model, prob.data[0], parameters=prob.start, max_iter=1,
                     progress=False)
    w = report_warnings(r)
    assert any(s.startswith("estimation did not converge") for s in w)
    assert any("std =" in s and "> 50 %" in s for s in w)  # Z0, M0 are ~0: huge std %
    page = render_report(r, reference=prob.truth)
    assert "model not available: eigenvalues not shown" in page
    assert "<th class=\"\">reference</th>" in page
