"""Regressor pools: term grammar, families of the gliding-vehicle study, spline terms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aerosid.data import FlightData
from aerosid.errors import ChannelError, EstimationError, OptionError
from aerosid.estimation.regressors import (
    FAMILIES,
    Derived,
    RegressorPool,
    family_pool,
    nondimensional_rates,
    parse_term,
    spline_terms,
)


def sample_data(n=50):
    rng = np.random.default_rng(0)
    names = ["alpha", "beta", "p", "q", "r", "da", "de", "dr", "mach"]
    return FlightData.from_arrays(np.arange(n) * 0.1, {k: rng.normal(size=n) for k in names})


def test_family_sizes_follow_table_1():
    sizes = {k: len(v) for k, v in FAMILIES.items()}
    assert sizes == {"alpha": 27, "beta": 27, "alpha_beta": 10, "rates": 18, "delta": 11,
                     "mach": 1}
    pool = family_pool()
    assert len(pool) == 94
    for name in ("alpha^2*beta", "alpha*de", "alpha^2*delta2", "beta*p*q", "p^2*q",
                 "delta2^2", "da^3", "mach", "alpha*beta*dr"):
        assert name in pool.names


def test_pool_values_and_delta_family():
    d = sample_data()
    pool = family_pool(["alpha", "delta"], extra=["(alpha-0.1)+^2", "(beta>0)"])
    X = pool.matrix(d)
    col = dict(zip(pool.names, X.T, strict=True))
    a, da, de, dr = d["alpha"], d["da"], d["de"], d["dr"]
    delta2 = da ** 2 + de ** 2 + dr ** 2
    np.testing.assert_allclose(col["alpha^2*delta2"], a ** 2 * delta2)
    np.testing.assert_allclose(col["delta2^2"], delta2 ** 2)
    np.testing.assert_allclose(col["alpha*de^2"], a * de ** 2)
    np.testing.assert_allclose(col["(alpha-0.1)+^2"], np.maximum(a - 0.1, 0) ** 2)
    np.testing.assert_array_equal(col["(beta>0)"], (d["beta"] > 0).astype(float))


def test_variable_renaming_and_user_derived():
    d = nondimensional_rates(sample_data().with_channels({"V": np.full(50, 50.0)}),
                             span=10.0, chord=1.0)
    np.testing.assert_allclose(d["qhat"], d["q"] * 1.0 / 100.0)
    pool = family_pool(["rates"], variables={"p": "phat", "q": "qhat", "r": "rhat"})
    assert pool.names[:3] == ("phat", "qhat", "rhat")
    user = RegressorPool.from_names(
        ["cosa*de"], derived={"cosa": Derived(("alpha",), np.cos)})
    np.testing.assert_allclose(user.matrix(d)[:, 0], np.cos(d["alpha"]) * d["de"])
    assert user.variables() == ("alpha", "de")


@given(st.lists(st.sampled_from(["alpha", "beta", "de", "q"]), min_size=1, max_size=4),
       st.lists(st.integers(1, 4), min_size=4, max_size=4),
       st.floats(-0.5, 0.5, allow_nan=False).map(lambda x: round(x, 3)))
def test_term_names_round_trip(variables, powers, knot):
    factors = [f"{v}^{p}" if p > 1 else v for v, p in zip(variables, powers, strict=False)]
    factors.append(spline_terms("alpha", [knot], degree=powers[0])[0])
    term = parse_term("*".join(factors))
    assert parse_term(term.name).name == term.name
    assert parse_term(term.name) == term


def test_grammar_merges_and_rejects():
    assert parse_term("alpha*alpha^2").name == "alpha^3"
    assert parse_term("const").is_constant and parse_term("1").is_constant
    assert parse_term("(alpha+0.05)+").factors[0].knot == -0.05
    for bad in ("alpha**2", "sin(alpha)", "__import__('os')", "alpha^-1", "alpha*"):
        with pytest.raises(EstimationError, match="cannot parse"):
            parse_term(bad)
    with pytest.raises(ChannelError, match="neither a channel"):
        RegressorPool.from_names(["gamma"]).matrix(sample_data())
    with pytest.raises(OptionError, match="unknown family"):
        family_pool(["lateral"])
    with pytest.raises(OptionError, match="canonical"):
        family_pool(["alpha"], variables={"aoa": "alpha"})


def test_several_maneuvers_are_concatenated():
    d = sample_data()
    pool = RegressorPool.from_names(["alpha*de"])
    X = pool.matrix([d, d.slice(0, 1.0)])
    assert X.shape == (50 + 11, 1)


def test_division_in_the_grammar():
    d = sample_data()
    assert parse_term("alpha/q").name == "alpha/q"
    assert parse_term("alpha^2*de/alpha").name == "alpha*de"
    assert parse_term("1/q^2").name == "1/q^2"
    assert parse_term("alpha/alpha").is_constant
    q = d["q"]
    safe = np.where(np.abs(q) < 1e-3, 1e-3, q)
    d2 = d.with_channels({"qs": safe})
    np.testing.assert_allclose(RegressorPool.from_names(["alpha*de/qs^2"]).matrix(d2)[:, 0],
                               d["alpha"] * d["de"] / safe ** 2)
    for bad in ("alpha/(alpha-0.1)+", "alpha/(alpha>0)", "alpha/"):
        with pytest.raises(EstimationError, match="cannot parse"):
            parse_term(bad)


def test_pitch_rate_with_alpha_dot_and_skipping_missing_variables():
    d = sample_data()
    d = d.with_channels({"adot": 0.5 * d["q"] + 0.1})
    pool = family_pool(["rates"], pitch_rate="q+alpha_dot", variables={"alpha_dot": "adot"})
    assert "q_alpha_dot" in pool.names and "q" not in pool.names
    k = pool.names.index("q_alpha_dot")
    np.testing.assert_allclose(pool.matrix(d)[:, k], d["q"] + d["adot"])
    with pytest.raises(OptionError, match="pitch_rate"):
        family_pool(["rates"], pitch_rate="alpha_dot")
    kept, skipped = family_pool(["alpha", "mach"]).available(d.select(
        [n for n in d.names if n != "mach"]))
    assert "mach" in skipped and "alpha*delta2" in kept.names
    assert all("mach" not in n for n in kept.names)
