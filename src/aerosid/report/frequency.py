"""Figures of frequency-domain identification: Bode and coherence, fits, estimate histories.

* :func:`plot_bode` — magnitude [dB], phase [deg] and coherence of every
  output/input pair of a :class:`~aerosid.estimation.frequency.FrequencyResponse`,
  with the ±2σ random-error band and, optionally, an identified transfer function.
* :func:`plot_fd_fit` — magnitudes of the measured and model output transforms of a
  frequency-domain output-error fit (SIDPAC example 7.1's figure).
* :func:`plot_transfer_check` — the time-domain check of a transfer function:
  simulated against measured output, with R².
* :func:`plot_estimate_history` — real-time estimates with ±2σ against time.

Figures are matplotlib ``Figure`` objects on the Agg canvas (pyplot is never
imported); write them with :func:`aerosid.report.figures.save_figure` (atomic).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_bode", "plot_estimate_history", "plot_fd_fit", "plot_transfer_check"]


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(left=0.8 / width, right=1 - 0.2 / width, top=1 - 0.75 / height,
                        bottom=0.5 / height, hspace=0.15, wspace=0.3)
    return fig


def plot_bode(response, *, model=None, title: str | None = None) -> Figure:
    """Bode plot (magnitude, phase) and coherence, one column per output/input pair.

    Parameters
    ----------
    response : FrequencyResponse
    model : TransferFunctionResult, optional
        Its response is drawn over the pair ``model.output / model.input``.
    title : str, optional
    """
    pairs = [(o, u) for o in response.outputs for u in response.inputs]
    fig = _figure(3.6 * len(pairs) + 0.6, 6.5)
    axes = fig.subplots(3, len(pairs), sharex=True, squeeze=False)
    f = response.frequency
    mag, phase = response.magnitude_db, response.phase_deg
    for c, (o, u) in enumerate(pairs):
        i, j = response.outputs.index(o), response.inputs.index(u)
        H, coh, err = response.pair(o, u)
        m, ph = mag[:, i, j], phase[:, i, j]
        band = 20 * np.log10(1 + 2 * np.clip(err, 0, 0.99))
        axm, axp, axc = axes[:, c]
        axm.fill_between(f, m - band, m + band, color="C0", alpha=0.2, lw=0, label="±2σ")
        axm.semilogx(f, m, "C0", lw=1.2, label="data")
        axp.fill_between(f, ph - np.degrees(2 * err), ph + np.degrees(2 * err), color="C0",
                         alpha=0.2, lw=0)
        axp.semilogx(f, ph, "C0", lw=1.2)
        axc.semilogx(f, coh, "C2", lw=1.2)
        axc.axhline(0.6, color="0.5", lw=0.8, ls=":")
        if model is not None and (model.output, model.input) == (o, u):
            w = 2j * np.pi * f
            Hm = np.polyval(model.numerator, w) / np.polyval(model.denominator, w) * np.exp(
                -w * model.delay)
            axm.semilogx(f, 20 * np.log10(np.abs(Hm)), "C3--", lw=1.2, label="model")
            pm = np.degrees(np.unwrap(np.angle(Hm)))
            pm += 360 * np.round((np.nanmean(ph) - pm.mean()) / 360)
            axp.semilogx(f, pm, "C3--", lw=1.2)
        axm.set_title(f"{o} / {u}", fontsize=9)
        axm.set_ylabel("magnitude [dB]", fontsize=8)
        axp.set_ylabel("phase [deg]", fontsize=8)
        axc.set_ylabel("coherence", fontsize=8)
        axc.set_ylim(0, 1.05)
        axc.set_xlabel("frequency [Hz]", fontsize=8)
        axm.legend(fontsize=7, loc="best")
        for ax in (axm, axp, axc):
            ax.grid(True, which="both", alpha=0.3)
            ax.tick_params(labelsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_fd_fit(result, *, title: str | None = None) -> Figure:
    """|measured| and |model| output transforms against frequency, one panel per output."""
    ny = len(result.outputs)
    nf = result.frequency.size
    fig = _figure(6.0, 1.4 * ny + 0.9)
    axes = fig.subplots(ny, 1, sharex=True, squeeze=False)[:, 0]
    for k, (ax, name) in enumerate(zip(axes, result.outputs, strict=True)):
        for m in range(result.measured.shape[0] // nf):
            sl = slice(m * nf, (m + 1) * nf)
            ax.plot(result.frequency, np.abs(result.measured[sl, k]), "C0",
                    lw=1.2, label="data" if m == 0 else None)
            ax.plot(result.frequency, np.abs(result.fitted[sl, k]), "C3--",
                    lw=1.2, label="model" if m == 0 else None)
        ax.set_ylabel(f"|{name}|", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("frequency [Hz]", fontsize=8)
    fig.suptitle(title or f"{result.method}: frequency-domain fit", fontsize=10)
    return fig


def plot_transfer_check(result, *, title: str | None = None) -> Figure:
    """Time-domain check of a transfer function: measured and simulated output, residual."""
    fig = _figure(6.5, 4.2)
    ax, axr = fig.subplots(2, 1, sharex=True)
    t = result.time
    ax.plot(t, result.measured, "C0", lw=1.0, label="data")
    ax.plot(t, result.simulated, "C3--", lw=1.0, label=f"model (R² {100 * result.r2:.2f} %)")
    ax.set_ylabel(result.output, fontsize=8)
    ax.legend(fontsize=7)
    axr.plot(t, result.measured - result.simulated, "C7", lw=0.8)
    axr.set_ylabel("residual", fontsize=8)
    axr.set_xlabel("time [s]", fontsize=8)
    for a in (ax, axr):
        a.grid(True, alpha=0.3)
        a.tick_params(labelsize=7)
    fig.suptitle(title or f"{result.method}: {result.output}/{result.input}", fontsize=10)
    return fig


def plot_estimate_history(result, *, truth: Mapping[str, float] | None = None,
                          title: str | None = None) -> Figure:
    """Real-time estimates against time with ±2σ bands (and true values when known)."""
    p = len(result.names)
    fig = _figure(6.0, 1.5 * p + 0.9)
    axes = fig.subplots(p, 1, sharex=True, squeeze=False)[:, 0]
    for k, (ax, name) in enumerate(zip(axes, result.names, strict=True)):
        e, s = result.estimates[:, k], result.std[:, k]
        ax.fill_between(result.time, e - 2 * s, e + 2 * s, color="C0", alpha=0.2, lw=0,
                        label="±2σ")
        ax.plot(result.time, e, "C0.-", lw=1.0, ms=3, label="estimate")
        if truth and name in truth:
            ax.axhline(truth[name], color="C3", ls="--", lw=1.0, label="truth")
        ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("time [s]", fontsize=8)
    fig.suptitle(title or f"real-time estimates of {result.output}", fontsize=10)
    return fig
