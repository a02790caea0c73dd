"""``aerosid models`` (library models with units, defaults, options), the demo's explanation
line and next command, and ``aerosid modes`` on cases without a vehicle model."""

from __future__ import annotations

import json

from aerosid.cli import main
from aerosid.cli.modes import vehicle_model
from aerosid.models.kinematics import flight_path_reconstruction
from aerosid.models.library import short_period


def test_models_lists_every_library_model(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    for name in ("short_period", "lateral_directional", "hfb320_longitudinal",
                 "rigid_body_6dof", "flight_path_reconstruction"):
        assert name in out
    assert "2 states, 1 inputs, 2 outputs, 8 parameters" in out


def test_models_name_shows_units_defaults_and_options(capsys):
    assert main(["models", "short_period"]) == 0
    out = capsys.readouterr().out
    assert 'source = "aerosid.models.library:short_period"' in out
    assert "states: alpha [rad], q [rad/s]" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("M_alpha"))
    assert line.split() == ["M_alpha", "1/s^2", "-2.73646"]
    assert "biases = True" in out
    assert main(["models", "hfb320_longitudinal", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    params = {p["name"]: p for p in d["parameters"]}
    assert params["Cm_alpha"] == {"name": "Cm_alpha", "unit": "1/rad", "default": -0.498586}
    assert d["options"] == {"rho": 0.792}


def test_models_unknown_name_exits_2(capsys):
    assert main(["models", "boeing_747"]) == 2
    err = capsys.readouterr().err
    assert "no library model 'boeing_747'" in err and "short_period" in err


def test_demo_explains_its_table_and_names_the_next_command(capsys):
    assert main(["demo"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "fit % = 100" in out and "TIC: Theil inequality coefficient" in out
    assert "1/s^2" in out and "units SI, angles in rad" in out
    assert "next: aerosid run examples/hfb320_output_error.toml" in out


def test_modes_only_names_vehicle_modes():
    assert vehicle_model(short_period())
    assert not vehicle_model(flight_path_reconstruction(longitudinal=True))


def test_modes_of_an_equation_error_case_has_no_state_space_model(tmp_path, capsys):
    case = tmp_path / "cn.toml"
    (tmp_path / "d.csv").write_text("time,beta,Cn\n0,0,0\n0.1,0.1,0.01\n0.2,0.2,0.02\n")
    case.write_text('[data]\nfiles = ["d.csv"]\n[regression]\noutput = "Cn"\n'
                    'terms = ["beta"]\n[method]\nname = "least_squares"\n')
    assert main(["modes", str(case)]) == 2
    err = capsys.readouterr().err
    assert "has no state-space model" in err and "least_squares" in err


def test_design_names_the_column_for_the_model(tmp_path):
    out = tmp_path / "de.csv"
    assert main(["design", "pulse", "--step-time", "1", "--names", "de", "-o", str(out)]) == 0
    assert out.read_text().splitlines()[0] == "time,de"
