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


# ------------------------------------------------------------------ formerly untyped failures
def test_csv_not_utf8_and_malformed(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(b"time,a\n0,1\n1,\xff\n")
    with raises(DataFileError, path, "not UTF-8 text (byte 0xff at offset 13)"):
        read(path)
    path = write(tmp_path, "long.csv", "time,a\n0,\"" + "1" * 200_000 + "\n")
    with raises(DataFileError, path, "malformed line 2: field larger than field limit"):
        read(path)
    path = tmp_path / "nul.csv"
    path.write_bytes(b"time,a\n0,1\x00\n")
    with raises(DataFileError, path, "not a text file (NUL byte at offset 10)"):
        read(path)
    with pytest.raises(OptionError, match="delimiter must be one character"):
        read_csv(write(tmp_path, "ok.csv", "time,a\n0,1\n1,2\n"), delimiter=";;")


def test_fvsysid_header_with_a_huge_count(tmp_path):
    path = write(tmp_path, "huge.asc", "title\n" + "9" * 5000 + " Variables plus time, with 2 "
                 "values each\nt a\ns m\n" + "0 1\n0.1 2\n")
    with raises(DataFileError, path, "header line 2 announces an impossible count"):
        read(path)


def test_named_arrays_one_sample_short_of_t(tmp_path):
    path = tmp_path / "short.mat"
    savemat(path, {"t": np.arange(10) * 0.1, "q": np.zeros(9), "u": np.zeros((9, 2))})
    with raises(DataFileError, path, "no numeric array has as many rows as time 't' (10 "
                "samples)", "q (9,), u (9, 2)"):
        read(path)


def test_time_span_that_overflows(tmp_path):
    path = write(tmp_path, "span.asc", "-1e308 1\n1e308 2\n")
    with raises(TimeVectorError, path, "time span", "overflows"):
        read(path)


def test_mat_structural_check_and_guarded_reader_agree_with_scipy(tmp_path):
    from scipy.io import loadmat

    from aerosid.io.mat5_check import check_mat5
    from aerosid.io.matlab import load_mat_guarded, load_mat_variables

    path = tmp_path / "mixed.mat"
    savemat(path, {"t": np.arange(4) * 0.5, "c": np.array([1 + 2j, 3 - 1j]), "s": "text",
                   "st": {"a": 1.0, "b": np.eye(2)}, "cell": np.array([1.0, "x"], dtype=object)},
            do_compression=True)
    assert check_mat5(path, path.read_bytes())
    ours, guarded = load_mat_variables(path), load_mat_guarded(path)
    ref = loadmat(path, squeeze_me=True, struct_as_record=False)
    for got in (ours, guarded):
        np.testing.assert_array_equal(got["c"], ref["c"])
        np.testing.assert_array_equal(got["st"].b, np.eye(2))
        assert got["s"] == "text"
    # a complex flag on a real array (no imaginary part) is refused before scipy reads it
    savemat(tmp_path / "real.mat", {"x": np.arange(3.0)})
    b = bytearray((tmp_path / "real.mat").read_bytes())
    b[128 + 16 + 1] |= 0x08
    (tmp_path / "real.mat").write_bytes(b)
    with raises(DataFileError, tmp_path / "real.mat", "array flagged complex has no imaginary "
                "part at byte 208"):
        read(tmp_path / "real.mat")
