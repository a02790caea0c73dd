"""Alignment of asynchronous topics: exact linear interpolation, zero-order hold,
anti-aliasing (a 40 Hz tone must not fold into a 50 Hz grid), quaternion sign flips,
derived kinematics; segments (mode runs, excitation detector)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.errors import ChannelError, TimeVectorError
from aerosid.io.flightlog import FlightLog, Topic
from aerosid.preprocess import kinematics as k
from aerosid.preprocess.align import align
from aerosid.preprocess.segments import detect_excitation, segments_by_value, time_window
from conftest import shared_file


def _log(p_values=None, seed=0):
    """A synthetic PX4 v1.15 log: rates 250 Hz, accel 100 Hz (jittered), attitude 50 Hz
    with random quaternion sign flips, status with mode steps."""
    rng = np.random.default_rng(seed)
    t_p = np.arange(0, 10, 1 / 250)
    p = np.sin(2 * np.pi * 1.0 * t_p) if p_values is None else p_values(t_p)
    t_a = np.sort(np.arange(0.01, 10, 0.01) + rng.uniform(-2e-3, 2e-3, 999))
    t_q = np.arange(0, 10, 0.02)
    q = k.euler_to_quaternion(0.1, 0.2, 0.8 * t_q - 3.0)
    q *= np.where(rng.random(t_q.size) < 0.3, -1.0, 1.0)[:, None]
    t_s = np.array([0.0, 3.0, 6.5])
    topics = (
        Topic("vehicle_angular_velocity", 0, t_p,
              {"xyz[0]": p, "xyz[1]": 0 * p, "xyz[2]": 0 * p}),
        Topic("vehicle_acceleration", 0, t_a,
              {"xyz[0]": 2.0 + 0.5 * t_a, "xyz[1]": 0 * t_a, "xyz[2]": -9.8 + 0 * t_a}),
        Topic("vehicle_attitude", 0, t_q, {f"q[{i}]": q[:, i].astype(np.float32)
                                           for i in range(4)}),
        Topic("vehicle_status", 0, t_s, {"nav_state": np.array([2, 17, 4], dtype=np.uint8)}),
    )
    return FlightLog("synthetic.ulg", "PX4", (1, 15, 0), topics, {"duration": 10.0})


def test_linear_hold_and_default_rate():
    d = align(_log(), channels=["p", "ax", "mode"])
    assert d.metadata["alignment"]["rate"] == pytest.approx(250.0, rel=1e-9)
    assert d.is_uniform
    assert d.time[0] >= 0.01 - 2e-3 and d.time[-1] <= 9.99 + 2e-3
    np.testing.assert_allclose(d["ax"], 2.0 + 0.5 * d.time, atol=1e-12)   # linear is exact
    expected = np.where(d.time < 3.0, 2, np.where(d.time < 6.5, 17, 4))
    np.testing.assert_array_equal(d["mode"], expected)
    how = d.metadata["alignment"]["interpolation"]
    assert how == {"p": "linear", "ax": "linear", "mode": "hold"}
    assert d.channel("ax").source_name == "vehicle_acceleration.xyz[0]"


def test_anti_aliasing_before_downsampling():
    tone = lambda t: np.sin(2 * np.pi * 2.0 * t) + np.sin(2 * np.pi * 40.0 * t)
    log = _log(tone)
    d = align(log, channels=["p"], rate=50.0)
    raw = align(log, channels=["p"], rate=50.0, anti_alias=False)
    assert d.metadata["alignment"]["interpolation"]["p"] == "anti-aliased"
    inner = (d.time > 1) & (d.time < 9)
    slow = np.sin(2 * np.pi * 2.0 * d.time)
    # without the filter the 40 Hz tone folds to 10 Hz at full amplitude
    assert np.max(np.abs(raw["p"] - slow)[inner]) > 0.9
    assert np.max(np.abs(d["p"] - slow)[inner]) < 0.02


def test_quaternion_sign_flips_and_derived_euler():
    d = align(_log(), channels=["q0", "q1", "q2", "q3", "phi", "theta", "psi"])
    q = d.matrix(["q0", "q1", "q2", "q3"])
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0.99)   # continuous: no flips left
    np.testing.assert_allclose(d["phi"], 0.1, atol=1e-6)
    np.testing.assert_allclose(d["theta"], 0.2, atol=1e-6)
    np.testing.assert_allclose(np.unwrap(d["psi"]), 0.8 * d.time - 3.0, atol=1e-5)


def test_window_and_errors():
    d = align(_log(), channels=["p"], t_start=2.0, t_end=4.0, rate=100)
    assert d.time[0] == pytest.approx(2.0) and d.time[-1] == pytest.approx(4.0)
    with pytest.raises(ChannelError, match="V.*airspeed_validated"):
        align(_log(), channels=["p", "V"])
    with pytest.raises(ChannelError, match="alpha.*lacks vn"):
        align(_log(), channels=["alpha"])
    with pytest.raises(TimeVectorError, match="overlap"):
        align(_log(), channels=["p"], t_start=20.0)


def test_shared_log_downsampled_matches_pyulog():
    from aerosid import read

    log = read(shared_file("px4/pyulog_sample_log_small_vtol.ulg"))
    d = align(log, channels=["p", "ax", "de", "vtol_state", "phi"], rate=100.0)
    how = d.metadata["alignment"]["interpolation"]
    assert how["ax"] == "anti-aliased" and how["vtol_state"] == "hold"   # 200 Hz -> 100 Hz
    de = log["de"]
    # de is a doublet (range 0.16): the anti-aliased value follows plain interpolation,
    # differing only at its steep edges (band-limited to 40 Hz)
    diff = d["de"] - np.interp(d.time, de.time, de.values)
    assert np.sqrt(np.mean(diff**2)) < 3e-3 and np.max(np.abs(diff)) < 0.03
    assert np.all(d["vtol_state"] == 3)


def test_segments():
    rng = np.random.default_rng(1)
    t = np.arange(0, 120, 0.02)
    de = 0.05 + 0.01 * rng.standard_normal(t.size)
    on = (t > 30) & (t < 37)
    de[on] += 0.2 * np.sign(np.sin(np.pi * (t[on] - 30)))
    mode = np.where(t < 60, 1.0, 4.0)
    d = FlightData.from_arrays(t, {"de": de, "mode": mode})
    segs = detect_excitation(d, ["da", "de"])
    assert len(segs) == 1
    s = segs[0]
    assert 29.0 < s.t_start <= 30.0 and 37.0 <= s.t_end < 38.0
    assert s.label == "excitation: de" and s.score > 4
    runs = segments_by_value(d, "mode", labels={4.0: "fixed wing"})
    assert [(r.label, r.t_start) for r in runs] == [("mode = 1", 0.0), ("fixed wing", 60.0)]
    assert time_window(30, 37).apply(d).duration == pytest.approx(7.0)
    with pytest.raises(ChannelError, match="none of the inputs"):
        detect_excitation(d, ["da"])
