"""Bounds of a staged estimation (aerosid.validation.staged) and the case layer's staged
runs: stage_passes, the delay step, x0 settings of sub-models, propagated std."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid import FlightData, Model, output_error
from aerosid.cases import load_case, run_case
from aerosid.cases.pipeline import delay_step
from aerosid.errors import CaseFileError
from aerosid.models._jax import jnp
from aerosid.models.transform import select_outputs
from aerosid.testing import short_period_problem
from aerosid.validation.staged import StagedCovariance, held_sensitivity
from test_cases_stages import SP, _csv


def _static():
    """y1 = a u1, y2 = b u2 + a u3: a from y1, then b from y2 with a held."""
    def h(t, x, u, p):
        return jnp.stack([p["a"] * u[0], p["b"] * u[1] + p["a"] * u[2]])

    return Model(states=[], inputs=["u1", "u2", "u3"], outputs=["y1", "y2"],
                 parameters={"a": 1.0, "b": 1.0}, f=None, h=h, name="static")


def test_propagation_is_the_closed_form_of_two_linear_stages():
    rng = np.random.default_rng(3)
    t = np.arange(400) * 0.01
    u = rng.standard_normal((t.size, 3))
    y1 = 2.0 * u[:, 0] + 0.3 * rng.standard_normal(t.size)
    y2 = -1.0 * u[:, 1] + 2.0 * u[:, 2] + 0.1 * rng.standard_normal(t.size)
    data = FlightData.from_arrays(t, {"u1": u[:, 0], "u2": u[:, 1], "u3": u[:, 2],
                                      "y1": y1, "y2": y2})
    model = _static()
    r1 = output_error(select_outputs(model, ["y1"]), data, fixed=["b"], progress=False)
    m2 = select_outputs(model, ["y2"])
    held = {"a": r1.values["a"]}
    r2 = output_error(m2, data, parameters=held, fixed=["a"], progress=False)
    S = held_sensitivity(r2, m2, data, ["a"], values=held)
    # b = sum u2 (y2 - a u3) / sum u2^2: db/da = -sum u2 u3 / sum u2^2
    slope = -np.sum(u[:, 1] * u[:, 2]) / np.sum(u[:, 1] ** 2)
    assert S[0, 0] == pytest.approx(slope, rel=1e-12)
    cov = StagedCovariance().update(["a"], r1.covariance)
    cov = cov.update(["b"], r2.covariance, ["a"], S)
    var_a, var_b = r1.covariance[0, 0], r2.covariance[0, 0]
    assert cov.std()["b"] == pytest.approx(np.sqrt(var_b + slope**2 * var_a), rel=1e-9)
    assert cov.matrix[0, 1] == pytest.approx(slope * var_a, rel=1e-9)
    with pytest.raises(Exception, match="do not fit"):
        cov.update(["b"], r2.covariance, ["a", "b"], S)


def test_held_sensitivity_in_groups_is_the_closed_form():
    """Ten held coefficients, more than one moments pass serves with the free ones (groups
    of FREE_BUCKET - 3), and one that no output reaches (zero sensitivity, no pass)."""
    rng = np.random.default_rng(5)
    t = np.arange(300) * 0.01
    u = rng.standard_normal((t.size, 13)) + 0.5 * rng.standard_normal((t.size, 1))
    names = [f"k{i}" for i in range(13)]

    def h(t, x, u, p):
        return jnp.stack([sum(p[n] * u[i] for i, n in enumerate(names))])

    model = Model(states=[], inputs=[f"u{i}" for i in range(13)], outputs=["y"],
                  parameters={**{n: 1.0 for n in names}, "unused": 2.0}, f=None, h=h,
                  name="sum")
    y = u @ np.linspace(-1.0, 1.0, 13) + 0.05 * rng.standard_normal(t.size)
    data = FlightData.from_arrays(t, {**{f"u{i}": u[:, i] for i in range(13)}, "y": y})
    held = [*names[3:], "unused"]
    r = output_error(model, data, fixed=held, progress=False)
    S = held_sensitivity(r, model, data, held)
    M = u.T @ u                                   # the weight 1/R cancels in S
    expected = -np.linalg.solve(M[:3, :3], M[:3, 3:])
    np.testing.assert_allclose(S[:, :10], expected, rtol=1e-10, atol=1e-12)
    assert np.all(S[:, 10] == 0.0)


def test_delay_step():
    d = FlightData.from_arrays(np.arange(6) * 0.1, {"de": np.arange(6.0)})
    out = delay_step(d, channels={"de_cmd": "de"}, delay=0.2)
    np.testing.assert_allclose(out["de_cmd"], [0, 0, 0, 1, 2, 3], atol=1e-12)


def _sp_case(tmp_path, body: str, top: str = ""):
    ident = _csv(tmp_path / "ident.csv", SP.data[0])
    path = tmp_path / "case.toml"
    start = "\n".join(f"{k} = {SP.start[k]!r}" for k in ("Z_alpha", "Z_q", "Z_de", "M_alpha",
                                                          "M_q", "M_de"))
    path.write_text(f'output = "out"\n{top}[data]\nfiles = ["{ident}"]\n'
                    '[model]\nsource = "aerosid.models.library:short_period"\n'
                    f"[parameters]\n{start}\nZ0 = {{ value = 0.0, free = false }}\n"
                    "M0 = { value = 0.0, free = false }\n"
                    "[[pipeline]]\nstep = \"delay\"\nchannels = { de_late = \"de\" }\n"
                    "delay = 0.0\n" + body)
    return path


STAGED = """
[initial_state]
values = { alpha = 0.0, q = 0.0 }
free = ["alpha", "q"]
[model.inputs]
de = "de_late"
[[stage]]
name = "pitch"
method = "output_error"
free = ["M_alpha", "M_q", "M_de"]
pseudo_inputs = { alpha = "alpha" }
outputs = ["q"]
[[stage]]
name = "heave"
method = "output_error"
free = ["Z_alpha", "Z_q", "Z_de"]
pseudo_inputs = { q = "q" }
outputs = ["alpha"]
"""


def test_stage_passes_x0_of_sub_models_and_propagated_std(tmp_path):
    run = run_case(load_case(_sp_case(tmp_path, STAGED, "stage_passes = 2\n")),
                   colored_bounds=False, progress=False)     # propagate the plain bounds
    assert [s.name for s in run.stages] == ["pitch (pass 1)", "heave (pass 1)",
                                            "pitch (pass 2)", "heave (pass 2)"]
    first, _, pitch, heave = run.stages
    # the x0 table and free list cut to each sub-model's states (pitch: q only)
    assert set(first.result.free_names) == {"M_alpha", "M_q", "M_de", "x0_q"}
    assert set(heave.result.free_names) == {"Z_alpha", "Z_q", "Z_de", "x0_alpha"}
    assert first.propagated_std == pytest.approx({n: first.result.std[n] for n in first.free
                                                  if n in first.propagated_std})
    for n in ("Z_alpha", "Z_q", "Z_de"):         # heave holds the pitch estimates
        assert heave.propagated_std[n] >= heave.result.std[n] * (1 - 1e-9)
        assert abs(heave.result.values[n] - SP.truth[n]) < 3 * heave.propagated_std[n], n
    assert set(run.fit_table()["identification"]) == {"q", "alpha"}
    record = run.to_dict()
    assert record["stages"][3]["propagated_std"].keys() == {"Z_alpha", "Z_q", "Z_de", "x0_alpha"}


def test_stage_passes_needs_stages(tmp_path):
    path = _sp_case(tmp_path, '[method]\nname = "output_error"\n', "stage_passes = 2\n")
    with pytest.raises(CaseFileError, match="stage_passes: applies to"):
        load_case(path)


def _counting(monkeypatch, cls, name: str, counts: dict):
    """Count the calls of ``cls.name`` in ``counts[name]``."""
    original = getattr(cls, name)

    def counted(*args, **kwargs):
        counts[name] = counts.get(name, 0) + 1
        return original(*args, **kwargs)

    monkeypatch.setattr(cls, name, counted)


def test_staged_bounds_take_the_held_pass_and_equal_the_two_apart(monkeypatch):
    """A stage on a record of two stretches (2501 samples): its coloured-residual bounds come
    from the held-value sensitivities' pass (one moments pass in all, no forward-mode pass of
    the whole record), the same numbers as held_sensitivity and corrected_bounds called apart
    (two passes), and those of the whole record's forward-mode sensitivities to 1e-12."""
    from aerosid.models.simulate import Simulator
    from aerosid.validation.bounds import (
        bounds_from_sensitivities,
        corrected_bounds,
        estimate_problem,
    )
    from aerosid.validation.staged import staged_bounds

    sp = short_period_problem(2, duration=50.0)
    model, data = sp.model, list(sp.data)
    held = ["Z_alpha", "Z_q", "Z_de", "M0", "Z0"]
    values = {**sp.start, **{n: sp.truth[n] for n in held}}
    r = output_error(model, data, parameters=values, fixed=held, progress=False)
    counts: dict = {}
    for name in ("_moments_batch", "jacobian"):
        _counting(monkeypatch, Simulator, name, counts)
    S, bounds = staged_bounds(r, model, data, held, values=values, fixed=held)
    assert counts == {"_moments_batch": 1}
    counts.clear()
    S0 = held_sensitivity(r, model, data, held, values=values, fixed=held)
    apart = corrected_bounds(r, model, data, fixed=held)
    assert counts == {"_moments_batch": 2}
    assert np.array_equal(S, S0)
    for a, b in ((bounds.std, apart.std), (bounds.std_corrected, apart.std_corrected),
                 (bounds.covariance, apart.covariance)):
        assert np.array_equal(a, b)
    # the sensitivities of the whole record at once (Simulator.jacobian)
    problem, names, theta = estimate_problem(r, model, data, fixed=held)
    m = problem.maneuvers[0]
    y, J = problem.simulator.jacobian(theta[m.theta_index], problem.full_vector(m, theta),
                                      m.time, m.inputs, m.measured, m.positions)
    whole = bounds_from_sensitivities(r, names, [np.asarray(J)], [m.measured - np.asarray(y)])
    np.testing.assert_allclose(bounds.std_corrected, whole.std_corrected, rtol=1e-12)
    np.testing.assert_allclose(bounds.std, whole.std, rtol=1e-12)
    scale = np.sqrt(np.outer(np.diag(whole.covariance), np.diag(whole.covariance)))
    assert np.max(np.abs(bounds.covariance - whole.covariance) / scale) < 1e-12


def test_staged_run_takes_its_bounds_from_the_held_passes(tmp_path, monkeypatch):
    """A staged run with the coloured-residual bounds: each stage's propagation takes one
    moments pass after its estimate (pitch: its own, nothing estimated before; the whole
    model's: the pass of the pitch estimates it holds, which serves its bounds too) and the
    final bounds are the last stage's, without a pass of their own."""
    import aerosid.cases.run as run_module
    import aerosid.cases.stages as stages_module
    from aerosid.models.simulate import Simulator

    counts: dict = {}
    _counting(monkeypatch, Simulator, "_moments_batch", counts)
    _counting(monkeypatch, run_module, "_colored_bounds", counts)
    propagated, passes = stages_module._propagated, []

    def counted(*args):
        before = counts.get("_moments_batch", 0)
        out = propagated(*args)
        passes.append(counts["_moments_batch"] - before)
        return out

    monkeypatch.setattr(stages_module, "_propagated", counted)
    whole = STAGED.split("[[stage]]\nname = \"heave\"")[0] + (
        '[[stage]]\nname = "whole"\nmethod = "output_error"\nfree = ["Z_alpha", "Z_q", "Z_de"]\n')
    run = run_case(load_case(_sp_case(tmp_path, whole)), progress=False)
    assert passes == [1, 1]
    assert "_colored_bounds" not in counts
    pitch, last = run.stages
    assert run.colored_bounds is last.bounds
    assert last.bounds.names == last.result.free_names
    names = last.covariance.names                  # the pitch estimates propagated
    z = [names.index(n) for n in ("Z_alpha", "Z_q", "Z_de")]
    m = [names.index(n) for n in ("M_alpha", "M_q", "M_de")]
    assert np.all(last.covariance.matrix[np.ix_(z, m)] != 0.0)
