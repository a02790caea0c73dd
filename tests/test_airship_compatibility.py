"""The airship study's compatibility check (``examples/airship/compatibility.toml``) on
simulated Lotte sensor flights: filter error on the longitudinal sensor kinematics with
the GPS latency as Padé delay states, every instrument error against the truth that
generated the data."""

from __future__ import annotations

import importlib.util
import math
import shutil
import sys
from pathlib import Path

import pytest

import aerosid
from aerosid.cases import load_case, run_case

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "airship"
SEEDS = (8, 9, 10)          # 8: the example's flight (flight.FLIGHTS); 9, 10: its noise redrawn


def _flight_module():
    spec = importlib.util.spec_from_file_location("airship_flight", EXAMPLE / "flight.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod          # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _case_folder(root: Path, flight) -> Path:
    """The example's case file and model.py next to the sensor flight ``flight``."""
    (root / "data").mkdir(parents=True)
    for f in ("compatibility.toml", "model.py"):
        shutil.copy(EXAMPLE / f, root / f)
    aerosid.write_csv(root / "data" / "sensors_3211.csv", flight.data)
    return root / "compatibility.toml"


@pytest.fixture(scope="module")
def truth():
    fl = _flight_module()
    return {"ax_bias": fl.OFFSETS["ax"], "az_bias": fl.OFFSETS["az"], "q_bias": fl.OFFSETS["q"],
            "theta_bias": fl.OFFSETS["theta"], "wA_bias": fl.OFFSETS["w_A"],
            "uA_scale": fl.SCALE["u_A"], "gps_delay": fl.GPS_DELAY}


@pytest.fixture(scope="module")
def imu_noise():
    """The process noise the IMU's white noise puts on u, w, θ: σ √Δt (ax; az and the
    gyro's noise times u0 through q u in dw/dt; the gyro)."""
    fl = _flight_module()
    n, root_dt = fl.NOISE, fl.DT ** 0.5
    return {"F_u": n["ax"] * root_dt, "F_w": math.hypot(n["az"], 9.5 * n["q"]) * root_dt,
            "F_theta": n["q"] * root_dt}


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    """Case files on the noise-free sensor flight and on the noisy one for each seed."""
    fl = _flight_module()
    root = tmp_path_factory.mktemp("compatibility")
    sensors = fl.FLIGHTS["sensors_3211"]
    cases = {"clean": _case_folder(root / "clean",
                                   fl.simulate_flight(**{**sensors, "noise": False}))}
    for seed in SEEDS:
        cases[seed] = _case_folder(root / f"seed{seed}",
                                   fl.simulate_flight(**{**sensors, "seed": seed}))
    return cases


@pytest.mark.slow
def test_noise_free_flight_recovers_every_error(flights, truth, imu_noise):
    """Without sensor noise the output-error stage recovers the biases, the anemometer
    scale factor and the GPS latency of the simulation to 2e-4 (the kinematics and the
    Padé delay are exact); the filter-error stage then finds next to no process noise
    (below 2 % of the IMU's) and keeps every error within 3 of its bounds."""
    run = run_case(load_case(flights["clean"]), colored_bounds=False)
    oe, fe = (s.result for s in run.stages)
    assert [s.method for s in run.stages] == ["output_error", "filter_error"]
    assert oe.converged, oe.message
    for n, v in truth.items():
        assert oe.values[n] == pytest.approx(v, rel=2e-4), n
    assert fe.converged, fe.message
    for n, v in imu_noise.items():
        assert abs(fe.values[n]) < 0.02 * v, n
    z = {n: (fe.values[n] - v) / fe.std[n] for n, v in truth.items()}
    assert max(abs(v) for v in z.values()) < 3.0, z


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_noisy_flight_every_error_within_3_cramer_rao_bounds(flights, truth, imu_noise, seed):
    """With the IMU's noise (0.02 m/s², 0.1°/s) integrating into u, w, θ, filter error
    puts every instrument error and the GPS latency within 3 Cramér–Rao bounds of the
    simulated truth, and the process noise it finds is the IMU's (within a factor 2)."""
    run = run_case(load_case(flights[seed]), colored_bounds=False)
    r = run.result
    assert r.method == "filter_error" and r.converged, r.message
    z = {n: (r.values[n] - v) / r.std[n] for n, v in truth.items()}
    assert max(abs(v) for v in z.values()) < 3.0, z
    for n, v in imu_noise.items():
        assert 0.5 * v < abs(r.values[n]) < 2.0 * v, (n, r.values[n], v)
