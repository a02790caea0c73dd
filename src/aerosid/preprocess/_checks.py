"""Front-door validation shared by the preprocessing functions.

Kernels in this package take a uniform sample interval ``dt`` and a 2-D array
``(n_samples, n_channels)``; these helpers turn what a caller passes (a time
vector, a 1-D or 2-D array) into that form, or raise a typed aerosid error that
names the argument at fault and how to fix it.
"""

from __future__ import annotations

import numpy as np

from aerosid.errors import ChannelError, OptionError, TimeVectorError

#: relative tolerance on the sample interval for a time vector to count as uniform
#: (time stamps in text files are rounded: HFB-320 steps 0.09999 s in a 0.1 s grid)
UNIFORM_RTOL = 1e-3


def uniform_dt(time, where: str, *, min_samples: int = 2) -> tuple[np.ndarray, float]:
    """Check that ``time`` is a finite, strictly increasing, uniform grid.

    Returns
    -------
    t : ndarray, shape (n,)
        Time [s] as float64.
    dt : float
        Sample interval [s], ``(t[-1] - t[0]) / (n - 1)``.
    """
    t = np.asarray(time, dtype=np.float64)
    if t.ndim != 1 or t.size < min_samples:
        raise TimeVectorError(
            f"{where}: time must be a 1-D vector of at least {min_samples} samples, "
            f"got shape {t.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise TimeVectorError(f"{where}: time is not finite at sample {bad[0]}")
    d = np.diff(t)
    if np.any(d <= 0.0):
        k = int(np.flatnonzero(d <= 0.0)[0])
        raise TimeVectorError(
            f"{where}: time is not strictly increasing at sample {k + 1} "
            f"({t[k + 1]!r} after {t[k]!r})"
        )
    dt = float((t[-1] - t[0]) / (t.size - 1))
    dev = np.abs(d - dt)
    if np.any(dev > UNIFORM_RTOL * dt):
        k = int(np.argmax(dev))
        raise TimeVectorError(
            f"{where}: time must be uniformly sampled (mean dt = {dt:g} s, but the step "
            f"after sample {k} is {d[k]:g} s); resample first, e.g. FlightData.resample(dt)"
        )
    return t, dt


def as_columns(values, n: int, where: str, name: str = "values") -> tuple[np.ndarray, bool]:
    """``values`` of shape (n,) or (n, m) as a float64 (n, m) array; True if it was 1-D."""
    v = np.asarray(values, dtype=np.float64)
    one_d = v.ndim == 1
    if one_d:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] != n:
        raise ChannelError(
            f"{where}: {name} must have shape (n,) or (n, m) with n = {n} samples "
            f"(one row per time sample), got {np.shape(values)}"
        )
    bad = ~np.isfinite(v)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ChannelError(
            f"{where}: {name} column {col} is not finite at sample {row}; "
            "fill or cut the gap before preprocessing"
        )
    return v, one_d


def shaped(v: np.ndarray, one_d: bool) -> np.ndarray:
    """Undo :func:`as_columns`: return 1-D when the input was 1-D."""
    return v[:, 0] if one_d else v


def positive(value, where: str, name: str) -> float:
    """A positive, finite float option."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{where}: {name} must be a positive number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise OptionError(f"{where}: {name} must be positive and finite, got {value!r}")
    return x


def choice(value, table, where: str, name: str):
    """Look ``value`` up in a strategy table, naming the allowed keys when it is absent."""
    try:
        return table[value]
    except (KeyError, TypeError):
        allowed = ", ".join(repr(k) for k in table)
        raise OptionError(f"{where}: {name} must be one of {allowed}, got {value!r}") from None


def replace_columns(data, names, new_values: np.ndarray, note: str):
    """New FlightData with columns ``names`` set to ``new_values`` (n, len(names)).

    Channel metadata (units, source names) is kept; ``note`` is appended to the
    ``preprocessing`` tuple of the metadata so the processing history travels with
    the data.
    """
    from aerosid.data import FlightData

    values = np.array(data.values)
    for j, name in enumerate(names):
        data.channel(name)  # raises ChannelError naming the available channels
        values[:, data.names.index(name)] = new_values[:, j]
    md = dict(data.metadata)
    md["preprocessing"] = (*md.get("preprocessing", ()), note)
    return FlightData(data.time, values, data.channels, md, data.allow_nonfinite)
