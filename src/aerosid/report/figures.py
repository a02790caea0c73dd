"""Figures of flight data and results (the only aerosid module that imports matplotlib).

Figures are drawn on the non-interactive Agg canvas (attached per figure, so the
process-wide matplotlib backend of a user's session is left alone; pyplot is never
imported) and written atomically: to
a temporary file in the target folder, then moved into place with
:func:`os.replace`, so a reader never sees a half-written PNG.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerosid.data import FlightData

__all__ = ["plot_channels", "save_figure"]


def save_figure(fig: Figure, path, *, dpi: int = 100) -> Path:
    """Write ``fig`` to ``path`` atomically (format from the extension); return the path."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    FigureCanvasAgg(fig)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".{fmt}",
                               dir=path.parent if str(path.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format=fmt, dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def plot_channels(data: FlightData, path, *, max_rows: int = 10, dpi: int = 100) -> Path:
    """Plot every channel of ``data`` against time, one small panel each, to a PNG.

    Parameters
    ----------
    data : FlightData
        The maneuver; values are plotted in their stored SI units (labelled).
    path : str or Path
        Output image (``.png``).
    max_rows : int, default 10
        Panels per column of the grid; further channels go into more columns.
    dpi : int, default 100
        Resolution.

    Returns
    -------
    Path
        The file written.
    """
    n = max(len(data.channels), 1)
    ncols = math.ceil(n / max_rows)
    nrows = min(n, max_rows)
    fig = Figure(figsize=(4.5 * ncols, 1.4 * nrows + 0.8), layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    for k, ax in enumerate(axes.T.flat):
        if k >= len(data.channels):
            ax.set_visible(False)
            continue
        ch = data.channels[k]
        ax.plot(data.time, data.values[:, k], lw=0.8)
        ax.set_ylabel(f"{ch.name} [{ch.unit}]" if ch.unit else ch.name, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    src = data.metadata.get("source", "")
    fig.suptitle(Path(str(src)).name if src else "flight data", fontsize=10)
    return save_figure(fig, path, dpi=dpi)
