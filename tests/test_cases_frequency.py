"""Frequency-domain methods in case files: SIDPAC example 7.1 through ``aerosid run``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aerosid.cli import main
from conftest import shared_file
from test_frequency_reference import EE_REF, OE_REF

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run_json(case: str, tmp_path, capsys) -> dict:
    shared_file("sidpac/totter_f1_017_data.mat")
    assert main(["run", str(EXAMPLES / case), "--json", "--output", str(tmp_path)]) == 0
    return json.loads(capsys.readouterr().out)


def test_fd_equation_error_case_reproduces_example_7_1_cn(tmp_path, capsys):
    d = _run_json("twin_otter_fd_equation_error.toml", tmp_path, capsys)
    terms, est, std = EE_REF["Cn"]
    assert d["names"] == [*terms, "const"]
    assert np.all(np.abs(np.array(d["estimates"]) - est) < 0.1 * np.array(std))
    assert np.allclose(d["std"], std, rtol=0.01)
    assert (tmp_path / "result.json").is_file()


def test_fd_output_error_case_reproduces_example_7_1(tmp_path, capsys):
    d = _run_json("twin_otter_fd_output_error.toml", tmp_path, capsys)
    values = dict(zip(d["names"], d["estimates"], strict=True))
    stds = dict(zip(d["names"], d["std"], strict=True))
    assert set(values) == set(OE_REF)
    for name, (ref, ref_std) in OE_REF.items():
        assert abs(values[name] - ref) < 0.1 * ref_std, name
        assert stds[name] == pytest.approx(ref_std, rel=0.01), name


def test_fd_method_options_are_checked(tmp_path, capsys):
    case = tmp_path / "bad.toml"
    text = (EXAMPLES / "twin_otter_fd_equation_error.toml").read_text()
    case.write_text(text.replace("../../shared", str(shared_file(
        "sidpac/totter_f1_017_data.mat").parents[2])).replace("band = [0.1, 1.5]",
                                                              "band = [0.1]"))
    assert main(["run", str(case), "--output", str(tmp_path / "out")]) == 2
    assert "band" in capsys.readouterr().err
