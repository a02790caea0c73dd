"""Multivariate orthogonal functions: SIDPAC offit reproduction and seeded truth."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.io import loadmat

from aerosid import FlightData
from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.orthogonal import (
    monomial_exponents,
    orthogonal_fit,
    orthogonal_fit_data,
)
from conftest import shared_file


@pytest.fixture(scope="module")
def demo():
    return loadmat(shared_file("sidpac/offit_demo_data.mat"), squeeze_me=True)


def test_reproduces_sidpac_offit_demo(demo):
    """Terms, coefficients, variances and PSE stored with SIDPAC's answer."""
    r = orthogonal_fit(demo["x"], demo["z"], max_orders=demo["nord"],
                       max_total_order=int(demo["maxord"]), variables=["alpha", "mach"])
    assert r.codes == tuple(int(c) for c in demo["iap"])         # 0 1 2 10 11 20 12
    assert r.names == ("const", "alpha", "alpha^2", "mach", "alpha*mach", "mach^2",
                       "alpha^2*mach")
    np.testing.assert_allclose(r.estimates, demo["ap"], rtol=1e-9)
    np.testing.assert_allclose(r.variances, demo["s2ap"], rtol=1e-9)
    assert r.pse == pytest.approx(float(demo["pse"]), rel=1e-9)
    np.testing.assert_allclose(r.fitted, demo["y"], atol=1e-10)
    assert r.n_functions == 7
    # the penalty counts the monomials the retained functions are built from (8: alpha^3
    # is generated before alpha^2*mach), not the 7 functions
    assert r.pse - 2 * r.noise_bound * 8 / r.fitted.size == pytest.approx(
        np.mean(r.residuals ** 2), rel=1e-9)
    d = json.loads(r.to_json(include_series=False))
    assert d["codes"] == [0, 1, 2, 10, 11, 20, 12] and "fitted" not in d
    assert "alpha^2*mach" in r.summary()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_seeded_scattered_data_recover_the_truth(seed):
    """Random (not gridded) alpha, Mach: true terms selected, estimates within 3 std."""
    rng = np.random.default_rng(seed)
    n = 600
    alpha = rng.uniform(-0.1, 0.4, n)
    mach = rng.uniform(0.3, 0.9, n)
    truth = {"const": 0.05, "alpha": 4.0, "alpha^2": -3.0, "mach": 0.4, "alpha*mach": 1.5}
    z = (truth["const"] + truth["alpha"] * alpha + truth["alpha^2"] * alpha ** 2
         + truth["mach"] * mach + truth["alpha*mach"] * alpha * mach)
    z = z + 0.01 * rng.standard_normal(n)
    r = orthogonal_fit(np.column_stack([alpha, mach]), z, max_orders=[3, 3],
                       max_total_order=3, variables=["alpha", "mach"],
                       noise_variance=0.01 ** 2)
    assert set(r.names) == set(truth)
    for name, value in truth.items():
        k = r.names.index(name)
        assert abs(r.estimates[k] - value) < 3 * r.std[k], name
    np.testing.assert_allclose(r.predict(np.column_stack([alpha, mach])), r.fitted)


def test_generation_order_and_data_front_door():
    assert monomial_exponents([4, 4], 2) == ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))
    assert monomial_exponents([1, 0], 3) == ((0, 0), (1, 0))
    t = np.arange(200) * 0.1
    a = 0.2 * np.sin(t)
    d = FlightData.from_arrays(t, {"alpha": a, "CL": 0.1 + 5.0 * a}, units={"CL": ""})
    r = orthogonal_fit_data(d, "CL", ["alpha"], max_orders=[3], max_total_order=3)
    assert r.names == ("const", "alpha")
    assert r["alpha"] == pytest.approx(5.0, rel=1e-9)
    with pytest.raises(EstimationError, match="no channel"):
        orthogonal_fit_data(d, "Cm", ["alpha"], max_orders=[3], max_total_order=3)


def test_errors():
    x = np.linspace(0.1, 1, 20)
    with pytest.raises(OptionError, match="max_orders"):
        orthogonal_fit(x, x, max_orders=[2, 2], max_total_order=2)
    with pytest.raises(EstimationError, match="non-finite"):
        orthogonal_fit(np.where(x > 0.5, np.nan, x), x, max_orders=[2], max_total_order=2)
    with pytest.raises(EstimationError, match="more than"):
        orthogonal_fit(x[:3], x[:3], max_orders=[4], max_total_order=4)
    with pytest.raises(OptionError, match="noise_variance"):
        orthogonal_fit(x, x, max_orders=[2], max_total_order=2, noise_variance=-1.0)
    with pytest.raises(EstimationError, match="no term"):
        orthogonal_fit(x, x, max_orders=[2], max_total_order=2)["beta"]


def test_surface_figure(demo, tmp_path):
    from aerosid.report.figures import save_figure
    from aerosid.report.regression import plot_orthogonal_fit

    r = orthogonal_fit(demo["x"], demo["z"], max_orders=demo["nord"],
                       max_total_order=int(demo["maxord"]), variables=["alpha", "mach"])
    fig = plot_orthogonal_fit(r, demo["x"], demo["z"], grid=12)
    ax = fig.axes[0]
    assert ax.name == "3d" and "alpha^2*mach" in ax.get_title()
    lo, hi = ax.get_zlim()
    assert lo <= demo["z"].min() and hi >= demo["z"].max()
    assert save_figure(fig, tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(OptionError, match="one or two"):
        plot_orthogonal_fit(r, np.ones((5, 3)), np.ones(5))
