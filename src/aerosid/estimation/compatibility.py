"""Data compatibility check: flight-path reconstruction by output error.

The kinematic model :func:`~aerosid.models.kinematics.flight_path_reconstruction`
is driven by the measured specific forces and angular rates; its reconstructed
air data and attitude are fitted to their measurements by maximum-likelihood
output error (:func:`~aerosid.estimation.output_error.output_error`), estimating
the selected instrument errors (accelerometer and gyro biases, air-data and
attitude scale factors and biases, constant wind, time delays) and, by
default, the initial states. The fit is the *plausibility criterion*: a
maneuver whose reconstruction does not match its measurements (R² of an output
below ``min_r_squared``) is not kinematically consistent (wind, turbulence,
cross-coupling, bad sensors) and should not be used for estimation (airship
study, appendix C.2.3; Jategaonkar 2015, ch. 10; Klein & Morelli 2006, ch. 10).

:func:`compatibility_check` is the front door and :func:`corrected_data` returns the
cleaned data set (instrument errors removed, optionally moved to the CG); case files
with ``[method] name = "compatibility"`` run through :mod:`aerosid.cases.methods.compatibility`.

Integrators
-----------
``integrator='rk4'`` (default) is aerosid's RK4 on the sample grid.
``integrator='ab3'`` reproduces SIDPAC's ``adamb3``: two second-order
Runge–Kutta (midpoint) steps, then third-order Adams–Bashforth with the inputs
at the sample times, :math:`x_{k+1} = x_k + \\tfrac{\\Delta t}{12}(23 f_k - 16
f_{k-1} + 5 f_{k-2})`. The two differ by a fraction of a Cramér–Rao bound
except for the extremely well determined gyro bias (about one bound on the
F-18 HARV record); use ``'ab3'`` to compare with SIDPAC's ``dcmp``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import ChannelError, EstimationError
from aerosid.estimation.output_error import output_error
from aerosid.estimation.results import EstimationResult
from aerosid.models.kinematics import (
    OUTPUT_ERRORS,
    airdata_at,
    flight_path_reconstruction,
    sensor_acceleration,
    sensor_velocity,
)

__all__ = [
    "DEFAULT_ESTIMATES",
    "CompatibilityResult",
    "compatibility_check",
    "corrected_data",
    "initial_kinematic_state",
]

#: instrument errors estimated by default per model variant (SIDPAC ``dcmp_psel`` for the
#: longitudinal case); True/False: longitudinal/full, as the ``longitudinal`` flag
DEFAULT_ESTIMATES = {
    True: ("ax_bias", "az_bias", "q_bias", "alpha_scale", "theta_scale"),
    False: ("ax_bias", "ay_bias", "az_bias", "p_bias", "q_bias", "r_bias",
            "alpha_scale", "beta_scale"),
    "lateral": ("ay_bias", "p_bias", "q_bias", "r_bias", "beta_scale"),
}

#: standard names the check looks up in the data (through ``channels``)
SIGNALS = ("ax", "ay", "az", "p", "q", "r", "pdot", "qdot", "rdot",
           "V", "alpha", "beta", "phi", "theta", "psi", "h", "v")


@functools.lru_cache(maxsize=32)
def _model(longitudinal, lateral, lateral_inputs, altitude, wind, positions, g):
    """One model object per structure, so its compiled simulation is reused across checks."""
    return flight_path_reconstruction(
        longitudinal=longitudinal, lateral=lateral, lateral_inputs=lateral_inputs,
        altitude=altitude, wind=wind, positions=dict(positions), g=g)


# ----------------------------------------------------------------------------- data
def _resolve(data: FlightData, channels: Mapping[str, str], name: str) -> str | None:
    chan = channels.get(name, name)
    return chan if chan in data else None


def _body_velocity(V, alpha, beta):
    """(u, v, w) [m/s] from airspeed and flow angles (no wind)."""
    return (V * np.cos(alpha) * np.cos(beta), V * np.sin(beta),
            V * np.sin(alpha) * np.cos(beta))


def _require(data, channels, name, why, k) -> np.ndarray:
    chan = _resolve(data, channels, name)
    if chan is None:
        src = data.metadata.get("source", f"maneuver {k + 1}")
        raise ChannelError(
            f"{src}: the compatibility check needs the {why} channel {channels.get(name, name)!r} "
            f"(standard name {name!r}), not in the data; map it with channels={{{name!r}: ...}}")
    return np.asarray(data[chan], dtype=float)


def _prepare(data: FlightData, model, channels, derivative_method, k) -> FlightData:
    """FlightData with the model's inputs and outputs under their standard names (SI)."""
    cols = {}
    for name in (*model.inputs, *model.outputs):
        if name in cols:
            continue
        chan = _resolve(data, channels, name)
        if chan is not None:
            cols[name] = np.asarray(data[chan], dtype=float)
        elif name == "v":
            V = _require(data, channels, "V", "airspeed (for v = V sin beta)", k)
            beta = _require(data, channels, "beta", "sideslip (or v)", k)
            cols["v"] = V * np.sin(beta)
        elif name in ("u", "w"):  # measured pseudo-inputs of the lateral variant
            V = _require(data, channels, "V", f"airspeed (for {name} from V, alpha)", k)
            alpha = _require(data, channels, "alpha", f"angle of attack (or {name})", k)
            beta_ch = _resolve(data, channels, "beta")
            beta = np.asarray(data[beta_ch], dtype=float) if beta_ch else np.zeros_like(V)
            u, _, w = _body_velocity(V, alpha, beta)
            cols[name] = u if name == "u" else w
        elif name in ("pdot", "qdot", "rdot"):
            from aerosid.preprocess import differentiate

            rate = _require(data, channels, name[0], "angular rate", k)
            cols[name] = differentiate(data.time, rate, method=derivative_method)
        else:
            _require(data, channels, name, "model input/output", k)
    md = {"source": data.metadata.get("source", f"maneuver {k + 1}")}
    return FlightData.from_arrays(data.time, cols, metadata=md)


def initial_kinematic_state(data: FlightData, model, *, channels=None, mode: str = "smoothed",
                            cutoff_hz: float = 2.0) -> dict[str, float]:
    """Initial states of the reconstruction model from the measurements.

    u, v, w = V (cos α cos β, sin β, sin α cos β) (β = 0 when not measured),
    φ, θ, ψ, h as measured.

    Parameters
    ----------
    data : FlightData
    model : Model
        A :func:`~aerosid.models.kinematics.flight_path_reconstruction` model.
    channels : mapping, optional
        Standard name -> data channel.
    mode : {'smoothed', 'measured'}
        ``'smoothed'``: SIDPAC's ``xsmep`` end-point estimate (low-pass the three
        samples after the first at ``cutoff_hz`` and extrapolate a line back,
        :func:`aerosid.preprocess.smoothing.smooth_endpoints`); ``'measured'``:
        the first sample.
    cutoff_hz : float
        Cut-off of the end-point smoother [Hz] (SIDPAC: 2 Hz).

    Returns
    -------
    dict
        State name -> value [m/s, rad, m].
    """
    channels = dict(channels or {})
    V = _require(data, channels, "V", "airspeed", 0)
    alpha = _require(data, channels, "alpha", "angle of attack", 0)
    beta_ch = _resolve(data, channels, "beta")
    beta = np.asarray(data[beta_ch]) if beta_ch else np.zeros_like(V)
    u, v, w = _body_velocity(V, alpha, beta)
    series = {"u": u, "v": v, "w": w}
    for s in model.states:
        if s not in series:
            series[s] = _require(data, channels, s, "attitude/altitude", 0)
    names = list(model.states)
    values = np.column_stack([series[s] for s in names])
    if mode == "smoothed":
        from aerosid.preprocess.smoothing import smooth_endpoints

        first = smooth_endpoints(values, float(data.dt), cutoff_hz)[0]
    elif mode == "measured":
        first = values[0]
    else:
        raise EstimationError(f"initial state mode must be 'smoothed' or 'measured', got {mode!r}")
    return dict(zip(names, first.tolist(), strict=True))


def _true_outputs(model, x0: Mapping[str, float], u0: np.ndarray) -> dict[str, float]:
    """Model outputs at the initial state with every instrument error zero.

    ``h`` is compiled as one function: a dozen primitives run one by one would each
    be compiled (or fetched from the compilation cache) on their own.
    """
    from aerosid.models._jax import jax

    p = {k: 0.0 for k in model.parameters}
    x = np.array([x0[s] for s in model.states])
    y = jax.jit(model.h)(0.0, x, np.asarray(u0, dtype=np.float64), p)
    return dict(zip(model.outputs, np.asarray(y).tolist(), strict=True))


# ----------------------------------------------------------------------------- result
@dataclasses.dataclass(frozen=True, eq=False)
class CompatibilityResult:
    """Outcome of :func:`compatibility_check`.

    Attributes
    ----------
    estimation : EstimationResult
        The output-error result (``method = 'compatibility'``): instrument errors
        with Cramér–Rao bounds, initial states, residual covariance, fitted and
        measured outputs per maneuver.
    r_squared : mapping
        Output -> coefficient of determination 1 − Σe²/Σ(z − z̄)² over all maneuvers.
    fit_percent : mapping
        Output -> normalised-RMS fit [%].
    min_r_squared : float
        Plausibility threshold applied to every output.
    channels : mapping
        Standard name -> data channel used.
    """

    estimation: EstimationResult
    r_squared: Mapping[str, float]
    fit_percent: Mapping[str, float]
    min_r_squared: float
    channels: Mapping[str, str]

    def __post_init__(self):
        for name in ("r_squared", "fit_percent", "channels"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @property
    def accepted(self) -> bool:
        """True when every output's R² reaches ``min_r_squared`` (the plausibility criterion)."""
        return all(v >= self.min_r_squared for v in self.r_squared.values())

    @property
    def errors(self) -> dict[str, float]:
        """Estimated instrument errors (free system parameters) by name [SI]."""
        return {p.name: p.value for p in self.estimation.parameters
                if p.free and p.role == "system"}

    @property
    def std(self) -> dict[str, float]:
        return self.estimation.std

    @property
    def measured(self) -> tuple[np.ndarray, ...]:
        """Measured outputs per maneuver, shape (N, n_outputs)."""
        return tuple(m.measured for m in self.estimation.maneuvers)

    @property
    def reconstructed(self) -> tuple[np.ndarray, ...]:
        """Reconstructed outputs per maneuver, shape (N, n_outputs)."""
        return tuple(m.simulated for m in self.estimation.maneuvers)

    def summary(self) -> str:
        verdict = "accepted" if self.accepted else "REJECTED"
        r2 = "  ".join(f"{o}: {100 * v:.2f}%" for o, v in self.r_squared.items())
        return (f"{self.estimation.summary()}\n\nplausibility (R² >= "
                f"{100 * self.min_r_squared:.1f}%): {r2}  -> {verdict}")

    def to_dict(self) -> dict:
        return {"estimation": self.estimation.to_dict(), "r_squared": dict(self.r_squared),
                "fit_percent": dict(self.fit_percent), "min_r_squared": self.min_r_squared,
                "accepted": self.accepted, "channels": dict(self.channels)}


def _r_squared(ys: np.ndarray, zs: np.ndarray) -> np.ndarray:
    den = np.sum((zs - zs.mean(axis=0)) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, 1.0 - np.sum((zs - ys) ** 2, axis=0) / den, np.nan)


# ----------------------------------------------------------------------------- front door
def compatibility_check(
    data,
    *,
    longitudinal: bool = True,
    lateral: bool = False,
    estimate: Sequence[str] | None = None,
    channels: Mapping[str, str] | None = None,
    model=None,
    lateral_inputs: bool = True,
    altitude: bool = False,
    wind: bool = False,
    positions: Mapping[str, Sequence[float]] | None = None,
    g: float | None = None,
    parameters: Mapping[str, float] | None = None,
    x0="smoothed",
    x0_free: bool | Sequence[str] = True,
    x0_cutoff_hz: float = 2.0,
    scale_reference: str = "zero",
    derivative_method: str = "savgol",
    input_delay: Mapping[str, float] | None = None,
    output_delay: Mapping[str, float] | None = None,
    integrator: str = "rk4",
    optimizer: str = "gauss-newton",
    max_iter: int = 50,
    tol_cost: float = 1e-6,
    tol_param: float = 1e-9,
    min_r_squared: float = 0.9,
    progress: bool | None = None,
) -> CompatibilityResult:
    """Check the kinematic consistency of flight data and estimate instrument errors.

    Parameters
    ----------
    data : FlightData or list of FlightData
        Maneuvers in SI units and radians with the measured ax, ay, az [m/s²],
        p, q, r [rad/s], V [m/s], alpha, beta, phi, theta, psi [rad] (those the
        model uses) under standard names or mapped by ``channels``. The
        longitudinal model takes v from a channel ``v`` or as V sin β.
    longitudinal : bool, default True
        States u, w, θ and outputs V, α, θ; False: the full six-state model.
    lateral : bool, default False
        The lateral-only variant (states v, φ, ψ, outputs β, φ, ψ; u, w from the
        measured V, α, β and θ measured, so air-data errors enter through them:
        fit with the full model when β is large); overrides ``longitudinal``.
    estimate : sequence of str, optional
        Free instrument errors (model parameter names: ``ax_bias``, ``q_bias``,
        ``alpha_scale``, ``V_bias``, ``wind_N`` …); default :data:`DEFAULT_ESTIMATES`
        for the library model (required with a user's model).
    channels : mapping, optional
        Standard name (ax, …, pdot, qdot, rdot, v, h) -> data channel.
    model : Model, optional
        A prebuilt :func:`~aerosid.models.kinematics.flight_path_reconstruction`
        model, or a user's kinematic model whose inputs and outputs carry the
        standard names below (its states: u, v, w, φ, θ, ψ, h or channels of the
        same names for the initial state); otherwise one is built from
        ``longitudinal``, ``lateral``, ``lateral_inputs``, ``altitude``, ``wind``,
        ``positions``, ``g``.
    lateral_inputs, altitude, wind, positions, g
        See :func:`~aerosid.models.kinematics.flight_path_reconstruction`. With an
        accelerometer position the rate derivatives come from channels
        pdot, qdot, rdot or from :func:`aerosid.preprocess.differentiate`.
    parameters : mapping, optional
        Start values of instrument errors (fixed ones are held there).
    x0 : {'smoothed', 'measured'}, mapping or list of mappings
        Initial states (see :func:`initial_kinematic_state`) or explicit values.
    x0_free : bool or sequence of str, default True
        Estimate the initial states (per maneuver).
    x0_cutoff_hz : float
        Cut-off of the end-point smoother for ``x0='smoothed'`` [Hz].
    scale_reference : {'zero', 'initial'}
        Reference of the output scale factors: 0, or the outputs at the initial
        state of the first maneuver (SIDPAC).
    derivative_method : str
        :func:`aerosid.preprocess.differentiate` method for pdot, qdot, rdot.
    input_delay, output_delay : mapping, optional
        Estimable time shifts [s] of inputs / outputs (start values).
    integrator : {'rk4', 'ab3'}
        See the module notes; ``'ab3'`` is SIDPAC's integrator.
    optimizer, max_iter, tol_cost, tol_param, progress
        Passed to :func:`~aerosid.estimation.output_error.output_error`.
    min_r_squared : float
        Plausibility threshold on every output's R².

    Returns
    -------
    CompatibilityResult

    Raises
    ------
    ChannelError
        A needed measurement is missing.
    EstimationError
        Unknown parameter names or inconsistent options.

    Examples
    --------
    >>> res = compatibility_check(flight, longitudinal=True)  # doctest: +SKIP
    >>> res.errors["ax_bias"], res.std["ax_bias"], res.accepted  # doctest: +SKIP
    """
    items = [data] if isinstance(data, FlightData) else list(data)
    if not items or not all(isinstance(d, FlightData) for d in items):
        raise EstimationError("compatibility_check: data must be a FlightData or a list of them")
    for d in items:  # differentiation and integration need a uniform step
        d.check_uniform()
    channels = dict(channels or {})
    unknown = sorted(set(channels) - set(SIGNALS))
    if unknown:
        raise EstimationError(f"compatibility_check: channels has unknown standard name(s) "
                              f"{unknown}; known: {list(SIGNALS)}")
    if scale_reference not in ("zero", "initial"):
        raise EstimationError(f"scale_reference must be 'zero' or 'initial', "
                              f"got {scale_reference!r}")
    if not 0.0 <= min_r_squared <= 1.0:
        raise EstimationError(f"min_r_squared must lie in [0, 1], got {min_r_squared!r}")
    if model is None:
        from aerosid.atmosphere import G0

        pos = tuple(sorted((k, tuple(float(c) for c in v)) for k, v in (positions or {}).items()))
        model = _model(bool(longitudinal) and not lateral, bool(lateral), bool(lateral_inputs),
                       bool(altitude), bool(wind), pos, float(G0 if g is None else g))
    elif model.metadata.get("kind") != "flight_path_reconstruction":
        foreign = sorted((set(model.inputs) | set(model.outputs)) - set(SIGNALS) - {"u", "w"})
        if foreign:
            raise EstimationError(
                f"compatibility_check: model {model.name} has inputs/outputs {foreign} that "
                f"are not standard signal names ({', '.join(SIGNALS)}, u, w); rename them")
        if estimate is None:
            raise EstimationError(f"compatibility_check: name the instrument errors of model "
                                  f"{model.name} to estimate (estimate=[...])")
    if estimate is None:
        md = model.metadata
        estimate = DEFAULT_ESTIMATES["lateral" if md.get("lateral") else bool(md["longitudinal"])]
    estimate = tuple(estimate)
    names = set(model.parameter_names)
    bad = sorted((set(estimate) | set(parameters or {})) - names)
    if bad:
        raise EstimationError(f"compatibility_check: unknown instrument error(s) {bad}; the model "
                              f"has {sorted(n for n in names if not n.endswith('_ref'))}")
    refs = [n for n in estimate if n.endswith("_ref")]
    if refs:
        raise EstimationError(f"compatibility_check: references {refs} cannot be estimated")

    prepared = [_prepare(d, model, channels, derivative_method, k) for k, d in enumerate(items)]
    if isinstance(x0, str):
        x0_values = [initial_kinematic_state(d, model, channels=channels, mode=x0,
                                             cutoff_hz=x0_cutoff_hz) for d in items]
    elif isinstance(x0, Mapping):
        x0_values = [dict(x0)] * len(items)
    else:
        x0_values = [dict(v) for v in x0]
    start = dict(parameters or {})
    if scale_reference == "initial":
        u0 = prepared[0].matrix(list(model.inputs))[0]
        for o, v in _true_outputs(model, x0_values[0], u0).items():
            start.setdefault(f"{o}_ref", v)
    fixed = sorted(names - set(estimate))
    result = output_error(
        model, prepared, integrator=integrator, parameters=start, fixed=fixed,
        x0=x0_values, x0_free=x0_free, input_delay=input_delay, output_delay=output_delay,
        optimizer=optimizer, max_iter=max_iter, tol_cost=tol_cost, tol_param=tol_param,
        progress=progress)
    zs = np.concatenate([m.measured for m in result.maneuvers])
    ys = np.concatenate([m.simulated for m in result.maneuvers])
    r2 = dict(zip(model.outputs, _r_squared(ys, zs).tolist(), strict=True))
    fit = {o: v["fit_percent"] for o, v in result.fit.items()}
    used = {n: channels.get(n, n) for n in SIGNALS
            if n in model.inputs or n in model.outputs}
    extras = {**dict(result.extras), "r_squared": r2, "min_r_squared": float(min_r_squared),
              "accepted": all(v >= min_r_squared for v in r2.values()), "channels": used,
              "scale_reference": scale_reference, "x0": x0 if isinstance(x0, str) else "given",
              "model_metadata": _plain(dict(model.metadata))}
    estimation = dataclasses.replace(result, method="compatibility", extras=extras,
                                     options={**dict(result.options), "estimate": list(estimate)})
    return CompatibilityResult(estimation, r2, fit, float(min_r_squared), used)


def _plain(obj):
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


# ----------------------------------------------------------------------------- cleaned data
def _values(result) -> dict[str, float]:
    est = result.estimation if isinstance(result, CompatibilityResult) else result
    return est.values


def _metadata(result) -> Mapping[str, Any]:
    est = result.estimation if isinstance(result, CompatibilityResult) else result
    md = est.extras.get("model_metadata")
    if md is None:
        raise EstimationError("corrected_data needs the result of compatibility_check")
    return md


def corrected_data(data: FlightData, result, *, channels: Mapping[str, str] | None = None,
                   to_cg: bool = True) -> FlightData:
    """The cleaned data set: measurements with the estimated instrument errors removed.

    Accelerometers and gyros: :math:`a - b_a`, :math:`\\Omega - b_\\Omega`; outputs:
    :math:`x = (y - b_x - x_{ref}) / (1 + k_x) + x_{ref}`. With ``to_cg`` and
    sensor positions in the model, accelerations are moved to the CG
    (:math:`- \\dot\\Omega \\times r_a - \\Omega \\times (\\Omega \\times r_a)`, with
    :math:`\\dot\\Omega` from ``pdot, qdot, rdot`` channels or differentiated
    rates) and V, α, β to the CG (velocity :math:`- \\Omega \\times r_s` of each
    sensor; exact when the three air-data sensors share one position).

    Parameters
    ----------
    data : FlightData
        The maneuver as given to :func:`compatibility_check`.
    result : CompatibilityResult or EstimationResult
        From :func:`compatibility_check` (or its ``estimation``).
    channels : mapping, optional
        Standard name -> data channel, as given to the check.
    to_cg : bool, default True

    Returns
    -------
    FlightData
        Same channels (names, units) with corrected values; ``metadata['preprocessing']``
        records the correction.
    """
    channels = dict(channels or {})
    vals, md = _values(result), _metadata(result)
    pos = {k: tuple(v) for k, v in md["positions"].items()}
    new, units = {}, {}

    def col(name):
        chan = _resolve(data, channels, name)
        return (chan, np.asarray(data[chan], dtype=float)) if chan else (None, None)

    omega = []
    for s in ("p", "q", "r"):
        chan, x = col(s)
        if chan is not None:
            x = x - vals.get(f"{s}_bias", 0.0)
            new[chan] = x
        omega.append(x if x is not None else np.zeros(data.n_samples))
    acc = {}
    for s in ("ax", "ay", "az"):
        chan, x = col(s)
        if chan is not None:
            acc[s] = (chan, x - vals.get(f"{s}_bias", 0.0))
    if to_cg and any(v != 0.0 for v in pos["acc"]) and acc:
        wdot = []
        for s, w in zip(("pdot", "qdot", "rdot"), omega, strict=True):
            chan, x = col(s)
            if x is None:
                from aerosid.preprocess import differentiate

                x = differentiate(data.time, w)
            wdot.append(x)
        extra = sensor_acceleration((0.0, 0.0, 0.0), omega, wdot, pos["acc"])
        acc = {s: (c, x - extra[("ax", "ay", "az").index(s)]) for s, (c, x) in acc.items()}
    new.update({c: x for c, x in acc.values()})
    air = {}
    for s in OUTPUT_ERRORS:
        chan, y = col(s)
        if chan is None:
            continue
        ref = vals.get(f"{s}_ref", 0.0)
        x = (y - vals.get(f"{s}_bias", 0.0) - ref) / (1.0 + vals.get(f"{s}_scale", 0.0)) + ref
        if s in ("V", "alpha", "beta"):
            air[s] = (chan, x)
        else:
            new[chan] = x
    if to_cg and air and any(v != 0.0 for k in ("V", "alpha", "beta") for v in pos[k]):
        V = air["V"][1] if "V" in air else None
        if V is None:
            raise ChannelError("corrected_data: moving air data to the CG needs the airspeed V")
        alpha = air["alpha"][1] if "alpha" in air else np.zeros_like(V)
        beta = air["beta"][1] if "beta" in air else np.zeros_like(V)
        v_s = _body_velocity(V, alpha, beta)
        for i, s in enumerate(("V", "alpha", "beta")):
            if s in air:
                r = tuple(-c for c in pos[s])
                air[s] = (air[s][0], np.asarray(airdata_at(sensor_velocity(v_s, omega, r))[i]))
    new.update({c: x for c, x in air.values()})
    for c in new:
        units[c] = data.channel(c).unit
    out = data.with_channels(new, units=units)
    md_out = dict(out.metadata)
    errs = ", ".join(f"{k} = {v:.6g}" for k, v in sorted(vals.items())
                     if not k.endswith("_ref") and not k.startswith("x0_") and v != 0.0)
    md_out["preprocessing"] = (*md_out.get("preprocessing", ()),
                               f"compatibility corrections ({errs})"
                               + (", moved to the CG" if to_cg else ""))
    return FlightData(out.time, out.values, out.channels, md_out, out.allow_nonfinite)

