"""``aerosid run`` with method "least_squares" / "stepwise": example cases vs SIDPAC."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aerosid.cases import load_case, run_case
from aerosid.cli import main
from aerosid.errors import CaseFileError
from aerosid.estimation.equation_error import EquationErrorResult
from aerosid.estimation.results import EstimationResult
from conftest import shared_file

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"

# ../shared/data/README.md, SIDPAC example 5.1 (Twin Otter Cn), constant last
CN_NAMES = ["beta", "phat", "rhat", "da", "dr", "const"]
CN_EST = [0.0854368, -0.0515108, -0.197585, 0.00233649, -0.130535, 4.59883e-4]
CN_STD = [3.576e-4, 1.435e-3, 1.302e-3, 4.998e-4, 5.974e-4, 7.421e-6]
CN_STD_COLORED = [1.161e-3, 4.008e-3, 3.665e-3, 1.267e-3, 1.881e-3, 2.712e-5]
# ../shared/data/README.md, swr_demo: OLS on the selected x1, x2, x4 + constant
SWR_EST = [-1.001238, 2.001737, 3.003929, -0.516601]
SWR_STD = [0.005402, 0.005623, 0.026973, 0.015463]


def _sig(actual, expected, digits=4):
    np.testing.assert_allclose(actual, expected, rtol=0.5 * 10.0 ** (1 - digits), atol=0)


def _run_json(case: Path, tmp_path, capsys) -> dict:
    rc = main(["run", str(case), "--json", "--output", str(tmp_path), "--no-report"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    return json.loads(captured.out)


def test_twin_otter_cn_least_squares_case(tmp_path, capsys):
    shared_file("sidpac/totter_f1_017_data.mat")
    out = _run_json(ROOT / "examples" / "twin_otter_cn_least_squares.toml", tmp_path, capsys)
    assert out["method"] == "least_squares" and out["converged"] and out["iterations"] == 1
    p = out["parameters"]
    assert list(p) == CN_NAMES
    assert all(v["free"] for v in p.values())
    _sig([p[n]["value"] for n in CN_NAMES], CN_EST)
    _sig([p[n]["std"] for n in CN_NAMES], CN_STD)
    _sig([p[n]["std_colored"] for n in CN_NAMES], CN_STD_COLORED)
    assert round(100 * out["r2"], 3) == 99.622
    assert out["cost_name"] == "fit_error" and out["cost"] == out["fit_error"]
    assert out["R"] == [[pytest.approx(out["fit_error"] ** 2, rel=1e-12)]]
    assert set(out["fit"]["Cn"]) == {"tic", "fit_percent"}
    assert out["fit"]["Cn"]["fit_percent"] == pytest.approx(
        100 * (1 - np.sqrt(1 - out["r2"])), rel=1e-9)      # 1 - |e|/|z - mean z|
    assert out["steps"] == [] and "maneuvers" not in out   # bulky series only in result.json
    saved = json.loads((tmp_path / "result.json").read_text())
    assert len(saved["maneuvers"][0]["time"]) == 1001
    back = EstimationResult.from_dict(saved)               # report / cross-tools can read it
    assert back.values == {n: p[n]["value"] for n in CN_NAMES}


def test_swr_demo_stepwise_case(tmp_path, capsys):
    shared_file("sidpac/swr_demo_data.mat")
    out = _run_json(ROOT / "examples" / "swr_demo_stepwise.toml", tmp_path, capsys)
    assert out["method"] == "stepwise" and out["converged"]
    assert out["selected"] == ["x1", "x2", "x4"] and not out["used_default_model"]
    p = out["parameters"]
    assert list(p) == ["x1", "x2", "x4", "const"]
    np.testing.assert_allclose([v["value"] for v in p.values()], SWR_EST, rtol=2e-6)
    np.testing.assert_allclose([v["std"] for v in p.values()], SWR_STD, rtol=1e-4)
    assert round(100 * out["r2"], 3) == 99.745
    assert out["cost"] == pytest.approx(0.170054, rel=5e-6)
    steps = out["steps"]
    assert out["iterations"] == len(steps) - 1 == 3
    assert [(s["action"], s["term"]) for s in steps] == [
        ("start", ""), ("enter", "x2"), ("enter", "x1"), ("enter", "x4")]
    assert steps[0]["f"] is None                             # NaN written as null
    assert "x3" in out["stop_reason"] and out["pool"] == ["x1", "x2", "x3", "x4"]


def test_stepwise_case_with_families_and_table_output(tmp_path, capsys):
    shared_file("sidpac/totter_f1_017_data.mat")
    case = tmp_path / "cn_stepwise.toml"
    case.write_text(
        f'[data]\nfiles = ["{SHARED / "sidpac/totter_f1_017_data.mat"}"]\n'
        'preset = "sidpac-standard"\n'
        '[regression]\noutput = "Cn"\n'
        'pool = { families = ["beta", "rates"], variables = { p = "phat", r = "rhat" }, '
        'extra = ["da", "dr"] }\n'
        '[method]\nname = "stepwise"\nmax_terms = 5\n')
    rc = main(["run", str(case), "--output", str(tmp_path), "--no-report"])
    text = capsys.readouterr().out
    assert rc == 0 and "stepwise regression:" in text and "enter" in text
    result = run_case(load_case(case)).result
    assert isinstance(result, EquationErrorResult)
    assert {"beta", "rhat", "dr"} <= set(result.regression.selected)
    assert len(result.regression.selected) <= 5


def _case(tmp_path, body: str) -> Path:
    data = SHARED / "sidpac/swr_demo_data.mat"
    path = tmp_path / "c.toml"
    path.write_text(f'[data]\nfiles = ["{data}"]\n' + body)
    return path


@pytest.mark.parametrize("body, match", [
    ('[method]\nname = "least_squares"\n', r"needs a \[regression\] table"),
    ('[regression]\noutput = "z"\nterms = ["x_1"]\nbogus = 1\n[method]\nname = "least_squares"\n',
     r"\[regression\] bogus: unknown key"),
    ('[regression]\noutput = "z"\npool = { extra = ["x_1"] }\n[method]\nname = "least_squares"\n',
     r"\[regression\] pool: unknown key"),
    ('[regression]\nterms = ["x_1"]\n[method]\nname = "least_squares"\n',
     r"\[regression\] output: missing"),
    ('[regression]\noutput = "z"\nterms = ["x_1"]\n[method]\nname = "least_squares"\nf_in = 4\n',
     r"\[method\] f_in: unknown key"),
    ('[regression]\noutput = "z"\npool = { extra = ["x_1"], fams = [] }\n'
     '[method]\nname = "stepwise"\n', r"pool.fams: unknown key \(did you mean 'pool.families'\?\)"),
    ('[regression]\noutput = "z"\npool = {}\n[method]\nname = "stepwise"\n', "holds no terms"),
    ('[regression]\noutput = "z"\npool = { extra = ["x_1"], pitch_rate = "q+alpha" }\n'
     '[method]\nname = "stepwise"\n', r"pool.pitch_rate: 'q\+alpha' is not one of q, q\+alpha_dot"),
    ('[regression]\noutput = "z"\nterms = ["x_1"]\n[parameters]\na = 1\n'
     '[method]\nname = "least_squares"\n', r"\[parameters\]: does not apply"),
    ('[regression]\noutput = "z"\nterms = ["x1"]\nchannels = { x1 = "nope" }\n'
     '[method]\nname = "least_squares"\n', r"no channel\(s\) \['nope'\]"),
])
def test_regression_case_errors_name_the_key(tmp_path, body, match):
    shared_file("sidpac/swr_demo_data.mat")
    with pytest.raises(CaseFileError, match=match):
        run_case(load_case(_case(tmp_path, body)))


def test_model_table_still_required_for_output_error(tmp_path, capsys):
    path = _case(tmp_path, '[method]\nname = "output_error"\n')
    with pytest.raises(CaseFileError, match=r"missing \[model\] table"):
        load_case(path)
    assert load_case(_case(tmp_path, '[method]\nname = "stepwise"\n')).model is None
    shared_file("sidpac/swr_demo_data.mat")
    rc = main(["run", str(_case(tmp_path, '[method]\nname = "stepwise"\n')), "--json"])
    assert rc == 2 and "[regression]" in capsys.readouterr().err


def test_recursive_rls_case_runs_without_a_report(tmp_path, capsys):
    """Recursive results have no time-history fits: run writes result.json and says so."""
    data = shared_file("fvsysid/hfb320_1_10.asc")
    case = tmp_path / "rls.toml"
    case.write_text(f'[data]\nfiles = ["{data}"]\npreset = "fvsysid-hfb320"\n'
                    '[model]\nsource = "aerosid.models.library:short_period"\n'
                    '[method]\nname = "rls"\noutput = "qdot"\n'
                    'regressors = ["alpha", "q", "de"]\nconstant = true\nforgetting = 1.0\n')
    assert main(["run", str(case), "--output", str(tmp_path / "out")]) == 0
    assert "no HTML report for rls" in capsys.readouterr().err
    assert (tmp_path / "out" / "result.json").is_file()
    assert not (tmp_path / "out" / "report.html").exists()
