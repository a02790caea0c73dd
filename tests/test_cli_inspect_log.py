"""``aerosid inspect`` on PX4 and ArduPilot logs: topics, channels, segments, --plot."""

from __future__ import annotations

import json

import pytest

from aerosid.cli import main
from conftest import shared_file


def test_inspect_ulog_json(capsys):
    path = shared_file("px4/pyulog_sample_px4_events_sitl_v1.15.ulg")
    assert main(["inspect", str(path), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["firmware"] == "PX4" and s["version"] == "v1.15.0"
    assert s["topics"]["vehicle_torque_setpoint"]["n_samples"] == 1558
    assert s["topics"]["vehicle_angular_velocity"]["rate"] == pytest.approx(50.03, rel=1e-3)
    assert s["channels"]["de"] == "vehicle_torque_setpoint.xyz[1]"
    assert s["channels"]["alpha"] == "derived"
    assert s["aligned"]["rate"] == pytest.approx(s["topics"]["vehicle_angular_velocity"]["rate"])
    modes = [seg for seg in s["segments"] if seg["label"].startswith("mode")]
    assert [m["label"] for m in modes] == ["mode = 4", "mode = 17", "mode = 5"]


def test_inspect_dataflash_table_and_plot(capsys, tmp_path):
    pytest.importorskip("pymavlink")
    path = shared_file("ardupilot/pymavlink_test_arduplane_3.8.2.BIN")
    png = tmp_path / "log.png"
    assert main(["inspect", str(path), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "ArduPilot v3.8.2" in out and "IMU[1]" in out and "NKQ1.Q1" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
