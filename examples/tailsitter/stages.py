"""The 7-stage sequential output error of the UAV study (Table 3), each stage as data.

A :class:`Stage` is the study's row of Table 3: the coefficient subset it
estimates, the sub-model (the variables integrated by eqs. 6–9; every other one
of V, α, β, p, q, r, φ, θ is the measured signal substituted as an input) and
the weight vector w_k over the errors of (p, q, r, a_x, a_y, a_z) (eq. 23). The
outputs of a stage's model are the channels with a non-zero weight.

:func:`run_stages` runs the stages in order with :func:`aerosid.output_error`,
every stage starting from the values the previous ones left: Gauss–Newton
(maximum likelihood, with Cramér–Rao bounds) by default, or Nelder–Mead on the
weighted squared errors as in the study (``optimizer='nelder-mead'``). The
δr coefficients are held at zero (no rudder excitation, as in the study), and so
are the coefficients the study fixes (``FIXED_ZERO``).

Data preparation (:func:`prepare`): the logged commands are delayed by the
servo delay τ_a (Table 2) into the model inputs ``da_cmd, de_cmd, dr_cmd``;
initial states are the means of the first ``n_x0`` samples (level flight before
the excitation), the servo states the first delayed commands and the motor
speed its steady state for the first throttle and battery voltage.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

import aerosid
from aerosid import FlightData, simulate
from aerosid.models.tailsitter import (
    CFD,
    COEFFICIENTS,
    FIXED_ZERO,
    TABLE2,
    VARIABLES,
    tailsitter,
)
from aerosid.validation.bounds import corrected_bounds
from aerosid.validation.staged import StagedCovariance, held_sensitivity

#: the error channels of eq. 23, in the order of the weight vectors w_k
CHANNELS = ("p", "q", "r", "ax_i", "ay_i", "az_i")


@dataclass(frozen=True)
class Stage:
    """One row of Table 3."""

    number: int
    free: tuple[str, ...]
    dynamic: tuple[str, ...]
    weights: tuple[float, ...]
    note: str = ""

    @property
    def outputs(self) -> tuple[str, ...]:
        return tuple(c for c, w in zip(CHANNELS, self.weights, strict=True) if w)

    @property
    def measured(self) -> tuple[str, ...]:
        """Variables substituted by their measurement (model inputs)."""
        return tuple(v for v in VARIABLES if v not in self.dynamic)


#: Table 3 (δr coefficients dropped: no yaw input, Table 4 sets them to zero)
STAGES = (
    Stage(1, ("CL0", "CL_alpha", "CL_de"), ("alpha",), (0, 0, 0, 0, 0, 1),
          "α from (8), V from (2)"),
    Stage(2, ("CD0",), ("alpha",), (0, 0, 0, 1, 0, 0), "α from (8), V from (2)"),
    Stage(3, ("CY_beta", "CY_da"), ("alpha", "beta"), (0, 0, 0, 0, 1, 0), "α, β from (8)-(9)"),
    Stage(4, ("Cm0", "Cm_alpha", "Cm_de", "Cm_q"), ("V", "alpha", "q"), (0, 1, 0, 0, 0, 0),
          "q from (6), V, α from (7)-(8)"),
    Stage(5, ("Cl0", "Cl_beta", "Cl_p", "Cl_da"), ("V", "alpha", "beta", "p"),
          (1, 0, 0, 0, 0, 0), "p from (6), V, α, β from (7)-(9)"),
    Stage(6, ("CD0", "CD_q", "CD_de"), ("V", "alpha"), (0, 0, 0, 1, 0, 0), "V, α from (7)-(8)"),
    Stage(7, ("Cn_beta", "Cn_r", "Cn_da"), ("V", "alpha", "beta", "r"), (0, 0, 1, 0, 0, 0),
          "r from (6), V, α, β from (7)-(9)"),
)


def prepare(data: FlightData, *, tau_a: float = TABLE2["tau_a"]) -> FlightData:
    """Add the servo inputs ``da_cmd, de_cmd, dr_cmd``: the commands delayed by ``tau_a``."""
    t = data.time
    return data.with_channels({f"{c}_cmd": np.interp(t - tau_a, t, data[c])
                               for c in ("da", "de", "dr")})


def _motor_speed(dt: float, V_bat: float) -> float:
    u_m = V_bat * dt
    return TABLE2["a_esc"] * u_m**2 + TABLE2["b_esc"] * u_m


def initial_state(model, data: FlightData, n_x0: int = 10) -> dict:
    """x0 of a stage model (see the module docstring)."""
    first = {n: float(np.mean(data[n][:n_x0])) for n in data.names}
    x0 = {}
    for s in model.states:
        if s in ("da", "de", "dr"):
            x0[s] = float(data[f"{s}_cmd"][0])
        elif s == "Omega":
            x0[s] = _motor_speed(first["dt"], first["V_bat"])
        elif s == "Omega_dot":
            x0[s] = 0.0
        else:
            x0[s] = first[s]
    return x0


@dataclass(frozen=True)
class StagedResult:
    """Values after every stage, each stage's EstimationResult and the joint covariance.

    ``covariance`` propagates the uncertainty of the values each stage held
    (:class:`aerosid.validation.staged.StagedCovariance`) from each stage's
    coloured-residual bounds; :meth:`std` gives its bounds, :meth:`stage_std` the
    conditional Cramér–Rao ones of the stages themselves.
    """

    values: Mapping[str, float]
    results: tuple = field(default_factory=tuple)
    stages: tuple = STAGES
    covariance: StagedCovariance = field(default_factory=StagedCovariance)

    def summary(self) -> str:
        lines = []
        for st, r in zip(self.stages * (len(self.results) // len(self.stages)), self.results,
                         strict=True):
            lines.append(f"stage {st.number} ({', '.join(st.outputs)}; {st.note}): "
                         f"{r.iterations} iterations, {r.status.name.lower()}")
            for n in st.free:
                lines.append(f"  {n:10s} {r.values[n]: .5f} ± {r.std[n]:.2e}")
        return "\n".join(lines)

    def std(self) -> dict:
        """Std of each coefficient with the uncertainty of the held values propagated."""
        return self.covariance.std()

    def stage_std(self) -> dict:
        """Conditional Cramér–Rao std from the last stage that estimated each coefficient."""
        out = {}
        for st, r in zip(self.stages * (len(self.results) // len(self.stages)), self.results,
                         strict=True):
            out.update({n: float(r.std[n]) for n in st.free})
        return out

    def to_dict(self) -> dict:
        return {"values": dict(self.values), "std": self.std(), "stage_std": self.stage_std()}


def stage_model(stage: Stage):
    return tailsitter(dynamic=stage.dynamic, outputs=stage.outputs)


def _settings(stage: Stage, model, data: FlightData) -> dict:
    """The problem settings of a stage: its subset free, x0 from the data."""
    return {"fixed": [n for n in model.parameter_names if n not in stage.free],
            "x0": initial_state(model, data)}


def run_stage(stage: Stage, data: FlightData, values: Mapping[str, float], *,
              optimizer: str = "gauss-newton", model=None, max_iter: int = 30):
    """One stage: its coefficient subset free, everything else held at ``values``."""
    model = stage_model(stage) if model is None else model
    start = {n: v for n, v in values.items() if n in model.parameters}
    options = {"weights": [w for w in stage.weights if w]} if optimizer == "nelder-mead" else {}
    return aerosid.output_error(model, data, parameters=start, optimizer=optimizer,
                                max_iter=max_iter, progress=False,
                                **_settings(stage, model, data), **options)


def stage_covariance(stage: Stage, result, model, data: FlightData, values, covariance, *,
                     colored: bool = True) -> StagedCovariance:
    """``covariance`` after ``stage``: its bounds (coloured-residual corrected, Morelli–Klein:
    the noise of the substituted measurements colours the residuals) with the uncertainty
    of the estimates it held propagated."""
    settings = _settings(stage, model, data)
    held = [n for n in covariance.names if n not in stage.free]
    S = held_sensitivity(result, model, data, held, values=values, **settings)
    C = corrected_bounds(result, model, data, **settings).covariance if colored \
        else result.covariance
    return covariance.update(result.free_names, C, held, S)


def run_stages(data: FlightData, *, start: Mapping[str, float] | None = None,
               stages: Sequence[Stage] = STAGES, passes: int = 1,
               optimizer: str = "gauss-newton", models=None,
               colored: bool = True) -> StagedResult:
    """Run ``stages`` in order (``passes`` times); returns the final values and the results.

    ``start`` overrides the coefficients' start values (default: Table 4);
    ``models`` (stage number -> model) reuses compiled stage models; ``colored``:
    propagate the coloured-residual bounds of each stage (else its Cramér–Rao ones).
    """
    values = dict(COEFFICIENTS)
    values.update(start or {})
    values.update({n: 0.0 for n in FIXED_ZERO})
    data = prepare(data) if "de_cmd" not in data else data
    results, cov = [], StagedCovariance()
    for _ in range(passes):
        for st in stages:
            model = (models or {}).get(st.number) or stage_model(st)
            r = run_stage(st, data, values, optimizer=optimizer, model=model)
            cov = stage_covariance(st, r, model, data, values, cov, colored=colored)
            values.update({n: float(r.values[n]) for n in st.free})
            results.append(r)
    return StagedResult(values, tuple(results), tuple(stages), cov)


def fit_percent(measured: np.ndarray, simulated: np.ndarray) -> float:
    """Eq. 24: 100 (1 − ‖y_s − y_m‖ / ‖y_m − mean(y_m)‖)."""
    return float(100 * (1 - np.linalg.norm(simulated - measured)
                        / np.linalg.norm(measured - np.mean(measured))))


def stage_fits(staged: StagedResult, data: FlightData, *, models=None) -> dict:
    """Fit % of each stage's output(s), simulated by its sub-model with the final values."""
    data = prepare(data) if "de_cmd" not in data else data
    out = {}
    for st in staged.stages:
        model = (models or {}).get(st.number) or stage_model(st)
        params = {n: v for n, v in staged.values.items() if n in model.parameters}
        x0 = initial_state(model, data)
        u = data.matrix(model.inputs)
        _, y = simulate(model, data.time, u, parameters=params,
                        x0=[x0[s] for s in model.states])
        for i, o in enumerate(model.outputs):
            out[o] = fit_percent(data[o], y[:, i])
    return out


def against_cfd(values: Mapping[str, float]) -> list[tuple]:
    """Table 4's comparison: (name, estimate, CFD, abs. error, rel. error %) where CFD exists."""
    rows = []
    for n, ref in CFD.items():
        est = values[n]
        rel = abs(est - ref) / abs(ref) * 100 if ref else float("nan")
        rows.append((n, est, ref, abs(est - ref), rel))
    return rows
