"""Figure of an aligned flight log with its proposed segments (``aerosid inspect LOG --plot``).

One panel per channel (angles, rates and controls in degrees where
:func:`~aerosid.report.series.display_unit` says so), shaded spans for the
segments (excitation proposals and flight-mode runs), written atomically with
:func:`~aerosid.report.figures.save_figure`.
"""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.figure import Figure

from aerosid.data import FlightData
from aerosid.report.figures import save_figure
from aerosid.report.series import display_unit

__all__ = ["DEFAULT_LOG_CHANNELS", "plot_log"]

#: channels drawn when none are named (those present)
DEFAULT_LOG_CHANNELS = ("p", "q", "r", "ax", "ay", "az", "phi", "theta", "V", "da", "de", "dr",
                        "dt", "vtol_state", "mode")


def plot_log(data: FlightData, segments: Sequence, path, *,
             channels: Sequence[str] | None = None, dpi: int = 100):
    """Draw ``channels`` of ``data`` with ``segments`` marked; write the figure to ``path``.

    Excitation proposals are shaded; mode and state runs are dashed lines at
    their starts, labelled above the top panel.

    Parameters
    ----------
    data : FlightData
        Aligned log (:func:`aerosid.preprocess.align`).
    segments : sequence of Segment
        Shaded in the background, labelled in the top panel.
    path : str or Path
        Output file (format from the extension, e.g. ``.png``).
    channels : sequence of str, optional
        Default: those of :data:`DEFAULT_LOG_CHANNELS` present in ``data``.
    """
    names = [n for n in (channels or DEFAULT_LOG_CHANNELS) if n in data]
    if not names:
        names = list(data.names[:10])
    fig = Figure(figsize=(10, 1.3 * len(names) + 0.8), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    colours = ["tab:orange", "tab:green", "tab:purple", "tab:red"]
    for ax, name in zip(axes, names, strict=True):
        factor, unit = display_unit(name, {name: data.channel(name).unit})
        ax.plot(data.time, data[name] * factor, lw=0.8)
        ax.set_ylabel(f"{name} [{unit}]" if unit else name, fontsize=8)
        ax.tick_params(labelsize=7)
        for k, seg in enumerate(segments):
            if seg.label.startswith("excitation"):
                ax.axvspan(seg.t_start, seg.t_end, color=colours[k % len(colours)], alpha=0.2,
                           lw=0)
            else:
                ax.axvline(seg.t_start, color="0.5", lw=0.6, ls="--")
    for k, seg in enumerate(segments):
        excitation = seg.label.startswith("excitation")
        axes[0].text(seg.t_start, 1.02 + (0.0 if excitation else 0.25), seg.label,
                     transform=axes[0].get_xaxis_transform(), fontsize=7,
                     color=colours[k % len(colours)] if excitation else "0.3")
    axes[-1].set_xlabel("time since log start [s]")
    fig.suptitle(str(data.metadata.get("source", "")), fontsize=9)
    return save_figure(fig, path, dpi=dpi)
