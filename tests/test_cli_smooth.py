"""``aerosid smooth``: the CLI writes what the library computes, and reads back losslessly."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.cli import main
from aerosid.io import read
from aerosid.preprocess import AIRSHIP_FIR, filter_channels, smooth_channels
from conftest import shared_file

HFB = "fvsysid/hfb320_1_10.asc"


def test_fourier_smoothing_written_and_read_back(tmp_path, capsys):
    path = shared_file(HFB)
    out = tmp_path / "clean.csv"
    assert main(["smooth", str(path), "--preset", "fvsysid-hfb320", "--channels", "q,alpha",
                 "--cutoff", "1.0", "-o", str(out)]) == 0
    assert "Fourier smoothing" in capsys.readouterr().out
    back = read(out)
    ref = smooth_channels(read(path, preset="fvsysid-hfb320"), ["q", "alpha"], cutoff_hz=1.0)
    assert np.allclose(back["q"], ref["q"], rtol=0, atol=1e-15)
    assert np.array_equal(back["thrust"], ref["thrust"])  # other channels copied unchanged
    assert back.channel("q").unit == "rad/s"


def test_fir_then_resample(tmp_path):
    path = shared_file(HFB)
    out = tmp_path / "fir.csv"
    assert main(["smooth", str(path), "--preset", "fvsysid-hfb320", "--channels", "q",
                 "--method", "airship-fir", "--resample", "5", "-o", str(out)]) == 0
    back = read(out)
    assert back.dt == pytest.approx(0.2)
    fir = filter_channels(read(path, preset="fvsysid-hfb320"), ["q"], AIRSHIP_FIR)
    assert back["q"][0] == pytest.approx(fir["q"][0], abs=2e-4)


def test_bad_options_exit_with_status_2(tmp_path, capsys):
    path = shared_file(HFB)
    rc = main(["smooth", str(path), "--preset", "fvsysid-hfb320", "--channels", "q",
               "--method", "butterworth", "-o", str(tmp_path / "x.csv")])
    assert rc == 2 and "--cutoff" in capsys.readouterr().err
    rc = main(["smooth", str(path), "--preset", "fvsysid-hfb320", "--channels", "nosuch",
               "-o", str(tmp_path / "x.csv")])
    assert rc == 2 and "nosuch" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_plot_shows_the_sine_coefficients_and_sidpac_rule(tmp_path, capsys):
    """--plot writes the fig. 6 / fig. 7 PNG; --cutoff-rule sidpac gives smoo's cut-offs."""
    path = shared_file("sidpac/totter_f1_017_data.mat")
    png = tmp_path / "smooth.png"
    assert main(["smooth", str(path), "--preset", "sidpac-standard", "--channels", "beta,r,phi",
                 "--cutoff-rule", "sidpac", "--plot", str(png), "-o",
                 str(tmp_path / "clean.csv")]) == 0
    out = capsys.readouterr().out
    # SIDPAC prints the last coefficient with W >= 1/2: 1.75, 1.725, 1.225 Hz
    assert "beta 1.763 Hz" in out and "r 1.736 Hz" in out and "phi 1.245 Hz" in out
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["smooth", str(path), "--preset", "sidpac-standard", "--channels", "beta",
                 "--method", "butterworth", "--cutoff", "2", "--plot", str(png), "-o",
                 str(tmp_path / "b.csv")]) == 2
    assert "--method fourier" in capsys.readouterr().err
