r"""Equation-error start-up values for linear state-space models.

Gauss–Newton output error and filter error converge fast only from a good start.
With every state measured, the state equations of a :class:`~aerosid.models.LinearModel`

.. math::  \dot x = A(\theta)\,x + B(\theta)\,u + b_x(\theta)

are linear regressions, one per state: row ``i`` reads
:math:`\dot x_i = \sum_j A_{ij} x_j + \sum_k B_{ik} u_k + b_{x,i}` with the measured
(or smoothed-differentiated) derivative as the dependent variable and the measured
states, inputs and a constant as regressors. Each row is solved by
:func:`~aerosid.estimation.regression.least_squares` in one pass, with no a-priori
values (Jategaonkar 2015, §6.2; the airship study, section 4.5.5, eq. 4.34, where
the known coefficients are moved to the left-hand side).

**Entries that are expressions.** An entry that is a number, or an expression of
fixed parameters only, is *known*: its contribution :math:`a\,x_j` is subtracted
from the dependent variable. An entry *affine in one free parameter*,
:math:`a + b\,\theta` (``"1 + Z_q"``, ``"Y_r - 1"``, ``"-2*L_p"``), contributes
:math:`a\,x_j` to the known part and the scaled regressor :math:`b\,x_j` to the
column of θ (columns of entries sharing θ in one row add up). Affinity is checked
numerically at five parameter values — never by evaluating text. Entries using
two free parameters or a non-affine function of one (``"Z_q**2"``,
``"exp(M_q)"``) cannot be regressed and raise :class:`~aerosid.errors.ModelError`
naming the entry.

A parameter that appears in several rows is estimated in the first row that holds
it (state rows in order, then output rows) and is known in the later ones. With
``output_rows=True`` the output equations :math:`y = Cx + Du + b_y` are regressed
too, against the measured outputs, for parameters not already estimated.

Equation error is biased when the regressors (the measured states) are noisy;
these values are meant as *start* values, not as final estimates.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015, ch. 6.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006, ch. 5.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.errors import EstimationError, ModelError, OptionError
from aerosid.estimation.regression import RegressionResult, least_squares

__all__ = ["StartupResult", "affine_coefficients", "startup_values"]

_PROBES = (0.0, 1.0, -2.5, 0.7, 3.1)


# ---------------------------------------------------------------------------- entries
def affine_coefficients(expression, parameter: str, values: Mapping[str, float],
                        label: str) -> tuple[float, float]:
    """Coefficients ``(a, b)`` of an entry affine in one parameter, ``a + b*theta``.

    Parameters
    ----------
    expression : Expression
        Parsed matrix entry (:func:`aerosid.expressions.parse_expression`).
    parameter : str
        The free parameter θ the entry depends on.
    values : mapping
        Values of every other parameter the entry may use (held fixed).
    label : str
        Entry name for messages (``"A[alpha, q]"``).

    Raises
    ------
    ModelError
        The entry is not affine in ``parameter`` (checked at five values of θ).
    """
    def at(theta: float) -> float:
        p = dict(values)
        p[parameter] = theta
        with np.errstate(all="ignore"):
            try:
                return float(expression.evaluate(p))
            except (ArithmeticError, ValueError, TypeError):
                return np.nan

    v = np.array([at(t) for t in _PROBES])
    a, b = v[0], v[1] - v[0]
    pred = a + b * np.asarray(_PROBES)
    scale = max(1.0, float(np.max(np.abs(v))) if np.all(np.isfinite(v)) else 1.0)
    if not (np.all(np.isfinite(v)) and np.allclose(v, pred, rtol=0.0, atol=1e-9 * scale)):
        raise ModelError(
            f"startup_values: entry {label} = {expression.text!r} is not affine in "
            f"{parameter!r} (a + b*{parameter}); equation-error start values need entries "
            "that are numbers or affine in one free parameter; fix the parameters it uses "
            "(fixed=[...]) or give start values by hand")
    return float(a), float(b)


def _entries(model, kind: str):
    """``(row, entry label, expression, regressor key)`` of the state or output equations."""
    grids = model.spec["grids"]
    rows = model.states if kind == "state" else model.outputs
    first, second, bias = ("A", "B", "state_bias") if kind == "state" else ("C", "D",
                                                                            "output_bias")
    out = []
    for i, row in enumerate(rows):
        items = [(f"{first}[{row}, {s}]", grids[first][i][j], ("x", j))
                 for j, s in enumerate(model.states)]
        items += [(f"{second}[{row}, {u}]", grids[second][i][k], ("u", k))
                  for k, u in enumerate(model.inputs)]
        if model.spec[bias] is not None:
            items.append((f"{bias}[{row}]", model.spec[bias][i], ("1", 0)))
        out.append((row, items))
    return out


def _constant_value(expression, values: Mapping[str, float], label: str) -> float:
    """Value of an entry without free parameters; a callable entry must not depend on p."""
    base = float(expression.evaluate(dict(values)))
    if not expression.names:
        moved = {k: 1.37 * v + 0.29 for k, v in values.items()}
        try:
            other = float(expression.evaluate(moved))
        except (ArithmeticError, ValueError, TypeError, KeyError):
            other = np.nan
        if not np.isclose(other, base, rtol=1e-12, atol=1e-300):
            raise ModelError(
                f"startup_values: entry {label} is a callable whose parameter dependence is "
                "unknown; write it as a name or an expression of parameters")
    return base


@dataclass(frozen=True)
class _Row:
    known: list            # [(coefficient a, regressor key)]
    columns: dict          # parameter -> [(coefficient b, regressor key)]


def _plan_row(row_items, free: set, values: Mapping[str, float]) -> _Row:
    known, columns = [], {}
    for label, expr, key in row_items:
        names = expr.names & free
        if not names:
            a = _constant_value(expr, values, label)
            if a != 0.0:
                known.append((a, key))
            continue
        if len(names) > 1:
            raise ModelError(
                f"startup_values: entry {label} = {expr.text!r} uses several free parameters "
                f"{sorted(names)}; equation-error start values need one free parameter per "
                "entry (fix the others with fixed=[...])")
        (name,) = names
        a, b = affine_coefficients(expr, name, values, label)
        if a != 0.0:
            known.append((a, key))
        columns.setdefault(name, []).append((b, key))
    return _Row(known, columns)


# ---------------------------------------------------------------------------- signals
def _channel(d, name: str, what: str, k: int):
    if name not in d:
        raise EstimationError(
            f"startup_values: maneuver {k + 1} has no channel {name!r} for {what}; "
            f"channels: {', '.join(d.names)}")
    return np.asarray(d[name], dtype=np.float64)


def _savgol_smoother(options: Mapping[str, Any]):
    """The smoothing twin of the Savitzky–Golay differentiator (same window and degree)."""
    from scipy import signal

    from aerosid.preprocess.differentiation import SavitzkyGolay

    try:
        strategy = SavitzkyGolay(**options)
    except TypeError:
        raise OptionError(f"startup_values: derivative_options {sorted(options)} are not "
                          "options of method 'savgol' (window, window_s, polyorder)") from None

    def smooth(values: np.ndarray, dt: float) -> np.ndarray:
        w = strategy._window(dt, values.shape[0])
        return signal.savgol_filter(values, w, strategy.polyorder, deriv=0, axis=0,
                                    mode="interp")

    return smooth


def _signals(model, d, k, *, states, inputs, outputs, derivatives, derivative_channels,
             derivative_options, need_outputs, smoother):
    from aerosid.preprocess import differentiate

    x = np.column_stack([_channel(d, states[s], f"state {s!r}", k) for s in model.states])
    u = (np.column_stack([_channel(d, inputs[i], f"input {i!r}", k) for i in model.inputs])
         if model.inputs else np.empty((d.n_samples, 0)))
    xdot = np.empty_like(x)
    dt = (d.time[-1] - d.time[0]) / (d.n_samples - 1)
    for j, s in enumerate(model.states):
        if s in derivative_channels:
            c = derivative_channels[s]
            v = _channel(d, c, f"the derivative of state {s!r}", k)
            if np.ptp(v) == 0.0:
                raise EstimationError(
                    f"startup_values: derivative channel {c!r} of state {s!r} is constant in "
                    f"maneuver {k + 1} (unusable); differentiate {s!r} instead")
            xdot[:, j] = v if smoother is None else smoother(v, dt)
        else:
            xdot[:, j] = differentiate(d.time, x[:, j], method=derivatives, **derivative_options)
    y = (np.column_stack([_channel(d, outputs[o], f"output {o!r}", k) for o in model.outputs])
         if need_outputs else None)
    if smoother is not None:
        x = smoother(x, dt)
        u = smoother(u, dt) if u.shape[1] else u
        y = smoother(y, dt) if y is not None else None
    return x, u, xdot, y


def _regressor(key, x, u):
    kind, j = key
    if kind == "x":
        return x[:, j]
    if kind == "u":
        return u[:, j]
    return np.ones(x.shape[0])


# ---------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class StartupResult:
    """Equation-error start values of a linear model (immutable).

    Attributes
    ----------
    values : mapping str -> float
        Estimated parameters.
    parameters : mapping str -> float
        Every model parameter: the model's (or given) start values updated with
        ``values``; pass it as ``output_error(..., parameters=result.parameters)``.
    rows : mapping str -> RegressionResult
        The regression of each row (``'d(alpha)/dt'``, ``'y(az)'``) that held a free
        parameter; its ``names`` are parameter names.
    derivatives : mapping str -> str
        Source of each state derivative: ``'channel qdot'`` or ``'savgol'`` etc.
    not_estimated : tuple of str
        Free parameters that no regressed row holds (they keep their start value).
    """

    values: Mapping[str, float]
    parameters: Mapping[str, float]
    rows: Mapping[str, RegressionResult]
    derivatives: Mapping[str, str]
    not_estimated: tuple[str, ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        for name in ("values", "parameters", "rows", "derivatives", "options"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @property
    def std(self) -> dict[str, float]:
        """Conventional regression standard error of every estimated parameter."""
        return {n: float(r.std[r.names.index(n)]) for r in self.rows.values() for n in r.names}

    def summary(self) -> str:
        """One table per row: name, start value, std, then R² of the row."""
        lines = ["equation-error start values"]
        for row, r in self.rows.items():
            lines.append(f"{row}: R^2 = {100 * r.r2:.3f} %, s = {r.fit_error:.4g} "
                         f"(N = {r.n_samples})")
            for k, n in enumerate(r.names):
                lines.append(f"  {n:<16}{r.estimates[k]:>14.6g}{r.std[k]:>12.4g}")
        lines.append("derivatives: " + ", ".join(f"{s}: {v}" for s, v in self.derivatives.items()))
        if self.not_estimated:
            lines.append(f"not estimated (kept at start value): {list(self.not_estimated)}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (row regressions without their time histories)."""
        return {"kind": "StartupResult", "values": dict(self.values),
                "parameters": dict(self.parameters), "std": self.std,
                "rows": {k: r.to_dict(include_series=False) for k, r in self.rows.items()},
                "derivatives": dict(self.derivatives), "not_estimated": list(self.not_estimated),
                "options": dict(self.options)}


# ---------------------------------------------------------------------------- front door
def _mapping(value, names, label):
    out = {n: n for n in names}
    if value is None:
        return out
    if not isinstance(value, Mapping):
        raise OptionError(f"startup_values: {label} must be a mapping name -> channel")
    unknown = sorted(set(value) - set(names))
    if unknown:
        raise OptionError(f"startup_values: {label} names unknown {unknown}; known: {list(names)}")
    out.update({k: str(v) for k, v in value.items()})
    return out


def startup_values(
    model,
    data,
    *,
    derivatives: str | None = "savgol",
    derivative_channels: Mapping[str, str] | None = None,
    derivative_options: Mapping[str, Any] | None = None,
    states: Mapping[str, str] | None = None,
    inputs: Mapping[str, str] | None = None,
    outputs: Mapping[str, str] | None = None,
    parameters: Mapping[str, float] | None = None,
    fixed: Sequence[str] = (),
    smooth_regressors: bool | None = None,
    output_rows: bool = False,
    colored: bool = False,
) -> StartupResult:
    r"""Start values of a linear model's free parameters by equation-error regression.

    Parameters
    ----------
    model : LinearModel
        Entries of A, B, ``state_bias`` (and C, D, ``output_bias`` with
        ``output_rows``) must be numbers, or expressions affine in one free parameter.
    data : FlightData or sequence of FlightData
        Maneuvers with every state measured; they are concatenated (data
        partitioning); derivatives are computed per maneuver.
    derivatives : {'savgol', 'fourier', 'central'} or None, default 'savgol'
        Smoothed numerical differentiation
        (:func:`aerosid.preprocess.differentiate`) of the states that have no
        entry in ``derivative_channels``; None requires every derivative measured.
    derivative_channels : mapping state -> channel, optional
        Measured state derivatives, e.g. ``{'q': 'qdot'}`` [unit of the state / s].
    derivative_options : mapping, optional
        Options of the differentiation method (``window``, ``polyorder``, ...).
    states, inputs, outputs : mapping name -> channel, optional
        Data channels of the measured states, the inputs and (with ``output_rows``)
        the outputs; default: channels named like them.
    parameters : mapping, optional
        Values overriding the model's start values (used for fixed parameters).
    fixed : sequence of str
        Parameters held at their value (their entries count as known).
    smooth_regressors : bool, optional
        Pass the states, inputs, measured derivatives (and outputs) through the
        smoothing twin of the Savitzky–Golay differentiator (same window and
        degree), so that both sides of :math:`\dot x = Ax + Bu + b_x` see the same
        linear filter and the equation still holds for the filtered signals. This
        removes most of the bias that smoothing the derivative alone causes where
        the derivative jumps (step inputs). Default: True with
        ``derivatives='savgol'``; only that method has a matching linear smoother.
    output_rows : bool, default False
        Also regress the output equations on the measured outputs.
    colored : bool, default False
        Coloured-residual standard errors in the row regressions.

    Returns
    -------
    StartupResult

    Raises
    ------
    ModelError
        An entry is not affine in a single free parameter (the message names it).
    EstimationError
        Missing channels, a constant derivative channel, or a row whose
        regressors are linearly dependent.
    OptionError
        Unknown names in the mappings or options.

    Examples
    --------
    >>> from aerosid.testing import short_period_problem
    >>> prob = short_period_problem(seed=1, noise_std=(1e-4, 1e-4))
    >>> res = startup_values(prob.model, prob.data)
    >>> round(res.values["M_alpha"], 1), prob.truth["M_alpha"]
    (-6.0, -6.0)
    """
    from aerosid.data import FlightData
    from aerosid.models.linear import LinearModel

    if not isinstance(model, LinearModel):
        raise EstimationError(
            f"startup_values: needs a LinearModel (A, B entries), got {type(model).__name__}")
    items = [data] if isinstance(data, FlightData) else list(data)
    if not items or not all(isinstance(d, FlightData) for d in items):
        raise EstimationError("startup_values: data must be a FlightData or a list of them")
    names = set(model.parameter_names)
    values = dict(model.parameters)
    for label, group in (("parameters", parameters or {}), ("fixed", fixed)):
        unknown = sorted(set(group) - names)
        if unknown:
            raise OptionError(f"startup_values: {label} names unknown parameter(s) {unknown}; "
                              f"the model has {sorted(names)}")
    values.update({k: float(v) for k, v in (parameters or {}).items()})
    if smooth_regressors is None:
        smooth_regressors = derivatives == "savgol"
    if smooth_regressors and derivatives != "savgol":
        raise OptionError(f"startup_values: smooth_regressors=True needs derivatives='savgol' "
                          f"(its smoothing twin), got derivatives={derivatives!r}")
    smoother = _savgol_smoother(dict(derivative_options or {})) if smooth_regressors else None
    dchan = {k: v for k, v in _mapping(derivative_channels, model.states,
                                        "derivative_channels").items()
             if k in (derivative_channels or {})}
    if derivatives is None:
        missing = [s for s in model.states if s not in dchan]
        if missing:
            raise OptionError(f"startup_values: derivatives=None but no derivative_channels for "
                              f"state(s) {missing}; give them or a method such as 'savgol'")
    sig = [_signals(model, d, k, states=_mapping(states, model.states, "states"),
                    inputs=_mapping(inputs, model.inputs, "inputs"),
                    outputs=_mapping(outputs, model.outputs, "outputs"),
                    derivatives=derivatives, derivative_channels=dchan,
                    derivative_options=dict(derivative_options or {}),
                    need_outputs=output_rows, smoother=smoother)
           for k, d in enumerate(items)]
    x = np.concatenate([s[0] for s in sig])
    u = np.concatenate([s[1] for s in sig])
    xdot = np.concatenate([s[2] for s in sig])
    y = np.concatenate([s[3] for s in sig]) if output_rows else None
    segments = [s[0].shape[0] for s in sig]

    free = names - set(fixed)
    rows: dict[str, RegressionResult] = {}
    estimated: dict[str, float] = {}
    plans = [("state", f"d({r})/dt", xdot[:, i], it)
             for i, (r, it) in enumerate(_entries(model, "state"))]
    if output_rows:
        plans += [("output", f"y({r})", y[:, i], it)
                  for i, (r, it) in enumerate(_entries(model, "output"))]
    for _, label, dependent, row_items in plans:
        todo = free - set(estimated)
        plan = _plan_row(row_items, todo, {**values, **estimated})
        if not plan.columns:
            continue
        z = dependent - sum((a * _regressor(key, x, u) for a, key in plan.known),
                            np.zeros_like(dependent))
        pnames = list(plan.columns)
        X = np.column_stack([sum(b * _regressor(key, x, u) for b, key in plan.columns[p])
                             for p in pnames])
        try:
            fit = least_squares(X, z, pnames, segments=segments, colored=colored, output=label)
        except EstimationError as exc:
            raise EstimationError(f"startup_values: row {label}: {exc}") from None
        rows[label] = fit
        estimated.update({p: float(v) for p, v in zip(pnames, fit.estimates, strict=True)})
    source = {s: (f"channel {dchan[s]}" if s in dchan else str(derivatives))
              for s in model.states}
    return StartupResult(
        values=estimated, parameters={**values, **estimated}, rows=rows, derivatives=source,
        not_estimated=tuple(sorted(free - set(estimated))),
        options={"derivatives": derivatives, "derivative_options": dict(derivative_options or {}),
                 "smooth_regressors": bool(smooth_regressors), "output_rows": output_rows,
                 "colored": colored, "fixed": list(fixed)})
