"""Case files on records with time gaps, jitter, and flight logs: pipeline steps, typed errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerosid import FlightData
from aerosid.cli import main
from aerosid.io.writers import write_csv
from aerosid.testing import SHORT_PERIOD_TRUTH, short_period_problem
from conftest import shared_file

CASE = """
name = "short period, {what}"
[data]
files = ["flight.csv"]
[model]
source = "aerosid.models.library:short_period"
[parameters]
{start}
[initial_state]
values = "measured"
[method]
name = "output_error"
{pipeline}
"""


def _case(tmp_path, data: FlightData, what: str, pipeline: str = "") -> str:
    write_csv(tmp_path / "flight.csv", data)
    start = "\n".join(f"{k} = {0.8 * v!r}" for k, v in SHORT_PERIOD_TRUTH.items())
    path = tmp_path / "case.toml"
    path.write_text(CASE.format(what=what, start=start, pipeline=pipeline), encoding="utf-8")
    return str(path)


def _units(d: FlightData) -> dict[str, str]:
    return {n: d.channel(n).unit for n in d.names}


@pytest.fixture(scope="module")
def gappy():
    """Two short-period maneuvers glued into one record with a 3-s hole in the time axis."""
    sp = short_period_problem(4, n_maneuvers=2)
    a, b = sp.data
    shifted = FlightData.from_arrays(b.time + a.time[-1] + 3.0,
                                     {n: b[n] for n in b.names}, units=_units(a))
    return FlightData.from_arrays(np.concatenate([a.time, shifted.time]),
                                  {n: np.concatenate([a[n], shifted[n]]) for n in a.names},
                                  units=_units(a))


def test_a_gap_is_a_typed_error_naming_the_time(tmp_path, gappy, capsys):
    assert main(["run", _case(tmp_path, gappy, "gap"), "--quiet", "--no-report"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gap" in err and "12" in err


def test_split_at_gaps_step_makes_two_maneuvers_that_recover_truth(tmp_path, gappy, capsys):
    case = _case(tmp_path, gappy, "split", '[[pipeline]]\nstep = "split_at_gaps"\n')
    assert main(["run", case, "--json", "--no-report", "--output", str(tmp_path / "o")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["converged"] and len(d["data_labels"]) == 2
    for name in ("Z_alpha", "M_alpha", "M_q", "M_de"):
        p = d["parameters"][name]
        assert abs(p["value"] - SHORT_PERIOD_TRUTH[name]) < 3 * p["std"], name
    record = json.loads((tmp_path / "o" / "result.json").read_text())
    assert record["case"]["pipeline"][0]["step"] == "split_at_gaps"


def test_jittered_time_stamps_need_the_regrid_step(tmp_path, capsys):
    d = short_period_problem(5).data[0]
    t = d.time + np.random.default_rng(0).uniform(-0.1, 0.1, d.n_samples) * 0.02
    t[0], t[-1] = d.time[0], d.time[-1]
    jittered = FlightData.from_arrays(t, {n: d[n] for n in d.names}, units=_units(d))
    assert main(["run", _case(tmp_path, jittered, "jitter"), "--quiet", "--no-report"]) == 2
    assert "jitter" in capsys.readouterr().err
    case = _case(tmp_path, jittered, "regrid", '[[pipeline]]\nstep = "regrid"\n')
    assert main(["run", case, "--json", "--no-report", "--output", str(tmp_path / "o")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["converged"]
    assert abs(out["parameters"]["M_q"]["value"] - SHORT_PERIOD_TRUTH["M_q"]) < \
        3 * out["parameters"]["M_q"]["std"]


def test_a_flight_log_in_a_case_is_aligned_to_one_maneuver():
    from aerosid.cases.data import read_case_data
    from aerosid.cases.schema import DataFile

    path = shared_file("px4/pyulog_sample_log_small_vtol.ulg")
    (d,) = read_case_data([DataFile(path, t_start=1.0, t_end=5.0)])
    assert isinstance(d, FlightData)
    assert {"p", "q", "r", "ax", "phi"} <= set(d.names)
    assert d.time[0] >= 1.0 and d.time[-1] <= 5.0
    d.check_uniform()
