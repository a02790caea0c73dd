"""What the report's figures show, without matplotlib: display units, residual statistics,
spectra and decade labels.

Used by the report's vector figures (:mod:`aerosid.report.svgfigures`) and the regression
and flight-log figures, so that ``aerosid run`` computes the figures'
data (:func:`aerosid.report.html.figure_data`) and draws its report without importing
matplotlib.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ACCEL_NAMES", "ANGLE_NAMES", "RATE_NAMES", "column", "decade_label",
           "display_unit", "residual_statistics", "result_spectra", "signal_label"]

#: data channels shown in degrees (value × 180/π): angles, control deflections
ANGLE_NAMES = frozenset({"alpha", "beta", "theta", "phi", "psi", "gamma", "chi", "mu",
                         "de", "da", "dr", "dele", "dail", "drud", "dsp", "df", "ih", "dlf",
                         "delta_e", "delta_a", "delta_r", "elevator", "aileron", "rudder"})
#: angular rates (deg/s) and angular accelerations (deg/s²)
RATE_NAMES = frozenset({"p", "q", "r", "alpha_dot", "beta_dot", "phi_dot", "theta_dot",
                        "psi_dot"})
ACCEL_NAMES = frozenset({"pdot", "qdot", "rdot", "p_dot", "q_dot", "r_dot"})
_SI = {"V": "m/s", "u": "m/s", "v": "m/s", "w": "m/s", "ax": "m/s²", "ay": "m/s²",
       "az": "m/s²", "thrust": "N", "h": "m"}


def column(a, j: int) -> np.ndarray:
    """Column ``j`` of a 2-D array of channels, or the 1-D array itself (one channel)."""
    a = np.asarray(a)
    return a if a.ndim == 1 else a[:, j]


def display_unit(name: str, units=None) -> tuple[float, str]:
    """Scale and unit label used to plot the signal ``name`` (angles in degrees).

    ``units`` (mapping name -> SI unit label) overrides the built-in guesses; a
    unit of ``'rad'``, ``'rad/s'`` or ``'rad/s^2'`` is shown in degrees.
    """
    unit = (units or {}).get(name)
    if unit is not None:
        conv = {"rad": "deg", "rad/s": "deg/s", "rad/s^2": "deg/s²", "rad/s²": "deg/s²"}
        return (180.0 / math.pi, conv[unit]) if unit in conv else (1.0, unit)
    base = name.split("@")[0]
    if base in ANGLE_NAMES:
        return 180.0 / math.pi, "deg"
    if base in RATE_NAMES:
        return 180.0 / math.pi, "deg/s"
    if base in ACCEL_NAMES:
        return 180.0 / math.pi, "deg/s²"
    return 1.0, _SI.get(base, "")


def signal_label(name: str, units=None) -> str:
    """``name [unit]`` in display units (:func:`display_unit`), or ``name`` without a unit."""
    _, u = display_unit(name, units)
    return f"{name} [{u}]" if u else name


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def decade_label(value: float, _pos=None) -> str:
    """``10ⁿ`` for a power of ten (other values: ``%g``)."""
    if value <= 0:
        return ""
    e = math.log10(value)
    return f"10{str(round(e)).translate(_SUPERSCRIPT)}" if abs(e - round(e)) < 1e-9 \
        else f"{value:g}"


def residual_statistics(result, *, max_lag: int | None = None) -> dict:
    """Whiteness statistics of maneuver 1's residuals, per output (JSON-ready).

    Returns
    -------
    dict
        ``{"band": b, "outputs": {name: {"rho": [...], "pvalue": p}}}``: the
        autocorrelation at lags 0 … L (L = ``max_lag`` or min(50, n/5)), the 95 %
        white-noise band ±b and the Ljung–Box p-value over min(20, L) lags.
    """
    from aerosid.validation.residuals import autocorrelation, ljung_box, whiteness_band

    E = result.maneuvers[0].residuals
    n = E.shape[0]
    lag = max_lag if max_lag is not None else max(1, min(50, n // 5))
    return {"band": float(whiteness_band(n)),
            "outputs": {o: {"rho": autocorrelation(E[:, i], lag).tolist(),
                            "pvalue": float(ljung_box(E[:, i], min(20, lag)).pvalue)}
                        for i, o in enumerate(result.outputs)}}


def result_spectra(result, *, units=None) -> dict:
    """Welch PSDs of maneuver 1's signals in display units (JSON-ready).

    Returns
    -------
    dict
        name -> ``{"frequency": [...], "input": [...]}`` for an input,
        ``{"frequency", "measured", "model"}`` for an output [unit²/Hz].
    """
    from aerosid.preprocess.spectra import psd

    m = result.maneuvers[0]
    out = {}
    for k, name in enumerate(result.inputs):
        s, _ = display_unit(name, units)
        sp = psd(m.time, s * m.inputs[:, k])
        out[name] = {"frequency": sp.frequency.tolist(), "input": sp.density.tolist()}
    for i, name in enumerate(result.outputs):
        s, _ = display_unit(name, units)
        sp = psd(m.time, s * m.measured[:, i])
        model = psd(m.time, s * m.simulated[:, i])
        out[name] = {"frequency": sp.frequency.tolist(), "measured": sp.density.tolist(),
                     "model": model.density.tolist()}
    return out
