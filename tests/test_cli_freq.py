"""``aerosid freq``: the CLI writes what the library computes (CSV, JSON, figure)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy import signal

from aerosid.cli import main
from aerosid.data import FlightData
from aerosid.estimation.frequency import frequency_response
from aerosid.io import read
from aerosid.io.writers import write_csv


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 60.0, 0.02)
    de = np.deg2rad(2.0) * signal.chirp(t, 0.05, 60.0, 3.0, method="logarithmic")
    q = signal.lsim(([-9.0, -3.0], [1.0, 3.2, 6.0]), de, t)[1]
    data = FlightData.from_arrays(t, {"de": de, "q": q + 1e-4 * rng.standard_normal(t.size)},
                                  units={"de": "rad", "q": "rad/s"})
    return write_csv(tmp_path_factory.mktemp("freq") / "sweep.csv", data)


def test_freq_writes_the_library_response(sweep_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["freq", str(sweep_file), "--input", "de", "--output", "q", "--band", "0.1",
                 "2", "--points", "30", "--window", "20", "10", "--tf", "1", "2", "--delay",
                 "0.2", "-o", str(out)]) == 0
    assert "loest" in capsys.readouterr().out
    ref = frequency_response(read(sweep_file), ["de"], ["q"], band=(0.1, 2.0), points=30,
                             window_s=(20.0, 10.0))
    with open(out / "response.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["frequency_hz", "q/de magnitude_db", "q/de phase_deg"]
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(table[:, 1], ref.magnitude_db[:, 0, 0], rtol=1e-8)
    js = json.loads((out / "response.json").read_text())
    np.testing.assert_allclose(js["coherence"], ref.coherence, rtol=1e-12)
    tf = json.loads((out / "transfer.json").read_text())
    assert tf["names"] == ["b1", "b0", "a1", "a0", "tau"]
    np.testing.assert_allclose(tf["estimates"][:4], [-9.0, -3.0, 3.2, 6.0], rtol=0.02)
    assert (out / "bode.png").stat().st_size > 10_000


def test_freq_bad_options_exit_2(sweep_file, tmp_path, capsys):
    assert main(["freq", str(sweep_file), "--input", "de", "--output", "nope",
                 "-o", str(tmp_path)]) == 2
    assert "nope" in capsys.readouterr().err
    assert main(["freq", str(sweep_file), "--input", "de", "--output", "q", "--delay", "0.1",
                 "-o", str(tmp_path)]) == 2
