"""Output error on real flight data against the FVSysID reference results (data README)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerosid import output_error
from aerosid.cli import main
from aerosid.io import read
from aerosid.models.library import hfb320_longitudinal, short_period
from conftest import ROOT, shared_file

HFB_NAMES = ["CD0", "CD_V", "CD_alpha", "CL0", "CL_V", "CL_alpha", "Cm0", "Cm_V", "Cm_alpha",
             "Cm_q", "Cm_de"]
HFB_EST = [0.117758, -0.0517459, 0.234846, -0.204711, 0.363549, 3.21232, 0.134413, -0.0139045,
           -1.00241, -27.0570, -1.43707]
HFB_STD = [3.228e-3, 2.801e-3, 6.389e-3, 1.963e-2, 1.726e-2, 3.943e-2, 5.119e-3, 4.728e-3,
           8.674e-3, 0.6813, 1.743e-2]
HFB_R = [0.325965, 5.17615e-6, 1.45097e-4, 6.93392e-6, 6.24068e-5, 6.03819e-4, 0.0471518]

ATTAS_NAMES = ["Z0", "Z_alpha", "Z_q", "Z_de", "M0", "M_alpha", "M_q", "M_de"]
ATTAS_EST = [-8.98779e-3, -0.483362, 0.104198, 0.676322, 0.475234, -4.92651, -2.00573, -7.20806]
ATTAS_STD = [6.520e-4, 6.587e-3, 5.502e-3, 1.189e-2, 1.414e-3, 1.609e-2, 1.152e-2, 2.531e-2]


@pytest.fixture(scope="module")
def hfb320():
    data = read(shared_file("fvsysid/hfb320_1_10.asc"), preset="fvsysid-hfb320")
    return output_error(hfb320_longitudinal(), data,
                        x0=[106.023, 0.111685, 0.104887, -0.00332659])


@pytest.fixture(scope="module")
def attas():
    data = [read(shared_file(f"fvsysid/fAttasElv{k}.mat"), preset="fvsysid-attas")
            for k in (1, 2)]
    x0 = [data[0]["alpha"][0], data[0]["q"][0]]
    return output_error(short_period(), data, x0=[x0, x0])


def _check(result, names, est, std):
    values, sigma = result.values, result.std
    for n, e, s in zip(names, est, std, strict=True):
        assert abs(values[n] - e) < 0.1 * s, (n, values[n], e)
        assert sigma[n] == pytest.approx(s, rel=0.05), (n, sigma[n], s)


def test_hfb320_estimates_and_cramer_rao_bounds_match_reference(hfb320):
    assert hfb320.converged
    _check(hfb320, HFB_NAMES, HFB_EST, HFB_STD)


def test_hfb320_det_R_iterations_and_correlations(hfb320):
    assert hfb320.cost == pytest.approx(3.0161e-24, rel=0.01)
    assert np.diag(hfb320.R) == pytest.approx(HFB_R, rel=0.01)
    assert abs(hfb320.iterations - 5) <= 2
    pairs = {frozenset((a, b)): abs(r) for a, b, r in hfb320.high_correlations(0.9)}
    assert pairs.keys() == {frozenset(p) for p in (("CD_V", "CD0"), ("CL_V", "CL0"),
                                                   ("Cm_V", "Cm0"))}
    assert pairs[frozenset(("Cm_V", "Cm0"))] == pytest.approx(0.99, abs=0.006)


def test_attas_two_maneuvers_match_reference(attas):
    assert attas.converged
    _check(attas, ATTAS_NAMES, ATTAS_EST, ATTAS_STD)
    assert attas.cost == pytest.approx(2.1646e-11, rel=0.01)
    assert abs(attas.iterations - 6) <= 2


def test_result_round_trips_through_json(hfb320):
    from aerosid import EstimationResult

    back = EstimationResult.from_json(hfb320.to_json())
    assert back.values == hfb320.values
    assert np.array_equal(back.covariance, hfb320.covariance)
    assert np.array_equal(back.maneuvers[0].simulated, hfb320.maneuvers[0].simulated)
    assert np.array_equal(back.maneuvers[0].measured, hfb320.maneuvers[0].measured)
    assert back.status is hfb320.status
    for o, m in hfb320.fit.items():  # derived values: equal up to summation order
        assert back.fit[o] == pytest.approx(m, rel=1e-12)


@pytest.mark.parametrize("case, iterations, det_R", [
    ("hfb320_output_error.toml", 5, 3.0161e-24),
    ("attas_short_period.toml", 6, 2.1646e-11),
])
def test_example_case_files_via_cli_json(case, iterations, det_R, tmp_path, capsys):
    shared_file("fvsysid/hfb320_1_10.asc")
    rc = main(["run", str(ROOT / "examples" / case), "--json", "--output", str(tmp_path)])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "output_error" and out["converged"]
    assert abs(out["iterations"] - iterations) <= 2
    assert out["cost"] == pytest.approx(det_R, rel=0.01)
    assert set(out) >= {"parameters", "R", "fit"}
    assert all(set(p) >= {"value", "std", "free"} for p in out["parameters"].values())
    saved = json.loads((tmp_path / "result.json").read_text())
    assert saved["cost"] == out["cost"]
