"""result.json and report.html are replaced together; no temporary files are left behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from aerosid.cases.output import write_outputs


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_files_replaced_and_old_report_removed(tmp_path):
    write_outputs(tmp_path, {"run": 1}, report=lambda p: p.write_text("report of run 1"))
    assert (tmp_path / "report.html").read_text() == "report of run 1"
    written = write_outputs(tmp_path, {"run": 2})          # e.g. --no-report
    assert set(written) == {"result.json"}
    assert json.loads((tmp_path / "result.json").read_text()) == {"run": 2}
    assert not (tmp_path / "report.html").exists()          # no stale report beside run 2
    assert _leftovers(tmp_path) == []


def test_failing_report_leaves_the_previous_pair_and_no_temporary_files(tmp_path):
    write_outputs(tmp_path, {"run": 1}, report=lambda p: p.write_text("report of run 1"))

    def broken(path):
        path.write_text("half a report")
        raise RuntimeError("renderer failed")

    with pytest.raises(RuntimeError):
        write_outputs(tmp_path, {"run": 2}, report=broken,
                      extra={"cleaned.csv": lambda p: p.write_text("a,b\n")})
    assert json.loads((tmp_path / "result.json").read_text()) == {"run": 1}
    assert (tmp_path / "report.html").read_text() == "report of run 1"
    assert not (tmp_path / "cleaned.csv").exists()
    assert _leftovers(tmp_path) == []


def test_nan_in_the_record_is_refused_before_anything_is_replaced(tmp_path):
    write_outputs(tmp_path, {"run": 1})
    with pytest.raises(ValueError):
        write_outputs(tmp_path, {"run": float("nan")})
    assert json.loads((tmp_path / "result.json").read_text()) == {"run": 1}
    assert _leftovers(tmp_path) == []


def test_temporary_folder_of_a_killed_process_is_removed_by_the_next_write(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    stale = tmp_path / f".aerosid-tmp-{int(dead.stdout)}-abc"
    stale.mkdir()
    (stale / "result.json").write_text("{}")
    write_outputs(tmp_path, {"run": 3})
    assert _leftovers(tmp_path) == []


def test_sigterm_during_the_write_cleans_up(tmp_path):
    code = (
        "import os, signal, sys, time\n"
        "from aerosid.cases.output import write_outputs\n"
        "def slow(path):\n"
        "    path.write_text('x')\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    time.sleep(5)\n"
        "write_outputs(sys.argv[1], {'run': 2}, report=slow)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 128 + 15, proc.stderr
    assert _leftovers(tmp_path) == [] and not (tmp_path / "result.json").exists()


def test_output_naming_a_file_is_a_typed_error(tmp_path):
    from aerosid.errors import OptionError

    (tmp_path / "taken").write_text("x")
    with pytest.raises(OptionError, match="taken: the output folder is an existing file"):
        write_outputs(tmp_path / "taken", {"run": 1})
    assert (tmp_path / "taken").read_text() == "x"


def test_unwritable_output_is_a_typed_error(tmp_path):
    from aerosid.errors import DataFileError

    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):      # root ignores permissions
            pytest.skip("running as a user who can write anywhere")
        with pytest.raises(DataFileError, match="locked: cannot write the results"):
            write_outputs(locked, {"run": 1})
    finally:
        locked.chmod(0o700)
