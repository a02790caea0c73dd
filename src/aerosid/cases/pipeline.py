"""The data pipeline of a case: named steps applied to every maneuver after reading.

A case lists its steps in order as ``[[pipeline]]`` tables; ``step`` names a
registered step and the other keys are its keyword options::

    [constants]                 # numbers for expressions, SI or { value, unit }
    b = { value = 32.8, unit = "ft" }

    [[pipeline]]
    step = "derive"             # channels from safe expressions
    channels = { phat = "p * b / (2 * V)", rhat = "r * b / (2 * V)" }

    [[pipeline]]
    step = "smooth"             # global Fourier smoothing of channels
    names = ["p", "r"]

Every step is a public function ``step(data: FlightData, **options)`` returning a
:class:`~aerosid.data.FlightData` (or a list of them: a step may split a maneuver,
as ``clip`` does), so the same processing is one call from Python. Steps run on
the identification and the validation maneuvers before any estimation; a step
that names a missing channel fails then, naming the step and the channel.
result.json records the steps and their options (``pipeline``).

Registering a step is one line, with the function named lazily::

    from aerosid.cases.pipeline import register_step

    register_step("px4_segments", "aerosid.cases.px4:select_segments")

A step function that has a ``constants`` keyword receives the case's
``[constants]`` (in SI units) unless the step gives its own.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from aerosid.cases._check import (
    Where,
    check_registration,
    check_signature_options,
    did_you_mean,
    resolve_target,
)
from aerosid.data import FlightData
from aerosid.errors import AerosidError, CaseFileError, OptionError, TimeVectorError

__all__ = ["StepEntry", "apply_pipeline", "clip_step", "delay_step", "filter_step",
           "inflight_step", "register_step", "step_entry", "step_names", "time_slice"]


@dataclass(frozen=True)
class StepEntry:
    """One registered pipeline step: name, function (or ``"module:function"``), description;
    ``needs_time=False`` steps (sample by sample) also run on time-less data."""

    name: str
    function: str | Callable
    description: str = ""
    needs_time: bool = True

    def resolve(self) -> Callable:
        """The step function (importing its module when given as a string)."""
        return resolve_target(self.function)


_STEPS: dict[str, StepEntry] = {}


def register_step(name: str, function: str | Callable, *, description: str = "",
                  needs_time: bool = True) -> StepEntry:
    """Register (or replace) pipeline step ``name``; ``function(data, **options)``."""
    check_registration("step", name, function)
    entry = StepEntry(name, function, description, needs_time)
    _STEPS[name] = entry
    return entry


def step_names() -> list[str]:
    """The registered step names, sorted."""
    return sorted(_STEPS)


def step_entry(name: str) -> StepEntry:
    """The entry of step ``name``; CaseFileError with the closest name when unknown."""
    if name not in _STEPS:
        raise CaseFileError(f"unknown pipeline step {name!r}{did_you_mean(name, _STEPS)}; "
                            f"available: {', '.join(step_names())}")
    return _STEPS[name]


# ----------------------------------------------------------------------------- applying
def _call_options(function: Callable, options: Mapping, constants: Mapping) -> dict:
    options = dict(options)
    if constants and "constants" in inspect.signature(function).parameters:
        options.setdefault("constants", dict(constants))
    return options


def check_pipeline(steps, path, constants: Mapping | None = None) -> list[Callable]:
    """Resolve every step and check its options against its signature (before reading)."""
    functions = []
    for k, step in enumerate(steps):
        function = step_entry(step.name).resolve()
        where = Where(path, f"pipeline {k + 1}")
        check_signature_options(where, "", function,
                                _call_options(function, step.options, constants or {}),
                                skip=("data",))
        functions.append(function)
    return functions


def apply_pipeline(maneuvers, steps, *, path, constants=None) -> list[tuple[str, FlightData]]:
    """Apply the pipeline ``steps`` (PipelineStep objects) to every ``(label, maneuver)``.

    A step that splits a maneuver gives labels ``"<label>#1"``, ``"<label>#2"``, ...

    Raises
    ------
    CaseFileError
        Naming the case file, the step (number and name), the maneuver and the
        cause (for example the missing channel).
    """
    functions = check_pipeline(steps, path, constants)
    out = list(maneuvers)
    for k, (step, function) in enumerate(zip(steps, functions, strict=True)):
        options = _call_options(function, step.options, constants or {})
        new = []
        for label, d in out:
            if d.metadata.get("time_less") and step_entry(step.name).needs_time:
                raise TimeVectorError(f"{path}: [[pipeline]] step {k + 1} ({step.name}) needs "
                                      f"a time vector, but {label} has none (a time-less "
                                      "table); only sample-by-sample steps apply to it")
            try:
                result = function(d, **options)
            except (AerosidError, TypeError, ValueError) as exc:   # bad option values too
                what = "" if isinstance(exc, AerosidError) else f"{type(exc).__name__}: "
                raise CaseFileError(f"{path}: [[pipeline]] step {k + 1} ({step.name}) on "
                                    f"{label}: {what}{exc}") from None
            if isinstance(result, list | tuple):
                new.extend((f"{label}#{j + 1}", r) for j, r in enumerate(result))
            else:
                new.append((label, result))
        out = new
    return out


# ----------------------------------------------------------------------------- steps
def time_slice(data: FlightData, *, t_start: float | None = None,
               t_end: float | None = None) -> FlightData:
    """The samples with ``t_start <= t <= t_end`` [s] (:meth:`FlightData.slice`)."""
    return data.slice(t_start, t_end)


def filter_step(data: FlightData, *, names: Sequence[str], kernel: str = "airship",
                cutoff_hz: float | None = None, order: int = 4, n_points: int = 5,
                ends: str | None = None) -> FlightData:
    """Zero-phase low-pass of channels ``names`` (:func:`aerosid.preprocess.filter_channels`).

    ``kernel``: ``"airship"`` (the airship study's FIR), ``"spencer15"``,
    ``"moving-average"`` (``n_points``) or ``"butterworth"`` (``cutoff_hz`` [Hz], ``order``).
    """
    from aerosid.preprocess import KERNELS, Butterworth, filter_channels, moving_average

    if kernel == "butterworth":
        if cutoff_hz is None:
            raise OptionError("filter: kernel 'butterworth' needs cutoff_hz")
        filt = Butterworth(cutoff_hz, order)
    elif kernel == "moving-average":
        filt = moving_average(n_points)
    elif kernel in KERNELS:
        filt = KERNELS[kernel]
    else:
        choices = [*KERNELS, "butterworth", "moving-average"]
        raise OptionError(f"filter: unknown kernel {kernel!r}{did_you_mean(kernel, choices)}; "
                          f"choose from {', '.join(choices)}")
    return filter_channels(data, list(names), filt, ends=ends)


def delay_step(data: FlightData, *, channels: Mapping[str, str], delay: float) -> FlightData:
    """Channels delayed by ``delay`` [s]: ``new = source(t - delay)`` (``channels``: new = source).

    Linear interpolation on the record; before ``t_0 + delay`` the first sample is
    held (the source is not known earlier). For a known fixed delay of logged
    commands, e.g. the servo delay τ_a of the UAV study.
    """
    import numpy as np

    if not isinstance(channels, Mapping) or not all(
            isinstance(v, str) for v in channels.values()):
        raise OptionError("delay: channels must be a table new = source channel")
    t = data.time
    return data.with_channels({new: np.interp(t - float(delay), t, data[src])
                               for new, src in channels.items()})


def clip_step(data: FlightData, **options) -> list[FlightData]:
    """The portions of dynamic content (:func:`aerosid.clip`), each a maneuver.

    ``windows = [[t0, t1], ...]`` keeps user windows; ``channels = [...]`` with
    ``threshold``, ``window``, ``min_duration``, ``min_gap`` the energetic portions.
    """
    from aerosid.estimation.collinearity import clip

    if "windows" in options:
        options["windows"] = [tuple(w) for w in options["windows"]]
    return list(clip(data, **options).segments)


def inflight_step(data: FlightData, *, mass, inertia: Mapping[str, float], sarea: float,
                  span: float, chord: float, **options) -> FlightData:
    """In-flight coefficients CX … Cn (:func:`aerosid.inflight_coefficients`).

    ``inertia = { Ixx = ..., Iyy = ..., Izz = ..., Ixz = ... }`` [kg·m²]; the
    other options are those of :func:`~aerosid.estimation.inflight.inflight_coefficients`.
    """
    from aerosid.estimation.inflight import Inertia, inflight_coefficients

    if not isinstance(inertia, Mapping):
        raise OptionError("inflight_coefficients: inertia must be a table "
                          "{ Ixx, Iyy, Izz, Ixz } [kg m^2]")
    return inflight_coefficients(data, mass=mass, inertia=Inertia(**inertia), sarea=sarea,
                                 span=span, chord=chord, **options)


def split_step(data: FlightData, *, gap_factor: float | None = None) -> list[FlightData]:
    """The record cut at its time gaps into maneuvers (:meth:`FlightData.split_at_gaps`).

    A gap is a step over ``gap_factor`` (default 1.5) median steps; each piece
    records ``metadata['segment']``.
    """
    return data.split_at_gaps(**({} if gap_factor is None else {"gap_factor": gap_factor}))


def regrid_step(data: FlightData, *, dt: float | None = None, method: str = "linear",
                across_gaps: bool = False) -> FlightData:
    """Interpolate onto a uniform step (:meth:`FlightData.regrid`; jittered time stamps).

    ``dt`` [s] defaults to the median step; ``across_gaps = true`` also bridges gaps.
    Recorded in ``metadata['regrid']``.
    """
    return data.regrid(dt, method=method, across_gaps=across_gaps)


_P = "aerosid.preprocess"
register_step("derive", f"{_P}.derived:derive_channels", needs_time=False,
              description="channels from safe expressions of channels and [constants]")
register_step("slice", time_slice, description="keep a time window")
register_step("filter", filter_step, description="zero-phase low-pass filter")
register_step("delay", delay_step, description="channels delayed by a fixed time")
register_step("smooth", f"{_P}.smoothing:smooth_channels",
              description="global Fourier smoothing with Wiener filter")
register_step("differentiate", f"{_P}.differentiation:differentiate_channels",
              description="smoothed derivatives added as <name>_dot")
register_step("resample", f"{_P}.resampling:resample", description="polyphase resampling")
register_step("decimate", f"{_P}.resampling:decimate", description="anti-aliased decimation")
register_step("clip", clip_step, description="keep the portions with dynamic content")
register_step("air_data", f"{_P}.airdata:air_data", needs_time=False,
              description="V, alpha, beta from body or NED velocities and wind")
register_step("flow_conditions", f"{_P}.airdata:flow_conditions", needs_time=False,
              description="rho, Mach, qbar from the ISA or measured p, T")
register_step("split_at_gaps", split_step, description="cut the record at time gaps")
register_step("regrid", regrid_step, description="interpolate onto a uniform time step")
register_step("kinematics", f"{_P}.kinematics:add_kinematics",
              description="Euler angles, V_a, alpha, beta, inertial accelerations from a log")
register_step("inflight_coefficients", inflight_step, needs_time=False,
              description="force and moment coefficients from accelerations and rates")
