"""Predicted Cramér–Rao bounds and D-optimal input design on the HFB-320 (issue 5)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.design import three_two_one_one
from aerosid.design.fisher import (
    MultistepFamily,
    optimise_input,
    predicted_information,
)
from aerosid.design.signals import SignalError
from aerosid.errors import ModelError
from aerosid.models.library import hfb320_longitudinal
from aerosid.models.linear import LinearModel  # noqa: F401  (models layer import check)
from conftest import shared_file

# FVSysID test case 4, output-error reference (../shared/data/README.md)
NAMES = ["CD0", "CD_V", "CD_alpha", "CL0", "CL_V", "CL_alpha", "Cm0", "Cm_V", "Cm_alpha",
         "Cm_q", "Cm_de"]
EST = [0.117758, -0.0517459, 0.234846, -0.204711, 0.363549, 3.21232, 0.134413, -0.0139045,
       -1.00241, -27.0570, -1.43707]
STD = [3.228e-3, 2.801e-3, 6.389e-3, 1.963e-2, 1.726e-2, 3.943e-2, 5.119e-3, 4.728e-3,
       8.674e-3, 0.6813, 1.743e-2]
DIAG_R = [0.325965, 5.17615e-6, 1.45097e-4, 6.93392e-6, 6.24068e-5, 6.03819e-4, 0.0471518]
X0 = [106.023, 0.111685, 0.104887, -0.00332659]


@pytest.fixture(scope="module")
def hfb():
    data = np.loadtxt(shared_file("fvsysid/hfb320_1_10.asc"))
    assert data.shape == (601, 20)
    model = hfb320_longitudinal(parameters=dict(zip(NAMES, EST, strict=True)))
    return model, data[:, 0], data[:, [1, 3]]  # time, [elevator, thrust]


def test_predicted_crb_on_flown_input_matches_output_error(hfb):
    model, t, u = hfb
    pred = predicted_information(model, t, u, noise_covariance=DIAG_R, x0=X0)
    assert pred.names == tuple(NAMES)
    ratio = pred.std / np.asarray(STD)
    # measured: all ratios within 0.1 %; the issue asks for 10 %
    np.testing.assert_allclose(ratio, 1.0, atol=0.01)
    # README: correlations above 0.9 are (CDV, CD0) 0.98, (CLV, CL0) 0.98, (CmV, Cm0) 0.99
    c = np.abs(pred.correlation)
    assert c[0, 1] == pytest.approx(0.98, abs=0.005)
    assert c[3, 4] == pytest.approx(0.98, abs=0.005)
    assert c[6, 7] == pytest.approx(0.99, abs=0.005)
    assert "Cm_q" in pred.summary()
    assert pred.to_dict()["names"] == NAMES


def test_optimised_multistep_beats_flown_input_at_same_amplitude(hfb):
    model, t, u = hfb
    de = u[:, 0]
    amplitude = float(np.max(np.abs(de - de[0])))  # flown elevator excursion from trim [rad]
    flown = predicted_information(model, t, u, noise_covariance=DIAG_R, x0=X0)
    base = u.copy()
    base[:, 0] = de[0]
    family = MultistepFamily(n_steps=6, length=30.0, amplitude=amplitude, t_start=1.0)
    design = optimise_input(model, t, family, family.variables_of([3, 2, 1, 1, 1, 1]),
                            input="de", base_inputs=base, noise_covariance=DIAG_R, x0=X0,
                            max_evaluations=150)
    pert = design.inputs[:, 0] - de[0]
    assert np.max(np.abs(pert)) <= amplitude * (1 + 1e-12)
    assert design.prediction.log_det >= design.start.log_det
    # measured: flown log det M = 124.86, optimised about 135 (D-criterion better by e^10)
    assert design.prediction.log_det > flown.log_det + 5.0
    assert "D-optimal" in design.summary()


def test_fisher_validation(hfb):
    model, t, u = hfb
    with pytest.raises(ModelError, match="noise_covariance"):
        predicted_information(model, t, u, noise_covariance=[1.0, 2.0], x0=X0)
    with pytest.raises(ModelError, match="free"):
        predicted_information(model, t, u, noise_covariance=DIAG_R, free=["nope"])
    fam = MultistepFamily(n_steps=4, length=10.0, amplitude=0.01)
    with pytest.raises(SignalError, match="start"):
        optimise_input(model, t, fam, [3, 2, 1, 1], input="de", base_inputs=u,
                       noise_covariance=DIAG_R, x0=X0)
    with pytest.raises(SignalError, match="criterion"):
        optimise_input(model, t, fam, fam.variables_of([3, 2, 1, 1]), input="de",
                       base_inputs=u, noise_covariance=DIAG_R, criterion="E")
    s = fam.signal(fam.variables_of([3, 2, 1, 1]))
    ref = three_two_one_one(10.0 / 7.0, amplitude=0.01)
    tt = np.arange(0.025, 12.0, 0.05)  # off the switching instants
    np.testing.assert_allclose(s.sample(tt), ref.sample(tt), atol=1e-12)


def test_optimised_multisine_amplitudes_beat_flat_power_at_same_peak(hfb):
    from aerosid.design.fisher import MultisineFamily

    model, t, u = hfb
    de = u[:, 0]
    amplitude = float(np.max(np.abs(de - de[0])))
    base = u.copy()
    base[:, 0] = de[0]
    family = MultisineFamily(harmonics=tuple(range(1, 13)), length=40.0, amplitude=amplitude,
                             t_start=2.0)
    design = optimise_input(model, t, family, np.ones(12), input="de", base_inputs=base,
                            noise_covariance=DIAG_R, x0=X0, max_evaluations=120)
    pert = design.inputs[:, 0] - de[0]
    assert np.max(np.abs(pert)) <= amplitude * (1 + 1e-9)  # the peak stays at the limit
    assert design.prediction.log_det > design.start.log_det + 0.5  # power moved where it pays
    with pytest.raises(SignalError, match="harmonics"):
        MultisineFamily(harmonics=(1, 1), length=10.0, amplitude=0.01)
