"""SIDPAC example 7.1 (Twin Otter lateral, frequency domain) within 0.1 std of the peer."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.estimation.frequency import fd_output_error, fd_regression
from aerosid.io import read
from aerosid.models.nondimensional import lateral_nondimensional, mean_condition
from conftest import shared_file

F71 = np.arange(0.1, 1.5 + 1e-9, 0.02)

# ../shared/data/README.md, frequency-domain references (SIDPAC 2.0 under Octave)
EE_REF = {
    "Cn": (["beta", "phat", "rhat", "da", "dr"],
           [0.0850522, -0.0552427, -0.200479, 3.98326e-4, -0.131904, -1.46e-5],
           [8.295e-4, 3.473e-3, 2.917e-3, 1.232e-3, 1.362e-3, 4.06e-5]),
    "CY": (["beta", "rhat", "dr"],
           [-0.845644, 0.954574, 0.336636, 1.685e-4],
           [8.191e-3, 5.213e-2, 2.541e-2, 7.73e-4]),
    "Cl": (["beta", "phat", "rhat", "da", "dr"],
           [-0.113762, -0.571564, 0.179157, -0.227049, 0.0258692, 1.434e-5],
           [1.579e-3, 6.611e-3, 5.554e-3, 2.346e-3, 2.593e-3, 7.72e-5]),
}
OE_REF = {"CY_beta": (-0.860832, 7.134e-3), "CY_r": (0.888834, 4.385e-2),
          "CY_dr": (0.3417, 2.167e-2), "Cl_beta": (-0.119795, 9.19e-4),
          "Cl_p": (-0.592847, 4.032e-3), "Cl_r": (0.173812, 2.934e-3),
          "Cl_da": (-0.23304, 1.461e-3), "Cl_dr": (0.0260597, 1.359e-3),
          "Cn_beta": (0.0854689, 5.545e-4), "Cn_p": (-0.0661027, 2.535e-3),
          "Cn_r": (-0.193295, 1.686e-3), "Cn_da": (-3.63508e-3, 9.41e-4),
          "Cn_dr": (-0.137372, 7.725e-4)}


def twin_otter_017():
    """Example 7.1 data (SI, rad, as the reader preset gives them) and the lateral model."""
    data = read(shared_file("sidpac/totter_f1_017_data.mat"), preset="sidpac-standard")
    return data, lateral_nondimensional(**mean_condition(data), g=32.174 * 0.3048)


@pytest.fixture(scope="module")
def example_7_1():
    data, model = twin_otter_017()
    ee = {c: fd_regression(data, c, terms, frequency=F71)
          for c, (terms, _, _) in EE_REF.items()}
    return data, model, ee


@pytest.mark.parametrize("coef", list(EE_REF))
def test_equation_error_matches_sidpac(example_7_1, coef):
    _, _, ee = example_7_1
    res = ee[coef]
    _, est, std = EE_REF[coef]
    assert res.n_samples == F71.size and res.dof == F71.size - len(est)
    assert np.all(np.abs(res.estimates - est) < 0.1 * np.asarray(std))
    assert np.all(np.abs(res.std / std - 1) < 0.01)        # std given to 4 digits


def test_output_error_matches_sidpac(example_7_1):
    data, model, ee = example_7_1
    start = {"CY_beta": ee["CY"]["beta"], "CY_r": ee["CY"]["rhat"], "CY_dr": ee["CY"]["dr"]}
    for c in ("Cl", "Cn"):
        for n, term in zip(("beta", "p", "r", "da", "dr"),
                           ("beta", "phat", "rhat", "da", "dr"), strict=True):
            start[f"{c}_{n}"] = ee[c][term]
    res = fd_output_error(model, data, frequency=F71, parameters=start)
    assert res.converged, res.message
    for name, (value, std) in OE_REF.items():
        k = res.names.index(name)
        assert abs(res.estimates[k] - value) < 0.1 * std, name
        assert abs(res.std[k] / std - 1) < 0.01, name
