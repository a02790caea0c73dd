"""Output-error options: full R, free initial states, output biases and delays, FD sensitivities,
model files next to a case, and the generic 6-DoF model."""

from __future__ import annotations

import json

import jax.numpy as jnp
import numpy as np
import pytest

from aerosid import FlightData, output_error, simulate
from aerosid.cli import main
from aerosid.models.library import rigid_body_6dof
from aerosid.testing import lateral_directional_problem, short_period_problem

SP_FIXED = ("Z0", "M0")


@pytest.fixture(scope="module")
def problem():
    return short_period_problem(21)


def test_full_noise_covariance_has_off_diagonal_terms(problem):
    r = output_error(problem.model, list(problem.data), parameters=problem.start,
                     fixed=SP_FIXED, x0=[0.0, 0.0], noise="full")
    d = output_error(problem.model, list(problem.data), parameters=problem.start,
                     fixed=SP_FIXED, x0=[0.0, 0.0])
    assert r.converged and r.R[0, 1] != 0.0 and d.R[0, 1] == 0.0
    assert r.cost <= d.cost  # det of the full covariance never exceeds det of its diagonal
    for n in d.free_names:
        assert r.values[n] == pytest.approx(d.values[n], abs=0.5 * d.std[n])


def test_free_initial_states_and_output_bias_are_recovered(problem):
    d = problem.data[0]
    x0_true = np.array([0.02, -0.03])
    u = d["de"][:, None]
    _, y = simulate(problem.model, d.time, u, parameters=problem.truth, x0=x0_true)
    rng = np.random.default_rng(3)
    y = y + rng.standard_normal(y.shape) * problem.noise_std + np.array([0.0, 0.01])
    data = FlightData.from_arrays(d.time, {"de": u[:, 0], "alpha": y[:, 0], "q": y[:, 1]})
    r = output_error(problem.model, data, parameters=problem.start, fixed=SP_FIXED,
                     x0=[0.0, 0.0], x0_free=True, output_bias=["q"])
    assert r.converged
    for name, true in (("x0_alpha", 0.02), ("x0_q", -0.03), ("bias_q", 0.01)):
        assert abs(r.values[name] - true) < 3 * r.std[name], name
    assert {p.role for p in r.parameters if p.free} == {"system", "initial_state", "output_bias"}


def test_output_time_delay_is_estimated(problem):
    d = problem.data[0]
    _, y = simulate(problem.model, d.time, d["de"][:, None], parameters=problem.truth)
    q_late = np.interp(d.time - 0.05, d.time, y[:, 1])  # the rate gyro lags by 50 ms
    rng = np.random.default_rng(8)
    data = FlightData.from_arrays(d.time, {
        "de": d["de"], "alpha": y[:, 0] + 0.002 * rng.standard_normal(d.n_samples),
        "q": q_late + 0.004 * rng.standard_normal(d.n_samples)})
    r = output_error(problem.model, data, parameters=problem.start, fixed=SP_FIXED,
                     x0=[0.0, 0.0], output_delay={"q": 0.0})
    assert abs(r.values["delay_q"] - 0.05) < 3 * r.std["delay_q"] and r.std["delay_q"] < 0.01


def test_finite_difference_sensitivities_reach_the_same_optimum(problem):
    kw = dict(parameters=problem.start, fixed=SP_FIXED, x0=[0.0, 0.0])
    exact = output_error(problem.model, list(problem.data), **kw)
    fd = output_error(problem.model, list(problem.data), sensitivities="fd", **kw)
    for n in exact.free_names:
        assert fd.values[n] == pytest.approx(exact.values[n], abs=1e-3 * exact.std[n])
        assert fd.std[n] == pytest.approx(exact.std[n], rel=1e-4)


@pytest.mark.slow
def test_lateral_spread_over_50_seeds_agrees_with_reported_std():
    names = ["L_beta", "L_p", "L_r", "L_da", "L_dr", "N_beta", "N_p", "N_r", "N_da", "N_dr"]
    est, std = [], []
    for seed in range(200, 250):
        p = lateral_directional_problem(seed)
        r = output_error(p.model, list(p.data), parameters=p.start, x0=[0.0, 0.0])
        est.append([r.values[n] for n in names])
        std.append([r.std[n] for n in names])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(std, axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), dict(zip(names, ratio, strict=True))


def test_case_with_a_model_file_next_to_it(tmp_path, capsys):
    p = short_period_problem(9)
    d = p.data[0]
    rows = zip(d.time, d["de"], d["alpha"], d["q"], strict=True)
    (tmp_path / "maneuver.csv").write_text(
        "time,de,alpha,q\n" + "\n".join(",".join(f"{v:.17g}" for v in row) for row in rows)
        + "\n")
    (tmp_path / "my_model.py").write_text(
        "from aerosid import model_factory\n"
        "from aerosid.models.library import short_period\n\n"
        "@model_factory\n"
        "def build(scale=1.0):\n"
        "    return short_period(biases=False)\n")
    start = "\n".join(f"{k} = {v!r}" for k, v in p.start.items() if k not in SP_FIXED)
    (tmp_path / "case.toml").write_text(
        '[data]\nfiles = ["maneuver.csv"]\n[model]\nsource = "my_model.py:build"\n'
        f"options = {{ scale = 2.0 }}\n[parameters]\n{start}\n"
        '[initial_state]\nvalues = [0.0, 0.0]\n[method]\nname = "output_error"\n')
    assert main(["run", str(tmp_path / "case.toml"), "--json", "--no-report"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["converged"]
    direct = output_error(p.model, d, parameters=p.start, fixed=SP_FIXED, x0=[0.0, 0.0])
    for n in ("M_alpha", "M_q", "M_de"):
        assert out["parameters"][n]["value"] == pytest.approx(direct.values[n], rel=1e-9)
    assert (tmp_path / "out" / "case" / "result.json").is_file()


def test_case_file_errors_exit_with_status_2(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text('[data]\nfiles = ["x.csv"]\n[model]\nsource = "m"\n'
                                       '[method]\nname = "output_error"\n')
    assert main(["run", str(tmp_path / "bad.toml")]) == 2
    assert "module:function" in capsys.readouterr().err
    (tmp_path / "typo.toml").write_text('[data]\nfiles = ["x.csv"]\n[modle]\nsource = "m:f"\n')
    assert main(["run", str(tmp_path / "typo.toml")]) == 2
    assert "modle" in capsys.readouterr().err


def test_rigid_body_6dof_free_fall_and_user_coefficients():
    def no_aero(air, controls, p):
        z = 0.0 * air["V"]
        return z, z, z, z, z, z

    model = rigid_body_6dof(coefficients=no_aero, parameters={"unused": 0.0})
    t = np.arange(0, 1.0001, 0.01)
    x, y = simulate(model, t, np.zeros((t.size, 4)), x0=[50, 0, 0, 0, 0, 0, 0, 0, 0])
    # no aerodynamics and no thrust: w grows at g, the accelerometers read zero specific force
    assert x[-1, 2] == pytest.approx(9.80665 * 1.0, rel=1e-9)
    assert np.allclose(y[:, 9:12], 0.0, atol=1e-12)
    # a steady roll: p constant, phi = p t
    x, _ = simulate(model, t, np.zeros((t.size, 4)), x0=[50, 0, 0, 0.2, 0, 0, 0, 0, 0])
    assert x[-1, 6] == pytest.approx(0.2, rel=1e-6) and x[-1, 3] == pytest.approx(0.2)
    assert isinstance(jnp.asarray(y), jnp.ndarray)
