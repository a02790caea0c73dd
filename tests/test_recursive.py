"""Recursive estimation: RLS against batch least squares, EKF/UKF on the HFB-320 data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerosid.cli import main
from aerosid.errors import OptionError
from aerosid.estimation.output_error import output_error
from aerosid.estimation.recursive import MerweScaledSigmaPoints, ekf, rls, ukf
from aerosid.io import read
from aerosid.models.library import hfb320_longitudinal
from conftest import ROOT, shared_file

X0 = [106.023, 0.111685, 0.104887, -0.00332659]


# ------------------------------------------------------------------ RLS
def test_rls_converges_to_ordinary_least_squares():
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.normal(size=500), rng.normal(size=500), np.ones(500)])
    truth = np.array([-1.0, 2.0, 0.5])
    z = X @ truth + 0.1 * rng.standard_normal(500)
    res = rls(X, z, names=["a", "b", "c"])
    ols, *_ = np.linalg.lstsq(X, z, rcond=None)
    e = z - X @ ols
    cov = np.linalg.inv(X.T @ X) * (e @ e) / (500 - 3)
    np.testing.assert_allclose(res.history[-1], ols, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(res.std_history[-1], np.sqrt(np.diag(cov)), rtol=0.03)
    assert res.history.shape == (500, 3) and res.method == "rls"
    assert np.all(np.abs(res.history[-1] - truth) < 3 * res.std_history[-1])


def test_rls_forgetting_tracks_a_parameter_change():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(1000, 1))
    theta = np.where(np.arange(1000) < 500, 1.0, 2.0)
    z = x[:, 0] * theta + 0.05 * rng.standard_normal(1000)
    fixed = rls(x, z)
    forget = rls(x, z, forgetting=0.95)
    assert forget.history[-1, 0] == pytest.approx(2.0, abs=0.05)
    assert abs(fixed.history[-1, 0] - 1.5) < 0.1  # no forgetting: the average


def test_rls_front_door():
    with pytest.raises(OptionError, match="forgetting"):
        rls(np.ones((5, 1)), np.ones(5), forgetting=1.5)
    with pytest.raises(OptionError, match="shape"):
        rls(np.ones((5, 1)), np.ones(4))
    with pytest.raises(OptionError, match="sigma"):
        MerweScaledSigmaPoints(alpha=0.0)


# ------------------------------------------------------------------ EKF / UKF on HFB-320
@pytest.fixture(scope="module")
def hfb320():
    data = read(shared_file("fvsysid/hfb320_1_10.asc"), preset="fvsysid-hfb320")
    model = hfb320_longitudinal()
    oe = output_error(model, data, x0=X0, progress=False)
    return model, data, oe


@pytest.mark.parametrize("method", [ekf, ukf])
def test_recursive_filters_converge_to_output_error(hfb320, method):
    model, data, oe = hfb320
    # measurement noise: the OE residual variances, de-weighted by 3² for their colour
    res = method(model, data, x0=X0, measurement_noise=9.0 * np.diag(oe.R))
    assert res.finite and res.history.shape == (data.n_samples, 11)
    for name in res.names:
        assert abs(res.values[name] - oe.values[name]) < 3 * res.std[name], name
    # the uncertainty shrinks along the record
    assert np.all(res.std_history[-1] < 0.5 * res.std_history[0])
    assert res.innovations.shape == (data.n_samples, 7)
    d = res.to_dict()
    assert set(d["parameters"]) == set(res.names)
    json.dumps(d)


def test_recursive_front_door(hfb320):
    model, data, _ = hfb320
    with pytest.raises(OptionError, match="x0_free"):
        ekf(model, data, x0=X0, x0_free=True)
    with pytest.raises(OptionError, match="measurement_noise"):
        ekf(model, data, x0=X0, measurement_noise=np.ones(3))
    with pytest.raises(OptionError, match="does not accept"):
        ukf(model, data, x0=X0, optimizer="gauss-newton")


def test_rls_case_file_via_cli(tmp_path, capsys):
    path = shared_file("fvsysid/hfb320_1_10.asc")
    case = tmp_path / "rls.toml"
    case.write_text(f"""name = "HFB-320 pitching moment, RLS"
output = "{tmp_path / 'out'}"
[data]
files = ["{path}"]
preset = "fvsysid-hfb320"
[model]
source = "aerosid.models.library:hfb320_longitudinal"
[method]
name = "rls"
output = "qdot"
regressors = ["alpha", "q", "de"]
constant = true
forgetting = 1.0
""")
    assert main(["run", str(case), "--json", "--no-report"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "rls"
    assert set(out["parameters"]) == {"alpha", "q", "de", "constant"}
    assert out["parameters"]["de"]["value"] < 0  # elevator effectiveness


def test_example_ekf_method_is_registered():
    from aerosid.cases.registry import method_names

    assert {"filter_error", "ekf", "ukf", "rls"} <= set(method_names())
    assert (ROOT / "examples" / "hfb320_filter_error.toml").is_file()
