"""``aerosid inspect FILE``: what is in a flight-data file.

Prints the number of samples, sample interval, duration and, for every channel,
its unit, minimum, maximum and NaN count (a ``rich`` table), or with ``--json``
one JSON object ``{"file", "n_samples", "dt", "duration", "t_start", "t_end",
"channels": {name: {"unit", "source_unit", "min", "max", "nan"}}}``. ``--plot``
writes a PNG of all channels. NaN/inf values are kept (and counted), not refused.
Flight-controller logs (``.ulg``, ``.bin``) list their topics, standard channels
and proposed segments instead (:mod:`aerosid.cli._flightlog`).
"""

from __future__ import annotations

import json
import sys

import numpy as np

from aerosid.data import FlightData


def summarise(data: FlightData) -> dict:
    """JSON-ready summary of ``data`` (min/max ignore NaN; None when all are NaN)."""
    channels = {}
    for k, ch in enumerate(data.channels):
        col = data.values[:, k]
        finite = col[np.isfinite(col)]
        channels[ch.name] = {
            "unit": ch.unit,
            "source_unit": ch.source_unit,
            "min": float(finite.min()) if finite.size else None,
            "max": float(finite.max()) if finite.size else None,
            "nan": int(np.isnan(col).sum()),
            "inf": int(np.isinf(col).sum()),
        }
    return {
        "file": str(data.metadata.get("source", "")),
        "n_samples": data.n_samples,
        "dt": data.dt,
        "duration": data.duration,
        "t_start": float(data.time[0]),
        "t_end": float(data.time[-1]),
        "uniform": data.is_uniform,
        "channels": channels,
    }


def _fmt(x) -> str:
    return "—" if x is None else f"{x:.6g}"


def _print_table(summary: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(file=sys.stdout, soft_wrap=True)
    console.print(
        f"[bold]{summary['file']}[/bold]: {summary['n_samples']} samples, "
        f"dt = {summary['dt']:.6g} s{'' if summary['uniform'] else ' (mean, non-uniform)'}, "
        f"duration = {summary['duration']:.6g} s "
        f"(t = {summary['t_start']:.6g} … {summary['t_end']:.6g} s)"
    )
    table = Table(show_edge=False)
    for col, just in [("channel", "left"), ("unit", "left"), ("source unit", "left"),
                      ("min", "right"), ("max", "right"), ("NaN", "right")]:
        table.add_column(col, justify=just)
    for name, c in summary["channels"].items():
        table.add_row(name, c["unit"], c["source_unit"], _fmt(c["min"]), _fmt(c["max"]),
                      str(c["nan"]))
    console.print(table)


def run(args) -> int:
    """Execute ``aerosid inspect`` for parsed ``args``; returns the exit status."""
    from aerosid.io import is_flight_log, read

    if is_flight_log(args.file):
        return _run_log(args, read(args.file, preset=args.preset))
    data = read(args.file, preset=args.preset, allow_nonfinite=True)
    summary = summarise(data)
    if args.plot:
        from aerosid.report.figures import plot_channels

        plot_channels(data.select(_plot_channels(args, data)), args.plot)
    return _report(args, summary, _print_table)


def _run_log(args, log) -> int:
    from aerosid.cli._flightlog import log_summary, print_log_summary

    summary, data, segments = log_summary(log)
    if args.plot:
        from aerosid.report.flightlog import plot_log

        plot_log(data, segments, args.plot,
                 channels=_plot_channels(args, data) if args.channels else None)
    return _report(args, summary, print_log_summary)


def _report(args, summary: dict, print_table) -> int:
    """Print ``summary`` as JSON (``--json``) or with ``print_table``; exit status 0."""
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print_table(summary)
        if args.plot:
            print(f"plot written to {args.plot}")
    return 0


def _plot_channels(args, data) -> list[str]:
    """The ``--channels`` to plot (all by default); unknown names are a ChannelError."""
    import difflib

    from aerosid.errors import ChannelError

    if not args.channels:
        return list(data.names)
    names = [c.strip() for c in args.channels.split(",") if c.strip()]
    for n in names:
        if n not in data.names:
            close = difflib.get_close_matches(n, data.names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ChannelError(f"{args.file}: --channels: no channel {n!r}{hint}; channels: "
                               f"{', '.join(data.names)}")
    return names


def register(subparsers) -> None:
    """Add the ``inspect`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "inspect", help="summarise a flight-data file",
        description="Samples, sample interval, duration and per-channel unit, min, max, NaN.",
    )
    p.add_argument("file", help="data file (.asc, .txt, .dat, .csv, .mat) or flight log "
                   "(.ulg PX4, .bin ArduPilot)")
    p.add_argument("--preset", help="named layout: fvsysid-hfb320, fvsysid-attas, "
                   "sidpac-standard")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="OUT.png", help="write a PNG of all channels")
    p.add_argument("--channels", metavar="A,B,...",
                   help="with --plot: only these channels (comma-separated)")
    p.set_defaults(func=run)
