"""``[method] name = "coefficients"``: several coefficients in one case run (SIDPAC ex. 5.1)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aerosid.cli import main
from conftest import shared_file

ROOT = Path(__file__).resolve().parents[1]

# ../shared/data/README.md, SIDPAC example 5.1, constant last
REFERENCE = {
    "Cn": [0.0854368, -0.0515108, -0.197585, 0.00233649, -0.130535, 4.59883e-4],
    "CY": [-0.845134, 0.963112, 0.34262, -5.14596e-3],
    "Cl": [-0.105131, -0.528347, 0.192587, -0.211685, 0.0299433, -2.07957e-4],
}
STD = {"Cn": [3.576e-4, 1.435e-3, 1.302e-3, 4.998e-4, 5.974e-4, 7.421e-6],
       "CY": [2.692e-3, 1.673e-2, 7.941e-3, 1.002e-4],
       "Cl": [1.324e-3, 5.313e-3, 4.820e-3, 1.851e-3, 2.212e-3, 2.748e-5]}


def test_three_coefficients_in_one_case(tmp_path, capsys):
    shared_file("sidpac/totter_f1_017_data.mat")
    case = ROOT / "examples" / "twin_otter_lateral_coefficients.toml"
    rc = main(["run", str(case), "--json", "--output", str(tmp_path)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    out = json.loads(captured.out)
    assert out["kind"] == "CoefficientsResult" and set(out["fits"]) == {"CY", "Cl", "Cn"}
    for coef, est in REFERENCE.items():
        fit = out["fits"][coef]
        np.testing.assert_allclose(fit["estimates"], est, rtol=5e-4)
        np.testing.assert_allclose(fit["std"], STD[coef], rtol=5e-4)
    rows = [r for r in out["table"] if r["coefficient"] == "Cn" and r["term"] == "beta"]
    assert rows[0]["error_percent"] == pytest.approx(0.0, abs=1e-3)
    html = (tmp_path / "report.html").read_text()     # the Tables 3-8 layout and fit figures
    assert "Tables 3–8" in html and "PRESS" in html and 'id="fig-fits"' in html
    assert main(["report", str(tmp_path / "result.json"), "-o", str(tmp_path / "r.html")]) == 0
    rebuilt = (tmp_path / "r.html").read_text()   # from result.json: no series, no fit figure
    assert "Tables 3–8" in rebuilt and "0.085437" in rebuilt and "fig-fits" not in rebuilt
    assert json.loads((tmp_path / "result.json").read_text())["kind"] == "CoefficientsResult"


def test_bad_coefficient_table_names_the_key(tmp_path, capsys):
    shared_file("sidpac/totter_f1_017_data.mat")
    text = (ROOT / "examples" / "twin_otter_lateral_coefficients.toml").read_text()
    data = str(ROOT.parent / "shared" / "data" / "sidpac" / "totter_f1_017_data.mat")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('"../../shared/data/sidpac/totter_f1_017_data.mat"',
                                json.dumps(data)).replace("colored = true", "f_inn = 4"))
    assert main(["run", str(bad), "--output", str(tmp_path / "o")]) == 2
    assert "f_inn" in capsys.readouterr().err


def test_least_squares_case_takes_the_tls_definitions(tmp_path, capsys):
    """variant = "tls" with tls_std = "fvsysid" and r2 = "explained" (FVSysID's LS_Stat)."""
    shared_file("sidpac/totter_f1_017_data.mat")
    text = (ROOT / "examples" / "twin_otter_cn_least_squares.toml").read_text()
    data = str(ROOT.parent / "shared" / "data" / "sidpac" / "totter_f1_017_data.mat")
    case = tmp_path / "tls.toml"
    case.write_text(text.replace('"../../shared/data/sidpac/totter_f1_017_data.mat"',
                                 json.dumps(data)).replace(
        'variant = "ols"', 'variant = "tls"\ntls_std = "fvsysid"\nr2 = "explained"'))
    rc = main(["run", str(case), "--json", "--output", str(tmp_path / "o"), "--no-report"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    fit = out["equation_error"]
    assert fit["method"] == "tls" and fit["options"]["tls_std"] == "fvsysid"
    assert fit["options"]["r2"] == "explained"
