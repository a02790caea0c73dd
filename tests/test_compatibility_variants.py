"""Data compatibility check: the lateral-only variant and a user's kinematic model, on the
seeded six-degree-of-freedom trajectory of test_compatibility_simulated."""

from __future__ import annotations

import pytest

from aerosid.errors import EstimationError, ModelError
from aerosid.estimation.compatibility import compatibility_check
from aerosid.models import Model
from aerosid.models.kinematics import flight_path_reconstruction
from test_compatibility_simulated import SENSOR_BIAS, _flight, truth  # noqa: F401

LATERAL = ("ay_bias", "p_bias", "q_bias", "r_bias", "beta_scale")


@pytest.fixture(scope="module")
def lateral_flight(truth):  # noqa: F811
    # no air-data scale errors: the lateral variant takes u, w from the measured V, alpha, beta
    # (a beta scale error enters u through cos(beta); beta reaches 0.57 rad on this record)
    return _flight(truth, 17, SENSOR_BIAS, {})


@pytest.fixture(scope="module")
def lateral_check(lateral_flight):
    return compatibility_check(lateral_flight, lateral=True, x0="measured", progress=False)


def test_lateral_variant_recovers_its_instrument_errors(lateral_check):
    res = lateral_check
    m = res.estimation
    assert m.converged and res.accepted
    assert tuple(m.outputs) == ("beta", "phi", "psi")
    assert set(m.options["estimate"]) == set(LATERAL)  # the lateral default
    known = {"ay_bias": SENSOR_BIAS["ay"], "p_bias": SENSOR_BIAS["p"], "q_bias": SENSOR_BIAS["q"],
             "r_bias": SENSOR_BIAS["r"], "beta_scale": 0.0}
    for name, value in known.items():
        assert abs(res.errors[name] - value) < 3 * res.std[name], name
    assert res.std["p_bias"] < 2e-4


def test_lateral_model_structure():
    m = flight_path_reconstruction(lateral=True)
    assert m.states == ("v", "phi", "psi") and "u" in m.inputs and "theta" in m.inputs
    assert m.unit("ay_bias") == "m/s^2" and m.unit("beta_scale") == ""
    with pytest.raises(ModelError, match="exclude each other"):
        flight_path_reconstruction(lateral=True, longitudinal=True)


def test_a_users_kinematic_model_is_accepted(lateral_flight, lateral_check):
    lib = flight_path_reconstruction(lateral=True)
    mine = Model(states=lib.states, inputs=lib.inputs, outputs=lib.outputs,
                 parameters=lib.parameters, f=lib.f, h=lib.h, name="my_lateral_kinematics")
    res = compatibility_check(lateral_flight, model=mine, estimate=LATERAL, x0="measured",
                              progress=False)
    for name in LATERAL:
        assert res.errors[name] == pytest.approx(lateral_check.errors[name], rel=1e-9, abs=1e-12)
    with pytest.raises(EstimationError, match="name the instrument errors"):
        compatibility_check(lateral_flight, model=mine, x0="measured")
    odd = Model(states=["v"], inputs=["accel_y"], outputs=["beta"], parameters={"k": 0.0},
                f=lambda t, x, u, p: u, h=lambda t, x, u, p: x, name="odd")
    with pytest.raises(EstimationError, match="accel_y"):
        compatibility_check(lateral_flight, model=odd, estimate=["k"])


MODEL_PY = '''
from aerosid import Model, model_factory
from aerosid.models.kinematics import flight_path_reconstruction


@model_factory
def my_lateral_kinematics():
    lib = flight_path_reconstruction(lateral=True)
    return Model(states=lib.states, inputs=lib.inputs, outputs=lib.outputs,
                 parameters=lib.parameters, f=lib.f, h=lib.h, name="my_lateral_kinematics")
'''


def test_a_users_kinematic_model_in_a_case_file(tmp_path, lateral_flight, lateral_check,
                                                capsys):
    import json

    from aerosid.cli import main
    from aerosid.io.writers import write_csv

    write_csv(tmp_path / "flight.csv", lateral_flight)
    (tmp_path / "model.py").write_text(MODEL_PY, encoding="utf-8")
    estimate = ", ".join(f'"{n}"' for n in LATERAL)
    case = tmp_path / "case.toml"
    case.write_text('[data]\nfiles = ["flight.csv"]\n[model]\n'
                    'source = "model.py:my_lateral_kinematics"\n[initial_state]\n'
                    'values = "measured"\n[method]\nname = "compatibility"\n'
                    f"estimate = [{estimate}]\n", encoding="utf-8")
    assert main(["run", str(case), "--json", "--no-report", "--output", str(tmp_path / "o")]) == 0
    params = json.loads(capsys.readouterr().out)["parameters"]
    for name in LATERAL:
        assert params[name]["value"] == pytest.approx(lateral_check.errors[name], rel=1e-7,
                                                      abs=1e-10)
    case.write_text(case.read_text().replace(f"estimate = [{estimate}]\n", ""))
    assert main(["run", str(case), "--no-report", "--output", str(tmp_path / "o")]) == 2
    assert "estimate = [...]" in capsys.readouterr().err
