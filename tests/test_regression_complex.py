"""Complex (frequency-domain) least squares: real parameters, N - p degrees of freedom."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from aerosid.errors import OptionError
from aerosid.estimation.regression import RegressionResult, least_squares


@pytest.fixture(scope="module")
def complex_problem():
    rng = np.random.default_rng(7)
    n, theta = 80, np.array([1.5, -0.7, 0.2])
    X = rng.normal(size=(n, 3)) + 1j * rng.normal(size=(n, 3))
    noise = 0.05 * (rng.normal(size=n) + 1j * rng.normal(size=n))
    return X, X @ theta + noise, theta


def test_complex_estimate_is_the_real_parameter_minimiser(complex_problem):
    X, z, theta = complex_problem
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no ComplexWarning: nothing is cast to real
        res = least_squares(X, z, ["a", "b", "c"])
    M = np.real(X.conj().T @ X)
    est = np.linalg.solve(M, np.real(X.conj().T @ z))
    np.testing.assert_allclose(res.estimates, est, rtol=1e-12)
    v = z - X @ est
    s2 = np.vdot(v, v).real / (X.shape[0] - 3)          # N - p, N complex equations
    np.testing.assert_allclose(res.std, np.sqrt(np.diag(s2 * np.linalg.inv(M))), rtol=1e-10)
    assert res.dof == X.shape[0] - 3
    assert np.iscomplexobj(res.residuals)
    assert np.all(np.abs(res.estimates - theta) < 3 * res.std)


def test_complex_std_convention_over_seeds():
    """SIDPAC's std (s² = v^H v / (N - p)) is sqrt(2) times the scatter for circular noise.

    Circular complex noise puts half its variance in each of the 2N real equations, which
    the N - p convention of the peers does not split; the module docstring says so.
    """
    rng = np.random.default_rng(11)
    X = rng.normal(size=(60, 2)) + 1j * rng.normal(size=(60, 2))
    ests, stds = [], []
    for _ in range(300):
        z = X @ [1.0, 2.0] + 0.1 * (rng.normal(size=60) + 1j * rng.normal(size=60))
        r = least_squares(X, z)
        ests.append(r.estimates)
        stds.append(r.std)
    ratio = np.mean(stds, axis=0) / np.std(ests, axis=0)
    assert np.all(np.abs(ratio / np.sqrt(2) - 1) < 0.12)


def test_complex_round_trip_and_errors(complex_problem):
    X, z, _ = complex_problem
    res = least_squares(X, z)
    back = RegressionResult.from_json(res.to_json())
    np.testing.assert_allclose(back.residuals, res.residuals)
    with pytest.raises(OptionError, match="tls"):
        least_squares(X, z, method="tls")
    with pytest.raises(OptionError, match="colored"):
        least_squares(X, z, colored=True)
