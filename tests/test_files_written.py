"""Files aerosid writes: the usual file mode, shortest round-trip CSV values."""

from __future__ import annotations

import os

import numpy as np

from aerosid import FlightData
from aerosid.io import read_csv
from aerosid.io.writers import flight_data_csv, write_csv


def _usual_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def test_png_and_csv_get_the_usual_file_mode(tmp_path):
    from matplotlib.figure import Figure

    from aerosid.report.figures import save_figure

    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    png = save_figure(fig, tmp_path / "f.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = FlightData.from_arrays(np.array([0.0, 0.1]), {"q": np.array([0.1, 0.2])})
    csv = write_csv(tmp_path / "f.csv", data)
    for path in (png, csv):
        assert os.stat(path).st_mode & 0o777 == _usual_mode(), path.name
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def test_csv_values_are_the_shortest_that_read_back_exactly(tmp_path):
    t = np.arange(4) * 0.1  # 0.30000000000000004 is not 0.3
    q = np.array([0.1, 1 / 3, -2.5e-300, 1e22])
    data = FlightData.from_arrays(t, {"q": q})
    text = flight_data_csv(data)
    rows = text.splitlines()[2:]
    assert rows[0] == "0.0,0.1" and rows[3] == "0.30000000000000004,1e+22"
    assert rows[1] == "0.1,0.3333333333333333"
    back = read_csv(write_csv(tmp_path / "q.csv", data))
    np.testing.assert_array_equal(back.time, t)
    np.testing.assert_array_equal(back["q"], q)
