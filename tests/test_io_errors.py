"""Malformed inputs: each gives a typed aerosid error naming the file and what is at fault.

Every bad file is written in tmp_path; messages are matched for the file name and the
line / column / channel / variable at fault.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.io import savemat

from aerosid.errors import (
    AerosidError,
    ChannelError,
    DataFileError,
    OptionError,
    PresetError,
    TimeVectorError,
    UnitError,
)
from aerosid.io import read, read_ascii, read_csv, read_mat

GOOD = "0.0 1.0 2.0\n0.1 1.1 2.1\n0.2 1.2 2.2\n0.3 1.3 2.3\n"


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def raises(exc, path, *fragments):
    """pytest.raises matching the file name and every fragment, in order."""
    pattern = ".*".join([re.escape(str(path))] + [re.escape(f) for f in fragments])
    return pytest.raises(exc, match=pattern)


def test_all_errors_share_the_family():
    for exc in (ChannelError, DataFileError, OptionError, PresetError, TimeVectorError,
                UnitError):
        assert issubclass(exc, AerosidError)


def test_missing_file(tmp_path):
    path = tmp_path / "nothere.asc"
    with raises(DataFileError, path, "file not found"):
        read(path)


def test_empty_file(tmp_path):
    path = write(tmp_path, "empty.asc", "")
    with raises(DataFileError, path, "empty"):
        read(path)


def test_header_only_file(tmp_path):
    path = write(tmp_path, "header.asc", "T  V\nS  M/S\n")
    with raises(DataFileError, path, "no data rows"):
        read(path)


def test_ragged_rows(tmp_path):
    path = write(tmp_path, "ragged.asc", "0.0 1 2\n0.1 1 2\n0.2 1\n0.3 1 2\n")
    with raises(DataFileError, path, "ragged rows: line 3 has 2 values", "line 1"):
        read(path)


def test_truncated_last_line(tmp_path):
    path = write(tmp_path, "cut.asc", GOOD + "0.4 1.")
    with raises(DataFileError, path, "line 5 (the last) has 2 of 3 values", "truncated"):
        read(path)


def test_truncated_fvsysid_header_count(tmp_path):
    text = ("Date file: x.cdf\n2 Variables plus time, with 6 values each\n\n"
            "  T  V  ALF\n  S  M/S  RAD\n\n" + GOOD)
    path = write(tmp_path, "short.asc", text)
    with raises(DataFileError, path, "line 2 announces 6 values", "4 data rows", "truncated"):
        read(path)


def test_non_numeric_cell(tmp_path):
    path = write(tmp_path, "text.asc", "0.0 1.0 2.0\n0.1 abc 2.1\n0.2 1.2 2.2\n")
    with raises(DataFileError, path, "non-numeric value 'abc' at line 2, column 2"):
        read(path)


def test_non_numeric_cell_names_header_column(tmp_path):
    text = "  T  V  ALF\n  S  M/S  RAD\n0.0 1.0 2.0\n0.1 1.1 x2\n"
    path = write(tmp_path, "text.asc", text)
    with raises(DataFileError, path, "'x2' at line 4, column 3 (ALF)"):
        read(path)


@pytest.mark.parametrize("bad", ["nan", "inf", "-Inf"])
def test_nonfinite_values_reported_and_kept_on_request(tmp_path, bad):
    path = write(tmp_path, "gap.asc", f"0.0 1.0 2.0\n0.1 1.1 {bad}\n0.2 1.2 2.2\n")
    with raises(ChannelError, path, "channel 'x'", "column 3", "1 NaN/inf", "line 2",
                "t_start/t_end", "[data] entry"):
        read(path, channel_map={"v": 2, "x": 3})
    d = read(path, channel_map={"v": 2, "x": 3}, allow_nonfinite=True)
    assert not np.isfinite(d["x"][1]) and d["x"][2] == 2.2


def test_nonfinite_time_always_refused(tmp_path):
    path = write(tmp_path, "tnan.asc", "0.0 1\nnan 2\n0.2 3\n")
    with raises(TimeVectorError, path, "time is not finite", "line 2"):
        read(path, allow_nonfinite=True)


def test_decreasing_time(tmp_path):
    path = write(tmp_path, "back.asc", "0.0 1\n0.1 1\n0.05 1\n0.3 1\n")
    with raises(TimeVectorError, path, "decreasing time stamp 0.05 s at line 3", "line 2"):
        read(path)


def test_duplicate_time(tmp_path):
    path = write(tmp_path, "dup.asc", "# c\n0.0 1\n0.1 1\n0.1 1\n0.3 1\n")
    with raises(TimeVectorError, path, "duplicate time stamp 0.1 s at line 4"):
        read(path)


def test_single_sample(tmp_path):
    path = write(tmp_path, "one.asc", "0.0 1\n")
    with raises(TimeVectorError, path, "only 1 sample"):
        read(path)


def test_unknown_preset(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with pytest.raises(PresetError, match="unknown preset 'hfb'.*fvsysid-hfb320"):
        read(path, preset="hfb")


def test_sidpac_preset_on_text_file(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with raises(PresetError, path, "'sidpac-standard' is for MATLAB"):
        read(path, preset="sidpac-standard")


def test_channel_map_past_last_column(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with raises(ChannelError, path, "entry 'V' points at column 25", "last column (3)"):
        read(path, channel_map={"V": 25})


@pytest.mark.parametrize(("spec", "why"), [(0, "numbered from 1"), ("V", "no header"),
                                           (2.5, "1-based column number")])
def test_channel_map_bad_entries(tmp_path, spec, why):
    path = write(tmp_path, "ok.asc", GOOD)
    with raises(ChannelError, path, why):
        read(path, channel_map={"q": spec})


def test_unknown_unit_in_map(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with pytest.raises(UnitError, match=rf"unknown unit 'furlong/fortnight' "
                       rf"\({re.escape(str(path))}, channel 'V' \(column 2\)\)"):
        read(path, channel_map={"V": (2, "furlong/fortnight")})


def test_unknown_unit_in_header(tmp_path):
    text = "  T  V  ALF\n  S  M/S  GRAD\n" + GOOD
    path = write(tmp_path, "unit.asc", text)
    with pytest.raises(UnitError, match=rf"unknown unit 'GRAD' \({re.escape(str(path))}, "
                       r"channel 'ALF' \(ALF\)\)"):
        read(path)


def test_units_for_unknown_channel(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with raises(ChannelError, path, "units given for unknown channel(s) ['beta']"):
        read(path, units={"beta": "deg"})


def test_header_width_mismatch(tmp_path):
    path = write(tmp_path, "hdr.asc", "  T  V\n" + GOOD)
    with raises(DataFileError, path, "header line 1 has 2 entries", "3 columns"):
        read(path)


def test_wrong_width_for_preset(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with raises(DataFileError, path, "wrong matrix shape: 3 columns", "expects 20 columns"):
        read(path, preset="fvsysid-hfb320")


def test_unknown_extension(tmp_path):
    path = write(tmp_path, "data.xyz", GOOD)
    with raises(DataFileError, path, "unknown file type '.xyz'"):
        read(path)


def test_variable_option_on_text_file(tmp_path):
    path = write(tmp_path, "ok.asc", GOOD)
    with raises(OptionError, path, "variable='x' applies to .mat files only"):
        read(path, variable="x")


def test_binary_content_in_text_file(tmp_path):
    path = tmp_path / "bin.asc"
    path.write_bytes(b"\x00\x01\x02binary")
    with raises(DataFileError, path, "not a text file"):
        read_ascii(path)


# ------------------------------------------------------------------ MATLAB
def attas_like(path, name, n_cols=45, n=10):
    m = np.zeros((n, n_cols))
    m[:, 0] = np.arange(n) * 0.04
    savemat(path, {name: m})
    return path


def test_mat_without_expected_variable(tmp_path):
    path = tmp_path / "fAttasElv9.mat"
    savemat(path, {"a": np.zeros((3, 45)), "b": np.zeros((3, 45))})
    with raises(DataFileError, path, "no variable named like the file ('fAttasElv9')",
                "2 matrices"):
        read(path, preset="fvsysid-attas")
    with raises(DataFileError, path, "expected variable 'c' is not in the file", "a (3, 45)"):
        read(path, variable="c")


def test_sidpac_without_fdata_or_t(tmp_path):
    path = tmp_path / "nofdata.mat"
    savemat(path, {"t": np.arange(3.0), "x": np.zeros((3, 2))})
    with raises(DataFileError, path, "expected variable 'fdata' is not in the file"):
        read(path, preset="sidpac-standard")
    path = tmp_path / "not.mat"
    savemat(path, {"fdata": np.zeros((3, 20))})
    with raises(DataFileError, path, "time variable 't' is not in the file"):
        read(path, preset="sidpac-standard")


def test_mat_wrong_matrix_shape(tmp_path):
    path = attas_like(tmp_path / "fAttasElv3.mat", "fAttasElv3", n_cols=44)
    with raises(DataFileError, path, "wrong matrix shape: 44 columns", "expects 45 columns"):
        read(path, preset="fvsysid-attas")
    path = tmp_path / "vec.mat"
    savemat(path, {"vec": np.arange(5.0)}, oned_as="column")
    with raises(DataFileError, path, "wrong matrix shape", "'vec' must be a 2-D"):
        read_mat(path)


def test_sidpac_rows_disagree_with_t(tmp_path):
    path = tmp_path / "rows.mat"
    savemat(path, {"t": np.arange(5) * 0.02, "fdata": np.zeros((4, 90))})
    with raises(DataFileError, path, "'fdata' has 4 rows but time 't' has 5 samples"):
        read(path, preset="sidpac-standard")


def test_truncated_mat(tmp_path):
    good = attas_like(tmp_path / "full.mat", "full", n=200)
    path = tmp_path / "full_cut.mat"
    path.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with raises(DataFileError, path, "not a readable MATLAB file (truncated or corrupt?)"):
        read(path)


def test_garbage_mat(tmp_path):
    path = write(tmp_path, "fake.mat", "this is not a MAT file at all, just text\n" * 5)
    with raises(DataFileError, path, "not a readable MATLAB file"):
        read(path)


def test_mat_nonfinite_names_row(tmp_path):
    path = tmp_path / "gap.mat"
    m = np.column_stack([np.arange(6) * 0.1, np.ones(6)])
    m[3, 1] = np.nan
    savemat(path, {"gap": m})
    with raises(ChannelError, path, "channel 'col2' (gap(:,2))", "row 4 of 'gap'"):
        read(path)
    assert np.isnan(read(path, allow_nonfinite=True)["col2"][3])


# ------------------------------------------------------------------ CSV
def test_csv_ragged_and_non_numeric(tmp_path):
    path = write(tmp_path, "r.csv", "time,a,b\n0,1,2\n1,1\n2,1,2\n")
    with raises(DataFileError, path, "ragged rows: line 3 has 2 values", "header has 3"):
        read(path)
    path = write(tmp_path, "n.csv", "time,a\ns,m\n0,1\n1,x\n")
    with raises(DataFileError, path, "non-numeric value 'x' at line 4, column 2 (a)"):
        read_csv(path)


def test_csv_duplicate_names_and_empty_cell(tmp_path):
    path = write(tmp_path, "d.csv", "time,a,a\n0,1,2\n1,1,2\n")
    with raises(ChannelError, path, "duplicate column name(s) ['a']"):
        read(path)
    path = write(tmp_path, "e.csv", "time,a\n0,1\n1,\n2,3\n")
    with raises(ChannelError, path, "channel 'a'", "line 3"):
        read(path)
    assert np.isnan(read(path, allow_nonfinite=True)["a"][1])


def test_csv_header_only(tmp_path):
    path = write(tmp_path, "h.csv", "time,a\n")
    with raises(DataFileError, path, "no data rows"):
        read(path)


def test_csv_channel_map_unknown_header_name(tmp_path):
    path = write(tmp_path, "m.csv", "time,a\n0,1\n1,2\n")
    with raises(ChannelError, path, "names column 'zz', which is not in the header"):
        read(path, channel_map={"q": "zz"})
