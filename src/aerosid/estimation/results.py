"""The one result schema shared by the time-domain estimators.

:class:`EstimationResult` is frozen and method-independent: estimates and
Cramér–Rao standard deviations, covariance and correlation (pairs with
|ρ| > 0.9 listed), the residual covariance R, cost and parameter history,
iteration count, a :class:`Status` with its message, the fitted outputs and
residuals per maneuver, and per-output fit metrics (Theil inequality
coefficient and fit %). Method-specific extras (process-noise matrix F, Kalman
gain K, …) live in ``extras``. ``to_dict`` is JSON-ready and ``from_dict``
restores the object losslessly (up to float formatting: JSON keeps 17 digits).
"""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.data import frozen_array
from aerosid.estimation.metrics import fit_percent, theil_inequality
from aerosid.models.parameters import Parameter
from aerosid.units import angle_display

__all__ = ["BIAS_CONVENTION", "EstimationResult", "ManeuverFit", "Status", "jsonable",
           "poor_fit_verdict", "table_notes"]


class Status(enum.Enum):
    """How an estimation ended; ``message`` of the result says more."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "iteration limit reached"
    STALLED = "no cost decrease after step halving"
    DIVERGED = "simulation diverged (non-finite outputs)"
    SINGULAR = "information matrix singular"
    POOR_FIT = "fit worse than a constant model"


def poor_fit_verdict(status: Status, message: str, maneuvers, outputs) -> tuple[Status, str]:
    """``(status, message)``, CONVERGED turned into POOR_FIT when an output fits worse
    than its mean (fit % < 0 over all maneuvers: the model explains less than a constant).
    """
    if status is not Status.CONVERGED:
        return status, message
    ym = np.concatenate([m.measured for m in maneuvers])
    ys = np.concatenate([m.simulated for m in maneuvers])
    with np.errstate(over="ignore", invalid="ignore"):
        fp = fit_percent(ys, ym)
    bad = [f"{o} ({f:.3g} %)" for o, f in zip(outputs, fp, strict=True) if f < 0]
    if not bad:
        return status, message
    return Status.POOR_FIT, (f"{message}, but the fit is worse than a constant model for "
                             f"{', '.join(bad)}: a local minimum or a wrong model")


@dataclass(frozen=True, eq=False)
class ManeuverFit:
    """Measured and model outputs of one maneuver (arrays of shape (N, n_outputs))."""

    time: np.ndarray
    measured: np.ndarray
    simulated: np.ndarray
    inputs: np.ndarray
    source: str = ""

    def __post_init__(self):
        for name in ("time", "measured", "simulated", "inputs"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))

    @property
    def residuals(self) -> np.ndarray:
        """Measured minus model outputs."""
        return self.measured - self.simulated

    def to_dict(self) -> dict:
        return {"time": self.time.tolist(), "measured": self.measured.tolist(),
                "simulated": self.simulated.tolist(), "inputs": self.inputs.tolist(),
                "source": self.source}

    @classmethod
    def from_dict(cls, d: dict) -> ManeuverFit:
        ny = len(d["measured"][0]) if d["measured"] else 0
        nu = len(d["inputs"][0]) if d["inputs"] else 0
        return cls(np.asarray(d["time"]), np.asarray(d["measured"]).reshape(-1, ny),
                   np.asarray(d["simulated"]).reshape(-1, ny),
                   np.asarray(d["inputs"]).reshape(-1, nu), d.get("source", ""))


@dataclass(frozen=True, eq=False)
class EstimationResult:
    """Result of output error, filter error and the other time-domain estimators.

    Attributes
    ----------
    method : str
        ``'output_error'``, ``'filter_error'``, ...
    model : str
        Model name.
    parameters : tuple of Parameter
        Every parameter (free and fixed) at its final value.
    covariance : ndarray, shape (n_free, n_free)
        Cramér–Rao covariance M⁻¹ of the free parameters.
    R : ndarray, shape (n_outputs, n_outputs)
        Measurement-noise (residual/innovation) covariance.
    cost : float
        Final cost (det R for maximum likelihood).
    cost_history : ndarray, shape (iterations + 1,)
    parameter_history : ndarray, shape (iterations + 1, n_free)
    iterations : int
    status : Status
    message : str
    outputs, inputs : tuple of str
    maneuvers : tuple of ManeuverFit
    at_bound : tuple of str
        Free parameters that ended on a bound.
    options : mapping
        Settings used.
    extras : mapping
        Method-specific arrays (e.g. ``F``, ``K``).
    """

    method: str
    model: str
    parameters: tuple[Parameter, ...]
    covariance: np.ndarray
    R: np.ndarray
    cost: float
    cost_history: np.ndarray
    parameter_history: np.ndarray
    iterations: int
    status: Status
    message: str
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    maneuvers: tuple[ManeuverFit, ...]
    at_bound: tuple[str, ...] = ()
    options: Any = field(default_factory=dict)
    extras: Any = field(default_factory=dict)

    def __post_init__(self):
        for name in ("covariance", "R", "cost_history", "parameter_history"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))
        extras = {k: (frozen_array(v) if isinstance(v, np.ndarray) else v)
                  for k, v in self.extras.items()}
        object.__setattr__(self, "extras", MappingProxyType(extras))

    # ------------------------------------------------------------------ derived views
    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters if p.free)

    @property
    def values(self) -> dict[str, float]:
        """All parameter values by name."""
        return {p.name: p.value for p in self.parameters}

    @property
    def std(self) -> dict[str, float]:
        """Cramér–Rao standard deviations of the free parameters, sqrt(diag(M⁻¹))."""
        d = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        return dict(zip(self.free_names, d.tolist(), strict=True))

    @property
    def std_percent(self) -> dict[str, float]:
        """Relative standard deviation 100·σ/|θ| [%] of the free parameters."""
        v = self.values
        return {n: (100.0 * s / abs(v[n]) if v[n] != 0 else math.inf) for n, s in self.std.items()}

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the free parameters."""
        d = np.sqrt(np.clip(np.diag(self.covariance), 1e-300, None))
        return self.covariance / np.outer(d, d)

    def high_correlations(self, threshold: float = 0.9) -> list[tuple[str, str, float]]:
        """Pairs of free parameters with |ρ| above ``threshold``, largest first."""
        c, names = self.correlation, self.free_names
        i, j = np.triu_indices(len(names), 1)
        sel = np.abs(c[i, j]) > threshold
        pairs = [(names[a], names[b], float(c[a, b])) for a, b in zip(i[sel], j[sel], strict=True)]
        return sorted(pairs, key=lambda x: -abs(x[2]))

    @property
    def fit(self) -> dict[str, dict[str, float]]:
        """Per output over all maneuvers: ``{'tic': ..., 'fit_percent': ...}``."""
        ym = np.concatenate([m.measured for m in self.maneuvers])
        ys = np.concatenate([m.simulated for m in self.maneuvers])
        tic, fp = theil_inequality(ys, ym), fit_percent(ys, ym)
        return {o: {"tic": float(tic[i]), "fit_percent": float(fp[i])}
                for i, o in enumerate(self.outputs)}

    # ------------------------------------------------------------------ presentation
    def summary(self, *, angles: str = "rad", system: str = "si", corrected=None) -> str:
        """The familiar parameter table (name, value, std, std %, unit), status, R and fit.

        Parameters
        ----------
        angles : {'rad', 'deg'}
            Display unit of angles in values, std and units (SI radians by default;
            ``'deg'`` shows ``Cm_alpha`` per degree, rates in deg/s, ...).
        system : {'si', 'us'}
            Lengths, masses and forces of the parameter table in SI (default) or US
            customary units (ft, slug, lbf; a SIDPAC ``ax_bias`` in ft/s²).
        corrected : CorrectedBounds, optional
            Coloured-residual bounds (:func:`aerosid.validation.corrected_bounds`):
            adds their std next to the Cramér–Rao std and says when the residuals
            failed the whiteness test.
        """
        std, pct = self.std, self.std_percent
        cstd = (dict(zip(corrected.names, np.asarray(corrected.std_corrected).tolist(),
                         strict=True)) if corrected is not None else {})
        lines = [f"{self.method} — {self.model}: {self.status.value} after {self.iterations} "
                 f"iterations ({self.message})", f"cost = {self.cost:.6e}", ""]
        lines += table_notes(self.parameters, corrected, system=system)
        head = f"{'parameter':<18}{'value':>14}{'std':>12}{'std %':>9}"
        head += f"{'std (coloured)':>16}" if corrected is not None else ""
        lines.append(head + f"  {'unit':<12}note")
        for p in self.parameters:
            scale, shown = angle_display(1.0, p.unit or "", angles, system=system)
            shown = "?" if p.unit is None else (shown or "-")
            if p.free:
                note = "at bound" if p.name in self.at_bound else ""
                row = (f"{p.name:<18}{p.value * scale:>14.6g}{std[p.name] * scale:>12.4g}"
                       f"{pct[p.name]:>9.2f}")
                if corrected is not None:
                    c = cstd.get(p.name)
                    row += f"{'' if c is None else format(c * scale, '.4g'):>16}"
            else:
                note = "fixed"
                row = f"{p.name:<18}{p.value * scale:>14.6g}{'':>12}{'':>9}"
                row += f"{'':>16}" if corrected is not None else ""
            lines.append(f"{row}  {shown:<12}{note}".rstrip())
        diag_R = zip(self.outputs, np.diag(self.R), strict=True)
        lines += ["", "R (diagonal, output units squared): "
                  + "  ".join(f"{o}={r:.4e}" for o, r in diag_R)]
        lines.append("fit: " + "  ".join(f"{o}: TIC {m['tic']:.3f} fit {m['fit_percent']:.1f}%"
                                         for o, m in self.fit.items()))
        hc = self.high_correlations()
        if hc:
            lines.append("|rho| > 0.9: " + ", ".join(f"({a}, {b}) {r:+.3f}" for a, b, r in hc))
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready dictionary (``from_dict`` restores the result)."""
        std = self.std
        return {
            "method": self.method, "model": self.model,
            "converged": self.converged, "status": self.status.name, "message": self.message,
            "iterations": self.iterations, "cost": self.cost,
            "parameters": {p.name: {"value": p.value, "std": std.get(p.name), "free": p.free,
                                    "lower": _num(p.lower), "upper": _num(p.upper),
                                    "role": p.role, "maneuver": p.maneuver,
                                    "unit": p.unit, "at_bound": p.name in self.at_bound}
                           for p in self.parameters},
            "R": self.R.tolist(), "fit": self.fit,
            "covariance": self.covariance.tolist(),
            "cost_history": self.cost_history.tolist(),
            "parameter_history": self.parameter_history.tolist(),
            "outputs": list(self.outputs), "inputs": list(self.inputs),
            "high_correlations": [list(h) for h in self.high_correlations()],
            "maneuvers": [m.to_dict() for m in self.maneuvers],
            "options": jsonable(dict(self.options)),
            "extras": jsonable(dict(self.extras)),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, d: dict) -> EstimationResult:
        params = tuple(
            Parameter(name, v["value"], v["free"], _inf(v["lower"], -1), _inf(v["upper"], 1),
                      v["role"], v["maneuver"], v.get("unit"))
            for name, v in d["parameters"].items())
        n_free = sum(p.free for p in params)
        extras = {k: (np.asarray(v) if isinstance(v, list) else v)
                  for k, v in d.get("extras", {}).items()}
        return cls(
            method=d["method"], model=d["model"], parameters=params,
            covariance=np.asarray(d["covariance"]).reshape(n_free, n_free),
            R=np.asarray(d["R"]), cost=d["cost"], cost_history=np.asarray(d["cost_history"]),
            parameter_history=np.asarray(d["parameter_history"], dtype=np.float64).reshape(
                len(d["parameter_history"]), n_free),  # (iterations + 1, 0) when nothing is free
            iterations=d["iterations"], status=Status[d["status"]], message=d["message"],
            outputs=tuple(d["outputs"]), inputs=tuple(d["inputs"]),
            maneuvers=tuple(ManeuverFit.from_dict(m) for m in d["maneuvers"]),
            at_bound=tuple(n for n, v in d["parameters"].items() if v.get("at_bound")),
            options=d.get("options", {}), extras=extras)

    @classmethod
    def from_json(cls, text: str) -> EstimationResult:
        return cls.from_dict(json.loads(text))


#: sign convention of additive biases, stated where biases appear in a table
BIAS_CONVENTION = ("biases are measurement errors: measured = true + bias "
                   "(SIDPAC's dcmp adds instrument biases with the opposite sign)")


def table_notes(parameters, corrected=None, *, system: str = "si") -> list[str]:
    """Lines above a parameter table: unit convention, bias sign, coloured residuals.

    Shared by :meth:`EstimationResult.summary` and the HTML report; the last line is empty.
    """
    kind = "US customary (ft, slug, lbf)" if system == "us" else "SI"
    notes = [f"units: {kind}, angles as shown ('-': dimensionless, '?': not declared by the "
             "model)"]
    if any(p.role == "output_bias" or p.name.endswith("_bias") for p in parameters):
        notes.append(BIAS_CONVENTION)
    coloured = getattr(corrected, "coloured_outputs", ())
    if coloured:
        ratio = np.asarray(corrected.std_corrected) / np.asarray(corrected.std)
        notes.append(f"residuals are coloured (Ljung–Box rejects whiteness for "
                     f"{', '.join(coloured)}): the Cramér–Rao std is optimistic, the "
                     f"coloured-residual std is {ratio.min():.2g}–{ratio.max():.2g} x larger")
    return [*notes, ""]


def _num(x: float):
    return x if math.isfinite(x) else None


def _inf(x, sign: int) -> float:
    return sign * math.inf if x is None else float(x)


#: the element types a list may hold to be taken by :func:`jsonable` as it is (when finite)
_PLAIN = frozenset({float, int, bool})


def _plain_finite(items) -> bool:
    """True when ``items`` holds finite Python floats, ints and bools only (nothing to convert:
    a series as ``tolist`` gives it), checked without a Python call per element."""
    if not set(map(type, items)) <= _PLAIN:
        return False
    try:
        return all(map(math.isfinite, items))
    except OverflowError:  # an int beyond a float's range: the element walk takes it as it is
        return False


def jsonable(obj):
    """``obj`` with numpy arrays/scalars as lists/floats and non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return list(obj) if _plain_finite(obj) else [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray | np.generic):
        if obj.dtype.kind in "biu" or (obj.dtype.kind == "f" and np.isfinite(obj).all()):
            return obj.tolist()  # numbers, every one finite: nothing to replace
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
