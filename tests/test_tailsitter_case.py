"""The UAV study's 7-stage case files (examples/tailsitter/*.toml) on the simulated flights:
Table 3 as [[stage]] tables, every estimate within 3 bounds of the truth (each stage's
coloured-residual bounds with the uncertainty of the values it held propagated), fit % per
output on both flights, the CFD comparison of Table 4."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from aerosid.cases import load_case, run_case
from aerosid.io.writers import write_csv
from aerosid.models.tailsitter import CFD, COEFFICIENTS

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tailsitter"
sys.path.insert(0, str(EXAMPLE))

import simulate_flights as sf  # noqa: E402
import stages as st  # noqa: E402

GN = "tailsitter_seven_stage.toml"
NM = "tailsitter_seven_stage_nelder_mead.toml"


def test_case_files_hold_table_3():
    """Both case files: the stages of stages.STAGES (subset, output, substituted
    measurements), two passes, Nelder-Mead with the weights w_k in the one."""
    for name, optimizer in ((GN, None), (NM, "nelder-mead")):
        case = load_case(EXAMPLE / name)
        assert case.stage_passes == 2 and case.reference == dict(CFD)
        assert case.validation_reestimate == ()     # the study's Fig. 4: pure prediction
        assert len(case.stages) == len(st.STAGES)
        for spec, stage in zip(case.stages, st.STAGES, strict=True):
            assert spec.free == stage.free and spec.outputs == stage.outputs
            assert set(spec.pseudo_inputs) == set(stage.measured)
            assert spec.method.options.get("optimizer") == optimizer
            if optimizer:
                assert spec.weights == {stage.outputs[0]: 1.0}


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    root = tmp_path_factory.mktemp("tailsitter")
    (root / "out" / "tailsitter").mkdir(parents=True)
    for name, data in zip(("tailsitter_id.csv", "tailsitter_val.csv"), sf.flights(),
                          strict=True):
        write_csv(root / "out" / "tailsitter" / name, data)
    folder = root / "examples" / "tailsitter"
    folder.mkdir(parents=True)
    shutil.copy(EXAMPLE / GN, folder / GN)
    return run_case(load_case(folder / GN), progress=False)


@pytest.mark.slow
def test_seven_stage_case_within_three_bounds(staged):
    assert len(staged.stages) == 14 and staged.stages[-1].name.endswith("(pass 2)")
    estimates = staged.estimates()
    assert set(estimates) == {n for s in st.STAGES for n in s.free}      # the 19 coefficients
    propagated = {}
    for s in staged.stages:             # the last stage estimating each coefficient
        propagated.update(s.propagated_std)
    z = {n: (e["value"] - COEFFICIENTS[n]) / propagated[n] for n, e in estimates.items()}
    assert all(abs(v) < 3 for v in z.values()), z


@pytest.mark.slow
def test_seven_stage_case_fits_and_cfd_comparison(staged):
    fits = staged.fit_table()
    assert set(fits) == {"identification", "tailsitter_val.csv"}
    for prediction in (staged.validation, *staged.stage_validation):   # nothing re-estimated
        pred = prediction["tailsitter_val.csv"]
        assert pred.options["reestimated"] == [] and pred.iterations == 0
    for label, per in fits.items():
        assert set(per) == set(st.CHANNELS), label          # every output, by its stage
        # a_x is as small as its noise (fit about 25 %); the others fit well
        assert per["ax_i"]["fit_percent"] > 10, (label, per)
        assert all(per[o]["fit_percent"] > 60 for o in st.CHANNELS if o != "ax_i"), (label, per)
    ref = staged.reference_table()
    for n, value in CFD.items():
        est = staged.estimates()[n]["value"]
        assert ref[n]["abs_error"] == pytest.approx(est - value)
        if value:
            assert ref[n]["rel_error"] == pytest.approx((est - value) / abs(value))
