"""``aerosid modes``: modal tables of the HFB-320 and ATTAS cases, checked against numpy."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aerosid.cli import main
from aerosid.estimation.results import EstimationResult, ManeuverFit, Status
from aerosid.models.library import HFB320_START, hfb320_longitudinal
from aerosid.models.parameters import Parameter
from conftest import ROOT, shared_file

HFB320_CASE = ROOT / "examples" / "hfb320_output_error.toml"
ATTAS_CASE = ROOT / "examples" / "attas_short_period.toml"
# FVSysID output-error estimates of the HFB-320 (test case 4) and ATTAS (test case 11)
HFB320_EST = dict(zip(["CD0", "CD_V", "CD_alpha", "CL0", "CL_V", "CL_alpha", "Cm0", "Cm_V",
                       "Cm_alpha", "Cm_q", "Cm_de"],
                      [0.117758, -0.0517459, 0.234846, -0.204711, 0.363549, 3.21232, 0.134413,
                       -0.0139045, -1.00241, -27.0570, -1.43707], strict=True))
HFB320_X0 = {"V": 106.023, "alpha": 0.111685, "theta": 0.104887, "q": -0.00332659}
ATTAS_START = {"Z_alpha": -0.213832, "Z_q": 2.78189e-2, "M_alpha": -2.73646, "M_q": -1.08034}


@pytest.fixture(autouse=True, scope="module")
def _compilation_cache(tmp_path_factory):
    """Keep JAX's persistent cache of ``aerosid modes``/``run`` out of the user's cache folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("AEROSID_CACHE_DIR", str(tmp_path_factory.mktemp("jax_cache")))
        yield


def modes_json(capsys, *args) -> dict:
    assert main(["modes", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _pairs(A):
    """(omega_n, zeta) of the complex pairs of A from numpy.linalg.eig, fastest first."""
    lam = np.linalg.eig(np.asarray(A))[0]
    lam = sorted(lam[lam.imag > 0], key=abs, reverse=True)
    return [(abs(z), -z.real / abs(z)) for z in lam]


def _mode(out, name):
    return next(m for m in out["modes"] if m["name"] == name)


def _result_file(tmp_path, model, values, x0, u0, case) -> str:
    """A result.json as ``aerosid run`` writes it (one maneuver, the given estimates and x0)."""
    params = [Parameter(n, v, True) for n, v in values.items()]
    params += [Parameter(f"x0_{s}", v, False, role="initial_state", maneuver=0)
               for s, v in x0.items()]
    n = len(values)
    ny = len(model.outputs)
    fit = ManeuverFit(np.array([0.0, 0.1]), np.zeros((2, ny)), np.zeros((2, ny)),
                      np.array([u0, u0]))
    result = EstimationResult(
        method="output_error", model=model.name, parameters=tuple(params),
        covariance=np.eye(n), R=np.eye(ny), cost=1.0, cost_history=np.ones(1),
        parameter_history=np.array([list(values.values())]), iterations=0,
        status=Status.CONVERGED, message="", outputs=tuple(model.outputs),
        inputs=tuple(model.inputs), maneuvers=(fit,))
    record = result.to_dict()
    record["case"] = {"name": "test", "file": str(case), "data": []}
    path = tmp_path / "result.json"
    path.write_text(json.dumps(record))
    return str(path)


# ---------------------------------------------------------------------------- HFB-320
def test_hfb320_case_at_start_values(capsys):
    shared_file("fvsysid/hfb320_1_10.asc")
    out = modes_json(capsys, HFB320_CASE)
    assert out["model"] == "hfb320_longitudinal" and out["vehicle"] == "aircraft_longitudinal"
    assert out["parameters"] == pytest.approx(HFB320_START)
    op = out["operating_point"]
    assert op["states"] == pytest.approx(HFB320_X0)  # [initial_state] values of the case
    assert op["inputs"]["de"] == pytest.approx(-0.0079912, abs=1e-7)  # first sample
    assert op["inputs"]["thrust"] == pytest.approx(11548.7, abs=0.1)
    # the same A by central differences of f, then numpy.linalg.eig
    model = hfb320_longitudinal(rho=0.792)
    x, u = np.array(list(op["states"].values())), np.array(list(op["inputs"].values()))
    f = lambda xx: np.asarray(model.f(0.0, xx, u, dict(model.parameters)))  # noqa: E731
    h = 1e-6 * np.maximum(1.0, np.abs(x))
    A_fd = np.column_stack([(f(x + e) - f(x - e)) / (2 * e[i])
                            for i, e in enumerate(np.diag(h))])
    np.testing.assert_allclose(out["A"], A_fd, rtol=1e-6, atol=1e-9)
    (wn_sp, z_sp), (wn_ph, z_ph) = _pairs(out["A"])
    sp, ph = _mode(out, "short period"), _mode(out, "phugoid")
    assert sp["omega_n"] == pytest.approx(wn_sp, rel=1e-10)
    assert sp["zeta"] == pytest.approx(z_sp, rel=1e-10)
    assert ph["omega_n"] == pytest.approx(wn_ph, rel=1e-10)
    assert ph["zeta"] == pytest.approx(z_ph, rel=1e-10)
    # golden numbers of the FVSysID start values at the recorded initial condition
    assert sp["omega_n"] == pytest.approx(1.659, abs=1e-3)
    assert sp["zeta"] == pytest.approx(0.603, abs=1e-3)
    assert ph["omega_n"] == pytest.approx(0.1435, abs=1e-4)
    assert ph["zeta"] == pytest.approx(0.085, abs=1e-3)


@pytest.fixture(scope="module")
def hfb320_result(tmp_path_factory):
    model = hfb320_longitudinal(rho=0.792)
    return _result_file(tmp_path_factory.mktemp("hfb320"), model, HFB320_EST, HFB320_X0,
                        [-0.0079912, 11548.7], HFB320_CASE)


def test_hfb320_result_at_trim(capsys, hfb320_result):
    out = modes_json(capsys, hfb320_result, "--at", "trim")
    assert out["parameters"] == pytest.approx(HFB320_EST)
    op = out["operating_point"]
    assert op["at"] == "trim" and op["states"]["q"] == 0.0
    assert op["states"]["theta"] - op["states"]["alpha"] == pytest.approx(
        HFB320_X0["theta"] - HFB320_X0["alpha"], abs=1e-12)
    # measured trim of the flight (as in tests/test_analysis_trim.py)
    assert op["inputs"]["de"] == pytest.approx(-0.012763, abs=1e-5)
    assert op["inputs"]["thrust"] == pytest.approx(12032.6, rel=1e-4)
    (wn_sp, z_sp), (wn_ph, z_ph) = _pairs(out["A"])
    sp, ph = _mode(out, "short period"), _mode(out, "phugoid")
    assert (sp["omega_n"], sp["zeta"]) == pytest.approx((wn_sp, z_sp), rel=1e-10)
    assert (ph["omega_n"], ph["zeta"]) == pytest.approx((wn_ph, z_ph), rel=1e-10)
    assert sp["omega_n"] == pytest.approx(2.048, abs=1e-3)
    assert sp["zeta"] == pytest.approx(0.410, abs=1e-3)
    assert ph["omega_n"] == pytest.approx(0.1434, abs=5e-4)
    assert ph["zeta"] == pytest.approx(0.067, abs=1e-3)
    assert out["state_units"] == ["SI", "deg", "deg", "deg/s"]
    assert np.argmax(sp["magnitude"]) == 3  # short period dominated by pitch rate [deg/s]


def test_hfb320_result_table(capsys, hfb320_result):
    assert main(["modes", hfb320_result]) == 0
    text = capsys.readouterr().out
    assert "hfb320_longitudinal (nonlinear model) at the estimates of" in text
    assert "linearised at the first measured sample of maneuver 1: V = 106.023" in text
    assert "short period" in text and "phugoid" in text and "q [deg/s]" in text


# ---------------------------------------------------------------------------- ATTAS
def test_attas_case_start_values_without_data(capsys):
    out = modes_json(capsys, ATTAS_CASE, "--vehicle", "none")
    p = ATTAS_START
    A = [[p["Z_alpha"], 1 + p["Z_q"]], [p["M_alpha"], p["M_q"]]]
    np.testing.assert_allclose(out["A"], A, rtol=1e-15)
    assert out["operating_point"] is None and out["vehicle"] is None
    (wn, zeta), = _pairs(A)
    m = _mode(out, "mode 1")
    assert (m["omega_n"], m["zeta"]) == pytest.approx((wn, zeta), rel=1e-12)
    assert m["omega_n"] == pytest.approx(1.745, abs=1e-3)
    assert m["zeta"] == pytest.approx(0.371, abs=1e-3)


def test_attas_result_at_the_estimates(capsys, tmp_path):
    from aerosid.models.library import short_period

    est = dict(zip(["Z0", "Z_alpha", "Z_q", "Z_de", "M0", "M_alpha", "M_q", "M_de"],
                   [-8.98779e-3, -0.483362, 0.104198, 0.676322, 0.475234, -4.92651, -2.00573,
                    -7.20806], strict=True))
    path = _result_file(tmp_path, short_period(), est, {"alpha": 0.0389, "q": -0.0027}, [0.0],
                        ATTAS_CASE)
    out = modes_json(capsys, path)
    A = np.array([[est["Z_alpha"], 1 + est["Z_q"]], [est["M_alpha"], est["M_q"]]])
    np.testing.assert_allclose(out["A"], A, rtol=1e-15)
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0][0]
    sp = _mode(out, "short period")
    assert sp["eigenvalue"] == pytest.approx([lam.real, lam.imag], rel=1e-12)
    assert sp["omega_n"] == pytest.approx(2.532, abs=1e-3)
    assert sp["zeta"] == pytest.approx(0.492, abs=1e-3)
    assert out["parameters_from"].startswith("estimates of")


@pytest.mark.slow
def test_attas_run_then_modes_at_the_estimates(capsys, tmp_path):
    shared_file("fvsysid/fAttasElv1.mat")
    assert main(["run", str(ATTAS_CASE), "--quiet", "--json", "--output", str(tmp_path)]) == 0
    est = {k: v["value"] for k, v in json.loads(capsys.readouterr().out)["parameters"].items()}
    out = modes_json(capsys, tmp_path / "result.json")
    A = np.array([[est["Z_alpha"], 1 + est["Z_q"]], [est["M_alpha"], est["M_q"]]])
    np.testing.assert_allclose(out["A"], A, rtol=1e-15)
    np.testing.assert_allclose(out["B"], [[est["Z_de"]], [est["M_de"]]], rtol=1e-15)
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0][0]
    sp = _mode(out, "short period")
    assert sp["eigenvalue"] == pytest.approx([lam.real, lam.imag], rel=1e-12)
    assert sp["omega_n"] == pytest.approx(abs(lam), rel=1e-12)
    # FVSysID estimates: Z_alpha -0.4834, Z_q 0.1042, M_alpha -4.9265, M_q -2.0057
    assert sp["omega_n"] == pytest.approx(2.532, abs=2e-3)
    assert sp["zeta"] == pytest.approx(0.492, abs=2e-3)
    assert out["state_units"] == ["deg", "deg/s"]


# ---------------------------------------------------------------------------- errors
def test_errors_exit_2(capsys, tmp_path, hfb320_result):
    bad = tmp_path / "nocase.json"
    record = json.loads(open(hfb320_result).read())
    del record["case"]
    bad.write_text(json.dumps(record))
    cases = [
        ([str(bad)], "no 'case.file' entry"),
        ([str(tmp_path / "x.txt")], "give a case file (.toml) or a result.json"),
        ([str(tmp_path / "missing.toml")], "case file not found"),
        ([str(ATTAS_CASE), "--at", "trim"], "apply to nonlinear models"),
        ([hfb320_result, "--free", "alpha"], "--free applies only with --at trim"),
    ]
    (tmp_path / "broken.json").write_text("{not json")
    cases.append(([str(tmp_path / "broken.json")], "invalid JSON at line 1"))
    for args, message in cases:
        assert main(["modes", *args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("aerosid modes: error:") and message in err, (args, err)


def test_si_eigenvectors(capsys, hfb320_result):
    deg = modes_json(capsys, hfb320_result)
    si = modes_json(capsys, hfb320_result, "--si")
    assert si["state_units"] == ["SI"] * 4
    a_deg, a_si = _mode(deg, "phugoid")["magnitude"], _mode(si, "phugoid")["magnitude"]
    # phugoid normalised on V [m/s] in both: theta in deg is 180/pi times theta in rad
    assert a_deg[2] == pytest.approx(a_si[2] * 180 / math.pi, rel=1e-10)
