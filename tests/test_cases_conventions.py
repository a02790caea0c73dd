"""``[method] conventions = "fvsysid" | "sidpac"``: a case follows a peer's conventions."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aerosid.cli import main
from conftest import shared_file

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "hfb320_output_error.toml"


def _options(tmp_path, capsys, extra: str) -> dict:
    data = shared_file("fvsysid/hfb320_1_10.asc")
    text = EXAMPLE.read_text().replace("../../shared/data/fvsysid/hfb320_1_10.asc", str(data))
    text = text.replace("max_iter = 50", f"max_iter = 1\n{extra}")
    case = tmp_path / "case.toml"
    case.write_text(text, encoding="utf-8")
    code = main(["run", str(case), "--json", "--no-report", "--output", str(tmp_path / "o")])
    out = capsys.readouterr()
    return code, (json.loads(out.out)["options"] if code == 0 else out.err)


@pytest.mark.parametrize(("extra", "expected"), [
    ('conventions = "sidpac"', {"integrator": "rk2"}),
    ('conventions = "fvsysid"', {"stabilization_convention": "fvsysid",
                                 "delay_convention": "fvsysid", "integrator": "rk4"}),
    ('conventions = "sidpac"\nintegrator = "rk4"', {"integrator": "rk4"}),   # explicit wins
    ("", {"integrator": "rk4", "stabilization_convention": "aerosid"}),
])
def test_peer_conventions_set_the_estimator_defaults(tmp_path, capsys, extra, expected):
    code, options = _options(tmp_path, capsys, extra)
    assert code == 0
    assert {k: options[k] for k in expected} == expected


def test_unknown_conventions_are_a_typed_error(tmp_path, capsys):
    code, err = _options(tmp_path, capsys, 'conventions = "fvsysd"')
    assert code == 2 and "conventions" in err and "did you mean 'fvsysid'" in err
