"""``aerosid design``: design rules, CSV/JSON time histories, summary numbers, errors (exit 2)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aerosid.cli import main
from aerosid.design.signals import doublet, three_two_one_one
from aerosid.design.spectra import energy_spectrum
from aerosid.io import read

DEG = math.pi / 180.0


def design(capsys, *args) -> dict:
    """Run ``aerosid design ... --json`` in-process; the printed summary."""
    assert main(["design", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_3211_design_rule_for_the_airship_pendulum(capsys, tmp_path):
    # airship study: omega_n = 0.23 rad/s -> 3-2-1-1 unit step 1.6/0.23 = 6.957 s, total 48.7 s
    s = design(capsys, "3211", "--omega-n", 0.23, "-o", tmp_path / "u.csv")
    assert s["parameters"]["step_time"] == pytest.approx(6.9565, abs=1e-4)
    assert s["duration"] == pytest.approx(48.6957, abs=1e-4)
    assert s["n_samples"] == 4870 and s["dt"] == 0.01
    assert main(["design", "3211", "--omega-n", "0.23", "-o", str(tmp_path / "u.csv")]) == 0
    text = capsys.readouterr().out
    assert "step time 6.957 s" in text and "duration 48.7 s" in text


def test_csv_values_at_known_times(capsys, tmp_path):
    out = tmp_path / "de.csv"
    s = design(capsys, "3211", "--step-time", 2.0, "--amplitude", 2.0, "--bias", 1.0,
               "--unit", "deg", "--start", 5.0, "--tail", 3.0, "--dt", 0.05, "--names", "de",
               "-o", out)
    assert s["t_end"] == pytest.approx(19.0) and s["record_length"] == pytest.approx(22.0)
    lines = out.read_text().splitlines()
    assert lines[:2] == ["time,de", "s,rad"] and len(lines) == 2 + 441
    data = read(out)
    assert data.channel("de").unit == "rad"
    t, u = data.time, data["de"]
    at = lambda time: u[int(np.argmin(np.abs(t - time)))]  # noqa: E731
    hi, lo, trim = 3.0 * DEG, -1.0 * DEG, 1.0 * DEG
    # 3-2-1-1 from t = 5 s with 2 s unit step: + on [5, 11), - [11, 15), + [15, 17), - [17, 19)
    for time, value in [(0.0, trim), (4.95, trim), (5.0, hi), (10.95, hi), (11.0, lo),
                        (14.95, lo), (15.0, hi), (16.95, hi), (17.0, lo), (18.95, lo),
                        (19.0, trim), (22.0, trim)]:
        assert at(time) == pytest.approx(value, abs=1e-15), time


def test_doublet_and_3211_bandwidths_match_the_library(capsys, tmp_path):
    d = design(capsys, "doublet", "--step-time", 1.0, "-o", tmp_path / "d.csv")["channels"]["u"]
    m = design(capsys, "3211", "--step-time", 1.0, "-o", tmp_path / "m.csv")["channels"]["u"]
    # the doublet's energy peaks at omega * dt = 2.33 (Jategaonkar 2015)
    assert d["peak_frequency"] == pytest.approx(2.33, abs=0.01)
    grid = np.linspace(0.0, 12.0, 120001)
    for got, sig in ((d, doublet(1.0)), (m, three_two_one_one(1.0))):
        band = energy_spectrum(sig, grid).bandwidth(0.5)
        assert got["bandwidth"]["low"] == pytest.approx(band.low, rel=1e-4)
        assert got["bandwidth"]["high"] == pytest.approx(band.high, rel=1e-4)
    # broader band of the 3-2-1-1: about 1:3 for the doublet, about 1:10 for the 3-2-1-1
    assert d["bandwidth"]["ratio"] == pytest.approx(3.19, abs=0.01)
    assert m["bandwidth"]["ratio"] == pytest.approx(9.40, abs=0.01)
    assert d["peak_factor"] == pytest.approx(1 / math.sqrt(2), abs=1e-12)


def test_json_output_round_trip(capsys, tmp_path):
    out = tmp_path / "u.json"
    s = design(capsys, "doublet", "--omega-n", 0.23, "--amplitude", 0.1, "--dt", 0.1, "-o", out)
    doc = json.loads(out.read_text())
    assert doc["signal"] == "doublet" and doc["summary"] == s
    assert doc["parameters"]["step_time"] == pytest.approx(2.3 / 0.23)
    t = np.asarray(doc["time"])
    u = np.asarray(doc["channels"]["u"]["values"])
    assert doc["channels"]["u"]["unit"] == "rad" and t.size == u.size == 201
    np.testing.assert_allclose(u, doublet(10.0, amplitude=0.1).sample(t), rtol=0, atol=0)


def test_sweep_and_step(capsys, tmp_path):
    T, f0, f1 = 30.0, 0.1, 1.0
    design(capsys, "sweep", "--duration", T, "--f-min", f0, "--f-max", f1, "--start", 2.0,
           "-o", tmp_path / "s.csv")
    d = read(tmp_path / "s.csv")
    tau = d.time - 2.0
    w0, w1 = 2 * math.pi * f0, 2 * math.pi * f1
    expected = np.where((tau >= 0) & (tau < T), np.sin(w0 * tau + (w1 - w0) * tau**2 / (2 * T)),
                        0.0)
    np.testing.assert_allclose(d["u"], expected, atol=1e-12)
    s = design(capsys, "step", "--duration", 10.0, "--start", 1.0, "--tail", 2.0, "--amplitude",
               -3.0, "--unit", "deg", "-o", tmp_path / "st.csv")
    st = read(tmp_path / "st.csv")
    inside = (st.time >= 1.0 - 1e-9) & (st.time < 11.0 - 1e-9)
    np.testing.assert_allclose(st["u"][inside], -3.0 * DEG)
    np.testing.assert_allclose(st["u"][~inside], 0.0)
    # a step held 10 s: sinc^2 spectrum, half energy at omega = 2.783 / 10 rad/s
    assert s["channels"]["u"]["bandwidth"]["low"] == 0.0
    assert s["channels"]["u"]["bandwidth"]["high"] == pytest.approx(0.2783, abs=2e-4)
    assert s["channels"]["u"]["bandwidth"]["ratio"] is None


def test_schroeder_multisine_peak_and_band(capsys, tmp_path):
    s = design(capsys, "multisine", "--duration", 20.0, "--f-min", 0.1, "--f-max", 1.0,
               "--amplitude", 5.0, "--unit", "deg", "--dt", 0.005, "-o", tmp_path / "m.csv")
    assert s["parameters"]["harmonics"] == list(range(2, 21))
    c = s["channels"]["u"]
    assert max(abs(c["min"]), abs(c["max"])) == pytest.approx(5.0 * DEG, rel=1e-3)
    assert c["bandwidth"]["from"] == "components"
    assert c["bandwidth"]["low"] == pytest.approx(2 * math.pi * 0.1)
    assert c["bandwidth"]["high"] == pytest.approx(2 * math.pi * 1.0)


def test_orthogonal_multisines(capsys, tmp_path):
    out = tmp_path / "o.csv"
    s = design(capsys, "orthogonal-multisine", "--inputs", 2, "--duration", 10.0, "--f-max", 1.0,
               "--amplitude", 2.0, "--unit", "deg", "--names", "de,da", "-o", out)
    d = read(out)
    assert [c.name for c in d.channels] == ["de", "da"]
    one_period = d.time < 10.0 - 1e-9  # 1000 samples spanning exactly one period
    u = d.values[one_period]
    assert np.sum(one_period) == 1000
    rho = (u[:, 0] @ u[:, 1]) / (np.linalg.norm(u[:, 0]) * np.linalg.norm(u[:, 1]))
    assert abs(rho) < 1e-10
    assert np.max(np.abs(u)) == pytest.approx(2.0 * DEG, rel=2e-3)
    p = s["parameters"]
    assert p["harmonics"] == [[1, 3, 5, 7, 9], [2, 4, 6, 8, 10]]
    for pf, pf_schroeder in zip(p["design_peak_factors"], p["schroeder_peak_factors"],
                                strict=True):
        assert pf < pf_schroeder


def test_plot_writes_png(capsys, tmp_path):
    png = tmp_path / "spectrum.png"
    design(capsys, "3211", "--omega-n", 0.5, "-o", tmp_path / "u.csv", "--plot", png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, message", [
    (["211", "--omega-n", "1"], "--omega-n does not apply to 211"),
    (["3211"], "3211 needs exactly one of --step-time or --omega-n"),
    (["3211", "--step-time", "1", "--omega-n", "1"], "exactly one of"),
    (["3211", "--step-time", "1", "--duration", "5"], "--duration does not apply to 3211"),
    (["sweep", "--duration", "10", "--f-min", "0.1"], "sweep needs --f-max"),
    (["multisine", "--duration", "2", "--f-max", "0.2"], "no harmonic of 1/duration"),
    (["3211", "--step-time", "-1"], "step_time must be positive"),
    (["3211", "--step-time", "1", "--dt", "0"], "--dt must be positive"),
    (["doublet", "--step-time", "1", "--names", "a,b"], "--names must give 1"),
])
def test_errors_exit_2_with_a_message(capsys, tmp_path, args, message):
    assert main(["design", *args, "-o", str(tmp_path / "u.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aerosid design: error:") and message in err
    assert not (tmp_path / "u.csv").exists()


def test_bad_output_extension_and_plot_folder(capsys, tmp_path):
    assert main(["design", "pulse", "--step-time", "1", "-o", str(tmp_path / "u.txt")]) == 2
    assert "must end in .csv or .json" in capsys.readouterr().err
    assert main(["design", "pulse", "--step-time", "1", "-o", str(tmp_path / "u.csv"),
                 "--plot", str(tmp_path / "no" / "p.png")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_console_summary_speaks_the_units_it_was_given(capsys, tmp_path):
    # frequencies given in Hz are reported in Hz; amplitudes given in deg are shown in deg
    assert main(["design", "sweep", "--f-min", "0.1", "--f-max", "2", "--duration", "20",
                 "--amplitude", "2", "--unit", "deg", "-o", str(tmp_path / "s.csv")]) == 0
    line = capsys.readouterr().out.splitlines()[1]
    assert " Hz (ratio" in line and "rad/s" not in line
    assert "range -2 … 2 deg" in line
    lo, hi = (float(v) for v in line.split("E_max) ")[1].split(" Hz")[0].split(" … "))
    assert 0.1 < lo < hi < 2.0
    # --omega-n is in rad/s, and so is the report
    assert main(["design", "doublet", "--omega-n", "2", "-o", str(tmp_path / "d.csv")]) == 0
    assert "rad/s (ratio" in capsys.readouterr().out


def test_one_sided_signals_have_no_peak_factor(capsys, tmp_path):
    for signal, opt in (("pulse", "--step-time"), ("step", "--duration")):
        s = design(capsys, signal, opt, 1.0, "-o", tmp_path / "p.csv")
        assert s["channels"]["u"]["peak_factor"] is None
        assert main(["design", signal, opt, "1", "-o", str(tmp_path / "p.csv")]) == 0
        out = capsys.readouterr().out
        assert "peak factor n/a (one-sided signal)" in out and "0.0000" not in out
    assert design(capsys, "doublet", "--step-time", 1.0, "-o", tmp_path / "d.csv")[
        "channels"]["u"]["peak_factor"] == pytest.approx(1 / math.sqrt(2))
