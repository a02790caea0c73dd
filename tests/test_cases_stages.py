"""Stages, validation sets, references, fixed delays, the data pipeline (issue 11 items 2–6)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aerosid.cases import load_case, run_case
from aerosid.cli import main
from aerosid.errors import CaseFileError
from aerosid.estimation.output_error import output_error
from aerosid.testing import short_period_problem
from conftest import ROOT, shared_file

SP = short_period_problem(9, n_maneuvers=2)
FREE = ("Z_alpha", "Z_q", "Z_de", "M_alpha", "M_q", "M_de")


def _csv(path: Path, d) -> str:
    rows = zip(d.time, d["de"], d["alpha"], d["q"], strict=True)
    path.write_text("time,de,alpha,q\n"
                    + "\n".join(",".join(f"{v:.17g}" for v in row) for row in rows) + "\n")
    return path.name


def _case(tmp_path: Path, body: str, *, validation: str = "") -> Path:
    ident = _csv(tmp_path / "ident.csv", SP.data[0])
    _csv(tmp_path / "val.csv", SP.data[1])
    start = "\n".join(f"{k} = {SP.start[k]!r}" for k in FREE)
    path = tmp_path / "case.toml"
    path.write_text(f'output = "out"\n[data]\nfiles = ["{ident}"]\n{validation}'
                    '[model]\nsource = "aerosid.models.library:short_period"\n'
                    f"[parameters]\n{start}\nZ0 = {{ value = 0.0, free = false }}\n"
                    "M0 = { value = 0.0, free = false }\n"
                    "[initial_state]\nvalues = [0.0, 0.0]\n" + body)
    return path


TWO_STAGES = """
[[stage]]
name = "pitch"
method = "output_error"
free = ["M_alpha", "M_q", "M_de"]

[[stage]]
name = "all"
method = "output_error"
"""


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    path = _case(tmp_path_factory.mktemp("stages"), TWO_STAGES)
    return run_case(load_case(path), progress=False)


def test_stages_carry_estimates_forward(staged):
    first, second = staged.stages
    assert first.free == ("M_alpha", "M_q", "M_de")
    assert set(second.free) == set(FREE)
    # stage 1 fixed the Z derivatives at their start values
    assert all(first.result.values[n] == SP.start[n] for n in ("Z_alpha", "Z_q", "Z_de"))
    # stage 2 started from stage 1's estimates (first row of its parameter history)
    start2 = dict(zip(second.result.free_names, second.result.parameter_history[0],
                      strict=True))
    for n in first.free:
        assert start2[n] == first.result.values[n]
    # the chain ends at the optimum of a direct fit (within the convergence tolerance, far
    # inside the Cramér–Rao bounds), which recovers the truth
    direct = output_error(SP.model, SP.data[0], parameters=SP.start, fixed=("Z0", "M0"),
                          x0=[0.0, 0.0], progress=False)
    for n in FREE:
        assert abs(second.result.values[n] - direct.values[n]) < 0.01 * direct.std[n], n
        assert abs(second.result.values[n] - SP.truth[n]) < 3 * second.result.std[n], n
    table = staged.estimates()
    assert {e["stage"] for e in table.values()} == {"all"}
    assert table["M_q"]["std"] == second.result.std["M_q"]


def test_stage_records_in_result_json(staged):
    record = json.loads(json.dumps(staged.to_dict()))
    assert [s["name"] for s in record["stages"]] == ["pitch", "all"]
    assert record["stages"][0]["free"] == ["M_alpha", "M_q", "M_de"]
    assert record["estimates"]["Z_alpha"]["stage"] == "all"
    assert record["parameters"]["M_q"]["value"] == staged.result.values["M_q"]


def test_late_stage_failure_keeps_the_finished_stages(tmp_path, capsys):
    body = TWO_STAGES.replace('name = "all"\nmethod = "output_error"',
                              'name = "noise"\nmethod = "filter_error"\n'
                              'options = { process_noise = { nosuch = 0.1 } }')
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "report.html").write_text("report of an earlier run")
    path = _case(tmp_path, body)
    assert main(["run", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[[stage]] 2 ('noise', filter_error) failed" in err and "nosuch" in err
    record = json.loads((tmp_path / "out" / "result.json").read_text())
    assert [s["name"] for s in record["stages"]] == ["pitch"]
    assert "[[stage]] 2" in record["failed"]
    assert not (tmp_path / "out" / "report.html").exists()     # never a stale report
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["result.json"]


def test_first_stage_failure_writes_nothing(tmp_path, capsys):
    body = TWO_STAGES.replace('free = ["M_alpha", "M_q", "M_de"]', 'options = { max_iter = 0 }'
                              '\nfree = ["M_alpha", "M_q", "M_de"]\n[stage.regression]\n'
                              'output = "q"')
    with pytest.raises(CaseFileError, match=r"\[stage 1\] regression: does not apply"):
        load_case(_case(tmp_path, body))
    body = TWO_STAGES.replace('method = "output_error"\nfree',
                              'method = "output_error"\noptions = { optimiser = "x" }\nfree')
    assert main(["run", str(_case(tmp_path, body)), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[[stage]] 1" in err and "did you mean 'optimizer'" in err
    assert not (tmp_path / "out" / "result.json").exists()


def test_stage_names_checked_against_the_model(tmp_path):
    body = TWO_STAGES.replace('free = ["M_alpha", "M_q", "M_de"]', 'free = ["M_alfa"]')
    with pytest.raises(CaseFileError, match=r"\[stage 1\] M_alfa: .*did you mean 'M_alpha'"):
        run_case(load_case(_case(tmp_path, body)))


# ----------------------------------------------------------------------------- validation sets
VALIDATION = ('[validation]\nfiles = [{ path = "val.csv", label = "flight 2", '
              'segments = { first = [0.0, 6.0], second = [2.0, 10.0] } }]\n')


def test_validation_sets_and_one_fit_table(tmp_path, capsys):
    path = _case(tmp_path, '[method]\nname = "output_error"\n', validation=VALIDATION)
    assert main(["run", str(path), "--quiet", "--no-report"]) == 0
    out = capsys.readouterr().out
    assert "fit on the identification and validation sets:" in out
    assert "fit % flight 2:first" in out and "TIC flight 2:second" in out
    record = json.loads((tmp_path / "out" / "result.json").read_text())
    fits = record["fit_table"]
    assert list(fits) == ["identification", "flight 2:first", "flight 2:second"]
    assert set(record["validation"]) == {"flight 2:first", "flight 2:second"}
    v = record["validation"]["flight 2:first"]["maneuvers"][0]["time"]
    assert v[0] == 0.0 and v[-1] == pytest.approx(6.0)
    # same true model and noise level: prediction fits as well as identification
    for label in ("flight 2:first", "flight 2:second"):
        for o in ("alpha", "q"):
            assert fits[label][o]["tic"] < 2.5 * fits["identification"][o]["tic"], (label, o)
            assert fits[label][o]["tic"] < 0.1


# ----------------------------------------------------------------------------- references
def test_reference_table_abs_and_rel_errors(tmp_path, capsys):
    ref = "".join(f"{n} = {SP.truth[n]!r}\n" for n in ("M_alpha", "M_q", "Z_alpha"))
    path = _case(tmp_path, f'[reference]\n{ref}[method]\nname = "output_error"\n')
    run = run_case(load_case(path), progress=False)
    table = run.reference_table()
    for n in ("M_alpha", "M_q", "Z_alpha"):
        r, est = table[n], run.result.values[n]
        assert r["abs_error"] == est - SP.truth[n]
        assert r["rel_error"] == pytest.approx((est - SP.truth[n]) / abs(SP.truth[n]))
        assert abs(r["abs_error"]) < 3 * run.result.std[n]
    assert run.to_dict()["reference"] == {n: SP.truth[n] for n in table}
    assert "reference comparison:" in run.summary()
    bad = _case(tmp_path, '[reference]\nM_alfa = 1.0\n[method]\nname = "output_error"\n')
    with pytest.raises(CaseFileError, match=r"\[reference\] M_alfa: .*did you mean 'M_alpha'"):
        run_case(load_case(bad))


# ----------------------------------------------------------------------------- delays
def test_time_delay_can_be_fixed(tmp_path):
    body = ('[method]\nname = "output_error"\ninput_delay = { de = 0.03 }\n')
    path = _case(tmp_path, body)
    text = path.read_text().replace("[initial_state]",
                                    "delay_de = { value = 0.02, free = false }\n[initial_state]")
    path.write_text(text)
    res = run_case(load_case(path), progress=False).result
    p = {q.name: q for q in res.parameters}["delay_de"]
    assert (p.value, p.free, p.role) == (0.02, False, "delay")
    free = run_case(load_case(_case(tmp_path, body)), progress=False).result
    assert "delay_de" in free.free_names
    assert abs(free.values["delay_de"]) < 3 * free.std["delay_de"] + 1e-3   # truth: no delay


# ----------------------------------------------------------------------------- pipeline
def test_pipeline_derives_channels_and_records_the_steps(tmp_path):
    pipe = ('[constants]\nk = { value = 2.0, unit = "deg" }\n'
            '[[pipeline]]\nstep = "derive"\nchannels = { alpha2 = "alpha + k - k", '
            'qdeg = { expression = "q * 180 / pi", unit = "deg/s" } }\n'
            '[[pipeline]]\nstep = "slice"\nt_start = 0.5\n')
    path = _case(tmp_path, pipe + '[method]\nname = "output_error"\n'
                                  "max_iter = 1\n")
    job_case = load_case(path)
    assert job_case.constants == {"k": pytest.approx(np.deg2rad(2.0))}
    from aerosid.cases import prepare

    job = prepare(job_case)
    d = job.data[0]
    assert d.time[0] == pytest.approx(0.5)
    np.testing.assert_allclose(d["alpha2"], d["alpha"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(d["qdeg"], np.rad2deg(d["q"]), rtol=1e-14)
    assert d.channel("qdeg").unit == "deg/s"
    assert job_case.summary_dict()["pipeline"][1] == {"step": "slice",
                                                      "options": {"t_start": 0.5}}


@pytest.mark.parametrize("pipe, match", [
    ('[[pipeline]]\nstep = "derive"\nchannels = { x = "alpha * nope" }\n',
     r"\[\[pipeline\]\] step 1 \(derive\) on ident.csv: .*no channel\(s\) \['nope'\]"),
    ('[[pipeline]]\nstep = "derive"\nchannels = { x = "__import__(\'os\')" }\n',
     r"step 1 \(derive\).*only numbers, names"),
    ('[[pipeline]]\nstep = "smoth"\n', r"\[pipeline 1\] step: .*did you mean 'smooth'"),
    ('[[pipeline]]\nstep = "slice"\nt_strat = 1.0\n',
     r"\[pipeline 1\] t_strat: .*did you mean 't_start'"),
    ('[[pipeline]]\nstep = "filter"\nnames = ["q"]\nkernel = "airshp"\n',
     r"step 1 \(filter\).*did you mean 'airship'"),
])
def test_pipeline_errors_name_the_step_before_estimation(tmp_path, pipe, match):
    path = _case(tmp_path, pipe + '[method]\nname = "output_error"\n')
    with pytest.raises(CaseFileError, match=match):
        from aerosid.cases import prepare

        prepare(load_case(path))


# ----------------------------------------------------------------------------- example
@pytest.mark.slow
def test_hfb320_three_stage_example(tmp_path, capsys):
    """Equation-error start values -> output error (= FVSysID's optimum) -> filter error."""
    from aerosid.estimation.filter_error import filter_error
    from test_output_error_reference import HFB_EST, HFB_NAMES, HFB_STD

    shared_file("fvsysid/hfb320_1_10.asc")
    case = ROOT / "examples" / "hfb320_three_stage.toml"
    assert main(["run", str(case), "--quiet", "--no-report", "--output", str(tmp_path)]) == 0
    capsys.readouterr()
    record = json.loads((tmp_path / "result.json").read_text())
    stages = {s["name"]: s for s in record["stages"]}
    assert list(stages) == ["CD by equation error", "CL by equation error",
                            "Cm by equation error", "output error", "filter error"]
    assert set(stages["Cm by equation error"]["assigned"]) == {"Cm0", "Cm_V", "Cm_alpha",
                                                               "Cm_q", "Cm_de"}
    oe = stages["output error"]["result"]["parameters"]
    for name, est, std in zip(HFB_NAMES, HFB_EST, HFB_STD, strict=True):
        assert abs(oe[name]["value"] - est) < 0.05 * std, name   # FVSysID's OE optimum
    # the filter-error stage is exactly filter_error from the output-error estimates
    c = load_case(case)
    from aerosid.cases import prepare

    job = prepare(c)
    start = {n: stages["output error"]["assigned"][n] for n in HFB_NAMES}
    direct = filter_error(job.model, list(job.data), parameters=start,
                          x0=list(c.initial_state.values), x0_free=False, progress=False,
                          **c.stages[-1].method.options)
    fe = record["parameters"]
    for name in HFB_NAMES:
        assert fe[name]["value"] == pytest.approx(direct.values[name], rel=1e-9)
        assert record["estimates"][name]["stage"] == "filter error"


# ----------------------------------------------------------------------------- pseudo-inputs
def test_substitute_states_feeds_the_measured_state():
    from aerosid import simulate
    from aerosid.models.transform import select_outputs, substitute_states

    model, d = SP.model, SP.data[0]
    sub = substitute_states(model, ["alpha"])
    assert (sub.states, sub.inputs, sub.outputs) == (("q",), ("de", "alpha"), model.outputs)
    assert substitute_states(model, ["alpha"]) is sub            # one object, compiled once
    truth = {**model.parameters, **SP.truth}
    _, y_full = simulate(model, d.time, d.matrix(["de"]), x0=[0.0, 0.0], parameters=truth)
    alpha = np.asarray(y_full)[:, model.outputs.index("alpha")]
    _, y_part = simulate(sub, d.time, np.column_stack([d["de"], alpha]), x0=[0.0],
                         parameters=truth)
    q_full = np.asarray(y_full)[:, model.outputs.index("q")]
    q_part = np.asarray(y_part)[:, model.outputs.index("q")]
    assert np.max(np.abs(q_part - q_full)) < 1e-3 * np.max(np.abs(q_full))
    assert select_outputs(sub, ["q"]).outputs == ("q",)


def test_stage_with_pseudo_inputs_and_an_output_subset(tmp_path):
    body = TWO_STAGES.replace('free = ["M_alpha", "M_q", "M_de"]',
                              'free = ["M_alpha", "M_q", "M_de"]\n'
                              'pseudo_inputs = { alpha = "alpha" }\noutputs = ["q"]')
    run = run_case(load_case(_case(tmp_path, body)), progress=False)
    first, second = run.stages
    assert first.result.outputs == ("q",) and "de" in first.result.inputs
    for n in ("M_alpha", "M_q", "M_de"):    # q equation with measured alpha: near the truth
        assert abs(first.result.values[n] - SP.truth[n]) < 4 * first.result.std[n], n
    assert set(second.free) == set(FREE) and second.result.outputs == ("alpha", "q")
    bad = TWO_STAGES.replace('free = ["M_alpha", "M_q", "M_de"]',
                             'pseudo_inputs = { alpa = "alpha" }')
    with pytest.raises(CaseFileError, match=r"\[stage 1\] pseudo_inputs.alpa: not a state"):
        run_case(load_case(_case(tmp_path, bad)))


def test_report_of_a_staged_run_shows_stages_and_reference_errors(tmp_path, capsys):
    ref = f"[reference]\nM_alpha = {SP.truth['M_alpha']!r}\n"
    path = _case(tmp_path, ref + TWO_STAGES)
    assert main(["run", str(path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "stage 1: pitch (output_error)" in out and "reference comparison:" in out
    html = (tmp_path / "out" / "report.html").read_text()
    assert "Stage 1: pitch (output_error)" in html and "Stage 2: all (output_error)" in html
    assert "estimated in stage" in html and "rel error %" in html
    record = json.loads((tmp_path / "out" / "result.json").read_text())
    err = record["reference_comparison"]["M_alpha"]
    assert err["abs_error"] == record["parameters"]["M_alpha"]["value"] - SP.truth["M_alpha"]
    # the report rebuilt from result.json alone has the same sections
    assert main(["report", str(tmp_path / "out" / "result.json"), "-o",
                 str(tmp_path / "again.html")]) == 0
    assert "Stage 2: all (output_error)" in (tmp_path / "again.html").read_text()
