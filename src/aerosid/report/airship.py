"""Figures of the airship's linear models: root loci (airship study figs. 3.4, 3.7, 3.8)
and the a priori model against the identified one (chapter 6).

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

__all__ = ["plot_a_priori_comparison", "plot_airship_root_loci"]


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


def plot_a_priori_comparison(prior, values, std, names, *, k: float = 3.0,
                             title: str = "a priori vs identified") -> Figure:
    """Identified derivatives with ±k Cramér–Rao bars against the a priori model.

    Each derivative is drawn normalised by the magnitude of its a priori value
    (a priori = ±1), so derivatives of different units share one axis (linear within ±2,
    logarithmic beyond).

    Parameters
    ----------
    prior, values, std : mapping of str to float
        A priori values, estimates and their Cramér–Rao std (SI units).
    names : sequence of str
        The derivatives to show, in order.
    k : float
        Width of the bars in std.
    """
    names = list(names)
    scale = np.array([abs(prior[n]) or 1.0 for n in names])
    ref = np.array([prior[n] for n in names]) / scale
    est = np.array([values[n] for n in names]) / scale
    err = k * np.array([std[n] for n in names]) / scale
    fig = Figure(figsize=(max(6.0, 0.45 * len(names) + 2.0), 4.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(names))
    ax.plot(x, ref, "s", color="0.3", label="a priori (linearised model)")
    ax.errorbar(x, est, yerr=err, fmt="o", color="C0", capsize=3,
                label=f"identified ± {k:g} Cramér–Rao bounds")
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.set_yscale("symlog", linthresh=2.0)   # poorly determined derivatives stay readable
    ax.set_xticks(x, names, rotation=45, ha="right")
    ax.set_ylabel("derivative / |a priori value| (symlog)")
    ax.set_title(title)
    ax.legend(fontsize="small")
    fig.tight_layout()
    return fig
