"""``[method] name = "orthogonal"``: the offit demonstration as a case, time-less MAT tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.io import loadmat, savemat

from aerosid.cases import load_case, run_case
from aerosid.cli import main
from aerosid.errors import CaseFileError, DataFileError, TimeVectorError
from aerosid.io import read
from conftest import shared_file

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "offit_demo_orthogonal.toml"


def test_offit_case_reproduces_the_stored_answer(tmp_path, capsys):
    """Terms, coefficients, variances and PSE of SIDPAC's offit, from the case file."""
    demo = loadmat(shared_file("sidpac/offit_demo_data.mat"), squeeze_me=True)
    rc = main(["run", str(CASE), "--json", "--output", str(tmp_path)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    out = json.loads(captured.out)
    assert out["kind"] == "OrthogonalFitResult"
    assert out["codes"] == [int(c) for c in demo["iap"]]
    np.testing.assert_allclose(out["estimates"], demo["ap"], rtol=1e-9)
    np.testing.assert_allclose(np.square(out["std"]), demo["s2ap"], rtol=1e-9)
    assert out["pse"] == pytest.approx(float(demo["pse"]), rel=1e-9)
    html = (tmp_path / "report.html").read_text()
    assert 'id="fig-orthogonal"' in html and "alpha^2*mach" in html
    assert json.loads((tmp_path / "result.json").read_text())["n_functions"] == 7
    # aerosid report rebuilds it from result.json alone
    assert main(["report", str(tmp_path / "result.json"), "-o", str(tmp_path / "r.html")]) == 0
    rebuilt = (tmp_path / "r.html").read_text()
    assert 'id="fig-orthogonal"' in rebuilt and "0.0145052" in rebuilt


def test_time_less_mat_table_reads_with_a_sample_index(tmp_path):
    path = tmp_path / "table.mat"
    savemat(path, {"x": np.ones((5, 2)), "z": np.arange(5.0), "grid": np.zeros((3, 4))})
    d = read(path)
    assert d.metadata["time_less"] is True
    assert set(d.names) == {"x_1", "x_2", "z"} and d.time.tolist() == [0, 1, 2, 3, 4]
    tie = tmp_path / "tie.mat"
    savemat(tie, {"a": np.ones((5, 2)), "b": np.zeros((3, 4))})
    with pytest.raises(DataFileError, match="no most common row count"):
        read(tie)


def _case(tmp_path, method: str, pipeline: str = "") -> Path:
    data = tmp_path / "table.mat"
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (60, 2))
    savemat(data, {"x": x, "z": 1 + 2 * x[:, 0] + 0.01 * rng.normal(size=60),
                   "grid": np.zeros((3, 4))})
    text = {"output_error": '[model]\nsource = "aerosid.models.library:hfb320_longitudinal"\n',
            "least_squares": '[regression]\noutput = "z"\nterms = ["x_1"]\n'}[method]
    path = tmp_path / "case.toml"
    path.write_text(f'name = "t"\n[data]\nfiles = ["{data}"]\n{pipeline}{text}'
                    f'[method]\nname = "{method}"\n')
    return path


def test_time_needing_method_on_a_time_less_table_is_a_typed_error(tmp_path):
    with pytest.raises(TimeVectorError, match="needs a time vector.*table.mat"):
        run_case(load_case(_case(tmp_path, "output_error")), progress=False)


def test_regression_and_sample_steps_accept_a_time_less_table(tmp_path):
    derive = '[[pipeline]]\nstep = "derive"\nchannels = { x3 = "2 * x_1" }\n'
    run = run_case(load_case(_case(tmp_path, "least_squares", derive)))
    assert run.result.values["x_1"] == pytest.approx(2.0, abs=0.01)
    smooth = '[[pipeline]]\nstep = "smooth"\nnames = ["z"]\n'
    with pytest.raises(TimeVectorError, match=r"step 1 \(smooth\) needs a time vector"):
        run_case(load_case(_case(tmp_path, "least_squares", smooth)))


def test_orthogonal_case_errors_name_the_key(tmp_path):
    data = tmp_path / "table.mat"
    savemat(data, {"x": np.ones((5, 2)), "z": np.arange(5.0), "g": np.zeros((3, 4))})
    path = tmp_path / "case.toml"
    path.write_text(f'name = "t"\n[data]\nfiles = ["{data}"]\n[regression]\noutput = "z"\n'
                    'variables = ["x_1", "x_2"]\n[method]\nname = "orthogonal"\n'
                    'max_orders = [2]\nmax_total_order = 2\n')
    with pytest.raises(CaseFileError, match="max_orders.*one integer per variable"):
        run_case(load_case(path))
