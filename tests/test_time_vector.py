"""Gaps and jitter in the time vector: found, named, and never integrated silently.

The FVSysID aileron/rudder files jump from 80.08 s to 110.16 s (a 30 s gap in a
0.04 s record) and SIDPAC's dca_lat has jittered time stamps; neither file is in
../shared/data, so the same defects are built into the real ATTAS and HFB-320
records: ATTAS elevator maneuvers 1 and 2 joined with a 30.08 s jump, and HFB-320
time stamps moved by a seeded 1 % jitter.
"""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData, SamplingError, TimeVectorError
from aerosid.data import check_uniform_time, step_defect
from aerosid.errors import OptionError
from aerosid.estimation.output_error import output_error
from aerosid.io import read
from aerosid.models.library import short_period
from aerosid.models.simulate import simulate
from conftest import shared_file


@pytest.fixture(scope="module")
def attas():
    return [read(shared_file(f"fvsysid/fAttasElv{k}.mat"), preset="fvsysid-attas")
            for k in (1, 2)]


@pytest.fixture(scope="module")
def jumped(attas):
    """Both ATTAS maneuvers in one record, the second 30.04 s later than logged."""
    a, b = attas
    t = np.r_[a.time, b.time + 30.04]
    return FlightData(t, np.r_[a.values, b.values], a.channels, dict(a.metadata))


@pytest.fixture(scope="module")
def hfb_jitter():
    d = read(shared_file("fvsysid/hfb320_1_10.asc"), preset="fvsysid-hfb320")
    t = d.time + np.random.default_rng(3).uniform(-1e-3, 1e-3, d.n_samples)
    return FlightData(t, d.values, d.channels, dict(d.metadata))


def test_real_records_pass_the_uniform_check():
    for rel, preset in (("fvsysid/hfb320_1_10.asc", "fvsysid-hfb320"),
                        ("fvsysid/fAttasElv1.mat", "fvsysid-attas"),
                        ("sidpac/totter_f1_017_data.mat", "sidpac-standard"),
                        ("sidpac/oe_lon_demo_data.mat", "sidpac-standard")):
        d = read(shared_file(rel), preset=preset)
        assert d.check_uniform() == pytest.approx(d.dt, rel=1e-6)
        assert d.is_uniform


def test_gap_names_file_time_and_size(jumped):
    with pytest.raises(SamplingError, match=r"fAttasElv1\.mat: gap in the time vector: 30\.08 s "
                       r"from t = 25 s to t = 55\.08 s \(samples 625 and 626\), 752 times the "
                       r"median step 0\.04 s"):
        jumped.check_uniform()
    assert not jumped.is_uniform


def test_output_error_refuses_the_gap_and_the_split_gives_the_maneuvers(jumped, attas):
    model = short_period()
    with pytest.raises(SamplingError, match="gap in the time vector: 30.08 s"):
        output_error(model, jumped, inputs={"de": "de"}, outputs={"alpha": "alpha", "q": "q"})
    pieces = jumped.split_at_gaps()
    assert [p.n_samples for p in pieces] == [626, 626]
    np.testing.assert_array_equal(pieces[0].values, attas[0].values)
    np.testing.assert_allclose(pieces[1].time - 30.04, attas[1].time, rtol=0, atol=1e-12)
    assert dict(pieces[1].metadata["segment"]) == {"index": 2, "of": 2, "gap_factor": 1.5,
                                                  "dropped_samples": 0}
    assert all(p.is_uniform for p in pieces)


def test_jitter_is_refused_at_every_integrating_front_door_and_regrid_fixes_it(hfb_jitter):
    with pytest.raises(SamplingError, match=r"hfb320_1_10\.asc: time step not uniform: the step "
                       r".* deviates .*% from the median step 0\.1000\d+ s \(\d+ step\(s\) "
                       r"beyond the tolerance 0\.1 %\)"):
        hfb_jitter.check_uniform()
    model = short_period()
    u = np.zeros((hfb_jitter.n_samples, model.n_inputs))
    with pytest.raises(SamplingError, match="simulate: time step not uniform"):
        simulate(model, hfb_jitter.time, u)
    regridded = hfb_jitter.regrid()
    assert regridded.is_uniform
    info = regridded.metadata["regrid"]
    assert info["dt"] == pytest.approx(0.1, abs=2e-5) and info["method"] == "linear"
    assert 0.01 < info["max_step_deviation_before"] < 0.021
    # the interpolated channels stay within the jitter's effect on the record
    q = np.interp(regridded.time, hfb_jitter.time, hfb_jitter["q"])
    np.testing.assert_allclose(regridded["q"], q)


def test_regrid_refuses_gaps_unless_asked(jumped):
    with pytest.raises(SamplingError, match="regrid: gap in the time vector"):
        jumped.regrid()
    assert jumped.regrid(0.04, across_gaps=True).n_samples == 2003


def test_thresholds_are_validated_and_documented_defaults_hold():
    t = np.r_[0.0, 0.1, 0.2, 0.349, 0.449]  # a step of 1.49 median steps: jitter, not a gap
    assert step_defect(t).kind == "jitter"
    assert step_defect(np.r_[t[:3], 0.351, 0.451]).kind == "gap"
    assert step_defect(np.arange(5) * 0.1 + np.r_[0, 0, 0, 9e-5, 0]) is None
    for bad in ({"gap_factor": 1.0}, {"gap_factor": np.inf}, {"jitter_tol": 0.0},
                {"jitter_tol": np.nan}, {"jitter_tol": 0.6}):
        with pytest.raises(OptionError):
            check_uniform_time(t, **bad)
    with pytest.raises(TimeVectorError, match="overflows"):
        FlightData([-1e308, 1e308], [0.0, 1.0], ("x",))
