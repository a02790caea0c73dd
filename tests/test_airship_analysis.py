"""Trim, linear models and modes of the airship (airship study ch. 3, Table C.2)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.analysis import modal_analysis
from aerosid.analysis.airship import trim_sweep
from aerosid.models.airship import lotte

# Table C.2 (flight F4S1e): A of the longitudinal model (u, w, q, θ), three columns
TABLE_C2 = {
    # model value (B/G = 0.98); Zu is not printed and taken as 0
    "model": ([[-0.099, -0.419, -0.023, -0.249], [0.0, -0.390, 3.937, 0.015],
               [-0.004, 0.108, -0.620, -0.137], [0, 0, 1, 0]],
              [-0.07, -1.15, 0.042 + 0.2j]),
    "fully parametrized": ([[-0.009, 0.108, -0.002, -0.140], [-0.005, -0.805, 4.212, 0.147],
                            [0.0073, 0.076, -1.209, -0.201], [0, 0, 1, 0]],
                           [-0.015, -1.491, -0.258 + 0.173j]),
    "reduced": ([[-0.0006, 0, 0, 0], [0, -0.88, 4.507, 0], [0, 0.068, -1.313, -0.198],
                 [0, 0, 1, 0]],
                [-0.0006, -1.590, -0.317 + 0.083j]),
}
# |computed - printed| allowed per column and mode (surge, heave, pendulum): the printed
# derivatives are rounded to 2-3 digits, and the model column lacks Zu. The model column's
# derivatives give surge -0.105 and heave -1.090 where the table prints -0.07 and -1.15
# (the pendulum, 0.0427 ± 0.1987i, agrees with the printed 0.042 ± 0.2i); the reduced
# model's derivatives give a pendulum of -0.292 ± 0.152i for the printed -0.317 ± 0.083i,
# the fully parametrized one -1.514 and -0.247 ± 0.185i for -1.491 and -0.258 ± 0.173i.
TOLERANCE = {"model": (0.04, 0.07, 0.005), "fully parametrized": (0.001, 0.025, 0.02),
             "reduced": (1e-9, 0.021, 0.075)}


@pytest.mark.parametrize("column", list(TABLE_C2))
def test_table_c2_linear_models_give_the_study_eigenvalues(column):
    A, printed = TABLE_C2[column]
    ma = modal_analysis(A, states=["u", "w", "q", "theta"], vehicle="airship")
    got = [ma.mode("surge").eigenvalue, ma.mode("heave/pitch subsidence").eigenvalue,
           ma.mode("longitudinal pendulum").eigenvalue]
    for g, p, tol in zip(got, printed, TOLERANCE[column], strict=True):
        assert abs(g - p) <= tol, (column, g, p)


SPEEDS = np.linspace(4.0, 12.0, 9)
HEAVINESS = np.linspace(0.85, 1.0, 4)
Z_CG = 4.6 * np.linspace(0.2, 0.5, 4)


@pytest.fixture(scope="module")
def sweep():
    """One compiled sweep: speeds at B/G 0.98, then B/G and z_CG at 8 m/s (figs. 3.4, 3.7, 3.8)."""
    n1, n2 = SPEEDS.size, HEAVINESS.size
    u0 = np.concatenate([SPEEDS, np.full(n2 + Z_CG.size, 8.0)])
    bg = np.concatenate([np.full(n1, 0.98), HEAVINESS, np.full(Z_CG.size, 0.98)])
    zcg = np.concatenate([np.full(n1 + n2, 0.45), Z_CG])
    model = lotte()
    return None, trim_sweep(model, u0, parameters={"heaviness": bg, "z_cg": zcg}), model


def test_every_condition_trims_in_level_flight(sweep):
    _, sw, model = sweep
    assert sw.success.all()
    assert np.max(sw.residual) < 1e-8
    x, u = sw.x, sw.u
    i = model.states.index
    # level: w/u = tan θ, and the CG terms balance the pitch: nothing lateral
    assert np.allclose(x[:, i("w")], x[:, i("u")] * np.tan(x[:, i("theta")]), atol=1e-10)
    assert np.allclose(x[:, [i("v"), i("p"), i("r"), i("phi")]], 0.0)
    # neutral buoyancy needs no incidence; drag rises with speed
    neutral = sw.conditions["heaviness"] == 1.0
    assert np.abs(x[neutral, i("theta")]).max() < 1e-10
    assert np.all(np.diff(u[:9, model.inputs.index("thrust")]) > 0)


def test_sweep_linear_models_equal_the_generic_linearisation(sweep):
    from aerosid.analysis.trim import linearise

    _, sw, model = sweep
    k = 5
    p = {n: float(v[k]) for n, v in sw.conditions.items() if n in model.parameters}
    lin = linearise(model, sw.x[k], sw.u[k], parameters=p)
    assert np.allclose(sw.A[k], lin.A, rtol=1e-10, atol=1e-12)
    assert np.allclose(sw.C[k], lin.C, rtol=1e-10, atol=1e-12)
    lon = sw.subsystem(k, "longitudinal")
    assert lon.states == ("u", "w", "q", "theta") and lon.inputs == ("de", "thrust")
    lat = sw.subsystem(k, "lateral")
    assert lat.states == ("v", "p", "r", "phi") and lat.inputs == ("dr", "da")


def test_complex_step_jacobians_are_jax_forward_mode_ones_to_rounding(sweep):
    """The sweep's A, B, C, D (complex steps on the NumPy model) are JAX's forward-mode
    Jacobians of the same model at the same point to rounding: 1e-14 of each matrix's
    largest entry (1e-10 and 1e-12 in the test above)."""
    import jax

    _, sw, model = sweep
    for k in (0, 10, 16):
        p = {n: float(sw.conditions[n][k]) if n in sw.conditions else v
             for n, v in model.parameters.items()}
        for fn, (M, N) in ((model.f, (sw.A, sw.B)), (model.h, (sw.C, sw.D))):
            exact = jax.jacfwd(lambda x, u, fn=fn, p=p: fn(0.0, x, u, p),
                               argnums=(0, 1))(sw.x[k], sw.u[k])
            for got, want in zip((M[k], N[k]), exact, strict=True):
                want = np.asarray(want)
                assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))


def test_a_model_without_the_array_namespace_is_refused():
    """trim_sweep evaluates f and h with NumPy (``xp``): a model whose equations do not
    take it is refused with the reason."""
    from aerosid.errors import ModelError
    from aerosid.models.model import Model

    model = lotte()
    bare = Model(states=model.states, inputs=model.inputs, outputs=model.outputs,
                 parameters=model.parameters, f=lambda t, x, u, p: model.f(t, x, u, p),
                 h=model.h, name="wrapped")
    with pytest.raises(ModelError, match="wrapped: trim_sweep needs an airship model"):
        trim_sweep(bare, 9.5)


def test_sweep_without_observations_has_the_same_trim_and_a_b_to_the_bit(sweep):
    """observations=False (the a priori model's sweep) trims and linearises the same: the
    same x, u, A, B to the last bit, no outputs."""
    _, sw, model = sweep
    bare = trim_sweep(model, sw.conditions["u0"], observations=False,
                      parameters={n: sw.conditions[n] for n in ("heaviness", "z_cg")})
    for name in ("x", "u", "A", "B", "residual"):
        np.testing.assert_array_equal(getattr(bare, name), getattr(sw, name), err_msg=name)
    assert bare.outputs == () and bare.C.shape == (len(sw), 0, 12)
    assert bare.D.shape == (len(sw), 0, len(model.inputs))
    assert bare.subsystem(3, "lateral").outputs == ()


def test_named_modes_follow_the_studys_trends(sweep):
    _, sw, _ = sweep
    heave = [sw.modes(i).mode("heave/pitch subsidence").eigenvalue.real for i in range(9)]
    assert np.all(np.diff(heave) < 0)            # heave damping grows with speed (3.3.2)
    pend = [sw.modes(i).mode("longitudinal pendulum").omega_n for i in range(13, 17)]
    assert np.all(np.diff(pend) > 0)             # lower CG, faster pendulum (fig. 3.8)
    names = {m.name for m in sw.modes(4, "lateral").modes}
    assert names == {"roll pendulum", "sideslip subsidence", "yaw subsidence"}
    # the pendulum at rest-like low speed is near the gravity pendulum of the CG offset
    assert 0.15 < sw.modes(0).mode("longitudinal pendulum").omega_n < 0.35


def test_root_locus_figure_has_both_subsystems(sweep):
    from aerosid.report.airship import plot_airship_root_loci

    _, sw, _ = sweep
    fig = plot_airship_root_loci(sw, swept="u0", label="u0 [m/s]")
    axes = fig.get_axes()
    assert len(axes) == 3                         # two planes and the colour bar
    n_points = sum(len(c.get_offsets()) for c in axes[0].collections)
    assert n_points == 4 * len(sw)


def test_table_c2_interference_factors_give_the_study_unstable_pendulum():
    """With the hull-fin interference fitted to Table C.2 (the study gives no values, B.4.4)
    the linearised Lotte has the a priori model's derivatives and its unstable pendulum;
    the defaults give a stable one (the difference the example README explains)."""
    from aerosid.analysis.airship import study_derivatives
    from aerosid.models.airship import TABLE_C2_INTERFERENCE

    model = lotte()
    sw = trim_sweep(model, np.full(2, 9.5),
                    parameters={k: np.array([model.parameters[k], v])
                                for k, v in TABLE_C2_INTERFERENCE.items()})
    fitted = study_derivatives(sw, 1)
    for name, printed, rel in (("Mw", 0.108, 0.02), ("Mq", -0.620, 0.03), ("Mth", -0.137, 0.03),
                               ("Zw", -0.390, 0.1), ("Zq", 3.937, 0.1)):
        assert fitted[name] == pytest.approx(printed, rel=rel), name
    study = sw.modes(1).mode("longitudinal pendulum").eigenvalue
    assert study.real > 0 and abs(study - (0.042 + 0.2j)) < 0.02
    nominal = sw.modes(0).mode("longitudinal pendulum").eigenvalue
    assert nominal.real < -0.05


def test_a_priori_comparison_figure_draws_normalised_estimates_with_bounds():
    from aerosid.report.airship import plot_a_priori_comparison

    prior, values, std = {"Zw": -0.5, "Mq": -1.0}, {"Zw": -0.6, "Mq": -0.9}, {"Zw": 0.1,
                                                                             "Mq": 0.05}
    fig = plot_a_priori_comparison(prior, values, std, ["Zw", "Mq"], k=3.0)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["Zw", "Mq"]
    assert np.allclose(ax.containers[0].lines[0].get_ydata(), [-1.2, -0.9])
    bars = ax.containers[0].lines[2][0].get_segments()
    assert np.allclose([s[:, 1] for s in bars], [[-1.8, -0.6], [-1.05, -0.75]])
