"""``aerosid design SIGNAL``: an identification input written as a time history.

A thin layer over :mod:`aerosid.design`: it builds the signal object
(:mod:`aerosid.design.signals`, :mod:`aerosid.design.multisine`), samples it on a
uniform grid ``t = 0, dt, ... , start + duration + tail`` and writes

* ``OUT.csv``: a header row ``time,<channel>...``, a units row ``s,rad...`` and one
  row per sample, values in SI units and radians (:func:`aerosid.io.writers.write_csv`;
  ``aerosid inspect`` and :func:`aerosid.io.read` read it back losslessly), or
* ``OUT.json``: ``{"signal", "parameters", "summary", "time", "channels":
  {name: {"unit", "values"}}}``,

both atomically. It prints a short summary, frequencies in the unit they were
given in (Hz with ``--f-min``/``--f-max``, rad/s otherwise) and the range in
``--unit`` (the JSON summary stays in rad/s and rad):
duration, relative peak factor of the samples (none for the one-sided pulse and
step) and the useful bandwidth of the
energy spectrum (:func:`aerosid.design.spectra.energy_spectrum`, band around the
peak above ``--level`` of the peak energy; for multisines, whose energy sits in
separate lines, the band of the component frequencies). ``--plot`` writes the
normalised energy spectrum (:func:`aerosid.report.figures.plot_input_energy_spectra`).

Signals: ``3211``, ``211``, ``doublet``, ``pulse`` (multisteps; ``--step-time`` or,
for 3211 and doublet, ``--omega-n`` with the design rules Δt = 1.6/ωn and
Δt = 2.3/ωn), ``step`` (held ``--duration`` seconds), ``sweep`` and ``logsweep``
(``--f-min`` to ``--f-max`` [Hz] over ``--duration``), ``multisine`` (Schroeder
phases on the harmonics of 1/duration in [f-min, f-max]) and
``orthogonal-multisine`` (Morelli's orthogonal minimum-peak-factor multisines for
``--inputs N`` channels). ``--amplitude`` is the step height of multisteps and
sweeps and the peak excursion of multisines; ``--amplitude`` and ``--bias`` are in
``--unit`` (``rad`` or ``deg``), the files always in radians.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from aerosid.errors import OptionError

SIGNALS = ("3211", "211", "doublet", "pulse", "step", "sweep", "logsweep", "multisine",
           "orthogonal-multisine")
_MULTISTEPS = ("3211", "211", "doublet", "pulse")
_SWEEPS = ("sweep", "logsweep")
_MULTISINES = ("multisine", "orthogonal-multisine")

# option (argparse dest) -> signals it applies to; any other combination is refused
_APPLIES = {
    "step_time": _MULTISTEPS,
    "omega_n": ("3211", "doublet"),
    "duration": ("step", *_SWEEPS, *_MULTISINES),
    "f_min": (*_SWEEPS, *_MULTISINES),
    "f_max": (*_SWEEPS, *_MULTISINES),
    "inputs": ("orthogonal-multisine",),
}
_REQUIRED = {
    "duration": ("step", *_SWEEPS, *_MULTISINES),
    "f_min": _SWEEPS,
    "f_max": (*_SWEEPS, *_MULTISINES),
}
# spectrum grid: 0 ... _GRID_SCALE / (step time or hold) for multisteps and steps,
# 0 ... _GRID_MARGIN x highest frequency for sweeps and multisines
_GRID_SCALE, _GRID_MARGIN, _GRID_POINTS = 12.0, 1.5, 6001


def register(subparsers) -> None:
    """Add the ``design`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "design", help="design an input signal and write its time history",
        description="Write an identification input (3-2-1-1, doublet, sweep, multisine, ...) "
                    "as CSV or JSON, with its duration, peak factor and bandwidth.")
    p.add_argument("signal", choices=SIGNALS, metavar="SIGNAL",
                   help="one of: " + ", ".join(SIGNALS))
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv|OUT.json",
                   help="file to write (format from the extension)")
    p.add_argument("--step-time", type=float, metavar="S",
                   help="unit step time Δt of a multistep (pulse width) [s]")
    p.add_argument("--omega-n", type=float, metavar="RAD_S",
                   help="natural frequency to excite [rad/s]: Δt = 1.6/ωn (3211), 2.3/ωn "
                        "(doublet)")
    p.add_argument("--amplitude", type=float, default=1.0,
                   help="step height, or peak excursion of a multisine, in --unit (default 1)")
    p.add_argument("--bias", type=float, default=0.0, help="trim value, in --unit (default 0)")
    p.add_argument("--unit", choices=("rad", "deg"), default="rad",
                   help="unit of --amplitude and --bias (the file is in rad)")
    p.add_argument("--start", type=float, default=0.0, help="start time of the signal [s]")
    p.add_argument("--tail", type=float, default=0.0,
                   help="trim time after the signal's end [s] (default 0)")
    p.add_argument("--dt", type=float, default=0.01, help="sample interval [s] (default 0.01)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="length of a step, sweep or multisine [s]")
    p.add_argument("--f-min", type=float, metavar="HZ", help="lowest frequency [Hz]")
    p.add_argument("--f-max", type=float, metavar="HZ", help="highest frequency [Hz]")
    p.add_argument("--inputs", type=int, metavar="N",
                   help="number of orthogonal multisine inputs (default 2)")
    p.add_argument("--names", metavar="A,B,...",
                   help="channel names (default u, or u1..uN for several inputs); name the "
                        "column after the model input (--names de) and the file fits the "
                        "model without a channel map")
    p.add_argument("--level", type=float, default=0.5,
                   help="bandwidth level, fraction of the peak energy (default 0.5, -3 dB)")
    p.add_argument("--plot", metavar="SPECTRUM.png", help="write the energy-spectrum figure")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------------- checks
def _check_options(args) -> None:
    for opt, kinds in _APPLIES.items():
        if getattr(args, opt) is not None and args.signal not in kinds:
            raise OptionError(f"--{opt.replace('_', '-')} does not apply to {args.signal} "
                              f"(it applies to {', '.join(kinds)})")
    for opt, kinds in _REQUIRED.items():
        if getattr(args, opt) is None and args.signal in kinds:
            raise OptionError(f"{args.signal} needs --{opt.replace('_', '-')}")
    if args.signal in _MULTISTEPS:
        given = [o for o in ("step_time", "omega_n") if getattr(args, o) is not None]
        if len(given) != 1:
            rule = " or --omega-n" if args.signal in _APPLIES["omega_n"] else ""
            raise OptionError(f"{args.signal} needs exactly one of --step-time{rule}")
    for opt in ("dt", "level"):
        v = getattr(args, opt)
        if not (math.isfinite(v) and v > 0):
            raise OptionError(f"--{opt} must be positive, got {v!r}")
    if not args.level < 1:
        raise OptionError(f"--level must lie in (0, 1), got {args.level!r}")
    for opt in ("start", "tail"):
        v = getattr(args, opt)
        if not (math.isfinite(v) and v >= 0):
            raise OptionError(f"--{opt} must be non-negative [s], got {v!r}")
    suffix = Path(args.output).suffix.lower()
    if suffix not in (".csv", ".json"):
        raise OptionError(f"-o {args.output}: the output must end in .csv or .json")
    if args.plot and not Path(args.plot).resolve().parent.is_dir():
        raise OptionError(f"--plot {args.plot}: folder {Path(args.plot).parent} does not exist")


def _names(args, n: int) -> list[str]:
    if args.names is None:
        return ["u"] if n == 1 else [f"u{k + 1}" for k in range(n)]
    names = [s.strip() for s in args.names.split(",")]
    if len(names) != n or len(set(names)) != n or not all(names) or "time" in names:
        raise OptionError(f"--names must give {n} distinct channel name(s) other than 'time', "
                          f"got {args.names!r}")
    return names


# ---------------------------------------------------------------------------- signals
def _multistep(args, common):
    from aerosid.design import signals as sg

    makers = {"3211": sg.three_two_one_one, "211": sg.two_one_one, "doublet": sg.doublet,
              "pulse": lambda dt, **kw: sg.Pulse(step_time=dt, **kw)}
    rules = {"3211": sg.three_two_one_one_step_time, "doublet": sg.doublet_step_time}
    step = rules[args.signal](args.omega_n) if args.omega_n is not None else args.step_time
    signal = makers[args.signal](step, **common)
    info = {"step_time": signal.step_time, "omega_n": args.omega_n}
    return [signal], info, signal.step_time


def _step(args, common):
    from aerosid.design.signals import Step

    signal = Step(hold=args.duration, **common)
    return [signal], {"hold": signal.hold}, signal.hold


def _sweep(args, common):
    from aerosid.design.signals import LinearSweep, LogSweep

    cls = LinearSweep if args.signal == "sweep" else LogSweep
    signal = cls(omega_start=2 * math.pi * args.f_min, omega_end=2 * math.pi * args.f_max,
                 length=args.duration, **common)
    info = {"f_min": args.f_min, "f_max": args.f_max,
            "omega_start": signal.omega_start, "omega_end": signal.omega_end}
    return [signal], info, None


def _harmonic_range(args) -> range:
    """Harmonics k of 1/duration with f_min <= k/duration <= f_max (f_min: 1/duration)."""
    T = args.duration
    f_lo = 1.0 / T if args.f_min is None else args.f_min
    k_lo = max(1, math.ceil(f_lo * T - 1e-9))
    k_hi = math.floor(args.f_max * T + 1e-9)
    if k_hi < k_lo:
        raise OptionError(f"no harmonic of 1/duration = {1 / T:.4g} Hz lies in "
                          f"[{f_lo:g}, {args.f_max:g}] Hz; lengthen --duration or widen the band")
    return range(k_lo, k_hi + 1)


def _multisine(args, common):
    from aerosid.design.signals import schroeder_multisine

    k = _harmonic_range(args)
    peak = common.pop("amplitude")
    signal = schroeder_multisine(list(k), args.duration, **common).with_peak(peak)
    info = {"harmonics": list(k), "f_min": k[0] / args.duration, "f_max": k[-1] / args.duration}
    return [signal], info, None


def _orthogonal(args, common):
    from aerosid.design.multisine import orthogonal_multisines

    n = 2 if args.inputs is None else args.inputs
    if n < 1:
        raise OptionError(f"--inputs must be at least 1, got {n}")
    _harmonic_range(args)  # same refusal as for one multisine
    design = orthogonal_multisines(
        n, args.duration, omega_max=2 * math.pi * args.f_max,
        omega_min=None if args.f_min is None else 2 * math.pi * args.f_min,
        peak=common["amplitude"], biases=[common["bias"]] * n, t_start=common["t_start"])
    info = {"harmonics": [list(k) for k in design.harmonics],
            "design_peak_factors": list(design.peak_factors),
            "schroeder_peak_factors": list(design.schroeder_peak_factors)}
    return list(design.signals), info, None


_BUILDERS = {**dict.fromkeys(_MULTISTEPS, _multistep), "step": _step,
             **dict.fromkeys(_SWEEPS, _sweep), "multisine": _multisine,
             "orthogonal-multisine": _orthogonal}


def build(args):
    """Signal objects, design information and spectrum scale [s] (None: by frequency)."""
    from aerosid.units import to_si

    _check_options(args)
    common = {"amplitude": to_si(args.amplitude, args.unit, where="--amplitude"),
              "bias": to_si(args.bias, args.unit, where="--bias"), "t_start": args.start}
    return _BUILDERS[args.signal](args, common)


# ---------------------------------------------------------------------------- summary
def _omega_grid(signal, scale) -> np.ndarray:
    if scale is not None:
        top = _GRID_SCALE / scale
    elif hasattr(signal, "omegas"):
        top = _GRID_MARGIN * max(signal.omegas)
    else:
        top = _GRID_MARGIN * max(signal.omega_start, signal.omega_end)
    return np.linspace(0.0, top, _GRID_POINTS)


def channel_summary(signal, time, u, scale, level):
    """Peak factor, spectrum and band of one channel (``u`` sampled on ``time``)."""
    from aerosid.design.signals import Multisine, relative_peak_factor
    from aerosid.design.spectra import Band, energy_spectrum

    inside = (time >= signal.t_start) & (time < signal.t_end)
    if np.count_nonzero(inside) < 2:
        raise OptionError(f"--dt {time[1] - time[0]:g} s leaves fewer than two samples in the "
                          f"signal's {signal.duration:g} s; choose a smaller --dt")
    spectrum = energy_spectrum(signal, _omega_grid(signal, scale))
    if isinstance(signal, Multisine):
        band = Band(min(signal.omegas), max(signal.omegas), level)
        band_kind = "components"
    else:
        band = spectrum.bandwidth(level)
        band_kind = "spectrum"
    excursion = u[inside] - signal.bias
    info = {  # a one-sided signal (pulse, step) has no relative peak factor
        "peak_factor": (relative_peak_factor(excursion)
                        if excursion.max() > 0 > excursion.min() else None),
        "min": float(u.min()), "max": float(u.max()),
        "peak_frequency": spectrum.peak_frequency,
        "bandwidth": {"low": band.low, "high": band.high, "level": band.level,
                      "ratio": band.ratio if math.isfinite(band.ratio) else None,
                      "from": band_kind},
    }
    return info, spectrum, band


def _print_summary(summary: dict, *, frequency_unit: str, unit: str) -> None:
    """Print the summary with frequencies in ``frequency_unit`` ('Hz' or 'rad/s') and the
    signal range in ``unit`` ('rad' or 'deg'): the units the options were given in."""
    from aerosid.units import from_si

    s = summary
    hz = 1.0 / (2 * math.pi) if frequency_unit == "Hz" else 1.0
    head = f"{s['signal']}: duration {s['duration']:.4g} s"
    if "step_time" in s["parameters"]:
        head += f", step time {s['parameters']['step_time']:.4g} s"
    print(head + f", t = {s['t_start']:.4g} … {s['t_end']:.4g} s of a {s['record_length']:.4g} s "
          f"record, {s['n_samples']} samples at dt = {s['dt']:g} s")
    for name, c in s["channels"].items():
        b = c["bandwidth"]
        ratio = "inf" if b["ratio"] is None else f"{b['ratio']:.3g}"
        what = ("component band" if b["from"] == "components"
                else f"bandwidth (E >= {b['level']:g} E_max)")
        peak = ("n/a (one-sided signal)" if c["peak_factor"] is None
                else f"{c['peak_factor']:.4f}")
        lo, hi = (float(from_si(c[k], unit)) for k in ("min", "max"))
        print(f"  {name}: peak factor {peak}, {what} "
              f"{b['low'] * hz:.4g} … {b['high'] * hz:.4g} {frequency_unit} (ratio 1:{ratio}), "
              f"spectral peak at {c['peak_frequency'] * hz:.4g} {frequency_unit}, "
              f"range {lo:.4g} … {hi:.4g} {unit}")


def run(args) -> int:
    """Execute ``aerosid design`` for parsed ``args``; returns the exit status."""
    from aerosid.data import FlightData
    from aerosid.io.results import write_text
    from aerosid.io.writers import write_csv

    signals, params, scale = build(args)
    names = _names(args, len(signals))
    t_end = max(s.t_end for s in signals)
    record = t_end + args.tail
    n = int(math.floor(record / args.dt + 1e-9)) + 1
    time = np.arange(n) * args.dt
    values = {name: s.sample(time) for name, s in zip(names, signals, strict=True)}
    channels, spectra, bands = {}, {}, {}
    for name, s in zip(names, signals, strict=True):
        channels[name], spectra[name], bands[name] = channel_summary(
            s, time, values[name], scale, args.level)
    summary = {"signal": args.signal, "parameters": params,
               "duration": max(s.duration for s in signals),
               "t_start": args.start, "t_end": t_end, "record_length": float(time[-1]),
               "dt": args.dt, "n_samples": n, "unit": "rad", "channels": channels,
               "output": str(args.output)}
    data = FlightData.from_arrays(time, values, units=dict.fromkeys(names, "rad"),
                                  metadata={"source": f"aerosid design {args.signal}"})
    if Path(args.output).suffix.lower() == ".json":
        doc = {"signal": args.signal, "parameters": params, "summary": summary,
               "time": time.tolist(),
               "channels": {k: {"unit": "rad", "values": v.tolist()} for k, v in values.items()}}
        write_text(args.output, json.dumps(doc, indent=1, allow_nan=False))
    else:
        write_csv(args.output, data)
    if args.plot:
        from aerosid.report.figures import plot_input_energy_spectra, save_figure

        save_figure(plot_input_energy_spectra(spectra, bands=bands,
                                              title=f"energy spectrum of the {args.signal} input"),
                    args.plot)
        summary["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        _print_summary(summary, frequency_unit="Hz" if args.f_max is not None else "rad/s",
                       unit=args.unit)
        print(f"written to {args.output}" + (f", spectrum plot {args.plot}" if args.plot else ""))
    return 0
