"""The fleet view of a batch: one row per item, trends against flight condition, outliers.

A batch applies one case to many flights (or segments of flights). Each item
ends as an :class:`ItemOutcome`; :func:`fleet_rows` flattens the outcomes into
one table (estimates ± std, convergence, fit and flight conditions) and
:func:`fleet_trend` fits each parameter against a flight condition and flags the
items that lie off the fleet's trend.

Outlier rule
------------
The trend of a parameter θ against a condition c (mean airspeed by default) is
the weighted least-squares line θ ≈ a + b·c with weights 1/σᵢ² (σᵢ the item's
Cramér–Rao std); with fewer than three distinct conditions it is the weighted
mean. The fleet's scatter about the trend is the robust standard deviation
s = 1.4826 · median |rᵢ − median r| of the residuals rᵢ. An item is an outlier
when |rᵢ| > 3·√(s² + σᵢ²): more than three standard deviations (the fleet's
scatter and the item's own bound together) off the trend. The line is fitted
twice, the second time without the items flagged by the first, so that one
wild flight does not drag the trend towards itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from aerosid.data import frozen_array

__all__ = ["CONDITIONS", "FleetTrend", "ItemOutcome", "fleet_rows", "fleet_trend",
           "parameter_names"]

#: flight conditions recorded per item, in the order of the table columns
CONDITIONS = ("mean_airspeed", "mean_altitude", "mass")


@dataclass(frozen=True)
class ItemOutcome:
    """How one batch item ended.

    Attributes
    ----------
    key : str
        Hash of the item's data, segment and case (hex); names its result file.
    label : str
        ``file`` or ``file[t0:t1]`` for a segment.
    status : str
        ``"ok"`` or ``"failed"``.
    error : str or None
        The typed error's message (``"ErrorType: message"``) of a failed item.
    converged : bool or None
        The estimator's convergence flag (None for a failed item).
    iterations : int or None
    cost : float or None
    estimates, std : Mapping[str, float]
        Free parameters' estimates and Cramér–Rao standard deviations (SI units).
    fit_percent : Mapping[str, float]
        Fit % per output.
    conditions : Mapping[str, float]
        Flight conditions of the item (``CONDITIONS``; NaN where unknown):
        mean airspeed [m/s], mean altitude [m], mass [kg].
    result_file : str or None
        Path of the item's result.json.
    cpu_seconds : float
        CPU time of the item on its worker [s].
    """

    key: str
    label: str
    status: str
    error: str | None = None
    converged: bool | None = None
    iterations: int | None = None
    cost: float | None = None
    estimates: Mapping[str, float] = field(default_factory=dict)
    std: Mapping[str, float] = field(default_factory=dict)
    fit_percent: Mapping[str, float] = field(default_factory=dict)
    conditions: Mapping[str, float] = field(default_factory=dict)
    result_file: str | None = None
    cpu_seconds: float = 0.0

    def __post_init__(self):
        for name in ("estimates", "std", "fit_percent", "conditions"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @property
    def ok(self) -> bool:
        """True when the item produced a result."""
        return self.status == "ok"

    def to_dict(self) -> dict:
        """JSON-ready dict (NaN as None)."""
        def clean(x):
            if isinstance(x, float) and not math.isfinite(x):
                return None
            return x

        return {"key": self.key, "label": self.label, "status": self.status,
                "error": self.error, "converged": self.converged,
                "iterations": self.iterations, "cost": clean(self.cost),
                "estimates": {k: clean(v) for k, v in self.estimates.items()},
                "std": {k: clean(v) for k, v in self.std.items()},
                "fit_percent": {k: clean(v) for k, v in self.fit_percent.items()},
                "conditions": {k: clean(v) for k, v in self.conditions.items()},
                "result_file": self.result_file, "cpu_seconds": self.cpu_seconds}

    @classmethod
    def from_dict(cls, d: Mapping) -> ItemOutcome:
        """Inverse of :meth:`to_dict` (None back to NaN)."""
        def num(m):
            return {k: math.nan if v is None else float(v) for k, v in (m or {}).items()}

        return cls(key=d["key"], label=d["label"], status=d["status"], error=d.get("error"),
                   converged=d.get("converged"), iterations=d.get("iterations"),
                   cost=math.nan if d.get("cost") is None else float(d["cost"]),
                   estimates=num(d.get("estimates")), std=num(d.get("std")),
                   fit_percent=num(d.get("fit_percent")), conditions=num(d.get("conditions")),
                   result_file=d.get("result_file"),
                   cpu_seconds=float(d.get("cpu_seconds", 0.0)))


def parameter_names(outcomes: Sequence[ItemOutcome]) -> list[str]:
    """Every estimated parameter of the successful items, in first-seen order."""
    names: dict[str, None] = {}
    for o in outcomes:
        for n in o.estimates:
            names.setdefault(n, None)
    return list(names)


def fleet_rows(outcomes: Sequence[ItemOutcome]) -> list[dict]:
    """One flat row per item: the columns of the batch summary table.

    Columns: ``item``, ``key``, ``status``, ``error``, ``converged``, ``iterations``,
    ``cost``, ``cpu_seconds``, the flight conditions, ``fit_<output>`` per output,
    and ``<parameter>`` / ``<parameter>_std`` per parameter (NaN where an item lacks
    it), then ``outliers`` (the parameters for which the item is off the fleet's
    trend against mean airspeed, comma-separated).
    """
    names = parameter_names(outcomes)
    outputs: dict[str, None] = {}
    for o in outcomes:
        for k in o.fit_percent:
            outputs.setdefault(k, None)
    flags = outlier_table(outcomes, names)
    rows = []
    for i, o in enumerate(outcomes):
        row = {"item": o.label, "key": o.key, "status": o.status, "error": o.error or "",
               "converged": o.converged, "iterations": o.iterations,
               "cost": math.nan if o.cost is None else o.cost, "cpu_seconds": o.cpu_seconds}
        row.update({c: o.conditions.get(c, math.nan) for c in CONDITIONS})
        row.update({f"fit_{k}": o.fit_percent.get(k, math.nan) for k in outputs})
        for n in names:
            row[n] = o.estimates.get(n, math.nan)
            row[f"{n}_std"] = o.std.get(n, math.nan)
        row["outliers"] = ",".join(n for n in names if flags[n][i])
        rows.append(row)
    return rows


@dataclass(frozen=True, eq=False)
class FleetTrend:
    """A parameter's trend across the fleet (see the module docstring for the rule).

    Attributes
    ----------
    parameter, condition : str
    intercept, slope : float
        θ ≈ intercept + slope·c (slope 0 when the trend is a mean).
    scatter : float
        Robust standard deviation of the residuals about the trend.
    residuals : ndarray, shape (n_items,)
        Estimate minus trend (NaN for items without the parameter).
    outliers : ndarray of bool, shape (n_items,)
    """

    parameter: str
    condition: str
    intercept: float
    slope: float
    scatter: float
    residuals: np.ndarray
    outliers: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "residuals", frozen_array(self.residuals))
        flags = np.array(self.outliers, dtype=bool, copy=True)
        flags.flags.writeable = False
        object.__setattr__(self, "outliers", flags)

    def at(self, condition) -> np.ndarray:
        """The trend's value at ``condition``."""
        return self.intercept + self.slope * np.asarray(condition, dtype=float)


def _weighted_line(c, y, w, use_slope: bool) -> tuple[float, float]:
    if not use_slope:
        return float(np.sum(w * y) / np.sum(w)), 0.0
    a = np.column_stack([np.ones_like(c), c]) * np.sqrt(w)[:, None]
    coef = np.linalg.lstsq(a, y * np.sqrt(w), rcond=None)[0]
    return float(coef[0]), float(coef[1])


def fleet_trend(values, std, condition=None, *, parameter: str = "", condition_name: str = "",
                threshold: float = 3.0) -> FleetTrend:
    """Fit a parameter against a flight condition across items and flag outliers.

    Parameters
    ----------
    values, std : array_like, shape (n_items,)
        Estimates and their standard deviations (NaN where an item has none).
    condition : array_like, shape (n_items,), optional
        Flight condition per item (e.g. mean airspeed [m/s]); None or too few
        distinct finite values give a weighted-mean trend.
    threshold : float
        Outlier limit in combined standard deviations (default 3).

    Returns
    -------
    FleetTrend
    """
    y = np.asarray(values, dtype=float)
    s = np.asarray(std, dtype=float)
    c = np.zeros_like(y) if condition is None else np.asarray(condition, dtype=float)
    ok = np.isfinite(y) & np.isfinite(c)
    w = np.where(np.isfinite(s) & (s > 0), 1.0 / np.where(s > 0, s, 1.0) ** 2, 0.0)
    if ok.any() and not (w[ok] > 0).any():
        w = np.where(ok, 1.0, 0.0)           # no usable std: equal weights
    w = np.where(ok, w, 0.0)
    sigma = np.where(np.isfinite(s), s, 0.0)
    keep = ok & (w > 0)
    flagged = np.zeros_like(ok)
    intercept, slope, scatter = math.nan, 0.0, math.nan
    resid = np.full_like(y, math.nan)
    for _ in range(2):
        use = keep & ~flagged
        if use.sum() == 0:
            break
        use_slope = np.unique(c[use]).size >= 3
        intercept, slope = _weighted_line(c[use], y[use], w[use], use_slope)
        resid = np.where(ok, y - (intercept + slope * c), math.nan)
        r = resid[use]
        scatter = float(1.4826 * np.median(np.abs(r - np.median(r)))) if r.size else math.nan
        limit = threshold * np.sqrt(scatter ** 2 + sigma ** 2)
        flagged = ok & (np.abs(np.nan_to_num(resid)) > limit)
    return FleetTrend(parameter, condition_name, intercept, slope, scatter, resid, flagged)


def outlier_table(outcomes: Sequence[ItemOutcome], names: Sequence[str] | None = None,
                  condition: str = "mean_airspeed") -> dict[str, np.ndarray]:
    """Outlier flags per parameter (trend against ``condition``), shape (n_items,) each."""
    names = parameter_names(outcomes) if names is None else names
    cond = np.array([o.conditions.get(condition, math.nan) for o in outcomes], dtype=float)
    if not np.isfinite(cond).any():
        cond = None
    out = {}
    for n in names:
        y = [o.estimates.get(n, math.nan) for o in outcomes]
        s = [o.std.get(n, math.nan) for o in outcomes]
        out[n] = fleet_trend(y, s, cond, parameter=n, condition_name=condition).outliers
    return out
