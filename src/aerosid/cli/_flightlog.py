"""``aerosid inspect LOG.ulg|LOG.bin``: topics, standard channels, proposed segments.

Prints (rich tables) or returns as JSON: the firmware and version, every topic
instance with its sample count and mean rate, the standard channels this log
can give with the ``topic.field`` each comes from, and the proposed segments
(flight-mode / VTOL-state runs and excitation manoeuvres found by
:func:`aerosid.preprocess.segments.detect_excitation` on the aligned controls).
"""

from __future__ import annotations

import sys

from aerosid.io.flightlog import FlightLog
from aerosid.preprocess.align import align
from aerosid.preprocess.segments import detect_excitation, segments_by_value

__all__ = ["log_summary", "propose_segments"]

_INPUTS = ("da", "de", "dr", "da_fw", "de_fw", "dr_fw")
_VTOL = {1.0: "transition to FW", 2.0: "transition to MC", 3.0: "multicopter",
         4.0: "fixed wing"}


def propose_segments(data) -> list:
    """Mode / VTOL-state runs (≥ 1 s) and excitation proposals of an aligned log."""
    segs = []
    if "vtol_state" in data:
        segs += segments_by_value(data, "vtol_state", labels=_VTOL, min_duration=1.0)
    if "mode" in data:
        segs += segments_by_value(data, "mode", min_duration=1.0)
    if any(u in data for u in _INPUTS):
        segs += detect_excitation(data, [u for u in _INPUTS if u in data])
    return segs


def log_summary(log: FlightLog) -> tuple[dict, object, list]:
    """JSON-ready summary, the aligned data and the proposed segments of ``log``."""
    data = align(log)
    segments = propose_segments(data)
    summary = log.summary()
    summary["aligned"] = {"rate": data.metadata["alignment"]["rate"],
                          "n_samples": data.n_samples, "t_start": float(data.time[0]),
                          "t_end": float(data.time[-1])}
    summary["segments"] = [s.to_dict() for s in segments]
    return summary, data, segments


def print_log_summary(summary: dict) -> None:
    """Rich tables of :func:`log_summary`."""
    from rich.console import Console
    from rich.table import Table

    console = Console(file=sys.stdout, soft_wrap=True)
    a = summary["aligned"]
    console.print(
        f"[bold]{summary['file']}[/bold]: {summary['firmware']} {summary['version']}, "
        f"{summary['duration']:.6g} s, {len(summary['topics'])} topics; aligned at "
        f"{a['rate']:.6g} Hz: {a['n_samples']} samples, t = {a['t_start']:.6g} … "
        f"{a['t_end']:.6g} s"
    )
    topics = Table(title="topics", show_edge=False)
    for col, just in [("topic", "left"), ("samples", "right"), ("rate [Hz]", "right"),
                      ("fields", "right")]:
        topics.add_column(col, justify=just)
    for key, t in summary["topics"].items():
        topics.add_row(key, str(t["n_samples"]), f"{t['rate']:.1f}", str(t["fields"]))
    console.print(topics)
    chans = Table(title="standard channels", show_edge=False)
    chans.add_column("channel")
    chans.add_column("from")
    for name, src in summary["channels"].items():
        chans.add_row(name, src)
    console.print(chans)
    segs = Table(title="proposed segments", show_edge=False)
    for col, just in [("t_start [s]", "right"), ("t_end [s]", "right"), ("label", "left"),
                      ("score", "right")]:
        segs.add_column(col, justify=just)
    for s in summary["segments"]:
        segs.add_row(f"{s['t_start']:.3f}", f"{s['t_end']:.3f}", s["label"],
                     "" if s["score"] is None else f"{s['score']:.3g}")
    console.print(segs if summary["segments"] else "no segments proposed")
