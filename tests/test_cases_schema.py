"""Case-file schema: every bad input is one typed error naming file, table and key."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aerosid.cases import load_case, run_case
from aerosid.cases import schema as S
from aerosid.cases.schema import parse_case
from aerosid.cli import main
from aerosid.errors import AerosidError, CaseFileError
from conftest import shared_file

ROOT = Path(__file__).resolve().parents[1]
HFB = ROOT.parent / "shared" / "data" / "fvsysid" / "hfb320_1_10.asc"
GOOD = f"""name = "t"
[data]
files = ["{HFB}"]
preset = "fvsysid-hfb320"
[model]
source = "aerosid.models.library:hfb320_longitudinal"
options = {{ rho = 0.792 }}
[parameters]
CD0 = 5.67516e-3
Cm_q = {{ value = -25.8, free = true, lower = -60.0, upper = 0.0 }}
[initial_state]
values = "measured"
[method]
name = "output_error"
max_iter = 5
tol_cost = 1e-4
"""


def _write(tmp_path, text: str | bytes, name="case.toml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


# (case text, table/key the message must name, words of the message)
BAD = [
    (_replace("tol_cost = 1e-4", 'tol_cost = "x"'), "[method] tol_cost", "must be a number"),
    (_replace("tol_cost = 1e-4", "tol_cost = -1e-4"), "[method] tol_cost", "must be positive"),
    (_replace("tol_cost = 1e-4", "tol_cost = nan"), "[method] tol_cost", "finite"),
    (_replace("tol_cost = 1e-4", "tol_cost = inf"), "[method] tol_cost", "finite"),
    (_replace("tol_cost = 1e-4", "tol_cost = 0.0"), "[method] tol_cost", "must be positive"),
    (_replace("max_iter = 5", "max_iter = -1"), "[method] max_iter", "at least 0"),
    (_replace("max_iter = 5", "max_iter = 2.5"), "[method] max_iter", "integer"),
    (_replace("max_iter = 5", "multistart = { n = 0 }"), "[method] multistart.n", "at least 1"),
    (_replace("max_iter = 5", "multistart = { n = 2, spread = -0.3 }"),
     "[method] multistart.spread", "must be positive"),
    (_replace("max_iter = 5", "multistart = { n = 2, sprad = 0.3 }"),
     "[method] multistart.sprad", "did you mean 'multistart.spread'"),
    (_replace("max_iter = 5", "multistart = { spread = 0.3 }"), "[method] multistart",
     "needs n"),
    (_replace("max_iter = 5", "multistart = 5"), "[method] multistart", "must be a table"),
    (_replace('name = "output_error"', 'name = "ekf"\nmultistart = { n = 2 }'),
     "[method] multistart", "does not apply to method 'ekf'"),
    (_replace("CD0 = 5.67516e-3", 'CD0 = { value = "x" }'), "[parameters] CD0.value",
     "must be a number"),
    (_replace("CD0 = 5.67516e-3", 'CD0 = { value = 0.1, free = "no" }'),
     "[parameters] CD0.free", "true or false"),
    (_replace("CD0 = 5.67516e-3", "CD0 = { value = 0.1, fre = false }"),
     "[parameters] CD0.fre", "did you mean 'CD0.free'"),
    (_replace("CD0 = 5.67516e-3", "CD0 = { value = 0.1, lower = 1.0, upper = 0.0 }"),
     "[parameters] CD0.upper", "not above lower"),
    (_replace("CD0 = 5.67516e-3", "CD0 = nan"), "[parameters] CD0", "finite"),
    (_replace('preset = "fvsysid-hfb320"', 'channel_map = "x"'),
     "[data] files[1].channel_map", "must be a table"),
    (_replace('preset = "fvsysid-hfb320"', "units = 5"), "[data] files[1].units",
     "must be a table"),
    (_replace('preset = "fvsysid-hfb320"', 'preset = "fvsysid-hfb320"\nt_start = "a"'),
     "[data] files[1].t_start", "must be a number"),
    (_replace('preset = "fvsysid-hfb320"', 'preset = "fvsysid-hfb320"\nt_start = 5.0\n'
              "t_end = 2.0"), "[data] files[1].t_end", "not after t_start"),
    (GOOD.replace(f'files = ["{HFB}"]', "files = [5]"), "[data] files[1]",
     "path string or a table"),
    (GOOD.replace(f'files = ["{HFB}"]', "files = []"), "[data] files",
     "non-empty"),
    (GOOD.replace(f'files = ["{HFB}"]', 'files = [{ path = "a.asc", lable = "x" }]'),
     "[data] files[1].lable", "did you mean 'files[1].label'"),
    (GOOD.replace(f'files = ["{HFB}"]', 'files = [{ path = "a.asc", segments = { s = [2.0, '
                                         '1.0] } }]'),
     "[data] files[1].segments.s", "not after t_start"),
    (_replace('preset = "fvsysid-hfb320"', 'prest = "fvsysid-hfb320"'), "[data] prest",
     "did you mean 'preset'"),
    (_replace('source = "aerosid.models.library:hfb320_longitudinal"', 'source = ":"'),
     "[model] source", "'module:function'"),
    (_replace('source = "aerosid.models.library:hfb320_longitudinal"', "source = 5"),
     "[model] source", "must be a string"),
    (_replace('source = "aerosid.models.library:hfb320_longitudinal"',
              'source = "a:b:c"'), "[model] source", "'module:function'"),
    (_replace('options = { rho = 0.792 }', 'options = "rho"'), "[model] options",
     "must be a table"),
    (_replace('options = { rho = 0.792 }', 'inputs = { de = 5 }'), "[model] inputs.de",
     "must be a string"),
    (_replace('name = "output_error"', 'name = "output_eror"'), "[method] name",
     "did you mean 'output_error'"),
    (_replace('name = "output_error"', "name = 3"), "[method] name", "must be a string"),
    (_replace('values = "measured"', 'values = "measurd"'), "[initial_state] values",
     "did you mean 'measured'"),
    (_replace('values = "measured"', 'values = "measured"\nfrom_maneuver = 0'),
     "[initial_state] from_maneuver", "at least 1"),
    (_replace('values = "measured"', 'values = "measured"\nfree = "yes"'),
     "[initial_state] free", "true or false"),
    (_replace('[initial_state]', '[initial_sate]'), "initial_sate",
     "did you mean 'initial_state'"),
    (_replace('[initial_state]', '[regression]\noutput = "Cm"\n[initial_state]'),
     "regression", "does not apply to method 'output_error'"),
    (_replace('name = "t"', "name = 5"), "name", "must be a string"),
    (_replace('[method]\nname = "output_error"', '[method]\nmax_it = 1'), "[method] name",
     "missing"),
    (_replace("[method]", '[validation]\nfiles = ["v.asc"]\nreestimate = ["bias"]\n[method]'),
     "[validation] reestimate[1]", "did you mean 'biases'"),
    (_replace("[method]", '[validation]\nfiles = ["v.asc"]\nreestimate = "x0"\n[method]'),
     "[validation] reestimate", "must be a list of strings"),
    (_replace("[method]", '[validation]\nfiles = ["v.asc"]\nreestimate = ["x0", "x0"]\n'
                          "[method]"), "[validation] reestimate", "more than once"),
    (_replace("[method]", "[validation]\nreestimate = []\n[method]"),
     "[validation] reestimate", "applies to validation files"),
    (_replace("[method]", '[validation]\nfiles = ["v.asc"]\nreestimat = []\n[method]'),
     "[validation] reestimat", "did you mean 'reestimate'"),
    ("[data\nfiles = 1\n", "", "invalid TOML"),
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", "", "invalid TOML"),
]


@pytest.mark.parametrize("text, where, words", BAD)
def test_bad_inputs_name_file_table_and_key(tmp_path, text, where, words):
    path = _write(tmp_path, text)
    with pytest.raises(CaseFileError) as info:
        load_case(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert where in message and words in message, message
    assert "\n" not in message


def test_bad_case_exits_2_with_one_line(tmp_path, capsys):
    path = _write(tmp_path, _replace("tol_cost = 1e-4", 'tol_cost = "x"'))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[method] tol_cost" in err


def test_non_utf8_and_existing_output_file(tmp_path):
    path = _write(tmp_path, GOOD.encode() + b"# \xff\xfe\n")
    with pytest.raises(CaseFileError, match="not UTF-8"):
        load_case(path)
    (tmp_path / "taken").write_text("x")
    path = _write(tmp_path, 'output = "taken"\n' + GOOD)
    with pytest.raises(CaseFileError, match=r"output: .*taken is an existing file"):
        load_case(path)


def test_good_case_parses_to_typed_tables(tmp_path):
    case = load_case(_write(tmp_path, GOOD))
    assert case.method.name == "output_error" and case.method.options == {
        "max_iter": 5, "tol_cost": 1e-4}
    assert case.model.options == {"rho": 0.792}
    cd0, cmq = case.parameters
    assert (cd0.name, cd0.value, cd0.free, cd0.bounded) == ("CD0", 5.67516e-3, True, False)
    assert (cmq.value, cmq.lower, cmq.upper) == (-25.8, -60.0, 0.0)
    assert case.output == (tmp_path / "out" / "case").resolve()
    assert case.data[0].preset == "fvsysid-hfb320"


def test_adapter_errors_before_any_estimation(tmp_path):
    shared_file("fvsysid/hfb320_1_10.asc")
    cases = [
        (_replace("tol_cost = 1e-4", 'tol_cost = 1e-4\noptimiser = "lm"'),
         "[method] optimiser", "did you mean 'optimizer'"),
        (_replace("tol_cost = 1e-4", 'tol_cost = 1e-4\nfixed = ["CD0"]'),
         "[method] fixed", "[parameters]"),
        (_replace("tol_cost = 1e-4", "tol_cost = 1e-4\noptimizer = 5"),
         "[method] optimizer", "must be a string"),
        (_replace('name = "output_error"', 'name = "filter_error"\nprocess_noise = 5'),
         "[method] filter_error", "process_noise must be a mapping"),
        (_replace("[initial_state]", '[[pipeline]]\nstep = "smooth"\nnames = ["q"]\n'
                                     "bogus = 1\n[initial_state]"),
         "[[pipeline]] step 1 (smooth)", "bogus"),
    ]
    for text, where, words in cases:
        with pytest.raises(AerosidError) as info:
            run_case(load_case(_write(tmp_path, text)), progress=False)
        assert str(info.value).startswith(str(tmp_path))
        assert where in str(info.value) and words in str(info.value), str(info.value)
    # an estimator's own typed error gets the case file and method in front
    path = _write(tmp_path, _replace('values = "measured"', "values = [106.0, 0.1]"))
    with pytest.raises(AerosidError) as info:
        run_case(load_case(path), progress=False)
    assert str(info.value).startswith(f"{path}: [method] output_error: ")
    assert "2 values, the model has 4 states" in str(info.value)


def test_validation_reestimate_is_what_the_prediction_estimates(tmp_path):
    """Default: x0 re-estimated on the validation maneuver (FVSysID's convention);
    ``reestimate = []``: the final model simulated from the measured x0, nothing estimated."""
    from aerosid.models.simulate import simulate
    from aerosid.validation.prediction import REESTIMABLE

    assert S.VALIDATION_REESTIMABLE == REESTIMABLE
    shared_file("fvsysid/hfb320_1_10.asc")
    runs = {}
    for key, line in (("default", ""), ("none", "reestimate = []\n")):
        text = _replace("[method]", f'[validation]\nfiles = ["{HFB}"]\n{line}[method]')
        case = load_case(_write(tmp_path, text))
        assert case.summary_dict()["validation_reestimate"] == (
            [] if line else list(REESTIMABLE))
        runs[key] = run_case(case, progress=False, colored_bounds=False)
    default, = runs["default"].validation.values()
    none, = runs["none"].validation.values()
    model = runs["none"].model
    states = model.states
    assert default.options["reestimated"] == [f"x0_{s}" for s in states]
    assert none.options["reestimated"] == [] and none.iterations == 0
    fit, = none.maneuvers
    x0 = [none.values[f"x0_{s}"] for s in states]
    np.testing.assert_array_equal(x0, [runs["none"].data[0][s][0] for s in states])
    values = {n: v for n, v in runs["none"].result.values.items() if n in model.parameters}
    _, y = simulate(model, fit.time, fit.inputs, parameters=values, x0=x0)
    np.testing.assert_allclose(fit.simulated, y, rtol=1e-12, atol=0)
    assert default.cost < none.cost          # the re-estimated x0 fits better


def test_terms_empty_without_constant(tmp_path):
    data = shared_file("sidpac/swr_demo_data.mat")
    path = _write(tmp_path, f'[data]\nfiles = ["{data}"]\n[regression]\noutput = "z"\n'
                  'terms = []\nconstant = false\n[method]\nname = "least_squares"\n')
    with pytest.raises(CaseFileError, match=r"\[regression\] terms: is empty and constant"):
        run_case(load_case(path))


@pytest.mark.parametrize("old, new, message", [
    ("tol_cost = 1e-4", 'tol_cost = "x"', "[method] tol_cost"),
    (f'files = ["{HFB}"]', 'files = ["missing.asc"]', "missing.asc: file not found"),
    ("[method]", '[validation]\nfiles = ["gone.asc"]\n[method]', "gone.asc: file not found"),
    ('source = "aerosid.models.library:hfb320_longitudinal"', 'source = "os:system"',
     "is not allowed"),
])
def test_a_bad_case_or_missing_data_fails_without_importing_jax_or_scipy(tmp_path, old, new,
                                                                         message):
    if "gone.asc" in new:
        shared_file("fvsysid/hfb320_1_10.asc")  # read before the missing validation file
    path = _write(tmp_path, _replace(old, new))
    code = ("import sys\nfrom aerosid.cli import main\nrc = main(['run', sys.argv[1]])\n"
            "print(rc, sorted(m for m in ('jax', 'scipy', 'matplotlib') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.stdout.split("\n")[0] == "2 []", proc.stdout + proc.stderr
    assert message in proc.stderr


# ----------------------------------------------------------------------------- fuzzing
_EXAMPLES = int(os.environ.get("AEROSID_FUZZ_EXAMPLES", "150"))
_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                     st.sampled_from(["measured", "smoothed", "output_error", "x.csv",
                                      "aerosid.models.library:short_period", ":", "a:b"]))
_values = st.one_of(_scalars, st.lists(_scalars, max_size=4),
                    st.dictionaries(st.text(max_size=8), _scalars, max_size=4),
                    st.lists(st.dictionaries(st.text(max_size=8), _scalars, max_size=3),
                             max_size=3))
_KEYS = {
    "": ["name", "output", "description", "data", "model", "parameters", "initial_state",
         "biases", "method", "validation", "regression", "bogus"],
    "data": ["files", "preset", "channel_map", "units", "variable", "t_start", "t_end"],
    "model": ["source", "options", "inputs", "outputs"],
    "parameters": ["CD0", "Cm_q"],
    "initial_state": ["values", "free", "from_maneuver"],
    "biases": ["per_maneuver", "outputs"],
    "validation": ["files", "reestimate"],
    "method": ["name", "tol_cost", "max_iter", "tol_param", "optimizer", "multistart"],
}


def _base() -> dict:
    import tomllib

    return tomllib.loads(GOOD)


@st.composite
def _mutated(draw):
    doc = _base()
    for _ in range(draw(st.integers(1, 4))):
        table = draw(st.sampled_from(sorted(_KEYS)))
        key = draw(st.sampled_from(_KEYS[table]))
        value = draw(_values)
        target = doc if not table else doc.setdefault(table, {})
        if not isinstance(target, dict):
            continue
        if draw(st.booleans()) and key in target:
            del target[key]
        else:
            target[key] = value
    return doc


def _check_document(doc) -> None:
    path = Path("/nonexistent/case.toml")
    try:
        case = parse_case(doc, path)
    except CaseFileError as exc:
        assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc)
        return
    for p in case.parameters:
        assert p.value is None or math.isfinite(p.value)
    for key in ("tol_cost", "tol_param"):
        if key in case.method.options:
            assert case.method.options[key] > 0 and math.isfinite(case.method.options[key])
    reest = case.validation_reestimate          # parsed: distinct names predict takes
    assert set(reest) <= set(S.VALIDATION_REESTIMABLE) and len(set(reest)) == len(reest)
    if "multistart" in case.method.options:       # parsed: n a positive integer
        n = case.method.options["multistart"]["n"]
        assert isinstance(n, int) and not isinstance(n, bool) and n >= 1


@settings(max_examples=_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=_mutated())
def test_fuzzed_case_documents_parse_or_raise_case_file_error(doc):
    _check_document(doc)


@settings(max_examples=_EXAMPLES, deadline=None)
@given(data=st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_fuzzed_case_bytes_raise_only_case_file_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "case.toml"
    path.write_bytes(data)
    try:
        load_case(path)
    except CaseFileError as exc:
        assert str(exc).startswith(f"{path}")


def test_modes_of_a_least_squares_result_is_a_typed_error(tmp_path, capsys):
    shared_file("sidpac/totter_f1_017_data.mat")
    case = ROOT / "examples" / "twin_otter_cn_least_squares.toml"
    assert main(["run", str(case), "--quiet", "--no-report", "--output", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main(["modes", str(tmp_path / "result.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no state-space model (no [model] table)" in err


@pytest.mark.slow
@settings(max_examples=20 * _EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(doc=_mutated())
def test_fuzzed_case_documents_many(doc):
    """The fuzz above with twenty times the examples (slow run)."""
    _check_document(doc)
