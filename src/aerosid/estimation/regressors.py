r"""Regressor pools: candidate model terms built from named flight variables.

A *term* is a product of *factors*; a factor is a variable raised to an integer
power (``alpha^2``), a truncated-power spline term of a variable
(``(alpha-0.1)+`` :math:`=\max(\alpha-0.1,0)`, ``(alpha-0.1)+^2``) or a step
(``(alpha>0.1)``, 1 where α > 0.1). Term names are a small grammar, parsed by
:func:`parse_term` (never ``eval``)::

    term    := 'const' | factor (('*' | '/') factor)*
    factor  := NAME ['^' INT]
             | '(' NAME ('-'|'+') NUMBER ')+' ['^' INT]      spline (hinge) term
             | '(' NAME '>' NUMBER ')'                       step term

A factor after ``/`` divides (``alpha/V``, ``qbar*alpha/V^2``: a negative power of a
plain variable; hinge and step factors cannot divide). Powers of a variable add
up, so ``alpha^2/alpha`` is ``alpha``; a sample where a divisor is zero gives a
non-finite regressor, which the estimators reject naming the term.

Variables are channels of a :class:`~aerosid.data.FlightData` (or keys of a
mapping of arrays), or *derived variables* computed from them by a table of
small functions, e.g. the gliding-vehicle study's "delta family" variable

.. math::  \delta^2 = \delta_a^2 + \delta_e^2 + \delta_r^2

named ``delta2`` (δ⁴ is ``delta2^2``). The regressor *families* of that study
(Kutluay et al. 2009, Table 1) are tables of term templates (:data:`FAMILIES`),
instantiated with the caller's variable names by :func:`family_pool`:

========== ==========================================================================
family     terms (canonical names)
========== ==========================================================================
alpha      α..α⁴; {α, α²}·{δ², δa, δe, δr, p, q, r}; α·{δa², δe², δr², p², q², r², pq, pr, qr}
beta       the same with β
alpha_beta αβ, α²β, α³β, αβ², α²β², αβ³, αβ·{δ², δa, δe, δr}
rates      p, q, r, their squares and cubes, pq, p²q, pq², pr, p²r, pr², qr, q²r, qr²
delta      δa, δe, δr, their squares and cubes, δ², δ⁴
mach       M
========== ==========================================================================

References
----------
Kutluay, Ü., Mahmutyazıcıoğlu, G. and Platin, B. E., "An application of equation
error method to aerodynamic model identification and parameter estimation of a
gliding flight vehicle", AIAA 2009-5724.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, §5.4
(polynomial and spline regressors).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import product
from types import MappingProxyType

import numpy as np

from aerosid.errors import ChannelError, EstimationError, OptionError

__all__ = [
    "CONSTANT",
    "FAMILIES",
    "Derived",
    "Factor",
    "RegressorPool",
    "Term",
    "delta_squared",
    "family_pool",
    "nondimensional_rates",
    "parse_term",
    "spline_terms",
    "stack_maneuvers",
]

CONSTANT = "const"


# ---------------------------------------------------------------------------- factors
def _power(x, knot, power):
    return x ** power if power != 1 else x


def _hinge(x, knot, power):
    return np.maximum(x - knot, 0.0) ** power


def _step(x, knot, power):
    return (x > knot).astype(np.float64)


def _fmt_knot(knot: float) -> str:
    knot = float(knot) + 0.0          # no '-0'
    return f"-{knot:g}" if knot >= 0 else f"+{-knot:g}"


# kind -> (evaluator(x, knot, power), formatter(variable, knot, power))
_FACTOR_KINDS: Mapping[str, tuple[Callable, Callable]] = MappingProxyType({
    "power": (_power, lambda v, k, n: v if n == 1 else f"{v}^{n}"),
    "hinge": (_hinge, lambda v, k, n: f"({v}{_fmt_knot(k)})+" + ("" if n == 1 else f"^{n}")),
    "step": (_step, lambda v, k, n: f"({v}>{k:g})"),
})


@dataclass(frozen=True)
class Factor:
    """One factor of a term.

    Attributes
    ----------
    variable : str
        Variable (channel or derived variable) name.
    power : int
        Integer power ≠ 0 (negative: a divisor, plain powers only).
    kind : {'power', 'hinge', 'step'}
        Plain power, truncated power ``max(x - knot, 0)^power``, or step ``x > knot``.
    knot : float
        Knot of a hinge or step factor (unit of the variable).
    """

    variable: str
    power: int = 1
    kind: str = "power"
    knot: float = 0.0

    def __post_init__(self):
        if self.kind not in _FACTOR_KINDS:
            raise OptionError(
                f"Factor: kind must be one of {tuple(_FACTOR_KINDS)}, got {self.kind!r}")
        if int(self.power) != self.power or self.power == 0:
            raise OptionError(f"Factor {self.variable!r}: power must be a non-zero integer")
        if self.power < 0 and self.kind != "power":
            raise OptionError(f"Factor {self.variable!r}: only a plain variable can divide")

    @property
    def name(self) -> str:
        return _FACTOR_KINDS[self.kind][1](self.variable, self.knot, self.power)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        return _FACTOR_KINDS[self.kind][0](x, self.knot, int(self.power))


_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_NUM = r"[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?"
_PATTERNS = (
    (re.compile(rf"^({_NAME})(?:\^([0-9]+))?$"),
     lambda m: Factor(m[1], int(m[2] or 1))),
    (re.compile(rf"^\(({_NAME})([-+])({_NUM})\)\+(?:\^([0-9]+))?$"),
     lambda m: Factor(m[1], int(m[4] or 1), "hinge", float(m[3]) * (1 if m[2] == "-" else -1))),
    (re.compile(rf"^\(({_NAME})>([-+]?{_NUM})\)$"),
     lambda m: Factor(m[1], 1, "step", float(m[2]))),
)


def _parse_factor(text: str) -> Factor:
    for pattern, build in _PATTERNS:
        m = pattern.match(text)
        if m:
            return build(m)
    raise EstimationError(
        f"cannot parse regressor factor {text!r}: expected NAME, NAME^k, (NAME-a)+, "
        "(NAME-a)+^k or (NAME>a)"
    )


# ---------------------------------------------------------------------------- terms
@dataclass(frozen=True)
class Term:
    """A regressor: product of factors (empty product = the constant term)."""

    factors: tuple[Factor, ...] = ()

    def __post_init__(self):
        merged: dict[tuple, Factor] = {}
        for f in self.factors:
            key = (f.variable, f.kind, f.knot)
            if key in merged and f.kind == "power":
                old = merged[key]
                if old.power + f.power == 0:
                    del merged[key]
                else:
                    merged[key] = Factor(f.variable, old.power + f.power)
            elif key in merged and f.kind == "step":
                continue
            elif key in merged:
                old = merged[key]
                merged[key] = Factor(f.variable, old.power + f.power, "hinge", f.knot)
            else:
                merged[key] = f
        object.__setattr__(self, "factors", tuple(merged.values()))

    @property
    def name(self) -> str:
        num = "*".join(f.name for f in self.factors if f.power > 0)
        den = "".join("/" + Factor(f.variable, -f.power).name for f in self.factors
                      if f.power < 0)
        if not self.factors:
            return CONSTANT
        return (num or "1") + den

    @property
    def is_constant(self) -> bool:
        return not self.factors

    @property
    def variables(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(f.variable for f in self.factors))

    @property
    def degree(self) -> int:
        """Total polynomial degree (hinge/step factors count by their power; divisors
        subtract)."""
        return int(sum(f.power for f in self.factors))

    def __mul__(self, other: Term) -> Term:
        return Term(self.factors + other.factors)

    def evaluate(self, lookup: Callable[[str], np.ndarray], n: int) -> np.ndarray:
        """Values of the term; ``lookup(name)`` returns a variable's samples."""
        out = np.ones(n)
        for f in self.factors:
            out = out * f.evaluate(lookup(f.variable))
        return out

    def __str__(self) -> str:
        return self.name


def parse_term(text: str | Term) -> Term:
    """Parse a term name (``'alpha^2*beta'``, ``'(alpha-0.1)+'``, ``'const'``)."""
    if isinstance(text, Term):
        return text
    s = str(text).replace(" ", "")
    if s in (CONSTANT, "1"):
        return Term()
    if not s:
        raise EstimationError("empty regressor name")
    parts = re.split(r"([*/])", s)
    factors = [] if parts[0] == "1" and len(parts) > 1 else [_parse_factor(parts[0])]
    for op, text in zip(parts[1::2], parts[2::2], strict=True):
        f = _parse_factor(text)
        if op == "/":
            if f.kind != "power":
                raise EstimationError(
                    f"cannot parse regressor {text!r} after '/': only a plain variable "
                    "(NAME or NAME^k) can divide")
            f = Factor(f.variable, -f.power)
        factors.append(f)
    return Term(tuple(factors))


# ---------------------------------------------------------------------------- derived variables
@dataclass(frozen=True)
class Derived:
    """A derived variable: ``function(*inputs)`` of other variables.

    Attributes
    ----------
    inputs : tuple of str
        Names of the variables the function takes, in order.
    function : callable
        Vectorised numpy function of the inputs.
    description : str
    """

    inputs: tuple[str, ...]
    function: Callable[..., np.ndarray]
    description: str = ""


def delta_squared(da: str = "da", de: str = "de", dr: str = "dr") -> Derived:
    """The "delta family" variable δ² = δa² + δe² + δr² [rad²] of the given controls."""
    return Derived((da, de, dr), lambda a, e, r: a * a + e * e + r * r,
                   "delta family: da^2 + de^2 + dr^2")


def nondimensional_rates(data, *, span: float, chord: float, airspeed: str = "V",
                         rates: Sequence[str] = ("p", "q", "r")):
    """Add p̂ = pb/2V, q̂ = qc̄/2V, r̂ = rb/2V as channels ``phat``, ``qhat``, ``rhat``.

    Parameters
    ----------
    data : FlightData
        Needs the body rates [rad/s] and the true airspeed [m/s].
    span, chord : float
        Reference span b and mean aerodynamic chord c̄ [m].
    airspeed : str
        Airspeed channel.
    rates : sequence of 3 str
        Roll, pitch and yaw rate channels.

    Returns
    -------
    FlightData
    """
    if not (np.isfinite(span) and span > 0 and np.isfinite(chord) and chord > 0):
        raise OptionError("nondimensional_rates: span and chord must be positive lengths [m]")
    v = np.asarray(data[airspeed])
    if np.any(v <= 0):
        raise ChannelError(f"nondimensional_rates: airspeed channel {airspeed!r} is not positive")
    p, q, r = (np.asarray(data[c]) for c in rates)
    return data.with_channels(
        {"phat": p * span / (2 * v), "qhat": q * chord / (2 * v), "rhat": r * span / (2 * v)})


# ---------------------------------------------------------------------------- families (tables)
def _cross(*groups: Sequence[str]) -> tuple[str, ...]:
    return tuple("*".join(parts) for parts in product(*groups))


_CTRL1 = ("delta2", "da", "de", "dr", "p", "q", "r")
_CTRL2 = ("da^2", "de^2", "dr^2", "p^2", "q^2", "r^2", "p*q", "p*r", "q*r")

#: Regressor families of the gliding-vehicle study (canonical variable names:
#: alpha, beta, p, q, r, da, de, dr, mach; delta2 = da^2 + de^2 + dr^2).
FAMILIES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "alpha": ("alpha", "alpha^2", "alpha^3", "alpha^4",
              *_cross(("alpha", "alpha^2"), _CTRL1), *_cross(("alpha",), _CTRL2)),
    "beta": ("beta", "beta^2", "beta^3", "beta^4",
             *_cross(("beta", "beta^2"), _CTRL1), *_cross(("beta",), _CTRL2)),
    "alpha_beta": ("alpha*beta", "alpha^2*beta", "alpha^3*beta", "alpha*beta^2",
                   "alpha^2*beta^2", "alpha*beta^3",
                   *_cross(("alpha*beta",), ("delta2", "da", "de", "dr"))),
    "rates": ("p", "q", "r", "p^2", "q^2", "r^2", "p^3", "q^3", "r^3",
              "p*q", "p^2*q", "p*q^2", "p*r", "p^2*r", "p*r^2", "q*r", "q^2*r", "q*r^2"),
    "delta": ("da", "de", "dr", "da^2", "de^2", "dr^2", "delta2", "delta2^2",
              "da^3", "de^3", "dr^3"),
    "mach": ("mach",),
})

_CANONICAL = ("alpha", "beta", "p", "q", "r", "da", "de", "dr", "mach", "alpha_dot")

#: how family terms in q are built (the study's Table 1 note): canonical q -> variable
PITCH_RATES = ("q", "q+alpha_dot")


# ---------------------------------------------------------------------------- data access
def stack_maneuvers(data) -> tuple[Mapping[str, np.ndarray] | object, tuple[int, ...]]:
    """Concatenate maneuvers (data partitioning) into one column source.

    Parameters
    ----------
    data : FlightData, mapping of arrays, or sequence of FlightData

    Returns
    -------
    source : FlightData or dict
        Supports ``name in source`` and ``source[name]``.
    segments : tuple of int
        Length of every maneuver.
    """
    from aerosid.data import FlightData

    if isinstance(data, FlightData):
        return data, (data.n_samples,)
    if isinstance(data, Mapping):
        lengths = {np.size(v) for v in data.values()}
        if len(lengths) > 1:
            raise ChannelError(f"regressor data: columns have different lengths {sorted(lengths)}")
        return {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in data.items()}, (
            lengths.pop() if lengths else 0,)
    items = list(data)
    if not items or not all(isinstance(d, FlightData) for d in items):
        raise EstimationError("data must be a FlightData, a list of FlightData or a mapping")
    common = [n for n in items[0].names if all(n in d for d in items[1:])]
    source = {n: np.concatenate([d[n] for d in items]) for n in common}
    return source, tuple(d.n_samples for d in items)


def channel_units(data) -> dict[str, str]:
    """SI units of the channels of ``data`` (a FlightData or the first of a list; {} else)."""
    from aerosid.data import FlightData

    first = data if isinstance(data, FlightData) else (
        data[0] if isinstance(data, list | tuple) and data else None)
    if not isinstance(first, FlightData):
        return {}
    return {n: first.channel(n).unit for n in first.names}


def parameter_units(terms, output: str, units: Mapping[str, str]) -> dict[str, str]:
    """Unit of each term's parameter: [output] / [term] (terms whose units are known).

    A step factor ``(x>c)`` is dimensionless; the constant term has the output's unit.
    """
    from aerosid.units import format_unit, unit_powers, unit_quotient

    if output not in units:
        return {}
    out = {}
    for term in map(parse_term, terms):
        powers: dict[str, int] = {}
        known = True
        for f in term.factors:
            if f.kind == "step":
                continue
            if f.variable not in units:
                known = False
                break
            for sym, n in unit_powers(units[f.variable]).items():
                powers[sym] = powers.get(sym, 0) + n * int(f.power)
        if known:
            out[term.name] = unit_quotient(units[output], format_unit(
                {k: v for k, v in powers.items() if v}))
    return out


def _source_length(source) -> int:
    if hasattr(source, "n_samples"):
        return int(source.n_samples)
    return int(np.size(next(iter(source.values())))) if source else 0


# ---------------------------------------------------------------------------- pool
@dataclass(frozen=True)
class RegressorPool:
    """An ordered set of candidate terms plus the derived variables they use.

    Build one with :meth:`from_names`, :func:`family_pool`, :func:`spline_terms`
    and ``+``; evaluate it with :meth:`matrix`.

    Attributes
    ----------
    terms : tuple of Term
    derived : mapping str -> Derived
    """

    terms: tuple[Term, ...]
    derived: Mapping[str, Derived] = field(default_factory=dict)

    def __post_init__(self):
        terms = tuple(parse_term(t) for t in self.terms)
        seen: dict[str, Term] = {}
        for t in terms:
            seen.setdefault(t.name, t)
        object.__setattr__(self, "terms", tuple(seen.values()))
        object.__setattr__(self, "derived", MappingProxyType(dict(self.derived)))

    @classmethod
    def from_names(cls, names: Iterable[str | Term], *,
                   derived: Mapping[str, Derived] | None = None) -> RegressorPool:
        """Pool of the given term names (duplicates dropped, order kept)."""
        if isinstance(names, str):
            raise EstimationError("terms must be a sequence of names, not one string")
        base = {"delta2": delta_squared()}
        base.update(derived or {})
        return cls(tuple(names), base)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)

    @property
    def has_constant(self) -> bool:
        return any(t.is_constant for t in self.terms)

    def __len__(self) -> int:
        return len(self.terms)

    def __iter__(self):
        return iter(self.terms)

    def __add__(self, other: RegressorPool | Iterable[str]) -> RegressorPool:
        if not isinstance(other, RegressorPool):
            other = RegressorPool.from_names(other)
        return RegressorPool(self.terms + other.terms, {**self.derived, **other.derived})

    def with_constant(self) -> RegressorPool:
        """The pool with the constant term appended (last) if absent."""
        return self if self.has_constant else RegressorPool((*self.terms, Term()), self.derived)

    def without(self, names: Iterable[str]) -> RegressorPool:
        """The pool without the terms ``names``."""
        drop = {parse_term(n).name for n in names}
        return RegressorPool(tuple(t for t in self.terms if t.name not in drop), self.derived)

    def variables(self) -> tuple[str, ...]:
        """Base variables (channels) the pool needs, derived variables resolved."""
        out: dict[str, None] = {}
        for t in self.terms:
            out.update(dict.fromkeys(self._base(t)))
        return tuple(out)

    def _base(self, term: Term) -> tuple[str, ...]:
        out: dict[str, None] = {}

        def visit(name, depth=0):
            if name in self.derived and depth < 16:
                for inp in self.derived[name].inputs:
                    visit(inp, depth + 1)
            else:
                out[name] = None

        for v in term.variables:
            visit(v)
        return tuple(out)

    def available(self, data) -> tuple[RegressorPool, tuple[str, ...]]:
        """Split the pool by what ``data`` holds.

        Parameters
        ----------
        data : FlightData, sequence of FlightData or mapping of arrays

        Returns
        -------
        pool : RegressorPool
            The terms whose variables are all channels of ``data`` (a channel also
            stands in for a derived variable of its name).
        skipped : tuple of str
            Names of the other terms, in pool order.
        """
        source, _ = stack_maneuvers(data)

        def present(term: Term) -> bool:
            return all(v in source or all(b in source for b in self._base(Term((Factor(v),))))
                       for v in term.variables)

        keep = tuple(t for t in self.terms if present(t))
        skipped = tuple(t.name for t in self.terms if not present(t))
        return RegressorPool(keep, self.derived), skipped

    def matrix(self, data) -> np.ndarray:
        """Regressor matrix, shape (N, len(pool)), columns in pool order.

        Parameters
        ----------
        data : FlightData, sequence of FlightData (concatenated) or mapping of arrays
            Channels are looked up by name; a channel in the data takes precedence
            over a derived variable of the same name.
        """
        source, _ = stack_maneuvers(data)
        n = _source_length(source)
        cache: dict[str, np.ndarray] = {}

        def lookup(name: str, depth: int = 0) -> np.ndarray:
            if name in cache:
                return cache[name]
            if name in source:
                value = np.asarray(source[name], dtype=np.float64)
            elif name in self.derived and depth < 16:
                d = self.derived[name]
                value = np.asarray(d.function(*(lookup(i, depth + 1) for i in d.inputs)),
                                   dtype=np.float64)
            else:
                avail = ", ".join(source.names if hasattr(source, "names") else source)
                raise ChannelError(
                    f"regressor variable {name!r} is neither a channel of the data nor a derived "
                    f"variable; channels: {avail}"
                )
            cache[name] = value
            return value

        if not self.terms:
            return np.empty((n, 0))
        return np.column_stack([t.evaluate(lookup, n) for t in self.terms])


def family_pool(families: Iterable[str] = tuple(FAMILIES), *,
                variables: Mapping[str, str] | None = None, extra: Iterable[str] = (),
                derived: Mapping[str, Derived] | None = None,
                constant: bool = False, pitch_rate: str = "q") -> RegressorPool:
    """Pool of the gliding-vehicle regressor families with the caller's variable names.

    Parameters
    ----------
    families : iterable of str
        Keys of :data:`FAMILIES` (``'alpha'``, ``'beta'``, ``'alpha_beta'``,
        ``'rates'``, ``'delta'``, ``'mach'``).
    variables : mapping, optional
        Canonical name -> channel name, e.g. ``{'p': 'phat', 'q': 'qhat', 'r': 'rhat'}``
        to build the rate terms from nondimensional rates. Canonical names:
        alpha, beta, p, q, r, da, de, dr, mach, alpha_dot.
    extra : iterable of str
        User-supplied terms (any channel names, spline terms) appended to the pool.
    derived : mapping, optional
        Further derived variables.
    constant : bool
        Include the constant term (stepwise() always keeps one; not needed there).
    pitch_rate : {'q', 'q+alpha_dot'}
        Terms in q use the pitch rate alone (default) or the combination
        :math:`q + \\dot\\alpha` (the study's Table 1 note): a derived variable
        ``q_alpha_dot`` (the name in the terms) of the channels that
        ``variables`` gives for ``q`` and ``alpha_dot`` (e.g. ``qhat`` and a
        nondimensional :math:`\\dot\\alpha\\bar c/2V` channel).

    Returns
    -------
    RegressorPool

    Examples
    --------
    >>> pool = family_pool(["alpha", "delta"])
    >>> pool.names[:5]
    ('alpha', 'alpha^2', 'alpha^3', 'alpha^4', 'alpha*delta2')
    """
    variables = dict(variables or {})
    bad = [k for k in variables if k not in _CANONICAL]
    if bad:
        raise OptionError(f"family_pool: unknown canonical variable(s) {bad}; use {_CANONICAL}")
    if pitch_rate not in PITCH_RATES:
        raise OptionError(f"family_pool: pitch_rate must be one of {PITCH_RATES}, "
                          f"got {pitch_rate!r}")
    d = {"delta2": delta_squared(*(variables.get(c, c) for c in ("da", "de", "dr")))}
    if pitch_rate == "q+alpha_dot":
        d["q_alpha_dot"] = Derived((variables.get("q", "q"),
                                    variables.get("alpha_dot", "alpha_dot")),
                                   lambda q, ad: q + ad, "pitch rate plus alpha-dot")
        variables["q"] = "q_alpha_dot"
    names: list[Term] = []
    for fam in families:
        if fam not in FAMILIES:
            raise OptionError(f"family_pool: unknown family {fam!r}; families: {tuple(FAMILIES)}")
        for template in FAMILIES[fam]:
            t = parse_term(template)
            names.append(Term(tuple(Factor(variables.get(f.variable, f.variable), f.power, f.kind,
                                           f.knot) for f in t.factors)))
    names.extend(parse_term(e) for e in extra)
    if constant:
        names.append(Term())
    d.update(derived or {})
    return RegressorPool(tuple(names), d)


def spline_terms(variable: str, knots: Sequence[float], *, degree: int = 1,
                 step: bool = False) -> tuple[str, ...]:
    """Names of truncated-power spline terms ``(x-k)+^degree`` (or steps ``(x>k)``).

    Parameters
    ----------
    variable : str
        Variable name (e.g. ``'alpha'``).
    knots : sequence of float
        Knot locations in the variable's unit (rad for angles).
    degree : int
        Power of the hinge terms.
    step : bool
        Step terms instead of hinge terms.
    """
    if degree < 1:
        raise OptionError("spline_terms: degree must be >= 1")
    return tuple(Factor(variable, 1 if step else degree, "step" if step else "hinge",
                        float(k)).name for k in knots)
