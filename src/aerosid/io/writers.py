"""Writers of flight data: CSV that :func:`aerosid.io.read_csv` reads back losslessly.

The file has a header row of channel names (``time`` first), a second row of
SI units (``s`` for time; empty for dimensionless channels) and one row per
sample, each value in the shortest form that reads back as the same float64
(``repr``: ``0.1``, not ``0.10000000000000001``). Files are written atomically
(temporary file, then ``os.replace``).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import ChannelError
from aerosid.io.results import write_text

__all__ = ["flight_data_csv", "write_csv"]


def flight_data_csv(data: FlightData, *, channels=None) -> str:
    """CSV text of ``data`` (header of names, row of SI units, shortest round-trip values).

    Parameters
    ----------
    data : FlightData
    channels : sequence of str, optional
        Channels to write, in this order (default all).

    Returns
    -------
    str
    """
    names = list(data.names if channels is None else channels)
    missing = [n for n in names if n not in data]
    if missing:
        raise ChannelError(f"write_csv: channel(s) {missing} not in the data "
                           f"(channels: {', '.join(data.names)})")
    if "time" in names:
        raise ChannelError("write_csv: a channel named 'time' would clash with the time column")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["time", *names])
    w.writerow(["s", *(data.channel(n).unit for n in names)])
    values = np.column_stack([data.time, data.matrix(names)]) if names else data.time[:, None]
    for row in values:
        w.writerow([repr(v) for v in row.tolist()])
    return buf.getvalue()


def write_csv(path, data: FlightData, *, channels=None) -> Path:
    """Write ``data`` to the CSV file ``path`` atomically; returns the path.

    See :func:`flight_data_csv` for the layout.
    """
    return write_text(path, flight_data_csv(data, channels=channels))
