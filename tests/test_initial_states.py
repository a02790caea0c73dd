"""Initial states mixing given values and measured ones, per state."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.errors import EstimationError
from aerosid.estimation.problem import initial_state_values
from aerosid.models.library import hfb320_longitudinal

STATES = ("V", "alpha", "theta", "q")


@pytest.fixture(scope="module")
def flight():
    t = np.arange(5) * 0.1
    return FlightData.from_arrays(t, {"V": 100 + t, "alpha": 0.1 + t, "theta": 0.2 + t,
                                      "q": 0.01 + t, "q_filt": 0.02 + t, "de": 0 * t,
                                      "thrust": 0 * t, "qdot": 0 * t, "ax": 0 * t, "az": 0 * t})


def _x0(x0, d):
    model = hfb320_longitudinal()
    return initial_state_values(x0, model, d, model.outputs, 0).tolist()


def test_dict_mixes_values_measured_and_channels(flight):
    assert _x0({"V": 106.0, "alpha": "measured", "q": "q_filt"}, flight) == [
        106.0, 0.1, 0.2, 0.02]  # theta left out: measured too


def test_list_mixes_values_and_measured(flight):
    assert _x0([106.0, "measured", 0.1, "measured"], flight) == [106.0, 0.1, 0.1, 0.01]
    assert _x0([[106.0, "measured", 0.1, "measured"]], flight)[0] == 106.0  # per maneuver


def test_mixed_x0_errors_name_the_state(flight):
    with pytest.raises(EstimationError, match="unknown state"):
        _x0({"beta": 0.0}, flight)
    with pytest.raises(EstimationError, match="4 states"):
        _x0([106.0, "measured"], flight)
    with pytest.raises(EstimationError, match="state 'q'.*no channel 'gyro'"):
        _x0({"q": "gyro"}, flight)
