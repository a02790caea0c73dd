"""Reading the maneuvers of a case: each data file through :func:`aerosid.io.read`.

Each :class:`~aerosid.cases.schema.DataFile` is read with its preset, channel
map, units and MATLAB variable, then cut to its ``t_start``/``t_end`` window.
"""

from __future__ import annotations

from aerosid.data import FlightData
from aerosid.errors import TimeVectorError

__all__ = ["read_case_data"]


def read_case_data(files, *, where=None) -> list[FlightData]:
    """Read the data files ``files`` (DataFile objects), each sliced to its time window.

    ``where`` (a :class:`~aerosid.cases._check.Where`) names the table in errors
    about the time window.
    """
    from aerosid.io import read

    out = []
    for i, f in enumerate(files):
        d = read(f.path, preset=f.preset, channel_map=f.channel_map, units=f.units,
                 variable=f.variable)
        if f.t_start is not None or f.t_end is not None:
            try:
                d = d.slice(f.t_start, f.t_end)
            except TimeVectorError as exc:
                if where is None:
                    raise
                raise where.error(f"files[{i + 1}]", f"{f.path.name}: {exc}") from None
        out.append(d)
    return out
