r"""Automatic stepwise regression for aerodynamic model-structure determination.

The model always holds a constant term; candidate terms come from a pool. Because
the constant is in the model, the regression is carried out on *centred* data
(every column and ``z`` minus its mean), with candidates scaled to unit norm.

**Vectorised selection.** The current model's centred regressors span an
orthonormal basis ``Q`` (N, k). Every candidate is kept *residualised* against it,
:math:`W = X - QQ^TX`, and so is the output, :math:`v = z - QQ^Tz`. The partial
correlation of candidate ``j`` with ``z`` given the model is then

.. math::  r_j = \frac{w_j^Tv}{\|w_j\|\,\|v\|},

for all candidates in one matrix–vector product, and entering ``j`` would give

.. math::  \mathrm{SSE}^+ = \mathrm{SSE}(1-r_j^2),\qquad
           F_j^{\mathrm{in}} = \frac{r_j^2\,(N-k-2)}{1-r_j^2}.

Entering a term is a rank-one update, :math:`q = w_j/\|w_j\|`,
:math:`W \leftarrow W - q(q^TW)`, :math:`v \leftarrow v - q(q^Tv)`, costing
:math:`O(Nm)` for ``m`` candidates; no candidate is ever refitted. A removal
rebuilds ``Q`` and ``W`` by one QR factorisation.

**Automatic procedure** (Klein & Morelli 2006 §5.4.2; Jategaonkar 2015 §6.5; the
modified algorithm of Kutluay et al. 2009):

1. Start with the constant only. If the largest |correlation| of a candidate with
   ``z`` is below ``min_correlation``, the data cannot identify a model: fit the
   *default model* instead (when one is given) and say so in the result.
2. Enter the candidate with the largest |partial correlation|, unless it is
   below ``partial_correlation_limit`` or its F-to-enter is below ``f_in``
   (stop: no candidate qualifies while all model terms pass ``f_out``).
   By default (``f_in = f_out = "auto"``) both limits follow from the F
   distribution at every step, see *F limits* below.
3. Exclusion rule: if any pair of the model's parameters (constant excluded)
   now has |correlation| > ``exclusion_limit``, take the new term out again and
   delete it from the pool; go to 2.
4. Reject the entry and stop when R² improves by less than ``r2_improvement``,
   when the adjusted R² does not increase (``adjusted_r2``) or when the predicted
   squared error does not decrease (``pse``).
5. Re-test every model term by its partial F; remove (one at a time, smallest
   first) those below ``f_out``. Go to 2. A return to an earlier model, the
   ``max_terms`` limit or ``time_limit`` also stop the search.

**F limits.** The partial F of one term is the square of its t statistic: with
``p`` parameters (constant included) in the model that holds the term, it has 1 and
``N - p`` degrees of freedom. ``f_in = "auto"`` enters a candidate only when its F
exceeds :math:`F_{c}(1, N - k - 2)`, the ``f_confidence`` quantile (default 0.95) for
the model of ``k`` terms plus the constant and the candidate, and ``f_out = "auto"``
removes a term whose F is below :math:`F_{c}(1, N - k - 1)` for the current model
(Klein & Morelli 2006, §5.4.2: F-to-enter and F-to-remove as quantiles of the F
distribution, about 4 for long records). Both are recomputed after each step, so a
short record, whose quantile is larger (:math:`F_{0.95}(1, 10) = 4.96`), is held to a
stricter limit than 4. The gliding-vehicle study's "automatically decided" limit 19.25
is :math:`F_{0.95}(4, 2) = 19.247`, the quantile with 4 numerator and 2 denominator
degrees of freedom; a single-term partial F on thousands of samples never has 2
denominator degrees of freedom, so aerosid does not use that rule; pass
``f_in=19.25`` (with ``f_out`` at most that) to repeat the study's setting. A number
for ``f_in``/``f_out`` fixes the limit.

Every action is recorded as a :class:`StepRecord` (term in/out/excluded/
rejected, R², adjusted R², F, partial correlation, PSE, fit error), so the
selection can be shown as a table (:meth:`StepwiseResult.steps_table`). The
selected model is finally fitted by :func:`~aerosid.estimation.regression.least_squares`
(constant last), with coloured-residual standard errors.

**Default models** (:data:`DEFAULT_MODELS`) are those of Kutluay et al. (2009,
Table 2), with δ² = δa² + δe² + δr² and nondimensional rates p̂ = pb/2V,
q̂ = qc̄/2V, r̂ = rb/2V (channels ``phat``, ``qhat``, ``rhat``)::

    CD = CD0 + CD_alpha2 alpha^2 + CD_delta2 delta2
    CY = CY0 + CY_beta beta + CY_dr dr
    CL = CL0 + CL_alpha alpha + CL_de de
    Cl = Cl0 + Cl_beta beta + Cl_dr dr + Cl_da da + Cl_p phat
    Cm = Cm0 + Cm_alpha alpha + Cm_de de + Cm_q qhat
    Cn = Cn0 + Cn_beta beta + Cn_dr dr + Cn_da da + Cn_r rhat

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, §5.4.
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015.
Kutluay, Ü., Mahmutyazıcıoğlu, G. and Platin, B. E., AIAA 2009-5724.
"""

from __future__ import annotations

import dataclasses
import json
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy import linalg, special

from aerosid.errors import EstimationError, OptionError
from aerosid.estimation.regression import RegressionResult, least_squares

__all__ = [
    "DEFAULT_MODELS",
    "StepRecord",
    "StepwiseOptions",
    "StepwiseResult",
    "f_limit",
    "stepwise",
    "stepwise_data",
]

#: Library default models (Kutluay et al. 2009, Table 2), constant implied.
DEFAULT_MODELS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "CD": ("alpha^2", "delta2"),
    "CY": ("beta", "dr"),
    "CL": ("alpha", "de"),
    "Cl": ("beta", "dr", "da", "phat"),
    "Cm": ("alpha", "de", "qhat"),
    "Cn": ("beta", "dr", "da", "rhat"),
})


@dataclass(frozen=True)
class StepwiseOptions:
    """Stopping, entry/removal and exclusion settings of :func:`stepwise`.

    Attributes
    ----------
    partial_correlation_limit : float, default 0.1
        Candidates whose |partial correlation| is below this never enter.
    min_correlation : float, default 0.2
        If no candidate's |correlation| with z reaches this at the first step,
        the default model is fitted instead (gliding-vehicle study).
    f_in, f_out : float or 'auto', default 'auto'
        F-to-enter and F-to-remove limits (partial F of one term); ``'auto'`` takes
        the ``f_confidence`` quantile of the F distribution with 1 and N − p degrees of
        freedom at every step (module docstring), a number fixes the limit.
    f_confidence : float, default 0.95
        Confidence level of the automatic F limits.
    r2_improvement : float, default 1e-5
        Smallest accepted increase of R² (fraction; 1e-5 = 0.001 % as in the study).
    adjusted_r2 : bool, default True
        Stop when the adjusted R² does not increase.
    pse : bool, default True
        Stop when the predicted squared error does not decrease.
    exclusion_limit : float or None, default 0.9
        Exclusion rule limit on |parameter correlation|; None disables the rule.
    max_terms : int or None
        Largest number of terms besides the constant.
    time_limit : float, default 150.0
        Wall-clock safeguard [s].
    """

    partial_correlation_limit: float = 0.1
    min_correlation: float = 0.2
    f_in: float | str = "auto"
    f_out: float | str = "auto"
    f_confidence: float = 0.95
    r2_improvement: float = 1e-5
    adjusted_r2: bool = True
    pse: bool = True
    exclusion_limit: float | None = 0.9
    max_terms: int | None = None
    time_limit: float = 150.0

    def __post_init__(self):
        for name in ("partial_correlation_limit", "min_correlation"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise OptionError(f"stepwise: {name} must lie in [0, 1), got {v!r}")
        for name in ("f_in", "f_out"):
            v = getattr(self, name)
            if isinstance(v, str) and v != "auto":
                raise OptionError(f"stepwise: {name} must be a number or 'auto', got {v!r}")
        for name in ("r2_improvement", "time_limit",
                     *(n for n in ("f_in", "f_out") if not isinstance(getattr(self, n), str))):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise OptionError(f"stepwise: {name} must be finite and >= 0, got {v!r}")
        if not 0.5 <= self.f_confidence < 1.0:
            raise OptionError(
                f"stepwise: f_confidence must lie in [0.5, 1), got {self.f_confidence!r}")
        if (not isinstance(self.f_in, str) and not isinstance(self.f_out, str)
                and self.f_out > self.f_in):
            raise OptionError(
                f"stepwise: f_out = {self.f_out} must not exceed f_in = {self.f_in} "
                "(a term could enter and leave at once)")
        if self.exclusion_limit is not None and not 0.0 < self.exclusion_limit <= 1.0:
            raise OptionError("stepwise: exclusion_limit must lie in (0, 1] or be None")
        if self.max_terms is not None and self.max_terms < 1:
            raise OptionError("stepwise: max_terms must be >= 1 or None")


@dataclass(frozen=True)
class StepRecord:
    """One action of the stepwise search.

    Attributes
    ----------
    step : int
    action : str
        ``'start'``, ``'enter'``, ``'remove'``, ``'exclude'`` (exclusion rule),
        ``'reject'`` (a stopping rule refused the entry) or ``'default'``.
    term : str
        Term entered, removed, excluded or rejected ('' at the start).
    n_terms : int
        Model terms besides the constant after the action.
    r2, r2_adjusted, pse, fit_error : float
        Fit statistics of the model after the action (of the tentative model for
        'exclude' and 'reject').
    f : float
        Partial F of the term (to enter, or at removal).
    partial_correlation : float
        Partial correlation of the term with z given the model before entry.
    max_correlation : float
        Largest |parameter correlation| in the (tentative) model.
    model : tuple of str
        Terms in the model after the action.
    f_limit : float
        The F-to-enter (enter, exclude, reject) or F-to-remove (remove) limit in force.
    """

    step: int
    action: str
    term: str
    n_terms: int
    r2: float
    r2_adjusted: float
    pse: float
    fit_error: float
    f: float
    partial_correlation: float
    max_correlation: float
    model: tuple[str, ...]
    f_limit: float = float("nan")


@dataclass(frozen=True, eq=False)
class StepwiseResult:
    """Result of :func:`stepwise` (immutable).

    Attributes
    ----------
    selected : tuple of str
        Selected terms (constant excluded), in pool order (the order of entry is in
        ``steps``).
    fit : RegressionResult
        Least-squares fit of the selected terms plus the constant (last).
    steps : tuple of StepRecord
        Every action of the search.
    stop_reason : str
        Why the search ended.
    used_default_model : bool
        True when the data could not identify a model and the default model was fitted.
    excluded : tuple of str
        Terms deleted from the pool by the exclusion rule.
    pool : tuple of str
        The candidate pool.
    options : StepwiseOptions
    skipped : tuple of str
        Pool terms left out because the data lack one of their variables
        (:func:`stepwise_data` with ``missing='skip'``).
    """

    selected: tuple[str, ...]
    fit: RegressionResult | None
    steps: tuple[StepRecord, ...]
    stop_reason: str
    used_default_model: bool
    excluded: tuple[str, ...]
    pool: tuple[str, ...]
    options: StepwiseOptions = field(default_factory=StepwiseOptions)
    skipped: tuple[str, ...] = ()

    @property
    def identified(self) -> bool:
        """True when a model was selected by the data (not the default, not empty)."""
        return bool(self.selected) and not self.used_default_model

    @property
    def message(self) -> str:
        if self.used_default_model:
            return f"default model fitted: {self.stop_reason}"
        return self.stop_reason

    def steps_table(self) -> str:
        """The selection steps as a text table."""
        head = (f"{'step':>4}  {'action':<8}{'term':<20}{'n':>3}{'R2 %':>10}{'adj R2 %':>10}"
                f"{'F':>11}{'pcorr':>8}{'PSE':>12}{'max|rho|':>9}")
        lines = [head, "-" * len(head)]
        for s in self.steps:
            lines.append(f"{s.step:>4}  {s.action:<8}{s.term:<20}{s.n_terms:>3}"
                         f"{100 * s.r2:>10.4f}{100 * s.r2_adjusted:>10.4f}{s.f:>11.4g}"
                         f"{s.partial_correlation:>8.3f}{s.pse:>12.5g}{s.max_correlation:>9.3f}")
        return "\n".join(lines)

    def summary(self) -> str:
        """Selection table, stop reason and the final least-squares table."""
        parts = [f"stepwise regression: {len(self.pool)} candidates, selected "
                 f"{list(self.selected)} + const", self.steps_table(), f"stop: {self.message}"]
        if self.excluded:
            parts.append(f"excluded by the correlation rule: {list(self.excluded)}")
        if self.skipped:
            parts.append(f"{len(self.skipped)} pool terms skipped (variables not in the data): "
                         f"{list(self.skipped)}")
        if self.fit is not None:
            parts.append(self.fit.summary())
        return "\n".join(parts)

    def to_dict(self, *, include_series: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "kind": "StepwiseResult",
            "selected": list(self.selected),
            "fit": None if self.fit is None else self.fit.to_dict(include_series=include_series),
            "steps": [{**asdict(s), "model": list(s.model)} for s in self.steps],
            "stop_reason": self.stop_reason,
            "used_default_model": self.used_default_model,
            "excluded": list(self.excluded),
            "pool": list(self.pool),
            "options": asdict(self.options),
            "skipped": list(self.skipped),
        }

    def to_json(self, **kwargs) -> str:
        return json.dumps(self.to_dict(**kwargs))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StepwiseResult:
        if d.get("kind") != "StepwiseResult":
            raise EstimationError("from_dict: not a StepwiseResult dictionary (kind field)")
        return cls(
            selected=tuple(d["selected"]),
            fit=None if d["fit"] is None else RegressionResult.from_dict(d["fit"]),
            steps=tuple(StepRecord(**{**s, "model": tuple(s["model"])}) for s in d["steps"]),
            stop_reason=d["stop_reason"], used_default_model=d["used_default_model"],
            excluded=tuple(d["excluded"]), pool=tuple(d["pool"]),
            options=StepwiseOptions(**d["options"]), skipped=tuple(d.get("skipped", ())),
        )

    @classmethod
    def from_json(cls, text: str) -> StepwiseResult:
        return cls.from_dict(json.loads(text))


# ---------------------------------------------------------------------------- kernel
class _State:
    """Working state of the search on centred, unit-norm candidates (internal).

    Holds the orthonormal basis ``Q`` (N, k) of the model, ``C = Q^T X`` (k, m), the
    residual ``v`` and the squared norms ``w2`` of the residualised candidates
    ``W = X - Q C``; since ``v`` is orthogonal to ``Q``, ``W^T v = X^T v`` and ``W`` itself is
    never formed. Entering a term costs two products with ``X``: O(N m).
    """

    def __init__(self, Xs: np.ndarray, zc: np.ndarray):
        self.Xs = Xs
        self.zc = zc
        self.model: list[int] = []
        self.rebuild()

    def rebuild(self):
        m = self.Xs.shape[1]
        if self.model:
            self.Q, _ = linalg.qr(self.Xs[:, self.model], mode="economic", check_finite=False)
            self.C = self.Q.T @ self.Xs
            self.v = self.zc - self.Q @ (self.Q.T @ self.zc)
        else:
            self.Q = np.empty((self.Xs.shape[0], 0))
            self.C = np.empty((0, m))
            self.v = self.zc.copy()
        self.w2 = np.maximum(1.0 - np.einsum("ij,ij->j", self.C, self.C), 0.0)

    def partial_correlations(self, available: np.ndarray) -> np.ndarray:
        vv = float(self.v @ self.v)
        num = self.v @ self.Xs
        with np.errstate(divide="ignore", invalid="ignore"):
            r = num / np.sqrt(self.w2 * vv)
        r[~available | (self.w2 < 1e-10) | ~np.isfinite(r)] = 0.0
        return np.clip(r, -1.0, 1.0)

    def enter(self, j: int):
        w = self.Xs[:, j] - self.Q @ self.C[:, j]
        w -= self.Q @ (self.Q.T @ w)            # re-orthogonalise (classical GS twice)
        q = w / np.linalg.norm(w)
        c = q @ self.Xs
        self.Q = np.column_stack([self.Q, q])
        self.C = np.vstack([self.C, c])
        self.v -= q * (q @ self.v)
        self.w2 = np.maximum(self.w2 - c * c, 0.0)
        self.model.append(j)

    def remove(self, j: int):
        self.model.remove(j)
        self.rebuild()


def _model_stats(gram, xz, n, model, sst, sigma2_max):
    """Fit statistics, partial F and max |parameter correlation| of a centred model.

    Works on the Gram matrix ``gram = Xs^T Xs`` and ``xz = Xs^T zc`` of the centred,
    unit-norm candidates (computed once per search), so a trial costs O(k^3), not O(N k):
    :math:`\\hat\\theta = G_M^{-1} b_M`, SSE = SST − :math:`b_M^T\\hat\\theta`. The final
    fit is refitted by QR (:func:`~aerosid.estimation.regression.least_squares`).
    """
    k = len(model)
    p = k + 1
    if k == 0:
        sse = sst
        return dict(sse=sse, r2=0.0, r2_adj=0.0, pse=sse / n + sigma2_max * p / n,
                    s=np.sqrt(sse / (n - 1)), f=np.empty(0), max_corr=0.0)
    cinv = np.linalg.inv(gram[np.ix_(model, model)])
    b = xz[model]
    theta = cinv @ b
    sse = max(float(sst - b @ theta), 0.0)
    s2 = sse / (n - p)
    d = np.diag(cinv)
    f = theta ** 2 / (s2 * d) if s2 > 0 else np.full(k, np.inf)
    corr = cinv / np.sqrt(np.outer(d, d))
    max_corr = float(np.max(np.abs(corr - np.eye(k)))) if k > 1 else 0.0
    r2 = 1.0 - sse / sst
    return dict(sse=sse, r2=r2, r2_adj=1.0 - (1.0 - r2) * (n - 1) / (n - p),
                pse=sse / n + sigma2_max * p / n, s=float(np.sqrt(s2)), f=f, max_corr=max_corr)


def f_limit(value: float | str, confidence: float, dof: int) -> float:
    """An F-to-enter/remove limit: ``value``, or for ``'auto'`` the quantile F_c(1, dof).

    Parameters
    ----------
    value : float or 'auto'
    confidence : float
        Quantile level c of the automatic limit.
    dof : int
        Denominator degrees of freedom N − p of the model holding the term.

    Examples
    --------
    >>> round(f_limit("auto", 0.95, 1000), 3)
    3.851
    """
    if isinstance(value, str):
        return float(special.fdtri(1, max(dof, 1), confidence))
    return float(value)


def _search(X: np.ndarray, z: np.ndarray, names: Sequence[str], opt: StepwiseOptions):
    """Run the automatic search; returns (selected indices, steps, stop reason, excluded)."""
    t0 = _time.perf_counter()
    n, m = X.shape
    Xc = X - X.mean(axis=0)
    norms = np.sqrt(np.einsum("ij,ij->j", Xc, Xc))
    usable = norms > 1e-12 * max(1.0, float(np.max(norms, initial=0.0)))
    Xs = np.where(usable, Xc / np.where(usable, norms, 1.0), 0.0)
    zc = z - z.mean()
    sst = float(zc @ zc)
    sigma2_max = sst / n
    state = _State(Xs, zc)
    gram = Xs.T @ Xs
    xz = Xs.T @ zc
    available = usable.copy()
    steps: list[StepRecord] = []
    excluded: list[str] = []
    seen_models = {frozenset()}

    def record(action, term, stats, f=np.nan, pc=np.nan, limit=np.nan):
        steps.append(StepRecord(
            step=len(steps), action=action, term=term, n_terms=len(state.model),
            r2=float(stats["r2"]), r2_adjusted=float(stats["r2_adj"]), pse=float(stats["pse"]),
            fit_error=float(stats["s"]), f=float(f), partial_correlation=float(pc),
            max_correlation=float(stats["max_corr"]),
            model=tuple(names[i] for i in state.model), f_limit=float(limit)))

    cur = _model_stats(gram, xz, n, [], sst, sigma2_max)
    record("start", "", cur)
    if sst <= 0:
        return [], steps, "z is constant: nothing to explain", excluded, True
    r = state.partial_correlations(available)
    if not available.any() or np.max(np.abs(r)) < opt.min_correlation:
        best = float(np.max(np.abs(r))) if available.any() else 0.0
        return [], steps, (f"largest |correlation| of a candidate with z is {best:.3g} < "
                           f"min_correlation = {opt.min_correlation:g}"), excluded, True
    reason = "pool exhausted"
    while True:
        if _time.perf_counter() - t0 > opt.time_limit:
            reason = f"time limit of {opt.time_limit:g} s reached"
            break
        if opt.max_terms is not None and len(state.model) >= opt.max_terms:
            reason = f"max_terms = {opt.max_terms} reached"
            break
        r = state.partial_correlations(available)
        if not np.any(r != 0.0):
            reason = "pool exhausted"
            break
        j = int(np.argmax(np.abs(r)))
        rj = float(r[j])
        k = len(state.model)
        f_in = rj * rj * (n - k - 2) / max(1.0 - rj * rj, 1e-300)
        lim_in = f_limit(opt.f_in, opt.f_confidence, n - k - 2)
        if abs(rj) < opt.partial_correlation_limit or f_in < lim_in:
            reason = (f"no candidate qualifies: best {names[j]!r} has |partial correlation| "
                      f"{abs(rj):.3g} (limit {opt.partial_correlation_limit:g}) and F {f_in:.4g} "
                      f"(f_in {lim_in:.4g}); all model terms have F >= "
                      f"{f_limit(opt.f_out, opt.f_confidence, n - k - 1):.4g}")
            break
        trial = _model_stats(gram, xz, n, [*state.model, j], sst, sigma2_max)
        state.model.append(j)     # for recording the tentative model
        if opt.exclusion_limit is not None and trial["max_corr"] > opt.exclusion_limit:
            record("exclude", names[j], trial, f_in, rj, lim_in)
            state.model.pop()
            available[j] = False
            excluded.append(names[j])
            continue
        stop = None
        if trial["r2"] - cur["r2"] < opt.r2_improvement:
            stop = (f"R^2 improvement {trial['r2'] - cur['r2']:.3g} by {names[j]!r} below "
                    f"r2_improvement = {opt.r2_improvement:g}")
        elif opt.adjusted_r2 and trial["r2_adj"] <= cur["r2_adj"]:
            stop = f"adjusted R^2 would not increase with {names[j]!r}"
        elif opt.pse and trial["pse"] >= cur["pse"]:
            stop = f"PSE would not decrease with {names[j]!r}"
        if stop is not None:
            record("reject", names[j], trial, f_in, rj, lim_in)
            state.model.pop()
            reason = stop
            break
        state.model.pop()
        state.enter(j)
        available[j] = False
        cur = trial
        record("enter", names[j], cur, f_in, rj, lim_in)
        # backward elimination by partial F
        while len(state.model) > 0 and np.min(cur["f"]) < (
                lim_out := f_limit(opt.f_out, opt.f_confidence, n - len(state.model) - 1)):
            i = int(np.argmin(cur["f"]))
            idx = state.model[i]
            f_rm = float(cur["f"][i])
            state.remove(idx)
            available[idx] = True
            cur = _model_stats(gram, xz, n, state.model, sst, sigma2_max)
            record("remove", names[idx], cur, f_rm, limit=lim_out)
        key = frozenset(state.model)
        if key in seen_models and steps[-1].action == "remove":
            reason = "search returned to an earlier model"
            break
        seen_models.add(key)
    return list(state.model), steps, reason, excluded, False


# ---------------------------------------------------------------------------- front doors
def _resolve_default(default_model, output):
    if default_model is None:
        return None
    if isinstance(default_model, str):
        if default_model not in DEFAULT_MODELS:
            raise OptionError(
                f"stepwise: default_model {default_model!r} is not one of "
                f"{tuple(DEFAULT_MODELS)}; give a sequence of term names instead")
        return tuple(DEFAULT_MODELS[default_model])
    return tuple(str(t) for t in default_model)


def _build_options(options: StepwiseOptions | None, kwargs) -> StepwiseOptions:
    if options is not None and kwargs:
        raise OptionError(
            "stepwise: give either options=StepwiseOptions(...) or keywords, not both")
    if options is not None:
        return options
    known = set(StepwiseOptions.__dataclass_fields__)
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise OptionError(f"stepwise: unknown option(s) {unknown}; options: {sorted(known)}")
    return StepwiseOptions(**kwargs)


def _finish(X, z, names, sel, steps, reason, excluded, failed, opt, *, default_terms,
            default_X, segments, output, colored):
    n = z.size
    used_default = False
    if failed and default_terms is not None:
        Xd = np.column_stack([default_X, np.ones(n)])
        dnames = (*default_terms, "const")
        fit = least_squares(Xd, z, dnames, segments=segments, output=output, colored=colored)
        used_default = True
        selected = tuple(default_terms)
        steps = [*steps, StepRecord(len(steps), "default", "+".join(default_terms),
                                    len(default_terms), fit.r2, fit.r2_adjusted, fit.pse,
                                    fit.fit_error, np.nan, np.nan,
                                    float(np.max(np.abs(fit.correlation[:-1, :-1]
                                                        - np.eye(len(default_terms)))))
                                    if len(default_terms) > 1 else 0.0,
                                    selected)]
    elif sel:
        sel = sorted(sel)
        selected = tuple(names[i] for i in sel)
        Xf = np.column_stack([X[:, sel], np.ones(n)])
        fit = least_squares(Xf, z, (*selected, "const"), segments=segments, output=output,
                            colored=colored)
    else:
        selected = ()
        fit = None
        if failed:
            reason += "; no default model given"
    return StepwiseResult(selected=selected, fit=fit, steps=tuple(steps), stop_reason=reason,
                          used_default_model=used_default, excluded=tuple(excluded),
                          pool=tuple(names), options=opt)


def stepwise(
    X,
    z,
    names: Sequence[str] | None = None,
    *,
    default_model: str | Sequence[str] | None = None,
    segments: Sequence[int] | None = None,
    output: str = "z",
    colored: bool = True,
    options: StepwiseOptions | None = None,
    **option_values,
) -> StepwiseResult:
    """Automatic stepwise regression over a pool of candidate regressors.

    Parameters
    ----------
    X : array_like, shape (N, m)
        Candidate regressors (no constant column: the constant is always in the model).
    z : array_like, shape (N,)
        Dependent variable.
    names : sequence of str, optional
        Candidate names (default ``x1..xm``).
    default_model : str or sequence of str, optional
        Terms fitted (with a constant) when the data cannot identify a model: a key
        of :data:`DEFAULT_MODELS` (``'CD'``, ``'CY'``, ``'CL'``, ``'Cl'``, ``'Cm'``,
        ``'Cn'``) or term names; all must be among ``names``.
    segments : sequence of int, optional
        Lengths of concatenated maneuvers, for the coloured-residual errors.
    output : str
        Name of ``z``.
    colored : bool, default True
        Coloured-residual standard errors in the final fit.
    options : StepwiseOptions, optional
        All search settings at once; or give them as keywords
        (``partial_correlation_limit=0.1``, ``f_out=4.0``, ``exclusion_limit=0.9``...).

    Returns
    -------
    StepwiseResult

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> X = rng.normal(size=(400, 5))
    >>> z = 2 * X[:, 0] - X[:, 3] + 0.5 + 0.05 * rng.normal(size=400)
    >>> stepwise(X, z).selected
    ('x1', 'x4')
    """
    opt = _build_options(options, option_values)
    X = np.asarray(X, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if X.ndim != 2:
        raise EstimationError(f"stepwise: X must be 2-D (N, m), got shape {X.shape}")
    if names is None:
        names = tuple(f"x{k + 1}" for k in range(X.shape[1]))
    names = tuple(str(s) for s in names)
    if len(names) != X.shape[1]:
        raise EstimationError(f"stepwise: {len(names)} names for {X.shape[1]} columns of X")
    dup = sorted({s for s in names if names.count(s) > 1})
    if dup:
        raise EstimationError(f"stepwise: duplicate candidate name(s) {dup}")
    if z.ndim != 1 or z.size != X.shape[0]:
        raise EstimationError(f"stepwise: z must be 1-D with {X.shape[0]} samples, got {z.shape}")
    if X.shape[0] < 3:
        raise EstimationError("stepwise: needs at least 3 samples")
    bad = np.flatnonzero(~np.isfinite(X).all(axis=0))
    if bad.size:
        raise EstimationError(f"stepwise: candidate {names[bad[0]]!r} has non-finite values")
    if not np.isfinite(z).all():
        raise EstimationError("stepwise: z has non-finite values")
    dterms = _resolve_default(default_model, output)
    dX = None
    if dterms is not None:
        missing = [t for t in dterms if t not in names]
        if missing:
            raise OptionError(f"stepwise: default-model term(s) {missing} are not candidates; "
                              "use stepwise_data() or pass them in X")
        dX = X[:, [names.index(t) for t in dterms]]
    return _run(X, z, names, opt, dterms, dX, segments=segments, output=output, colored=colored)


def _run(X, z, names, opt, dterms, dX, *, segments, output, colored) -> StepwiseResult:
    sel, steps, reason, excluded, failed = _search(X, z, names, opt)
    if not sel and not failed:
        failed = True
        reason = f"no term selected ({reason})"
    return _finish(X, z, names, sel, steps, reason, excluded, failed, opt, default_terms=dterms,
                   default_X=dX, segments=segments, output=output, colored=colored)


def stepwise_data(
    data,
    output: str,
    pool,
    *,
    default_model: str | Sequence[str] | None = None,
    colored: bool = True,
    missing: str = "error",
    options: StepwiseOptions | None = None,
    **option_values,
) -> StepwiseResult:
    """Stepwise regression on one or several maneuvers (concatenated) and a regressor pool.

    Parameters
    ----------
    data : FlightData or sequence of FlightData
        Maneuvers or clipped segments (see :func:`~aerosid.estimation.collinearity.clip`).
    output : str
        Channel of the dependent variable (``'Cm'``).
    pool : RegressorPool or sequence of str
        Candidate terms (a constant in the pool is ignored: it is always in the model).
    default_model : str or sequence of str, optional
        As in :func:`stepwise`; here the default terms need not be in the pool, they
        are evaluated from the data (e.g. ``default_model='Cm'``).
    missing : {'error', 'skip'}
        A pool term whose variable is not in the data raises (default) or is left out
        of the pool and listed in ``result.skipped`` (family pools on data without,
        say, Mach or aileron).
    colored, options, **option_values
        As in :func:`stepwise`.

    Returns
    -------
    StepwiseResult
    """
    from aerosid.estimation.regressors import (
        RegressorPool,
        channel_units,
        parameter_units,
        stack_maneuvers,
    )

    opt = _build_options(options, option_values)
    pool = pool if isinstance(pool, RegressorPool) else RegressorPool.from_names(pool)
    pool = RegressorPool(tuple(t for t in pool.terms if not t.is_constant), pool.derived)
    source, segments = stack_maneuvers(data)
    if output not in source:
        raise EstimationError(f"stepwise_data: no output channel {output!r} in the data")
    if missing not in ("error", "skip"):
        raise OptionError(f"stepwise_data: missing must be 'error' or 'skip', got {missing!r}")
    skipped: tuple[str, ...] = ()
    if missing == "skip":
        pool, skipped = pool.available(source)
    X = pool.matrix(source)
    z = np.asarray(source[output], dtype=np.float64)
    dterms = _resolve_default(default_model, output)
    dX = None
    if dterms is not None:
        dpool = RegressorPool(tuple(dterms), pool.derived)
        dX = dpool.matrix(source)
        dterms = dpool.names
    if len(pool) == 0:
        raise EstimationError("stepwise_data: the pool holds no candidate terms")
    if not np.isfinite(X).all() or not np.isfinite(z).all():
        raise EstimationError("stepwise_data: regressors or output hold non-finite values")
    result = _run(X, z, pool.names, opt, dterms, dX, segments=segments, output=output,
                  colored=colored)
    if skipped:
        result = dataclasses.replace(result, skipped=skipped)
    if result.fit is None:
        return result
    units = parameter_units(result.fit.names, output, channel_units(data))
    return dataclasses.replace(result, fit=dataclasses.replace(result.fit, units=units))
