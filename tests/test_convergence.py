"""Honest convergence: validated tolerances, the cost *and* the remaining-step criterion,
POOR_FIT for fits worse than a constant, and start values that diverge.

The SIDPAC oe_lat (Twin Otter lateral) case of the issue is not in ../shared/data; the
same effect is shown on SIDPAC's oe_lon Twin Otter record (a flat likelihood: 25
iterations to the optimum): with a loose det-R tolerance the det-R rule alone stops
0.43 std short of the optimum, the new rule within 0.05 std. The optimum is that of
aerosid's RK4 model; SIDPAC itself integrates with RK2 (0.76 std apart, see
test_validation_reference.py), so the comparison is made against the optimum of the
same model.
"""

from __future__ import annotations

import math
from contextlib import nullcontext

import numpy as np
import pytest

from aerosid import FlightData, output_error
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.filter_error import filter_error
from aerosid.estimation.results import Status
from aerosid.io import read
from aerosid.models import LinearModel
from aerosid.models.library import hfb320_longitudinal
from aerosid.models.simulate import simulate
from conftest import shared_file
from test_output_error_reference import HFB_EST, HFB_NAMES, HFB_STD
from test_validation_reference import NAMES, SIDPAC_CRB, twin_otter

HFB_X0 = [106.023, 0.111685, 0.104887, -0.00332659]
HFB_START = dict(zip(HFB_NAMES, [5.67516e-3, 7.72612e-3, 0.674256, -0.318267, 0.260317, 5.37576,
                                 4.98218e-2, 1.89182e-2, -0.498586, -25.8439, -0.990687],
                     strict=True))


@pytest.fixture(scope="module")
def first_order():
    """ẋ = a x + b u, y = x: a = −8 1/s, b = 4; 10 s of doublets, seeded noise 0.01."""
    model = LinearModel(states=["x"], inputs=["u"], outputs=["x"], A=[["a"]], B=[["b"]],
                        C=[[1]], D=[[0]], parameters={"a": -8.0, "b": 4.0}, name="first_order")
    t = np.arange(0, 10.0, 0.01)
    u = np.sign(np.sin(2 * np.pi * 0.4 * t))
    _, y = simulate(model, t, u[:, None], x0=[0.0])
    z = y[:, 0] + np.random.default_rng(7).normal(0, 0.01, t.size)
    return model, FlightData.from_arrays(t, {"u": u, "x": z})


@pytest.mark.parametrize("bad", [math.inf, math.nan, -1e-4, 0.0, "x"])
def test_tolerances_are_validated(first_order, bad):
    model, data = first_order
    for name in ("tol_cost", "tol_param", "tol_step"):
        with pytest.raises(OptionError, match=f"{name} must be a finite positive number"):
            output_error(model, data, x0=[0.0], **{name: bad})
    with pytest.raises(OptionError, match="tol_cost must be a finite positive number"):
        filter_error(model, data, x0=[0.0], tol_cost=bad, process_noise={"x": 0.1})


def test_det_R_alone_stops_short_along_flat_directions():
    model, data, x0 = twin_otter()
    crb = np.array(SIDPAC_CRB)
    optimum = output_error(model, data, x0=x0, max_iter=100, tol_cost=1e-10, progress=False)
    best = np.array([optimum.values[n] for n in NAMES])
    old = output_error(model, data, x0=x0, tol_cost=1e-2, tol_step=1e6, progress=False)
    new = output_error(model, data, x0=x0, tol_cost=1e-2, progress=False)
    short = [np.max(np.abs(np.array([r.values[n] for n in NAMES]) - best) / crb)
             for r in (old, new)]
    assert short[0] > 0.3 and short[1] < 0.1, short
    assert new.converged and new.iterations > old.iterations
    assert new.extras["step_in_std"][-1] < 0.1 < new.extras["step_in_std"][-3]
    assert "remaining Gauss-Newton step" in new.message


def test_a_fit_worse_than_a_constant_is_never_converged(first_order):
    model, data = first_order
    flipped = FlightData.from_arrays(data.time, {"u": data["u"], "x": -data["x"]})
    # the sign of b is held wrong by its bound: the best it can do is worse than a constant
    fixed = output_error(model, flipped, x0=[0.0], parameters={"b": 4.0}, fixed=["a"],
                         bounds={"b": (3.0, 5.0)}, progress=False)
    assert fixed.status is Status.POOR_FIT
    assert "worse than a constant model for x" in fixed.message
    assert fixed.fit["x"]["fit_percent"] < 0


def test_diverging_start_is_diagnosed_by_time_and_parameter(first_order):
    model, data = first_order
    with pytest.raises(EstimationError, match=r"not finite \(outputs not finite from t = 8\.86 s "
                       r"in maneuver 1\): it becomes finite with any one of a = 80, b = 4 set to "
                       r"0; start values a = 80, b = 4"):
        output_error(model, data, x0=[0.0], parameters={"a": 80.0}, start_phase="none")
    with pytest.raises(OptionError, match="start_phase must be"):
        output_error(model, data, x0=[0.0], start_phase="yes")


# ------------------------------------------------------------------ HFB-320 start values
def perturbed_start(seed: int) -> dict[str, float]:
    """HFB-320 start values (data README) times 10^U(−1, 1), each sign flipped with p = 1/2."""
    rng = np.random.default_rng(seed)
    start = np.array([HFB_START[n] for n in HFB_NAMES])
    factor = 10 ** rng.uniform(-1, 1, start.size) * np.where(rng.random(start.size) < 0.5, -1, 1)
    return dict(zip(HFB_NAMES, start * factor, strict=True))


@pytest.fixture(scope="module")
def hfb320_data():
    return read(shared_file("fvsysid/hfb320_1_10.asc"), preset="fvsysid-hfb320")


def reaches_reference(result) -> bool:
    est = np.array([result.values[n] for n in HFB_NAMES])
    return result.converged and bool(np.all(np.abs(est - HFB_EST) < 0.1 * np.array(HFB_STD)))


def run_from(data, seed, **options):
    return output_error(hfb320_longitudinal(), data, x0=HFB_X0, parameters=perturbed_start(seed),
                        progress=False, **options)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
def test_hfb320_perturbed_start_values_reach_the_reference(hfb320_data, seed):
    """Seed 0 diverges at the start (CD_alpha named), seed 2 stalls at det R 1.6e14."""
    with pytest.raises(EstimationError, match="CD_alpha = -0.0814276 set to 0") if seed == 0 \
            else nullcontext():
        first = run_from(hfb320_data, seed, start_phase="none")
        assert first.status is Status.STALLED and first.cost > 1e10
    result = run_from(hfb320_data, seed)
    assert reaches_reference(result)
    assert [s["gain"] for s in result.options["start_phase"]["stages"]] == [1.0, 0.2]


@pytest.mark.slow
def test_hfb320_thirty_perturbed_starts(hfb320_data):
    """Before: 4 of 30 reach the reference, 17 stop with a start simulation not finite."""
    before = after = 0
    for seed in range(30):
        try:
            before += reaches_reference(run_from(hfb320_data, seed, start_phase="none"))
        except EstimationError as exc:
            assert "it becomes finite with" in str(exc) or "no single parameter" in str(exc)
        result = run_from(hfb320_data, seed)
        after += reaches_reference(result)
        assert result.converged or result.cost > 1e3 * 3.0161e-24  # never a false CONVERGED
    assert (before, after) == (4, 30)
