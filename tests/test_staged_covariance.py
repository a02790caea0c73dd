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
