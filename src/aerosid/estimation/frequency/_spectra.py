"""Front door shared by the frequency-domain estimators: frequency grids and transforms.

Every frequency-domain estimator works on the finite Fourier transforms of
perturbation signals: each channel of each maneuver has the straight line
through its first and last samples removed (SIDPAC ``zep``: trim values, biases
and the end-point step drop out, so no bias parameters are needed) and is
transformed with :func:`aerosid.preprocess.fourier_transform` at the analysis
frequencies. The zero frequency is not allowed: it carries exactly the trim and
bias information that the detrend removed. Several maneuvers contribute their
frequencies one after the other (data partitioning in the frequency domain).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError
from aerosid.preprocess.fourier import endpoint_detrend, fourier_transform

DETRENDS = ("endpoints", "none")


def frequency_grid(where: str, frequency=None, band=None, spacing=None) -> np.ndarray:
    """The analysis frequencies [Hz]: ``frequency`` or ``band = (lo, hi)`` with ``spacing``.

    Raises
    ------
    OptionError
        Both or neither given, a non-positive frequency, fewer than 2 frequencies.
    """
    if (frequency is None) == (band is None):
        raise OptionError(f"{where}: give either frequency=[...] (Hz) or band=(lo, hi) "
                          "with spacing= (Hz)")
    if band is not None:
        try:
            lo, hi = (float(b) for b in band)
        except (TypeError, ValueError):
            raise OptionError(f"{where}: band must be (lo, hi) in Hz, got {band!r}") from None
        if spacing is None or not np.isfinite(spacing) or spacing <= 0:
            raise OptionError(f"{where}: band needs a positive spacing= in Hz, got {spacing!r}")
        if not lo < hi:
            raise OptionError(f"{where}: band must have lo < hi, got {band!r}")
        n = int(np.floor((hi - lo) / spacing + 1e-9)) + 1
        f = lo + spacing * np.arange(n)
    else:
        if spacing is not None:
            raise OptionError(f"{where}: spacing applies to band=, not to frequency=")
        f = np.atleast_1d(np.asarray(frequency, dtype=np.float64))
    if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)):
        raise OptionError(f"{where}: need at least 2 finite analysis frequencies, got {f!r}")
    if np.any(f <= 0):
        raise OptionError(
            f"{where}: frequencies must be > 0 Hz (the zero frequency carries the trim "
            "and bias values that the frequency-domain methods remove)")
    return f


def channel_names(model_names: Sequence[str], channels, where: str) -> list[str]:
    """Data channels of ``model_names``: ``channels[name]`` where given, else the name."""
    channels = dict(channels or {})
    unknown = sorted(set(channels) - set(model_names))
    if unknown:
        raise OptionError(f"{where}: channels maps unknown model names {unknown}")
    return [str(channels.get(n, n)) for n in model_names]


def maneuvers(data, where: str) -> list[FlightData]:
    """``data`` as a non-empty list of uniformly sampled FlightData."""
    seq = [data] if isinstance(data, FlightData) else list(data) if isinstance(
        data, Sequence) else None
    if not seq or not all(isinstance(d, FlightData) for d in seq):
        raise OptionError(f"{where}: data must be a FlightData or a sequence of them")
    return seq


def transforms(data: Sequence[FlightData], names: Sequence[str], f: np.ndarray, *,
               detrend: str, where: str, columns=None) -> np.ndarray:
    """Fourier transforms of ``names`` (or of ``columns(d)``) stacked over maneuvers.

    Returns
    -------
    ndarray of complex, shape (len(data) * nf, n_channels)
    """
    if detrend not in DETRENDS:
        raise OptionError(f"{where}: detrend must be one of {DETRENDS}, got {detrend!r}")
    out = []
    for k, d in enumerate(data):
        if columns is None:
            missing = [n for n in names if n not in d]
            if missing:
                raise ChannelError(f"{where}: maneuver {k + 1} has no channel(s) {missing}; "
                                   f"channels: {', '.join(d.names)}")
            v = d.matrix(list(names))
        else:
            v = columns(d)
        if 0.5 / d.dt < f.max():
            raise OptionError(f"{where}: maneuver {k + 1} is sampled at {1 / d.dt:g} Hz; "
                              f"{f.max():g} Hz is above its Nyquist frequency")
        if detrend == "endpoints":
            v = endpoint_detrend(v)
        out.append(fourier_transform(d.time, v, f))
    return np.concatenate(out, axis=0)
