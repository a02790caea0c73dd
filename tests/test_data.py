"""FlightData invariants: time checks, immutability, slicing, resampling, pandas, pickling."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aerosid.data import Channel, FlightData
from aerosid.errors import ChannelError, OptionError, TimeVectorError


def make(n=11, dt=0.1, t0=0.0):
    t = t0 + dt * np.arange(n)
    return FlightData.from_arrays(
        t, {"alpha": np.sin(t), "q": np.cos(t)}, units={"alpha": "rad", "q": "rad/s"},
        metadata={"source": "test", "constants": {"S": 30.0}},
    )


def test_basic_properties():
    d = make()
    assert d.n_samples == 11 and len(d) == 11
    assert d.dt == pytest.approx(0.1)
    assert d.duration == pytest.approx(1.0)
    assert d.names == ("alpha", "q") and d.units == ("rad", "rad/s")
    assert d.is_uniform
    assert d.time.dtype == np.float64
    np.testing.assert_allclose(d.matrix(["q", "alpha"])[:, 0], np.cos(d.time))


@pytest.mark.parametrize(
    ("time", "match"),
    [
        ([0.0, 0.1, 0.1, 0.3], "duplicate time stamp 0.1 at sample 2, row 3"),
        ([0.0, 0.2, 0.1, 0.3], "decreasing"),
        ([0.0, np.nan, 0.2, 0.3], "not finite at sample 1"),
        ([0.0], "at least 2 samples"),
        ([[0.0, 0.1], [0.2, 0.3]], "1-D"),
    ],
)
def test_rejects_bad_time(time, match):
    n = np.size(time) if np.ndim(time) == 1 else 2
    with pytest.raises(TimeVectorError, match=match):
        FlightData(time, np.zeros((n, 1)), ("x",))


def test_rejects_bad_values():
    t = np.arange(4) * 0.1
    with pytest.raises(ChannelError, match="shape"):
        FlightData(t, np.zeros((3, 1)), ("x",))
    with pytest.raises(ChannelError, match="2 value columns but 1 channel"):
        FlightData(t, np.zeros((4, 2)), ("x",))
    with pytest.raises(ChannelError, match="duplicate channel name"):
        FlightData(t, np.zeros((4, 2)), ("x", "x"))
    v = np.zeros((4, 1))
    v[2, 0] = np.nan
    with pytest.raises(ChannelError, match=r"'x' has 1 non-finite value\(s\), first at sample 2"):
        FlightData(t, v, ("x",))
    kept = FlightData(t, v, ("x",), allow_nonfinite=True)
    assert np.isnan(kept["x"][2])


def test_unknown_channel_is_typed():
    with pytest.raises(ChannelError, match="no channel 'beta'; available: alpha, q"):
        make()["beta"]


def test_immutable():
    d = make()
    with pytest.raises(ValueError):
        d.time[0] = 5.0
    with pytest.raises(ValueError):
        d["q"][0] = 5.0
    with pytest.raises(AttributeError):
        d.time = np.zeros(3)
    with pytest.raises(TypeError):
        d.metadata["source"] = "x"
    with pytest.raises(TypeError):
        d.metadata["constants"]["S"] = 1.0


def test_input_arrays_are_copied():
    t = np.arange(5) * 0.1
    v = np.ones((5, 1))
    d = FlightData(t, v, ("x",))
    v[0, 0] = 7.0
    t[0] = -1.0
    assert d["x"][0] == 1.0 and d.time[0] == 0.0


def test_is_uniform_tolerates_jitter_not_dropouts():
    t = np.arange(11) * 0.1
    jitter = t + np.array([0, 1, -1, 0, 1, 0, -1, 0, 1, 0, 0]) * 1e-5
    assert FlightData(jitter, np.zeros(11), ("x",)).is_uniform
    dropped = np.delete(t, 5)
    assert not FlightData(dropped, np.zeros(10), ("x",)).is_uniform


def test_select_rename_with_channels():
    d = make()
    s = d.select(["q"])
    assert s.names == ("q",) and s.units == ("rad/s",)
    r = d.rename({"alpha": "a"})
    assert r.names == ("a", "q") and r.channel("a").unit == "rad"
    w = d.with_channels({"qq": 2 * d["q"]}, units={"qq": "rad/s"})
    np.testing.assert_allclose(w["qq"], 2 * d["q"])
    assert d.names == ("alpha", "q")  # original unchanged
    with pytest.raises(ChannelError, match="5 samples, data has 11"):
        d.with_channels({"bad": np.zeros(5)})


def test_slice_inclusive():
    d = make(n=101, dt=0.1)
    s = d.slice(2.0, 3.0)
    assert s.n_samples == 11
    assert s.time[0] == pytest.approx(2.0) and s.time[-1] == pytest.approx(3.0)
    np.testing.assert_array_equal(s["alpha"], d["alpha"][20:31])
    with pytest.raises(TimeVectorError, match="fewer than 2 samples"):
        d.slice(50.0, 60.0)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.01, 1.0), st.integers(3, 200), st.floats(-100, 100), st.floats(0.003, 2.0)
)
def test_resample_keeps_time_range(dt, n, t0, new_dt):
    d = make(n=n, dt=dt, t0=t0)
    if new_dt > d.duration:
        with pytest.raises(TimeVectorError, match="exceeds the record length"):
            d.resample(new_dt)
        return
    r = d.resample(new_dt)
    assert r.time[0] == d.time[0]
    assert r.time[-1] <= d.time[-1] + 1e-9 * new_dt
    assert r.time[-1] > d.time[-1] - new_dt * (1 + 1e-9)
    np.testing.assert_allclose(np.diff(r.time), new_dt, rtol=1e-9)
    assert r.names == d.names and r.units == d.units


def test_resample_linear_and_cubic_values():
    d = make(n=201, dt=0.01)
    lin = d.resample(0.025)
    np.testing.assert_allclose(lin["alpha"], np.sin(lin.time), atol=2e-5)
    cub = d.resample(0.025, method="cubic")
    np.testing.assert_allclose(cub["alpha"], np.sin(cub.time), atol=1e-8)
    with pytest.raises(TimeVectorError):
        d.resample(-0.1)
    with pytest.raises(OptionError, match="'linear' or 'cubic'"):
        d.resample(0.1, method="spline")


def test_pandas_round_trip():
    pytest.importorskip("pandas")
    d = make()
    frame = d.to_pandas()
    assert list(frame.columns) == ["alpha", "q"]
    back = FlightData.from_pandas(frame)
    np.testing.assert_array_equal(back.time, d.time)
    np.testing.assert_array_equal(back.values, d.values)
    assert back.units == d.units
    assert back.metadata["source"] == "test"


def test_pickle_and_deepcopy():
    d = make()
    for e in (pickle.loads(pickle.dumps(d)), copy.deepcopy(d)):
        np.testing.assert_array_equal(e.values, d.values)
        assert e.channels == d.channels
        assert e.metadata["constants"]["S"] == 30.0
        assert not e.values.flags.writeable


def test_channel_objects_and_strings():
    t = np.arange(3) * 1.0
    d = FlightData(t, np.zeros((3, 2)), (Channel("a", "m", "ft", "col 2"), "b"))
    assert d.channel("a").source_unit == "ft"
    assert d.channel("b") == Channel("b")
