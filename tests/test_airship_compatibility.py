"""The airship study's compatibility check (``examples/airship/compatibility.toml``) on
simulated Lotte sensor flights: filter error on the longitudinal sensor kinematics with
the GPS latency as Padé delay states, every instrument error against the truth that
generated the data."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

import aerosid
from aerosid.cases import load_case, run_case
from conftest import airship_flight_module

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "airship"
SEEDS = (8, 9, 10)          # 8: the example's flight (flight.FLIGHTS); 9, 10: its noise redrawn


def _case_folder(root: Path, flight) -> Path:
    """The example's case file and model.py next to the sensor flight ``flight``."""
    (root / "data").mkdir(parents=True)
    for f in ("compatibility.toml", "model.py"):
        shutil.copy(EXAMPLE / f, root / f)
    aerosid.write_csv(root / "data" / "sensors_3211.csv", flight.data)
    return root / "compatibility.toml"


@pytest.fixture(scope="module")
def truth():
    fl = airship_flight_module()
    return {"ax_bias": fl.OFFSETS["ax"], "az_bias": fl.OFFSETS["az"], "q_bias": fl.OFFSETS["q"],
            "theta_bias": fl.OFFSETS["theta"], "wA_bias": fl.OFFSETS["w_A"],
            "uA_scale": fl.SCALE["u_A"], "gps_delay": fl.GPS_DELAY}


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    """Case files on the noise-free sensor flight and on the noisy one for each seed."""
    fl = airship_flight_module()
    root = tmp_path_factory.mktemp("compatibility")
    sensors = fl.FLIGHTS["sensors_3211"]
    cases = {"clean": _case_folder(root / "clean",
                                   fl.simulate_flight(**{**sensors, "noise": False}))}
    for seed in SEEDS:
        cases[seed] = _case_folder(root / f"seed{seed}",
                                   fl.simulate_flight(**{**sensors, "seed": seed}))
    return cases


def test_held_process_noise_is_the_imus():
    """The filter-error stage holds F = σ √Δt of the simulated IMU (flight.NOISE at
    flight.DT; on w the accelerometer's and u0 times the gyro's), to the case's 4 digits."""
    fl = airship_flight_module()
    (fe,) = [s for s in load_case(EXAMPLE / "compatibility.toml").stages
             if s.method.name == "filter_error"]
    options = fe.method.options
    n, root_dt = fl.NOISE, fl.DT ** 0.5
    imu = {"u": n["ax"] * root_dt, "w": math.hypot(n["az"], 9.5 * n["q"]) * root_dt,
           "theta": n["q"] * root_dt}
    assert options["process_noise"] == pytest.approx(imu, rel=1e-4)
    assert sorted(options["noise_fixed"]) == sorted(f"F_{k}" for k in imu)


@pytest.mark.slow
def test_noise_free_flight_recovers_every_error_exactly(flights, truth):
    """Without sensor noise there is no process noise, so only the case's first stage
    applies (output error; the filter-error stage holds the IMU's noise): it recovers the
    biases, the anemometer scale factor and the GPS latency of the simulation to 2e-4, so
    the kinematics, the lever arms and the Padé delay are exact."""
    case = flights["clean"]
    head, first, _ = case.read_text(encoding="utf-8").split("[[stage]]")
    case.write_text(head + "[[stage]]" + first, encoding="utf-8")
    run = run_case(load_case(case), colored_bounds=False)
    assert [s.method for s in run.stages] == ["output_error"]
    r = run.result
    assert r.converged, r.message
    for n, v in truth.items():
        assert r.values[n] == pytest.approx(v, rel=2e-4), n


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_noisy_flight_every_error_within_3_cramer_rao_bounds(flights, truth, seed):
    """With the IMU's noise (0.02 m/s², 0.1°/s) integrating into u, w, θ, the filter-error
    stage (process noise of the IMU's data sheet) puts every instrument error and the GPS
    latency within 3 Cramér–Rao bounds of the simulated truth, with white innovations
    (Ljung–Box p > 0.001 on every output)."""
    run = run_case(load_case(flights[seed]), colored_bounds=False)
    assert [s.method for s in run.stages] == ["output_error", "filter_error"]
    r = run.result
    assert r.converged, r.message
    z = {n: (r.values[n] - v) / r.std[n] for n, v in truth.items()}
    assert max(abs(v) for v in z.values()) < 3.0, z
    assert min(r.extras["whiteness"]["p_value"]) > 1e-3, r.extras["whiteness"]["p_value"]
