"""Root-locus figures of the airship's linear models (airship study figs. 3.4, 3.7, 3.8).

Each figure shows the eigenvalues of the longitudinal and lateral-directional models
of an :class:`aerosid.analysis.airship.AirshipSweep` in the complex plane, one marker
colour per swept value (speed [m/s], heaviness B/G or CG height z_CG [m]), first and
last value labelled. Drawn on the Agg canvas; save with
:func:`aerosid.report.figures.save_figure`.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_airship_root_loci"]


def plot_airship_root_loci(sweep, *, swept: str = "u0", label: str | None = None,
                           title: str | None = None) -> Figure:
    """Longitudinal and lateral root loci of ``sweep`` over the condition ``swept``.

    Parameters
    ----------
    sweep : AirshipSweep
    swept : str
        Key of ``sweep.conditions`` used for the colour scale (``'u0'``, ``'heaviness'``,
        ``'z_cg'``).
    label : str, optional
        Colour-bar label (default: the key).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if swept not in sweep.conditions:
        from aerosid.errors import OptionError

        raise OptionError(f"plot_airship_root_loci: swept must be one of "
                          f"{list(sweep.conditions)}, got {swept!r}")
    values = np.asarray(sweep.conditions[swept])
    fig = Figure(figsize=(10.0, 4.2))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for ax, which in zip(axes, ("longitudinal", "lateral"), strict=True):
        lam = sweep.eigenvalues(which)
        for j in range(lam.shape[1]):
            sc = ax.scatter(lam[:, j].real, lam[:, j].imag, c=values, cmap="viridis", s=14,
                            marker="x")
        for k in (0, -1):
            for z in lam[k]:
                if z.imag >= 0:
                    ax.annotate(f"{values[k]:.3g}", (z.real, z.imag), fontsize=7,
                                textcoords="offset points", xytext=(3, 3))
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("real axis [1/s]")
        ax.set_ylabel("imaginary axis [rad/s]")
        ax.set_title(f"{which} ({', '.join(m.name for m in sweep.modes(0, which).modes)})",
                     fontsize=8)
    fig.colorbar(sc, ax=list(axes), label=label or swept)
    if title:
        fig.suptitle(title)
    return fig
