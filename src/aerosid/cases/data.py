"""Reading the maneuvers of a case: each data file through :func:`aerosid.io.read`.

Each :class:`~aerosid.cases.schema.DataFile` is read with its preset, channel
map, units and MATLAB variable, then cut to its ``t_start``/``t_end`` window
and, when it names ``segments``, split into one maneuver per segment. Every
maneuver carries a label (the file name, ``"<file>:<segment>"``) used in the
fit tables and the report.
"""

from __future__ import annotations

from aerosid.data import FlightData
from aerosid.errors import TimeVectorError

__all__ = ["read_case_data", "read_maneuvers"]


def read_maneuvers(files, *, where=None) -> list[tuple[str, FlightData]]:
    """``(label, maneuver)`` of every data file (and segment) in ``files``.

    ``where`` (a :class:`~aerosid.cases._check.Where`) names the table in errors
    about time windows and segments.
    """
    from aerosid.io import read

    def cut(d, t0, t1, key, f):
        try:
            return d.slice(t0, t1)
        except TimeVectorError as exc:
            if where is None:
                raise
            raise where.error(key, f"{f.path.name}: {exc}") from None

    out = []
    for i, f in enumerate(files):
        d = read(f.path, preset=f.preset, channel_map=f.channel_map, units=f.units,
                 variable=f.variable)
        if f.t_start is not None or f.t_end is not None:
            d = cut(d, f.t_start, f.t_end, f"files[{i + 1}]", f)
        label = f.label or f.path.name
        if not f.segments:
            out.append((label, d))
        for name, t0, t1 in f.segments:
            out.append((f"{label}:{name}", cut(d, t0, t1, f"files[{i + 1}].segments.{name}", f)))
    return out


def read_case_data(files, *, where=None) -> list[FlightData]:
    """The maneuvers of ``files`` (see :func:`read_maneuvers`), without labels."""
    return [d for _, d in read_maneuvers(files, where=where)]
