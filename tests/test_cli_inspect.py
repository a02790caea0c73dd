"""``aerosid inspect``: JSON numbers, the rich table, the PNG, and errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from aerosid.cli import main
from conftest import shared_file

CSV = "time,alpha,V\ns,deg,kt\n0.0,1.0,100\n0.5,nan,110\n1.0,3.0,120\n"


@pytest.fixture
def csv_file(tmp_path):
    path = tmp_path / "flight.csv"
    path.write_text(CSV)
    return path


def run_json(capsys, *args):
    assert main(["inspect", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_summary_numbers(capsys, csv_file):
    s = run_json(capsys, csv_file)
    assert s["n_samples"] == 3 and s["dt"] == 0.5 and s["duration"] == 1.0
    alpha = s["channels"]["alpha"]
    assert alpha["unit"] == "rad" and alpha["source_unit"] == "deg"
    assert alpha["nan"] == 1
    assert alpha["min"] == pytest.approx(np.deg2rad(1.0))
    assert alpha["max"] == pytest.approx(np.deg2rad(3.0))
    assert s["channels"]["V"]["max"] == pytest.approx(120 * 1852 / 3600)
    assert s["channels"]["V"]["nan"] == 0


def test_json_hfb320(capsys):
    s = run_json(capsys, shared_file("fvsysid/hfb320_1_10.asc"), "--preset", "fvsysid-hfb320")
    assert s["n_samples"] == 601
    assert s["dt"] == pytest.approx(0.1, rel=1e-6)
    assert s["duration"] == pytest.approx(60.00002)
    assert len(s["channels"]) == 19
    assert s["channels"]["V"]["unit"] == "m/s"
    assert s["channels"]["V"]["min"] <= 106.0321 <= s["channels"]["V"]["max"]


def test_json_twin_otter(capsys):
    s = run_json(capsys, shared_file("sidpac/totter_f1_017_data.mat"), "--preset",
                 "sidpac-standard")
    assert s["n_samples"] == 1001 and s["dt"] == pytest.approx(0.02)
    assert s["channels"]["V"]["unit"] == "m/s"
    assert s["channels"]["V"]["min"] == pytest.approx(70.4693988, rel=1e-8)


def test_table_output(capsys, csv_file):
    assert main(["inspect", str(csv_file)]) == 0
    out = capsys.readouterr().out
    assert "3 samples" in out and "dt = 0.5 s" in out and "duration = 1 s" in out
    row = next(line for line in out.splitlines() if line.strip().startswith("alpha"))
    assert "rad" in row and "deg" in row and "0.0174533" in row and "0.0523599" in row
    assert row.rstrip().endswith("1")


def test_plot_writes_png(capsys, tmp_path, csv_file):
    out = tmp_path / "sub" / "plot.png"
    out.parent.mkdir()
    assert main(["inspect", str(csv_file), "--plot", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    assert [p.name for p in out.parent.iterdir()] == ["plot.png"]  # no temp file left


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["missing.asc"], "file not found"),
        (["{csv}", "--preset", "nope"], "unknown preset 'nope'"),
    ],
)
def test_errors_exit_2(capsys, tmp_path, csv_file, args, fragment):
    args = [a.replace("{csv}", str(csv_file)) for a in args]
    if args[0] == "missing.asc":
        args[0] = str(tmp_path / "missing.asc")
    assert main(["inspect", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aerosid inspect: error:") and fragment in err
    assert "Traceback" not in err


def test_console_script_exit_status(tmp_path):
    bad = tmp_path / "ragged.asc"
    bad.write_text("0 1 2\n0.1 1\n0.2 1 2\n")
    proc = subprocess.run([sys.executable, "-m", "aerosid", "inspect", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "ragged rows: line 2" in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_plot_of_100_channels_stays_legible_and_channels_select(tmp_path, capsys):
    import struct

    import numpy as np

    from aerosid import FlightData
    from aerosid.io.writers import write_csv

    t = np.arange(0.0, 10.0, 0.1)
    path = tmp_path / "wide.csv"
    write_csv(path, FlightData.from_arrays(t, {f"ch{i:03d}": np.sin(t * (1 + i / 10))
                                               for i in range(100)}))

    def size(png):
        return struct.unpack(">II", png.read_bytes()[16:24])

    assert main(["inspect", str(path), "--plot", str(tmp_path / "all.png")]) == 0
    width, height = size(tmp_path / "all.png")
    assert width < 2000 and height > width          # 4 columns of 25 panels, not 10 columns
    assert main(["inspect", str(path), "--plot", str(tmp_path / "two.png"),
                 "--channels", "ch001,ch050"]) == 0
    assert size(tmp_path / "two.png")[1] < height / 5
    capsys.readouterr()
    assert main(["inspect", str(path), "--plot", str(tmp_path / "x.png"),
                 "--channels", "ch1000"]) == 2
    err = capsys.readouterr().err
    assert "--channels: no channel 'ch1000'" in err and err.count("\n") == 1
