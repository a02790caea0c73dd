"""Other packages plug into the case layer with one line: a method adapter, a pipeline step."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.cases import load_case, prepare, run_case
from aerosid.cases import pipeline as P
from aerosid.cases import registry as R
from aerosid.cases.methods.equation_error import run_least_squares
from aerosid.errors import CaseFileError
from conftest import shared_file


@pytest.fixture
def clean_registries(monkeypatch):
    monkeypatch.setattr(R, "_METHODS", dict(R._METHODS))
    monkeypatch.setattr(P, "_STEPS", dict(P._STEPS))


def _scaled(data, *, names, factor: float = 2.0):
    """A user's step: channels ``names`` times ``factor``."""
    return data.with_channels({n: factor * data[n] for n in names},
                              units={n: data.channel(n).unit for n in names})


def test_register_a_step_and_a_method(tmp_path, clean_registries):
    data = shared_file("sidpac/swr_demo_data.mat")
    P.register_step("scaled", _scaled)
    calls = []

    def my_regression(job, **overrides):
        calls.append(job.method.options)
        return run_least_squares(job, **overrides)

    R.register_method("my_regression", my_regression, needs_model=False,
                      tables=("regression",))
    path = tmp_path / "c.toml"
    path.write_text(f'[data]\nfiles = ["{data}"]\n'
                    '[[pipeline]]\nstep = "scaled"\nnames = ["z"]\nfactor = 3.0\n'
                    '[regression]\noutput = "z"\nterms = ["x_1", "x_2", "x_4"]\n'
                    '[method]\nname = "my_regression"\nvariant = "ols"\n')
    case = load_case(path)
    raw = prepare(case).data[0]
    run = run_case(case)
    assert calls == [{"variant": "ols"}]
    plain = run_case(load_case(_plain(tmp_path, data))).result
    # z scaled by 3: every coefficient scales by 3
    np.testing.assert_allclose([run.result.values[n] for n in ("x_1", "x_2", "x_4", "const")],
                               [3 * plain.values[n] for n in ("x_1", "x_2", "x_4", "const")],
                               rtol=1e-10)
    assert raw["z"] == pytest.approx(3 * prepare(load_case(_plain(tmp_path, data))).data[0]["z"])
    assert run.to_dict()["case"]["pipeline"] == [
        {"step": "scaled", "options": {"names": ["z"], "factor": 3.0}}]
    path.write_text(path.read_text().replace("factor = 3.0", 'factor = "x"'))
    with pytest.raises(CaseFileError, match=r"\[pipeline 1\] factor: must be a number"):
        prepare(load_case(path))


def _plain(tmp_path, data):
    path = tmp_path / "plain.toml"
    path.write_text(f'[data]\nfiles = ["{data}"]\n'
                    '[regression]\noutput = "z"\nterms = ["x_1", "x_2", "x_4"]\n'
                    '[method]\nname = "least_squares"\n')
    return path


def test_registration_checks_its_arguments(clean_registries):
    with pytest.raises(ValueError, match="identifier"):
        R.register_method("my method", "a:b")
    with pytest.raises(ValueError, match="'module:function'"):
        P.register_step("x", "no_colon")
    R.register_method("later", "some.module:adapter")        # imported only when used
    assert "later" in R.method_names()
