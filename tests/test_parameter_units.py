"""Units of estimated parameters: derived from the model, shown in summaries and the report,
SI by default, angles in degrees on request; bias sign convention and coloured residuals flagged."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aerosid import FlightData, output_error
from aerosid.errors import ModelError, UnitError
from aerosid.estimation.regression import least_squares_data
from aerosid.models import LinearModel
from aerosid.models.library import hfb320_longitudinal, short_period
from aerosid.testing import short_period_problem
from aerosid.units import angle_display, unit_quotient


def test_unit_algebra():
    assert unit_quotient("rad/s^2", "rad") == "1/s^2"
    assert unit_quotient("m/s^2", "rad") == "m/s^2/rad"
    assert unit_quotient("rad/s", "rad/s") == ""
    assert unit_quotient("", "rad") == "1/rad"
    value, unit = angle_display(-0.5, "1/rad", "deg")
    assert unit == "1/deg" and value == pytest.approx(-0.5 * math.pi / 180)
    assert angle_display(0.1, "rad/s", "deg") == (pytest.approx(0.1 * 180 / math.pi), "deg/s")
    assert angle_display(3.0, "1/s^2", "deg") == (3.0, "1/s^2")
    with pytest.raises(UnitError, match="not a product of SI units"):
        unit_quotient("ft/s", "s")


def test_linear_model_derives_parameter_units_from_its_signals():
    m = LinearModel(
        states=["alpha", "q"], inputs=["de"], outputs=["alpha", "q", "az"],
        A=[["Z_alpha", "1 + Z_q"], ["M_alpha", "M_q"]], B=[["Z_de"], ["M_de"]],
        C=[[1, 0], [0, 1], ["60 * Z_alpha", 0]], D=[[0], [0], ["K_az"]],
        state_bias=["Z0", "M0"], output_bias=[0, 0, "az_bias"],
        parameters=dict(Z_alpha=-1, Z_q=0, M_alpha=-5, M_q=-2, Z_de=-0.1, M_de=-8, Z0=0, M0=0,
                        az_bias=0, K_az=1),
        units={"alpha": "rad", "q": "rad/s", "de": "rad", "az": "m/s^2", "K_az": "m/s^2/rad"})
    assert {n: m.unit(n) for n in m.parameter_names} == {
        "Z_alpha": "1/s", "Z_q": "", "M_alpha": "1/s^2", "M_q": "1/s", "Z_de": "1/s",
        "M_de": "1/s^2", "Z0": "rad/s", "M0": "rad/s^2", "az_bias": "m/s^2",
        "K_az": "m/s^2/rad"}  # Z_alpha scaled in C: its A entry decides; K_az given
    with pytest.raises(ModelError, match="unknown name"):
        short_period().__class__(states=["a"], inputs=[], outputs=["a"], A=[[-1]], C=[[1]],
                                 parameters={}, units={"b": "rad"})


def test_library_models_declare_units():
    hfb = hfb320_longitudinal()
    assert hfb.unit("Cm_alpha") == "1/rad" and hfb.unit("CD0") == "" and hfb.unit("V") == "m/s"
    sp = short_period()
    assert sp.unit("M_alpha") == "1/s^2" and sp.unit("M0") == "rad/s^2"


@pytest.fixture(scope="module")
def estimate():
    p = short_period_problem(0)
    return output_error(p.model, list(p.data), parameters=p.start, fixed=("Z0", "M0"),
                        x0=[0.0, 0.0], output_bias=["q"], progress=False)


def _row(text, name):
    return next(line.split() for line in text.splitlines() if line.startswith(name + " "))


def test_summary_shows_units_and_converts_angles_on_request(estimate):
    si = estimate.summary()
    assert "measured = true + bias" in si and "opposite sign" in si  # the bias convention
    assert _row(si, "M_alpha")[-1] == "1/s^2" and _row(si, "Z_q")[-1] == "-"
    assert _row(si, "bias_q")[-1] == "rad/s" and _row(si, "x0_alpha")[-2:] == ["rad", "fixed"]
    deg = estimate.summary(angles="deg")
    row = _row(deg, "bias_q")
    assert row[-1] == "deg/s"
    assert float(row[1]) == pytest.approx(estimate.values["bias_q"] * 180 / math.pi, rel=1e-5)
    assert float(row[2]) == pytest.approx(estimate.std["bias_q"] * 180 / math.pi, rel=1e-3)
    assert _row(deg, "M_alpha")[1:3] == _row(si, "M_alpha")[1:3]  # 1/s^2 has no angle
    d = estimate.to_dict()["parameters"]
    assert d["M_alpha"]["unit"] == "1/s^2"
    back = type(estimate).from_dict(estimate.to_dict())
    assert back.summary() == si


def test_a_prediction_with_nothing_free_round_trips(estimate):
    """A validation flight predicted with nothing re-estimated has no free parameter: its
    record (as ``aerosid report`` reads it back) gives the same result."""
    from aerosid.validation import predict

    p = short_period_problem(1)
    pred = predict(estimate, list(p.data), model=p.model, reestimate=(), x0=[0.0, 0.0])
    assert pred.free_names == () and pred.parameter_history.shape[1] == 0
    back = type(pred).from_dict(json.loads(json.dumps(pred.to_dict())))
    assert back.parameter_history.shape == pred.parameter_history.shape
    assert back.summary() == pred.summary()
    assert {o: pytest.approx(f, rel=1e-12) for o, f in back.fit.items()} == pred.fit


def test_coloured_residuals_are_flagged_with_the_corrected_std(estimate):
    from aerosid.validation import corrected_bounds

    p = short_period_problem(0)
    # white measurement noise: Ljung-Box accepts, no flag
    b = corrected_bounds(estimate, p.model, list(p.data), fixed=("Z0", "M0"), x0=[0.0, 0.0],
                         output_bias=["q"])
    assert b.coloured_outputs == () and "coloured" not in estimate.summary(corrected=b).split(
        "parameter ")[0]
    # coloured noise (first-order Markov, 0.3 s): flagged, corrected std next to the CR std
    d = p.data[0]
    rng = np.random.default_rng(5)
    w = rng.standard_normal((d.n_samples, 2))
    for k in range(1, d.n_samples):
        w[k] = 0.93 * w[k - 1] + 0.37 * w[k]
    clean = output_error(p.model, d, parameters=p.truth, max_iter=0, fixed=("Z0", "M0"),
                         x0=[0.0, 0.0], progress=False).maneuvers[0].simulated
    noisy = clean + w * np.array(p.noise_std)
    data = FlightData.from_arrays(d.time, {"de": d["de"], "alpha": noisy[:, 0],
                                           "q": noisy[:, 1]})
    r = output_error(p.model, data, parameters=p.start, fixed=("Z0", "M0"), x0=[0.0, 0.0],
                     progress=False)
    b = corrected_bounds(r, p.model, data, fixed=("Z0", "M0"), x0=[0.0, 0.0])
    assert set(b.coloured_outputs) == {"alpha", "q"}
    text = r.summary(corrected=b)
    assert "residuals are coloured (Ljung–Box rejects whiteness for alpha, q)" in text
    row = _row(text, "M_alpha")
    assert float(row[4]) == pytest.approx(b.std_corrected[r.free_names.index("M_alpha")],
                                          rel=1e-3)
    assert float(row[4]) > 1.5 * float(row[2])


def test_regression_parameters_get_units_from_the_data_channels():
    t = np.arange(400) * 0.02
    rng = np.random.default_rng(1)
    alpha, q = 0.1 * np.sin(t), 0.2 * np.cos(1.3 * t)
    Cm = -0.8 * alpha - 12.0 * q + 0.02 + 1e-3 * rng.standard_normal(t.size)
    data = FlightData.from_arrays(t, {"alpha": alpha, "q": q, "Cm": Cm},
                                  units={"alpha": "rad", "q": "rad/s"})
    r = least_squares_data(data, "Cm", ["alpha", "q", "alpha*q"])
    assert r.units == {"alpha": "1/rad", "q": "s/rad", "alpha*q": "s/rad^2", "const": ""}
    row = _row(r.summary(angles="deg"), "alpha")
    assert row[-1] == "1/deg"
    assert float(row[1]) == pytest.approx(r["alpha"] * math.pi / 180, rel=1e-5)


def test_corrected_bounds_round_trip_keeps_the_whiteness_verdict():
    from aerosid.validation import CorrectedBounds

    b = CorrectedBounds(("a", "b"), np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.eye(2),
                        {"alpha": 0.001, "q": 0.4})
    back = CorrectedBounds.from_dict(b.to_dict())
    assert back.coloured_outputs == ("alpha",)
    np.testing.assert_array_equal(back.std_corrected, b.std_corrected)
    old = {k: v for k, v in b.to_dict().items() if k not in ("whiteness", "alpha")}
    assert CorrectedBounds.from_dict(old).coloured_outputs == ()


def test_us_customary_display_converts_lengths_masses_and_forces():
    from aerosid.units import FT, LBF, SLUG, angle_display

    assert angle_display(0.05, "m/s^2", system="us") == pytest.approx((0.05 / FT, "ft/s^2"))
    v, u = angle_display(2.0, "kg*m^2", system="us")
    assert u == "slug*ft^2" and v == pytest.approx(2.0 / (SLUG * FT ** 2))
    v, u = angle_display(100.0, "Pa", system="us")
    assert u == "lbf/ft^2" and v == pytest.approx(100.0 * FT ** 2 / LBF)
    v, u = angle_display(1.0, "rad/s^2", "deg", system="us")
    assert u == "deg/s^2" and v == pytest.approx(180 / np.pi)
    assert angle_display(1.5, "1/s", system="us") == (1.5, "1/s")


def test_run_units_us_shows_sidpac_units(tmp_path, capsys):
    from aerosid.cli import main
    from conftest import ROOT, shared_file

    shared_file("sidpac/dca_lon_demo_data.mat")
    case = ROOT / "examples" / "dca_lon_compatibility.toml"
    assert main(["run", str(case), "--quiet", "--no-report", "--units", "us",
                 "--output", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("ax_bias"))
    assert row.split()[-1] == "ft/s^2"
    assert float(row.split()[1]) == pytest.approx(0.168569, abs=2e-6)   # SIDPAC: -0.1686 ft/s²
    assert "units: US customary" in out
