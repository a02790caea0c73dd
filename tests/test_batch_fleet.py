"""Fleet trends and outliers of a batch (pure numpy; no Dask needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerosid.batch import ItemOutcome, fleet_rows, fleet_trend


def test_trend_recovers_line_and_flags_only_the_planted_outlier():
    rng = np.random.default_rng(3)
    v = np.linspace(60.0, 120.0, 25)
    std = np.full(v.size, 0.02)
    y = -2.0 + 0.01 * v + rng.normal(0, 0.02, v.size)
    y[7] += 0.5                                   # 25 std off the trend
    trend = fleet_trend(y, std, v)
    assert trend.slope == pytest.approx(0.01, abs=0.002)
    assert trend.intercept == pytest.approx(-2.0, abs=0.15)
    assert trend.outliers.tolist() == [i == 7 for i in range(v.size)]
    # the planted outlier does not drag the trend: its residual is the full offset
    assert trend.residuals[7] == pytest.approx(0.5, abs=0.06)


def test_without_condition_the_trend_is_the_weighted_mean():
    y = np.array([1.0, 1.1, 0.9, 1.0, 3.0])
    std = np.array([0.1, 0.1, 0.1, 0.1, 0.1])
    trend = fleet_trend(y, std)
    assert trend.slope == 0.0
    assert trend.intercept == pytest.approx(1.0, abs=1e-12)
    assert trend.outliers.tolist() == [False, False, False, False, True]


def test_items_within_their_own_bounds_are_not_outliers():
    # scatter about the trend is small, but item 2's own std is large: not an outlier
    y = np.array([1.0, 1.001, 1.3, 0.999, 1.0, 1.0005])
    std = np.array([0.001, 0.001, 0.2, 0.001, 0.001, 0.001])
    assert not fleet_trend(y, std).outliers.any()


def test_rows_flatten_estimates_conditions_and_failures():
    ok = ItemOutcome(key="a", label="f1.csv", status="ok", converged=True, iterations=4,
                     cost=1e-9, estimates={"M_q": -2.0}, std={"M_q": 0.1},
                     fit_percent={"q": 97.0}, conditions={"mean_airspeed": 80.0})
    bad = ItemOutcome(key="b", label="f2.csv", status="failed", error="DataFileError: x")
    rows = fleet_rows([ok, bad])
    assert rows[0]["M_q"] == -2.0 and rows[0]["M_q_std"] == 0.1
    assert rows[0]["fit_q"] == 97.0 and rows[0]["mean_airspeed"] == 80.0
    assert math.isnan(rows[0]["mass"])
    assert rows[1]["status"] == "failed" and math.isnan(rows[1]["M_q"])
    assert rows[1]["error"] == "DataFileError: x"
    assert ItemOutcome.from_dict(ok.to_dict()) == ok
