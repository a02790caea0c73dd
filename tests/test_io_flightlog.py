"""PX4 ULog and ArduPilot DataFlash readers: golden values of the shared logs, checked
against pyulog / pymavlink directly, and the v1.11 vs v1.15 topic maps."""

from __future__ import annotations

import numpy as np
import pytest

import aerosid
from aerosid.errors import ChannelError, DataFileError, DependencyError, OptionError
from conftest import shared_file

VTOL = "px4/pyulog_sample_log_small_vtol.ulg"
V115 = "px4/pyulog_sample_px4_events_sitl_v1.15.ulg"
APM = "ardupilot/pymavlink_test_arduplane_3.8.2.BIN"


@pytest.fixture(scope="module")
def vtol():
    return aerosid.read(shared_file(VTOL))


@pytest.fixture(scope="module")
def v115():
    return aerosid.read(shared_file(V115))


@pytest.fixture(scope="module")
def apm():
    pytest.importorskip("pymavlink")
    return aerosid.read(shared_file(APM))


def _pyulog(path, topic, multi_id=0):
    from pyulog import ULog

    u = ULog(str(path), [topic])
    d = u.get_dataset(topic, multi_id)
    return u, d.data


def test_versions_and_firmware(vtol, v115, apm):
    assert (vtol.firmware, vtol.version) == ("PX4", (1, 11, 2))
    assert v115.version == (1, 15, 0)
    assert (apm.firmware, apm.version, apm.metadata["vehicle"]) == ("ArduPilot", (3, 8, 2),
                                                                   "ArduPlane")


@pytest.mark.parametrize("name, topic, n, rate", [
    ("vtol", "vehicle_angular_velocity", 1812, 278.68),
    ("vtol", "actuator_controls_0", 1812, 278.68),
    ("vtol", "airspeed", 595, 91.3),
    ("vtol", "sensor_combined", 1298, 199.7),
    ("v115", "vehicle_angular_velocity", 1558, 50.03),
    ("v115", "vehicle_torque_setpoint", 1558, 50.03),
    ("v115", "vehicle_acceleration", 624, 20.0),
])
def test_sample_counts_and_rates(name, topic, n, rate, request):
    log = request.getfixturevalue(name)
    t = log.topic(topic)
    assert t.n_samples == n
    assert t.rate == pytest.approx(rate, rel=2e-3)


def test_values_against_pyulog(vtol):
    u, raw = _pyulog(vtol.source, "vehicle_angular_velocity")
    p = vtol["p"]
    np.testing.assert_array_equal(p.values, raw["xyz[0]"].astype(float))
    np.testing.assert_allclose(p.time, (raw["timestamp"] - u.start_timestamp) * 1e-6,
                               rtol=0, atol=1e-12)
    assert p.source == "vehicle_angular_velocity.xyz[0]"
    _, att = _pyulog(vtol.source, "vehicle_attitude")
    np.testing.assert_array_equal(vtol["q2"].values, att["q[2]"])
    # multi-instance raw access
    _, bat1 = _pyulog(vtol.source, "battery_status", 1)
    np.testing.assert_array_equal(vtol["battery_status[1].voltage_v"].values, bat1["voltage_v"])
    assert vtol.topic("battery_status", 1).key == "battery_status[1]"


def test_v111_topic_map(vtol):
    """v1.11: controls from actuator_controls_0/1, acceleration and airspeed topics."""
    src = {n: vtol.source_of(n) for n in ("da", "dt", "da_fw", "ax", "V", "vtol_state", "wn")}
    assert src == {"da": "actuator_controls_0.control[0]", "dt": "actuator_controls_0.control[3]",
                   "da_fw": "actuator_controls_1.control[0]",
                   "ax": "sensor_combined.accelerometer_m_s2[0]",
                   "V": "airspeed_validated.true_airspeed_m_s",
                   "vtol_state": vtol.standard_channels["vtol_state"].sources[1].key,
                   "wn": "wind_estimate.windspeed_north"}
    # bench log, multicopter mode: vtol_in_rw_mode -> state 3
    assert set(np.unique(vtol["vtol_state"].values)) == {3.0}
    with pytest.raises(ChannelError, match=r"motor0.*actuator_motors\.control\[0\].*v1\.14"):
        vtol.channel("motor0")


def test_v115_topic_map(v115):
    """v1.15: torque/thrust setpoints, vehicle_acceleration, actuator_motors."""
    assert v115.source_of("de") == "vehicle_torque_setpoint.xyz[1]"
    assert v115.source_of("ax") == "vehicle_acceleration.xyz[0]"
    assert v115.source_of("pdot") == "vehicle_angular_velocity.xyz_derivative[0]"
    assert v115.source_of("motor3") == "actuator_motors.control[3]"
    assert "motor4" not in v115.channels()          # unused outputs are NaN
    _, thr = _pyulog(v115.source, "vehicle_thrust_setpoint")
    expected = np.linalg.norm([thr[f"xyz[{i}]"].astype(float) for i in range(3)], axis=0)
    np.testing.assert_allclose(v115["dt"].values, expected, rtol=1e-12)
    assert v115["dt"].values.max() > 0.3            # it flew
    with pytest.raises(ChannelError) as err:
        v115.channel("V")
    assert "airspeed_validated.true_airspeed_m_s" in str(err.value)
    assert "airspeed.true_airspeed_m_s" in str(err.value)


def test_dataflash_against_pymavlink(apm):
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(apm.source)
    imu2, att, aetr = [], [], []
    while (m := conn.recv_match(type=["IMU2", "ATT", "AETR"])) is not None:
        {"IMU2": imu2, "ATT": att, "AETR": aetr}[m.get_type()].append(m)
    assert apm.topic("IMU", 1).n_samples == len(imu2) == 45
    np.testing.assert_array_equal(apm["IMU[1].GyrX"].values, [m.GyrX for m in imu2])
    np.testing.assert_allclose(apm["theta"].values, np.deg2rad([m.Pitch for m in att]))
    np.testing.assert_allclose(apm["da"].values, [m.Ail / 4500 for m in aetr])
    t0 = apm.metadata["time_origin_us"]
    np.testing.assert_allclose(apm["phi"].time, [(m.TimeUS - t0) * 1e-6 for m in att],
                               atol=1e-9)
    src = {n: apm.source_of(n) for n in ("p", "q0", "vn", "wn", "mode", "V_bat")}
    assert src == {"p": "IMU.GyrX", "q0": "NKQ1.Q1", "vn": "NKF1.VN", "wn": "NKF2.VWN",
                   "mode": "MODE.ModeNum", "V_bat": "BAT.Volt"}


def test_errors(vtol, tmp_path):
    with pytest.raises(ChannelError, match="no field 'nope'"):
        vtol["vehicle_attitude.nope"]
    with pytest.raises(ChannelError, match="no topic 'nope"):
        vtol["nope.x"]
    with pytest.raises(ChannelError, match="derived"):
        vtol.channel("alpha")
    with pytest.raises(OptionError, match="preset"):
        aerosid.read(vtol.source, preset="sidpac-standard")
    bad = tmp_path / "x.ulg"
    bad.write_bytes(b"not a ulog at all" * 10)
    with pytest.raises(DataFileError, match="x.ulg"):
        aerosid.read(bad)


def test_missing_pymavlink_names_the_extra(monkeypatch, tmp_path):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name.startswith("pymavlink"):
            raise ImportError("no pymavlink")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    f = tmp_path / "x.bin"
    f.write_bytes(b"\xa3\x95" * 10)
    with pytest.raises(DependencyError, match=r"aerosid\[mavlink\]"):
        aerosid.read(f)


def test_other_topics_are_parsed_on_first_access():
    """By default only the standard-channel topics are parsed at once; any other topic
    comes on first access, equal to pyulog's, and the full topic list to topics='all'."""
    path = shared_file(V115)
    log = aerosid.read(path)
    assert object.__getattribute__(log, "rest") is not None      # nothing more parsed yet
    assert log["p"].n_samples == log.topic("vehicle_angular_velocity").n_samples
    assert object.__getattribute__(log, "rest") is not None      # standard channels: no pass
    _, raw = _pyulog(path, "cpuload")
    np.testing.assert_array_equal(log["cpuload.load"].values, raw["load"].astype(float))
    assert object.__getattribute__(log, "rest") is None
    full = aerosid.read(path, topics="all")
    assert sorted(t.key for t in log.topics) == sorted(t.key for t in full.topics)
    assert log.summary()["topics"] == full.summary()["topics"]
    with pytest.raises(OptionError, match="'standard' or 'all'"):
        aerosid.read(path, topics="most")
