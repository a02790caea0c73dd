"""Several aerodynamic coefficients in one equation-error run (the gliding-vehicle study).

The study (Kutluay et al. 2009) identifies all six coefficients CD, CY, CL, Cl,
Cm, Cn from the same prepared flight data, each by stepwise regression over the
Table 1 regressor pool with the Table 2 default model as fallback, and reports
one table per coefficient (Tables 3–8: term, estimate, error). This module runs
such a set: :func:`regress_coefficients` takes a mapping of coefficient name to a
*specification* and options shared by all of them, fits each on the same data
(least squares when the specification lists ``terms``, stepwise regression when
it gives a ``pool``), and returns one frozen :class:`CoefficientsResult` whose
:meth:`~CoefficientsResult.summary` is the study's table layout: term, estimate,
std, std %, and, where a reference value (e.g. a simulation's truth or a wind-tunnel
database) is given, the percent error against it.

A specification is a mapping with the keys

``terms``
    Regressor names (grammar of :mod:`aerosid.estimation.regressors`): least squares.
``pool``
    A :class:`~aerosid.estimation.regressors.RegressorPool`, a list of names, or
    a table ``{"families": [...], "variables": {...}, "extra": [...],
    "pitch_rate": "q" | "q+alpha_dot"}`` for :func:`~aerosid.estimation.regressors.family_pool`:
    stepwise regression. Family terms whose variables the data lack are skipped
    and listed in the result's notes.
``output``
    Data channel of the coefficient (default: the coefficient's name).
``reference``
    ``{term: value}`` for the percent-error column.
any other key
    An option of :func:`~aerosid.estimation.regression.least_squares` (``method``,
    ``colored``, ``confidence``, ``constant``) or of
    :func:`~aerosid.estimation.stepwise.stepwise_data` (``default_model``, the
    :class:`~aerosid.estimation.stepwise.StepwiseOptions` fields), the
    specification's value overriding ``defaults``.

``default_model = True`` in a stepwise specification takes the library default
model of the coefficient's name (:data:`~aerosid.estimation.stepwise.DEFAULT_MODELS`).

:func:`prepare_equation_error_data` is the data side of the study's fig. 8 chain:
flight data (α, β, V, Mach, q̄ channels) → angular accelerations by Fourier
differentiation → global Fourier smoothing → in-flight coefficients →
nondimensional rates → resampling → clipping.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.regression import RegressionResult
from aerosid.estimation.stepwise import DEFAULT_MODELS, StepwiseOptions, StepwiseResult

__all__ = ["CoefficientRow", "CoefficientsResult", "PreparedData", "expected_estimates",
           "prepare_equation_error_data", "regress_coefficients"]

_LS_KEYS = frozenset({"method", "colored", "confidence", "constant", "exact", "tls_std", "r2"})
_STEPWISE_KEYS = frozenset({"default_model", "colored"} | set(StepwiseOptions.__dataclass_fields__))
_SPEC_KEYS = frozenset({"terms", "pool", "output", "reference"})


@dataclass(frozen=True)
class CoefficientRow:
    """One line of the study's table: a term of one coefficient's model.

    Attributes
    ----------
    coefficient, term : str
    estimate, std : float
        Estimate and its conventional standard error.
    std_percent : float
        ``100 std / |estimate|``.
    reference : float
        Reference value (NaN when none was given).
    error_percent : float
        ``100 |estimate - reference| / |reference|`` (NaN without a reference).
    """

    coefficient: str
    term: str
    estimate: float
    std: float
    std_percent: float
    reference: float
    error_percent: float


@dataclass(frozen=True, eq=False)
class CoefficientsResult:
    """Result of :func:`regress_coefficients` (immutable).

    Attributes
    ----------
    fits : mapping str -> RegressionResult
        Final least-squares fit of each coefficient (None where stepwise selected
        nothing and no default model was given).
    searches : mapping str -> StepwiseResult
        The stepwise searches (coefficients fitted by stepwise regression only).
    notes : mapping str -> tuple of str
        Per coefficient: default model used, terms excluded by the correlation
        rule, pool terms skipped for missing variables, stop reason.
    references : mapping str -> mapping str -> float
    """

    fits: Mapping[str, RegressionResult | None]
    searches: Mapping[str, StepwiseResult] = field(default_factory=dict)
    notes: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    references: Mapping[str, Mapping[str, float]] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "fits", MappingProxyType(dict(self.fits)))
        object.__setattr__(self, "searches", MappingProxyType(dict(self.searches)))
        object.__setattr__(self, "notes", MappingProxyType(
            {k: tuple(v) for k, v in self.notes.items()}))
        object.__setattr__(self, "references", MappingProxyType(
            {k: MappingProxyType(dict(v)) for k, v in self.references.items()}))

    @property
    def coefficients(self) -> tuple[str, ...]:
        return tuple(self.fits)

    def __getitem__(self, coefficient: str) -> RegressionResult | None:
        try:
            return self.fits[coefficient]
        except KeyError:
            raise EstimationError(f"no coefficient {coefficient!r}; coefficients are "
                                  f"{', '.join(self.fits)}") from None

    def rows(self) -> tuple[CoefficientRow, ...]:
        """Every term of every coefficient, constant last within each (study layout)."""
        out = []
        for coef, fit in self.fits.items():
            if fit is None:
                continue
            ref = self.references.get(coef, {})
            for name, est, sd in zip(fit.names, fit.estimates, fit.std, strict=True):
                r = float(ref.get(name, np.nan))
                out.append(CoefficientRow(
                    coefficient=coef, term=name, estimate=float(est), std=float(sd),
                    std_percent=100.0 * float(sd) / abs(est) if est != 0 else np.inf,
                    reference=r,
                    error_percent=100.0 * abs(est - r) / abs(r) if np.isfinite(r) and r != 0
                    else np.nan))
        return tuple(out)

    def summary(self) -> str:
        """One table for all coefficients: term, estimate, std, std %, reference, error %."""
        head = (f"{'term':<22}{'estimate':>13}{'std':>11}{'std %':>8}{'reference':>13}"
                f"{'error %':>9}")
        lines = []
        rows = self.rows()
        for coef, fit in self.fits.items():
            lines.append(f"{coef}" + ("" if fit is None else
                         f"   (N = {fit.n_samples}, R^2 = {100 * fit.r2:.2f} %, "
                         f"s = {fit.fit_error:.4g}, PRESS = {fit.press:.4g})"))
            lines += [head, "-" * len(head)]
            for r in (r for r in rows if r.coefficient == coef):
                term = "static term" if r.term == "const" else r.term
                ref = f"{r.reference:>13.5g}" if np.isfinite(r.reference) else f"{'':>13}"
                err = f"{r.error_percent:>9.1f}" if np.isfinite(r.error_percent) else f"{'':>9}"
                lines.append(f"{term:<22}{r.estimate:>13.5g}{r.std:>11.3g}"
                             f"{r.std_percent:>8.1f}{ref}{err}")
            if fit is None:
                lines.append("(no model)")
            lines += [f"  note: {n}" for n in self.notes.get(coef, ())]
            lines.append("")
        return "\n".join(lines).rstrip()

    def to_dict(self, *, include_series: bool = False) -> dict[str, Any]:
        """JSON-ready dictionary (``include_series`` keeps fitted values and residuals)."""
        return {
            "kind": "CoefficientsResult",
            "fits": {k: None if v is None else v.to_dict(include_series=include_series)
                     for k, v in self.fits.items()},
            "searches": {k: v.to_dict(include_series=include_series)
                         for k, v in self.searches.items()},
            "notes": {k: list(v) for k, v in self.notes.items()},
            "references": {k: dict(v) for k, v in self.references.items()},
            "table": [dict(r.__dict__) for r in self.rows()],
        }

    def to_json(self, **kwargs) -> str:
        return json.dumps(self.to_dict(**kwargs))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CoefficientsResult:
        """Rebuild from :meth:`to_dict` output: fits, notes and references (the stepwise
        searches are not rebuilt; fitted values are NaN unless the series were kept)."""
        if d.get("kind") != "CoefficientsResult":
            raise EstimationError("from_dict: not a CoefficientsResult dictionary (kind field)")
        return cls(fits={k: None if v is None else RegressionResult.from_dict(v)
                         for k, v in d["fits"].items()},
                   notes=d.get("notes", {}), references=d.get("references", {}))


@dataclass(frozen=True, eq=False)
class PreparedData:
    """Result of :func:`prepare_equation_error_data`.

    Attributes
    ----------
    data : FlightData
        The whole prepared record (coefficients CD, CL, CY, Cl, Cm, Cn..., rates
        ``phat``, ``qhat``, ``rhat``), resampled.
    segments : tuple of FlightData
        The clipped portions (the whole record when no clipping was asked for).
    clip : ClipResult or None
    steps : tuple of str
        What was done, in order (with the cut-offs and rates).
    """

    data: Any
    segments: tuple
    clip: Any
    steps: tuple[str, ...]


def prepare_equation_error_data(
    data,
    *,
    mass,
    inertia,
    sarea: float,
    span: float,
    chord: float,
    cutoff_hz: float | None = None,
    endpoint_cutoff_hz: float | None = 1.0,
    smooth: tuple[str, ...] = ("V", "alpha", "beta", "p", "q", "r", "ax", "ay", "az", "de",
                               "da", "dr", "mach", "qbar"),
    rates: tuple[str, str, str] = ("p", "q", "r"),
    rate_hz: float | None = None,
    clip_channels: tuple[str, ...] | None = None,
    clip_options: Mapping[str, Any] | None = None,
    **inflight_options,
) -> PreparedData:
    """The data side of the gliding-vehicle study's tool chain (its fig. 8).

    1. Angular accelerations ``p_dot, q_dot, r_dot`` by differentiating the measured
       rates' Fourier sine series (:func:`aerosid.preprocess.differentiate`,
       ``method='fourier'``), with the Wiener filter of step 2, so that they are
       filtered exactly as the regressors are.
    2. Global Fourier smoothing of the ``smooth`` channels present in the data
       (:func:`aerosid.preprocess.smooth_channels`) at ``cutoff_hz`` (None: the
       automatic cut-off per channel; the study chose it by eye from the plot of
       the sine coefficients, ``aerosid smooth --plot``).
    3. In-flight coefficients (:func:`~aerosid.estimation.inflight.inflight_coefficients`)
       from the smoothed accelerations, rates and dynamic pressure.
    4. Nondimensional rates ``phat, qhat, rhat``
       (:func:`~aerosid.estimation.regressors.nondimensional_rates`).
    5. Resampling to ``rate_hz`` (:func:`aerosid.preprocess.resample`), if given.
    6. Clipping (:func:`~aerosid.estimation.collinearity.clip`) on ``clip_channels``,
       if given.

    Parameters
    ----------
    data : FlightData
        One uniformly sampled record (SI units, rad).
    mass, inertia, sarea, span, chord
        As in :func:`~aerosid.estimation.inflight.inflight_coefficients`.
    cutoff_hz : float, optional
        Smoothing and differentiation cut-off [Hz].
    endpoint_cutoff_hz : float or None
        End-point smoothing of the Fourier smoother (None keeps the measured end
        points: for records that do not start and end in steady flight).
    smooth : tuple of str
        Channels to smooth (absent ones are skipped).
    rates : (str, str, str)
        Body-rate channels.
    rate_hz : float, optional
        Resampling rate [Hz].
    clip_channels : tuple of str, optional
        Channels of the clipping excitation measure.
    clip_options : mapping, optional
        ``threshold``, ``window``, ``min_duration``, ``min_gap`` of ``clip``.
    **inflight_options
        Further keywords of ``inflight_coefficients`` (``thrust``, channel names).

    Returns
    -------
    PreparedData
    """
    from aerosid.estimation.collinearity import clip
    from aerosid.estimation.inflight import inflight_coefficients
    from aerosid.estimation.regressors import nondimensional_rates
    from aerosid.preprocess import differentiate_channels, resample, smooth_channels

    fourier = {"endpoint_cutoff_hz": endpoint_cutoff_hz}
    if cutoff_hz is not None:
        fourier["cutoff_hz"] = float(cutoff_hz)
    d = differentiate_channels(data, list(rates), method="fourier", **fourier)
    names = [c for c in smooth if c in d]
    d = smooth_channels(d, names, **fourier)
    d = inflight_coefficients(d, mass=mass, inertia=inertia, sarea=sarea, span=span,
                              chord=chord, rates=rates,
                              angular_accelerations=tuple(f"{r}_dot" for r in rates),
                              **inflight_options)
    d = nondimensional_rates(d, span=span, chord=chord, rates=rates)
    steps = [*d.metadata.get("preprocessing", ()), "in-flight coefficients",
             "nondimensional rates phat, qhat, rhat"]
    if rate_hz is not None:
        d = resample(d, rate_hz)
        steps.append(f"resampled to {rate_hz:g} Hz")
    if clip_channels:
        cr = clip(d, channels=list(clip_channels), **dict(clip_options or {}))
        steps.append(f"clipped: {len(cr.segments)} segments, {100 * cr.fraction:.1f} % kept")
        return PreparedData(d, tuple(cr.segments), cr, tuple(steps))
    return PreparedData(d, (d,), None, tuple(steps))


def _pool_of(spec_pool):
    from aerosid.estimation.regressors import RegressorPool, family_pool

    if isinstance(spec_pool, RegressorPool):
        return spec_pool
    if isinstance(spec_pool, Mapping):
        unknown = set(spec_pool) - {"families", "variables", "extra", "pitch_rate"}
        if unknown:
            raise OptionError(f"regress_coefficients: pool keys {sorted(unknown)} unknown; use "
                              "families, variables, extra, pitch_rate")
        return family_pool(spec_pool.get("families", ()), variables=spec_pool.get("variables"),
                           extra=spec_pool.get("extra", ()),
                           pitch_rate=spec_pool.get("pitch_rate", "q"))
    return RegressorPool.from_names(spec_pool)


def _run_one(data, coef: str, spec: Mapping[str, Any]):
    from aerosid.estimation.regression import least_squares_data
    from aerosid.estimation.stepwise import stepwise_data

    output = spec.get("output", coef)
    options = {k: v for k, v in spec.items() if k not in _SPEC_KEYS}
    if ("terms" in spec) == ("pool" in spec):
        raise OptionError(f"regress_coefficients: {coef!r} needs either 'terms' (least "
                          "squares) or 'pool' (stepwise), not both or neither")
    if "terms" in spec:
        bad = sorted(set(options) - _LS_KEYS)
        if bad:
            raise OptionError(f"regress_coefficients: {coef!r}: option(s) {bad} do not apply "
                              f"to least squares; options: {sorted(_LS_KEYS)}")
        constant = options.pop("constant", True)
        return least_squares_data(data, output, spec["terms"], constant=constant,
                                  **options), None, ()
    options.pop("constant", None)
    options.pop("method", None)
    bad = sorted(set(options) - _STEPWISE_KEYS)
    if bad:
        raise OptionError(f"regress_coefficients: {coef!r}: option(s) {bad} do not apply to "
                          f"stepwise; options: {sorted(_STEPWISE_KEYS)}")
    if options.get("default_model") is True:
        if coef not in DEFAULT_MODELS:
            raise OptionError(f"regress_coefficients: no library default model for {coef!r}; "
                              f"give its terms (defaults exist for {tuple(DEFAULT_MODELS)})")
        options["default_model"] = coef
    elif options.get("default_model") is False:
        options["default_model"] = None
    res = stepwise_data(data, output, _pool_of(spec["pool"]), missing="skip", **options)
    notes = []
    if res.used_default_model:
        notes.append(f"default model fitted: {res.stop_reason}")
    elif res.fit is None:
        notes.append(f"no model: {res.stop_reason}")
    else:
        notes.append(f"stop: {res.stop_reason}")
    for s in res.steps:
        if s.action == "exclude":
            notes.append(
                f"exclusion rule: {s.term!r} (entered after {list(s.model[:-1])}) made a "
                f"parameter correlation {s.max_correlation:.3f} > "
                f"{res.options.exclusion_limit:g}; it was removed and deleted from the pool, "
                "so a true term collinear with one already in the model can be replaced by it")
    if res.skipped:
        notes.append(f"{len(res.skipped)} pool terms skipped, their variables are not in the "
                     f"data: {', '.join(res.skipped[:12])}"
                     + (" ..." if len(res.skipped) > 12 else ""))
    return res.fit, res, tuple(notes)


def _stand_ins(data, fit: RegressionResult, reference: Mapping[str, float],
               limit: float = 0.9) -> tuple[str, ...]:
    """Notes on reference terms left out of the model and collinear with a selected one."""
    from aerosid.estimation.regressors import RegressorPool, parse_term

    chosen = [n for n in fit.names if n != "const"]
    missing = [parse_term(t).name for t, v in reference.items()
               if v != 0 and parse_term(t).name not in fit.names and t != "const"]
    if not missing or not chosen:
        return ()
    X = RegressorPool.from_names([*missing, *chosen]).matrix(data)
    Xc = X - X.mean(axis=0)
    norms = np.linalg.norm(Xc, axis=0)
    corr = (Xc.T @ Xc) / np.outer(norms, norms)
    out = []
    for i, name in enumerate(missing):
        row = corr[i, len(missing):]
        j = int(np.argmax(np.abs(row)))
        if abs(row[j]) > limit:
            out.append(f"reference term {name!r} is not in the model: {chosen[j]!r}, "
                       f"correlated {row[j]:+.3f} with it, stands in for it (collinear "
                       "regressors carry the same information; the estimate of the stand-in "
                       "absorbs the missing term's effect)")
    return tuple(out)


def expected_estimates(data, fit: RegressionResult, reference: Mapping[str, float]
                       ) -> np.ndarray:
    """What least squares on ``fit``'s terms estimates in expectation when ``reference`` is true.

    The reference (true) model's terms that the selected model leaves out are not
    lost: their contribution projects onto the selected regressors, and the
    estimates converge to :math:`\theta_S + (X_S^TX_S)^{-1}X_S^TX_O\theta_O`
    (the omitted-variable shift; ``S`` the selected, ``O`` the omitted terms)
    rather than to :math:`\theta_S`. With collinear regressors (an autopilot) the
    shift is many standard errors; it is what the result's notes explain.

    Parameters
    ----------
    data : FlightData, sequence of FlightData, or mapping of arrays
        The data the fit was made on.
    fit : RegressionResult
    reference : mapping term -> value
        The true model (terms in the regressor grammar, ``const`` for the bias).

    Returns
    -------
    ndarray, shape (p,)
        Expected estimate of each of ``fit.names``.
    """
    from aerosid.estimation.regressors import RegressorPool

    names = list(fit.names)
    base = np.array([float(reference.get(n, 0.0)) for n in names])
    omitted = {t: float(v) for t, v in reference.items() if t not in names and v != 0}
    if not omitted:
        return base
    X = RegressorPool.from_names(names).matrix(data)
    Xo = RegressorPool.from_names(list(omitted)).matrix(data)
    return base + np.linalg.lstsq(X, Xo @ np.array(list(omitted.values())), rcond=None)[0]


def _shift_notes(data, fit: RegressionResult, reference: Mapping[str, float],
                 k: float = 3.0) -> tuple[str, ...]:
    """Notes on the estimates more than ``k`` coloured std from the reference: what the
    omitted reference terms explain (:func:`expected_estimates`), and what they cannot."""
    expected = expected_estimates(data, fit, reference)
    std = np.asarray(fit.std_colored)
    omitted = [t for t, v in reference.items() if t not in fit.names and v != 0]
    out = []
    for j, name in enumerate(fit.names):
        if name not in reference or not std[j] > 0:
            continue
        off = (fit.estimates[j] - reference[name]) / std[j]
        if abs(off) <= k:
            continue
        head = (f"{name!r} = {fit.estimates[j]:.5g} is {off:+.1f} std (coloured) from the "
                f"reference {reference[name]:.5g}: ")
        left = (fit.estimates[j] - expected[j]) / std[j]
        if omitted and abs(left) <= k:
            out.append(head + f"the omitted reference term(s) {', '.join(map(repr, omitted))} "
                       f"shift its expectation to {expected[j]:.5g}, from which it is "
                       f"{left:+.1f} std (explained: the omitted terms' effect is absorbed by "
                       "the collinear selected regressors)")
        else:
            why = (f"the omitted reference term(s) {', '.join(map(repr, omitted))} shift its "
                   f"expectation to {expected[j]:.5g} only, {left:+.1f} std away"
                   if omitted else "no reference term is left out")
            out.append(head + why + ", so it is not a collinearity or exclusion effect; what "
                       "remains is a bias of the data preparation (moment coefficients use "
                       "differentiated rates), a standard error smaller than the actual "
                       f"scatter, or chance (P(|z| > {k:g}) = "
                       f"{100 * math.erfc(k / math.sqrt(2)):.2g} % per term, with "
                       f"{len(fit.names)} terms here)")
    return tuple(out)


def regress_coefficients(
    data,
    specs: Mapping[str, Mapping[str, Any]],
    *,
    defaults: Mapping[str, Any] | None = None,
) -> CoefficientsResult:
    """Fit several coefficients on the same prepared data, one table for all.

    Parameters
    ----------
    data : FlightData, sequence of FlightData, or mapping of arrays
        Prepared data (coefficients, regressor variables), maneuvers concatenated.
    specs : mapping str -> mapping
        Coefficient name -> specification (module docstring): ``terms`` (least
        squares) or ``pool`` (stepwise), ``output``, ``reference`` and options.
    defaults : mapping, optional
        Options (and e.g. a shared ``pool``) applied to every specification unless
        it sets them itself; each applies only where it is an option of the
        specification's method (``f_in`` to stepwise, ``method`` to least squares).

    Returns
    -------
    CoefficientsResult

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> a, de = rng.normal(0, 0.05, 300), rng.normal(0, 0.02, 300)
    >>> data = {"alpha": a, "de": de, "CL": 0.2 + 5 * a + 0.4 * de + 1e-3 * rng.normal(size=300),
    ...         "Cm": 0.02 - 0.8 * a - 1.5 * de + 1e-3 * rng.normal(size=300)}
    >>> res = regress_coefficients(data, {"CL": {"terms": ["alpha", "de"]},
    ...                                   "Cm": {"pool": ["alpha", "de", "alpha^2"]}},
    ...                            defaults={"colored": False})
    >>> res.fits["Cm"].names
    ('alpha', 'de', 'const')
    """
    if not isinstance(specs, Mapping) or not specs:
        raise OptionError("regress_coefficients: specs must be a non-empty mapping "
                          "coefficient -> specification")
    defaults = dict(defaults or {})
    unknown = sorted(set(defaults) - _LS_KEYS - _STEPWISE_KEYS - {"terms", "pool"})
    if unknown:
        raise OptionError(f"regress_coefficients: unknown default option(s) {unknown}")
    fits, searches, notes, refs = {}, {}, {}, {}
    for coef, spec in specs.items():
        if not isinstance(spec, Mapping):
            raise OptionError(f"regress_coefficients: the specification of {coef!r} must be "
                              "a mapping")
        own = {"terms", "pool"} & set(spec)
        stepwise_spec = "pool" in spec or (not own and "pool" in defaults)
        applies = (_STEPWISE_KEYS | {"pool"}) if stepwise_spec else (_LS_KEYS | {"terms"})
        # a shared default applies where it means something (f_in to stepwise only)
        merged = {k: v for k, v in defaults.items()
                  if k in applies and not (k in ("terms", "pool") and own)}
        merged.update(spec)
        fit, search, note = _run_one(data, str(coef), merged)
        if "reference" in merged and fit is not None:
            ref = {str(k): float(v) for k, v in dict(merged["reference"]).items()}
            note = note + _stand_ins(data, fit, ref) + _shift_notes(data, fit, ref)
        fits[coef] = fit
        if search is not None:
            searches[coef] = search
        if note:
            notes[coef] = note
        if "reference" in merged:
            refs[coef] = {str(k): float(v) for k, v in dict(merged["reference"]).items()}
    return CoefficientsResult(fits=fits, searches=searches, notes=notes, references=refs)
