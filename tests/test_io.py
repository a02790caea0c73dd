"""Readers on the reference flight data (skipped when ../shared/data is absent) and on
small files written in tmp_path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aerosid.io import PRESETS, get_preset, read, read_ascii, read_csv, read_mat
from aerosid.units import FT, G0, LBF, SLUG
from conftest import shared_file

DEG = math.pi / 180.0


# ------------------------------------------------------------------ FVSysID HFB-320
@pytest.fixture(scope="module")
def hfb():
    return read(shared_file("fvsysid/hfb320_1_10.asc"), preset="fvsysid-hfb320")


def test_hfb320_headerless_preset(hfb):
    assert hfb.n_samples == 601
    assert len(hfb.channels) == 19
    assert hfb.dt == pytest.approx(0.1, rel=1e-6)
    assert hfb.time[0] == 0.0 and hfb.time[-1] == pytest.approx(60.00002)
    assert hfb.is_uniform  # time stamps jitter by 1e-4 dt (7-digit ASCII)
    assert hfb["V"][0] == 106.0321
    assert hfb["alpha"][0] == 0.1117975
    assert hfb["de"][0] == -0.00799120
    assert hfb["qbar"][0] == 4467.594
    assert hfb["thrust"][1] == 11599.40
    assert hfb["q"][1] == -0.00412894
    assert hfb["dr"][-1] == -0.01602476
    v = hfb.channel("V")
    assert (v.unit, v.source_unit, v.source_name) == ("m/s", "m/s", "column 5")
    assert hfb.channel("qdot").unit == "rad/s^2"
    assert hfb.metadata["preset"] == "fvsysid-hfb320"


def test_hfb320_header_file_same_values(hfb):
    d = read(shared_file("fvsysid/hfb320_1_10_withHeader.asc"), preset="fvsysid-hfb320")
    assert d.names == hfb.names
    np.testing.assert_array_equal(d.values, hfb.values)
    np.testing.assert_array_equal(d.time, hfb.time)
    assert d.channel("V").source_name == "TASCG"
    assert d.metadata["header"][1].startswith("19 Variables plus time")


def test_hfb320_header_names_and_units_from_header():
    d = read_ascii(shared_file("fvsysid/hfb320_1_10_withHeader.asc"))
    assert d.names[:5] == ("DELV", "PDYN", "THRUST", "TASCG", "ALFCG")
    assert d["TASCG"][0] == 106.0321
    assert d.channel("QDOT").source_unit == "RAD/S2"
    assert d.channel("QDOT").unit == "rad/s^2"
    assert d.channel("PDYN").unit == "Pa"
    assert d.n_samples == 601


def test_hfb320_channel_map_and_unit_override():
    path = shared_file("fvsysid/hfb320_1_10.asc")
    d = read(path, channel_map={"time": 1, "V": (5, "m/s"), "alpha": 6})
    assert d.names == ("V", "alpha")
    assert d["V"][0] == 106.0321
    d = read(path, channel_map={"V": (5, "kt"), "alpha": (6, "deg")})
    assert d["V"][0] == pytest.approx(106.0321 * 1852.0 / 3600.0)
    assert d["alpha"][0] == pytest.approx(0.1117975 * DEG)
    assert d.channel("alpha").source_unit == "deg"
    d = read(path, preset="fvsysid-hfb320", units={"alpha": "deg"})
    assert d["alpha"][0] == pytest.approx(0.1117975 * DEG)


def test_hfb320_no_preset_generic_names():
    d = read(shared_file("fvsysid/hfb320_1_10.asc"))
    assert d.names[0] == "col2" and d.names[-1] == "col20"
    assert d["col5"][0] == 106.0321


# ------------------------------------------------------------------ FVSysID ATTAS
@pytest.fixture(scope="module")
def attas():
    return read(shared_file("fvsysid/fAttasElv1.mat"), preset="fvsysid-attas")


def test_attas_elv1(attas):
    assert attas.n_samples == 626
    assert attas.dt == pytest.approx(0.04, rel=1e-9)
    assert attas.time[0] == 0.0 and attas.time[-1] == pytest.approx(25.0)
    assert attas["alpha"][0] == pytest.approx(2.227537 * DEG, rel=1e-12)
    assert attas["alpha"][0] == pytest.approx(0.03887785486, rel=1e-9)
    assert attas["q"][0] == pytest.approx(-0.15517 * DEG, rel=1e-12)
    assert attas["de"][0] == pytest.approx(2.256026 * DEG, rel=1e-12)
    assert attas.channel("alpha").source_unit == "deg"
    assert attas.channel("q").unit == "rad/s"
    assert attas.channel("q").source_name == "fAttasElv1(:,8)"
    assert attas.channel("p_static").unit == "Pa"
    assert attas.channel("h").unit == "m"


def test_attas_derived_aileron_and_thrust(attas):
    assert attas["da"][0] == pytest.approx(0.5 * (0.48379 - (-0.1916)) * DEG, rel=1e-12)
    np.testing.assert_allclose(attas["da"], 0.5 * (attas["da_r"] - attas["da_l"]))
    np.testing.assert_allclose(attas["thrust"], attas["thrust_l"] + attas["thrust_r"])
    assert len(attas.channels) == 44 + 2


def test_attas_elv2_time_range():
    d = read_mat(shared_file("fvsysid/fAttasElv2.mat"), preset="fvsysid-attas")
    assert d.n_samples == 626
    assert d.time[0] == pytest.approx(25.04) and d.time[-1] == pytest.approx(50.04)
    assert d.metadata["variable"] == "fAttasElv2"


# ------------------------------------------------------------------ SIDPAC
@pytest.fixture(scope="module")
def totter():
    return read(shared_file("sidpac/totter_f1_017_data.mat"), preset="sidpac-standard")


def test_twin_otter_standard_layout(totter):
    assert totter.n_samples == 1001
    assert totter.dt == pytest.approx(0.02)
    assert totter.time[0] == 0.0 and totter.time[-1] == pytest.approx(20.0)
    assert totter["V"][0] == pytest.approx(241.822831 * FT, rel=1e-12)
    assert totter["V"][0] == pytest.approx(73.7075989, rel=1e-9)
    assert totter["alpha"][0] == pytest.approx(0.091725 * DEG, rel=1e-12)
    assert totter["az"][0] == pytest.approx(-1.019556 * G0, rel=1e-12)
    assert totter["qbar"][0] == pytest.approx(58.6944 * LBF / FT**2, rel=1e-12)
    assert totter["mass"][0] == pytest.approx(339.3391 * SLUG, rel=1e-12)
    assert totter["thrust"][0] == pytest.approx((718.6 + 713.4) * LBF, rel=1e-12)
    assert totter.channel("V").source_unit == "ft/s"
    assert totter.channel("Ixx").unit == "kg*m^2"
    assert totter["time_of_day"][0] == pytest.approx(54813.06)


def test_twin_otter_constants_in_si(totter):
    c = totter.metadata["constants"]
    assert c["sarea"] == pytest.approx(422.483473 * FT**2, rel=1e-12)
    assert c["sarea"] == pytest.approx(39.25, rel=1e-6)
    assert c["bspan"] == pytest.approx(64.993436 * FT, rel=1e-12)
    assert c["cbar"] == pytest.approx(6.496063 * FT, rel=1e-12)
    assert c["dt"] == 0.02
    assert totter.metadata["constant_units"]["sarea"] == "m^2"
    assert totter.metadata["description"]["aircraft"] == "Twin Otter"


def test_sidpac_oe_lon_demo_79_columns():
    d = read(shared_file("sidpac/oe_lon_demo_data.mat"), preset="sidpac-standard")
    assert d.n_samples == 376
    assert d.time[-1] == pytest.approx(7.5)
    assert d["V"][0] == pytest.approx(238.95673601219625 * FT, rel=1e-12)
    assert d["V"].mean() == pytest.approx(237.555390337736 * FT, rel=1e-12)
    assert "cbar" in d.names  # column 79 is the last one present
    assert d.metadata["constants"]["g"] == pytest.approx(32.174 * FT, rel=1e-12)


def test_sidpac_named_arrays():
    d = read(shared_file("sidpac/swr_demo_data.mat"))
    assert d.n_samples == 500
    assert d["x_1"].shape == (500,) and "z" in d
    assert d["z"][0] == pytest.approx(1.3089966497479784)
    assert d.channel("z").unit == ""
    dca = read(shared_file("sidpac/dca_lon_demo_data.mat"))
    assert dca.n_samples == 701 and dca.time[-1] == pytest.approx(14.0)
    assert dca["z_1"][0] == pytest.approx(333.0668)
    assert "V" in dca.channel("z_1").description
    dca_si = read(shared_file("sidpac/dca_lon_demo_data.mat"), units={"z_1": "ft/s"})
    assert dca_si["z_1"][0] == pytest.approx(333.0668 * FT)


# ------------------------------------------------------------------ small files
def test_csv_with_units_row(tmp_path):
    path = tmp_path / "flight.csv"
    path.write_text("time,alpha,V,q\ns,deg,kt,deg/s\n0.0,1.0,100,0\n0.5,2.0,110,-1.5\n"
                    "1.0,3.0,120,2\n")
    d = read(path)
    assert d.names == ("alpha", "V", "q")
    assert d.dt == 0.5
    np.testing.assert_allclose(d["alpha"], np.array([1.0, 2.0, 3.0]) * DEG)
    assert d["V"][2] == pytest.approx(120 * 1852 / 3600)
    assert d.channel("q").source_unit == "deg/s" and d.channel("q").unit == "rad/s"


def test_csv_units_in_names_and_time_column(tmp_path):
    path = tmp_path / "flight.csv"
    path.write_text("alpha [deg],t (ms),h (ft)\n1,0,1000\n2,20,1001\n3,40,1002\n")
    d = read_csv(path)
    assert d.names == ("alpha", "h")
    np.testing.assert_allclose(d.time, [0.0, 0.02, 0.04])
    assert d["h"][0] == pytest.approx(304.8)
    assert d.metadata["time_source_unit"] == "ms"
    m = read_csv(path, channel_map={"time": ("t", "ms"), "height": "h"})
    assert m.names == ("height",) and m["height"][1] == pytest.approx(1001 * FT)


def test_csv_without_units_is_dimensionless(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text("time,x\n0,1\n1,2\n")
    d = read(path)
    assert d.units == ("",) and list(d["x"]) == [1.0, 2.0]


def test_ascii_comments_blank_lines_and_fortran_exponents(tmp_path):
    path = tmp_path / "data.txt"
    path.write_text("# a comment\n\n0.0 1.0D-01\n% another\n0.1 2.0d+00\n\n0.2 3.0E0\n")
    d = read(path, channel_map={"x": (2, "deg")})
    np.testing.assert_allclose(d["x"], np.array([0.1, 2.0, 3.0]) * DEG)


def test_mat_matrix_with_channel_map(tmp_path):
    from scipy.io import savemat

    path = tmp_path / "run7.mat"
    t = np.arange(5) * 0.1
    savemat(path, {"run7": np.column_stack([t, t * 10, t * 20]), "other": 3.0})
    d = read(path, channel_map={"q": (2, "deg/s"), "V": (3, "ft/s")})
    assert d["q"][1] == pytest.approx(DEG)
    assert d["V"][1] == pytest.approx(2 * FT)


def test_unknown_extension_with_matlab_content(tmp_path):
    from scipy.io import savemat

    path = tmp_path / "run.bin"
    savemat(tmp_path / "run.mat", {"run": np.column_stack([np.arange(3.0), np.ones(3)])})
    path.write_bytes((tmp_path / "run.mat").read_bytes())
    d = read(path, variable="run")
    assert d.names == ("col2",)


def test_presets_are_tables():
    assert set(PRESETS) == {"fvsysid-hfb320", "fvsysid-attas", "sidpac-standard"}
    sidpac = get_preset("sidpac-standard")
    by_name = {c.name: c for c in sidpac.columns}
    assert (by_name["V"].column, by_name["V"].unit) == (2, "ft/s")
    assert (by_name["qbar"].column, by_name["qbar"].unit) == (27, "lbf/ft^2")
    assert (by_name["pdot"].column, by_name["Ixz"].column) == (42, 52)
    for preset in PRESETS.values():
        cols = [c.column for c in preset.columns]
        names = [c.name for c in preset.columns]
        assert len(set(cols)) == len(cols) and len(set(names)) == len(names)
        assert get_preset(preset) is preset


def test_readers_import_no_plotting_or_jax():
    import subprocess
    import sys

    code = ("import sys, aerosid.io, aerosid.cli.inspect; "
            "print(sorted(m for m in ('matplotlib', 'jax', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    assert out.strip() == "[]"


@settings(max_examples=25, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(2, 30), st.integers(1, 4)),
           elements=st.floats(-1e6, 1e6, allow_nan=False)),
    st.floats(1e-3, 10.0),
)
def test_csv_and_ascii_round_trip(tmp_path_factory, values, dt):
    folder = tmp_path_factory.mktemp("rt")
    t = dt * np.arange(values.shape[0])
    names = [f"c{j}" for j in range(values.shape[1])]
    rows = [",".join(repr(float(x)) for x in (ti, *row)) for ti, row in zip(t, values,
                                                                          strict=True)]
    (folder / "f.csv").write_text("time," + ",".join(names) + "\n" + "\n".join(rows) + "\n")
    d = read(folder / "f.csv")
    np.testing.assert_array_equal(d.time, t)
    np.testing.assert_array_equal(d.values, values)
    (folder / "f.asc").write_text("\n".join(r.replace(",", " ") for r in rows) + "\n")
    a = read(folder / "f.asc")
    np.testing.assert_array_equal(a.values, values)
