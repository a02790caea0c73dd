"""Safe model resolution: a case file cannot run code it does not name (issue 16 item 1)."""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aerosid.cases import load_case, load_model
from aerosid.cases._check import Where
from aerosid.cli import main
from aerosid.errors import CaseFileError
from aerosid.models import LinearModel

FACTORY = ("from aerosid import model_factory\n"
           "from aerosid.models.library import short_period\n\n"
           "@model_factory\n"
           "def build(*, biases: bool = True, scale: float = 1.0):\n"
           "    return short_period(biases=biases)\n")


def _case(folder: Path, source: str, options: str = "", name: str = "case.toml") -> Path:
    """A case file naming ``source``, with a readable (short, all-zero) maneuver beside it:
    the data are read before the model is built, so the model's errors are what remain."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "maneuver.csv").write_text("t,de,alpha,q\n" + "".join(
        f"{0.1 * k:.1f},0,0,0\n" for k in range(20)))
    path = folder / name
    path.write_text(f'[data]\nfiles = ["maneuver.csv"]\n[model]\nsource = "{source}"\n'
                    + (f"options = {{ {options} }}\n" if options else "")
                    + '[method]\nname = "output_error"\n')
    return path


def _load(path: Path, **kw):
    case = load_case(path)
    return load_model(case.model.source, base_dir=case.folder, options=case.model.options,
                      where=Where(case.path), **kw)


@pytest.mark.parametrize("source, options", [
    ("os:system", 'command = "touch {sentinel}"'),
    ("subprocess:run", 'args = ["touch", "{sentinel}"]'),
    ("shutil:copyfile", 'src = "{victim}", dst = "{sentinel}"'),
    ("runpy:run_path", 'path_name = "{script}"'),
    ("os:remove", 'path = "{victim}"'),
    ("sys:exit", ""),
    ("builtins:exec", 'source = "open(\'{sentinel}\', \'w\')"'),
    ("this:x", ""),
])
def test_stdlib_functions_cannot_be_named(tmp_path, capsys, source, options):
    sentinel, victim, script = tmp_path / "sentinel", tmp_path / "victim", tmp_path / "s.py"
    victim.write_text("keep me")
    script.write_text(f"open({str(sentinel)!r}, 'w').write('ran')\n")
    opts = options.format(sentinel=sentinel, victim=victim, script=script)
    case = _case(tmp_path, source, opts)
    was_imported = "this" in sys.modules
    assert main(["run", str(case), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(case) in err and "[model] source" in err and "is not allowed" in err
    assert not sentinel.exists()
    assert victim.read_text() == "keep me"
    assert ("this" in sys.modules) == was_imported      # not even imported


def test_model_file_outside_the_case_folder_is_refused(tmp_path, capsys):
    sentinel = tmp_path / "imported"
    (tmp_path / "evil.py").write_text(f"open({str(sentinel)!r}, 'w')\n" + FACTORY)
    for source in ("../evil.py:build", f"{tmp_path / 'evil.py'}:build"):
        case = _case(tmp_path / "cases", source)
        assert main(["run", str(case), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "inside the case folder" in err and "--allow-external-model" in err, err
        assert not sentinel.exists()


def test_symbolic_link_out_of_the_case_folder_is_refused(tmp_path):
    (tmp_path / "evil.py").write_text(FACTORY)
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "model.py").symlink_to(tmp_path / "evil.py")
    with pytest.raises(CaseFileError, match="outside the case folder"):
        _load(_case(tmp_path / "cases", "model.py:build"))


def test_external_model_file_with_the_flag(tmp_path):
    (tmp_path / "shared_model.py").write_text(FACTORY)
    model = _load(_case(tmp_path / "cases", "../shared_model.py:build", "biases = false"),
                  allow_external=True)
    assert isinstance(model, LinearModel) and model.n_states == 2


def test_model_file_in_a_subfolder_of_the_case(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "sp.py").write_text(FACTORY)
    model = _load(_case(tmp_path, "models/sp.py:build", "biases = false"))
    assert "M_alpha" in model.parameters and "M0" not in model.parameters


@pytest.mark.parametrize("body, match", [
    ("def build():\n    return None\n", "not declared a model factory"),
    ("from aerosid import model_factory\n@model_factory\ndef build():\n"
     "    raise ValueError('no such aircraft')\n", "raised ValueError: no such aircraft"),
    ("from aerosid import model_factory\n@model_factory\ndef build():\n    return {'A': 1}\n",
     "returned dict, not an aerosid Model"),
    ("raise RuntimeError('broken file')\n", "failed to import: RuntimeError: broken file"),
    ("x = 1\n", "no function 'build'"),
])
def test_bad_model_files(tmp_path, capsys, body, match):
    (tmp_path / "model.py").write_text(body)
    case = _case(tmp_path, "model.py:build")
    with pytest.raises(CaseFileError, match=match):
        _load(case)
    assert main(["run", str(case), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(case) in err and "[model] source" in err


def test_library_factories_are_declared_and_options_checked(tmp_path):
    case = _case(tmp_path, "aerosid.models.library:hfb320_longitudinal", 'rho = "dense"')
    with pytest.raises(CaseFileError, match=r"\[model\] options.rho: must be a number"):
        _load(case)
    case = _case(tmp_path, "aerosid.models.library:hfb320_longitudinal", "roh = 0.8")
    with pytest.raises(CaseFileError, match=r"options.roh: .*did you mean 'rho'"):
        _load(case)
    case = _case(tmp_path, "aerosid.models.library:hfb320_longitudnal")
    with pytest.raises(CaseFileError, match="no function 'hfb320_longitudnal'"):
        _load(case)
    case = _case(tmp_path, "aerosid.models.library:G0")      # a constant, not a factory
    with pytest.raises(CaseFileError, match="not declared a model factory"):
        _load(case)
    case = _case(tmp_path, "aerosid.cli:main")               # aerosid, but not its models
    with pytest.raises(CaseFileError, match="is not allowed"):
        _load(case)
    model = _load(_case(tmp_path, "aerosid.models.library:hfb320_longitudinal", "rho = 0.8"))
    assert model.n_states == 4


def test_registered_entry_points(tmp_path, monkeypatch):
    (tmp_path / "third_party_models.py").write_text(FACTORY)
    monkeypatch.syspath_prepend(str(tmp_path))
    eps = [importlib.metadata.EntryPoint("my_sp", "third_party_models:build", "aerosid.models")]
    monkeypatch.setattr("aerosid.cases.models._entry_points", lambda: eps)
    by_name = _load(_case(tmp_path / "c", "my_sp", "biases = false"))
    by_value = _load(_case(tmp_path / "c", "third_party_models:build", "biases = false"))
    assert by_name.n_states == by_value.n_states == 2
    with pytest.raises(CaseFileError, match="did you mean 'my_sp'"):
        _load(_case(tmp_path / "c", "my_spp"))
    with pytest.raises(CaseFileError, match="is not allowed"):
        _load(_case(tmp_path / "c", "third_party_models:other"))


def test_python_m_does_not_import_from_the_working_directory(tmp_path):
    sentinel = tmp_path / "imported"
    (tmp_path / "numpy.py").write_text(f"open({str(sentinel)!r}, 'w')\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-m", "aerosid", "--version"], cwd=tmp_path,
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert not sentinel.exists()
