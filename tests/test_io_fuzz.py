"""Fuzzing harness of every reader: mutated bytes of the real files and generated inputs.

The invariant: a reader either returns a FlightData or raises an AerosidError whose
message names the file; nothing else escapes, and nothing kills the process (a
corrupt MAT file is caught by the structural check before scipy's compiled reader).
The default run draws a bounded number of examples per reader (a few seconds in
all); ``-m slow`` runs many more.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aerosid import AerosidError, FlightData
from aerosid.io import read
from conftest import SHARED_DATA

# (file, preset) of the reference data: every reader and layout
FILES = [
    ("fvsysid/hfb320_1_10.asc", "fvsysid-hfb320"),
    ("fvsysid/hfb320_1_10_withHeader.asc", None),
    ("fvsysid/fAttasElv1.mat", "fvsysid-attas"),
    ("sidpac/totter_f1_017_data.mat", "sidpac-standard"),
    ("sidpac/swr_demo_data.mat", None),
    ("sidpac/offit_demo_data.mat", None),
]
FAST = settings(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SLOW = settings(max_examples=600, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def originals() -> dict[str, bytes]:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data folder {SHARED_DATA} not found")
    out = {}
    for rel, _ in FILES:
        path = SHARED_DATA / rel
        if path.is_file():
            out[rel] = path.read_bytes()
    hfb = SHARED_DATA / "fvsysid/hfb320_1_10.asc"
    if hfb.is_file():  # a CSV twin with a header and a units row, for the CSV reader
        rows = [line.split() for line in hfb.read_text().splitlines()[:120]]
        names = ",".join(["time"] + [f"c{k}" for k in range(2, len(rows[0]) + 1)])
        units = ",".join(["s"] + ["-"] * (len(rows[0]) - 1))
        out["hfb320.csv"] = "\n".join([names, units, *(",".join(r) for r in rows)]).encode()
    return out


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="aerosid-fuzz-") as d:
        yield Path(d)


def check_reader(path: Path, preset) -> None:
    """The invariant: FlightData, or an AerosidError naming the file."""
    try:
        out = read(path, preset=preset)
    except AerosidError as exc:
        assert str(path.name) in str(exc), f"message names no file: {exc}"
        return
    assert isinstance(out, FlightData)


def mutate(buf: bytes, edits, cut) -> bytes:
    """Overwrite bytes (offsets as fractions of the file or near its element headers), cut."""
    b = bytearray(buf)
    for where, near_header, value in edits:
        if near_header and len(b) > 256:  # MAT element headers: start of the file and the end
            span = list(range(128, 256)) + list(range(max(128, len(b) - 4096), len(b)))
            off = span[int(where * (len(span) - 1))]
        else:
            off = int(where * (len(b) - 1))
        b[off] = value
    if cut is not None:
        b = b[: max(1, int(cut * len(b)))]
    return bytes(b)


EDITS = st.lists(st.tuples(st.floats(0, 1), st.booleans(), st.integers(0, 255)),
                 min_size=1, max_size=4)
CUTS = st.none() | st.floats(0, 1)


def _fuzz_file(originals, workdir, data, index):
    rel, preset = ([*FILES, ("hfb320.csv", None)])[index]
    if rel not in originals:
        pytest.skip(f"{rel} not found")
    path = workdir / Path(rel).name
    path.write_bytes(mutate(originals[rel], data.draw(EDITS), data.draw(CUTS)))
    check_reader(path, preset)


@pytest.mark.parametrize("index", range(len(FILES) + 1), ids=[*(f for f, _ in FILES), "csv"])
@FAST
@given(data=st.data())
def test_mutated_real_files_give_data_or_a_typed_error(originals, workdir, index, data):
    _fuzz_file(originals, workdir, data, index)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(FILES) + 1), ids=[*(f for f, _ in FILES), "csv"])
@SLOW
@given(data=st.data())
def test_mutated_real_files_many_examples(originals, workdir, index, data):
    _fuzz_file(originals, workdir, data, index)


NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.integers(-10**6, 10**6).map(str), st.sampled_from(["1D-3", "-", "nan", "x"]))
CELLS = st.lists(st.lists(NUMBER, min_size=1, max_size=4), min_size=0, max_size=6)
TEXT = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=40)


@FAST
@given(rows=CELLS, title=TEXT, n_vars=st.integers(0, 10**40), n_vals=st.integers(0, 10**40),
       names=st.lists(TEXT, max_size=4))
def test_generated_fvsysid_headers(workdir, rows, title, n_vars, n_vals, names):
    text = "\n".join([title, f"{n_vars} Variables plus time, with {n_vals} values each",
                      " ".join(names), *(" ".join(r) for r in rows)])
    path = workdir / "generated.asc"
    path.write_text(text, encoding="utf-8")
    check_reader(path, None)


@FAST
@given(rows=CELLS, header=st.lists(TEXT, min_size=1, max_size=4), raw=st.binary(max_size=30),
       sep=st.sampled_from([",", ";"]))
def test_generated_csv(workdir, rows, header, raw, sep):
    body = "\n".join(sep.join(r) for r in rows).encode()
    path = workdir / "generated.csv"
    path.write_bytes(sep.join(header).encode() + b"\n" + body + raw)
    check_reader(path, None)


@FAST
@given(n=st.integers(2, 30), short=st.integers(-3, 3), names=st.lists(
    st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True), min_size=1, max_size=3, unique=True))
def test_generated_named_array_mat(workdir, n, short, names):
    from scipy.io import savemat

    arrays = {k: np.arange(max(1, n + short), dtype=float) for k in names if k != "t"}
    path = workdir / "generated.mat"
    savemat(path, {"t": np.arange(n) * 0.1, **arrays})
    check_reader(path, None)


def test_corrupt_mat_header_is_a_typed_error_not_a_crash(tmp_path):
    """One changed byte (offset 1504097 -> 0x7d) made scipy.io.loadmat segfault."""
    src = SHARED_DATA / "sidpac/totter_f1_017_data.mat"
    if not src.is_file():
        pytest.skip(f"{src} not found")
    b = bytearray(src.read_bytes())
    b[1504097] = 0x7D
    path = tmp_path / "totter_corrupt.mat"
    path.write_bytes(b)
    code = "import sys; from scipy.io import loadmat; loadmat(sys.argv[1])"
    crashed = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True)
    assert crashed.returncode < 0  # scipy alone dies of a signal (SIGSEGV) on this file
    cli = subprocess.run([sys.executable, "-m", "aerosid", "inspect", str(path)],
                         capture_output=True, text=True)
    assert cli.returncode == 2 and "Traceback" not in cli.stderr
    assert "totter_corrupt.mat: not a readable MATLAB file (truncated or corrupt?): unknown " \
           "array flag bits 0x7d at byte 1504096" in cli.stderr
