"""Data compatibility check vs SIDPAC on the F-18 HARV record (dca_lon_demo_data.mat).

Reference (../shared/data/README.md, SIDPAC 2.0 under Octave): ax bias −0.168569 ± 0.005746
ft/s², az bias −0.0827096 ± 0.00959 ft/s², q bias 1.72239e-3 ± 4.04e-6 rad/s, α scale factor
0.0726927 ± 0.006752, θ scale factor 0.0415567 ± 7.53e-4; R² V 98.76 %, α 97.39 %, θ 99.96 %.
SIDPAC adds its accelerometer/gyro "biases" to the measurements, aerosid's are measurement
errors: SIDPAC bias = −aerosid bias. The case file converts the data to SI.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerosid.units import FT
from conftest import ROOT, shared_file

CASE = ROOT / "examples" / "dca_lon_compatibility.toml"

# name -> (SIDPAC value, SIDPAC std, factor from aerosid SI to SIDPAC value)
REFERENCE = {
    "ax_bias": (-0.168569, 0.005746, -1.0 / FT),
    "az_bias": (-0.0827096, 0.00959, -1.0 / FT),
    "q_bias": (1.72239e-3, 4.04e-6, -1.0),
    "alpha_scale": (0.0726927, 0.006752, 1.0),
    "theta_scale": (0.0415567, 7.53e-4, 1.0),
}
R2 = {"V": 0.9876, "alpha": 0.9739, "theta": 0.9996}


@pytest.fixture(scope="module")
def cli_record(tmp_path_factory):
    """``aerosid run CASE --json`` in-process: the compact JSON it prints."""
    shared_file("sidpac/dca_lon_demo_data.mat")
    from aerosid.cli import main

    out = tmp_path_factory.mktemp("dca")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["run", str(CASE), "--json", "--no-report", "--output", str(out)])
    assert status == 0
    return json.loads(buf.getvalue())


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_instrument_errors_within_half_std_of_sidpac(cli_record, name):
    ref, std, factor = REFERENCE[name]
    p = cli_record["parameters"][name]
    assert p["free"]
    assert abs(p["value"] * factor - ref) < 0.5 * std
    # the Cramér–Rao bounds agree with SIDPAC's to 1 %
    assert p["std"] * abs(factor) == pytest.approx(std, rel=0.01)


def test_fit_is_the_plausibility_criterion(cli_record):
    assert cli_record["converged"]
    assert cli_record["method"] == "compatibility"
    r2 = cli_record["extras"]["r_squared"]
    for out, ref in R2.items():
        assert r2[out] == pytest.approx(ref, abs=1e-4)
    assert cli_record["extras"]["accepted"] is True


@pytest.fixture(scope="module")
def compat_run(tmp_path_factory):
    """``aerosid compat CASE``: result.json and the cleaned data set."""
    shared_file("sidpac/dca_lon_demo_data.mat")
    import contextlib
    import io

    from aerosid.cli import main

    out = tmp_path_factory.mktemp("compat")
    with contextlib.redirect_stdout(io.StringIO()):
        status = main(["compat", str(CASE), "--output", str(out)])
    return status, out


def test_compat_writes_the_cleaned_data_set(compat_run):
    from aerosid.io import read

    status, out = compat_run
    assert status == 0
    record = json.loads((out / "result.json").read_text())
    values = {n: p["value"] for n, p in record["parameters"].items()}
    cleaned = read(out / "dca_lon_demo_data_cleaned.csv")
    raw = read(shared_file("sidpac/dca_lon_demo_data.mat"),
               units={"u_1": "ft/s^2", "u_3": "ft/s^2", "u_5": "rad/s", "z_2": "rad",
                      "z_3": "rad"})
    np.testing.assert_allclose(cleaned["u_1"], raw["u_1"] - values["ax_bias"], atol=1e-12)
    np.testing.assert_allclose(cleaned["u_3"], raw["u_3"] - values["az_bias"], atol=1e-12)
    np.testing.assert_allclose(cleaned["u_5"], raw["u_5"] - values["q_bias"], atol=1e-15)
    a_ref = values["alpha_ref"]
    np.testing.assert_allclose(
        cleaned["z_2"], (raw["z_2"] - a_ref) / (1 + values["alpha_scale"]) + a_ref, atol=1e-15)
    assert cleaned.channel("u_1").unit == "m/s^2"
    assert record["compatibility"]["accepted"] is True


def test_rk4_integrator_differs_from_sidpac_only_in_the_gyro_bias():
    """aerosid's RK4 instead of SIDPAC's Adams–Bashforth: within 0.5 std but the q bias (~1.1)."""
    shared_file("sidpac/dca_lon_demo_data.mat")
    from aerosid.cases import load_case, run_case

    res = run_case(load_case(CASE), integrator="rk4", progress=False).result
    for name, (ref, std, factor) in REFERENCE.items():
        dev = abs(res.values[name] * factor - ref) / std
        assert dev < (1.5 if name == "q_bias" else 0.5), (name, dev)


def test_compat_leaves_the_result_of_aerosid_run_alone(tmp_path, capsys):
    from aerosid.cli import main

    data = shared_file("sidpac/dca_lon_demo_data.mat")
    case = tmp_path / "case.toml"
    case.write_text(CASE.read_text().replace("../../shared/data/sidpac/dca_lon_demo_data.mat",
                                             str(data)).replace(
        'output = "out/dca_lon_compatibility"', f'output = "{tmp_path / "out"}"'))
    assert main(["run", str(case), "--quiet", "--no-report"]) == 0
    run_record = (tmp_path / "out" / "result.json").read_text()
    assert main(["compat", str(case), "--json"]) in (0, 1)
    capsys.readouterr()
    assert (tmp_path / "out" / "result.json").read_text() == run_record
    assert (tmp_path / "out" / "compat" / "result.json").is_file()
    assert (tmp_path / "out" / "compat" / "dca_lon_demo_data_cleaned.csv").is_file()
