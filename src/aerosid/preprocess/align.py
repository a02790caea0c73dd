"""Alignment of a flight log's asynchronous topics onto one uniform time base.

:func:`align` takes a :class:`~aerosid.io.FlightLog` (topics on their own time
stamps) and returns a :class:`~aerosid.data.FlightData` on the grid
``t0 + k / rate``:

* continuous signals are interpolated linearly; a signal logged faster than the
  new rate is first low-passed without phase shift (Butterworth order 4,
  forward–backward, cut-off 0.4 · rate, i.e. 80 % of the new Nyquist frequency,
  on its own rate after a linear interpolation onto a uniform grid), so nothing
  above the new Nyquist frequency folds back;
* discrete signals (flight mode, VTOL state, flags) are held (zero-order hold:
  the last value logged at or before each grid time; before a topic's first
  sample its first value is held backwards);
* the quaternion is interpolated as a whole: signs are aligned sample to sample
  (``q`` and ``−q`` are one attitude), components are filtered/interpolated and
  renormalised (:func:`~aerosid.preprocess.kinematics.interpolate_quaternion`);
* derived channels (Euler angles, kinematic air data, inertial accelerations)
  are computed afterwards on the grid by
  :func:`~aerosid.preprocess.kinematics.add_kinematics`.

The grid spans the time that every requested continuous signal covers;
samples with repeated or decreasing time stamps are dropped (the later of two
equal stamps is kept) and counted in ``metadata['alignment']``, as is every
choice made here: nothing is resampled silently.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerosid.data import Channel, FlightData
from aerosid.errors import ChannelError, OptionError, TimeVectorError
from aerosid.preprocess.filters import Butterworth
from aerosid.preprocess.kinematics import QUATERNION, add_kinematics, align_hemisphere

__all__ = ["align", "anti_alias_cutoff"]

#: fraction of the new sample rate used as the anti-alias cut-off (0.8 of Nyquist)
CUTOFF_FRACTION = 0.4


def anti_alias_cutoff(rate: float) -> float:
    """Anti-alias cut-off [Hz] used for a new sample rate ``rate`` [Hz]."""
    return CUTOFF_FRACTION * rate


def _increasing(t: np.ndarray, v: np.ndarray):
    """Drop non-finite stamps/values and keep a strictly increasing time vector."""
    ok = np.isfinite(t) & np.all(np.isfinite(v.reshape(t.size, -1)), axis=1)
    t, v = t[ok], v[ok]
    # keep the later sample of equal stamps; drop samples going back in time
    keep = np.ones(t.size, bool)
    if t.size > 1:
        later_max = np.minimum.accumulate(t[::-1])[::-1]   # min of t[k:] for each k
        keep[:-1] = t[:-1] < later_max[1:]
    return t[keep], v[keep], int((~ok).sum() + (~keep).sum())


def _lowpass_onto(grid, t, v, rate):
    """Anti-aliased linear interpolation of v(t) (n, m) onto grid at ``rate``."""
    src_rate = (t.size - 1) / (t[-1] - t[0])
    if src_rate <= rate * 1.05 or t.size < 8:
        return np.column_stack([np.interp(grid, t, v[:, i]) for i in range(v.shape[1])]), False
    tu = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * src_rate)) + 1) / src_rate
    vu = np.column_stack([np.interp(tu, t, v[:, i]) for i in range(v.shape[1])])
    vf = Butterworth(anti_alias_cutoff(rate)).apply(vu, 1.0 / src_rate)
    return np.column_stack([np.interp(grid, tu, vf[:, i]) for i in range(v.shape[1])]), True


def _hold(grid, t, v):
    idx = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, t.size - 1)
    return v[idx]


def align(
    log,
    *,
    channels: Sequence[str] | None = None,
    rate: float | None = None,
    t_start: float | None = None,
    t_end: float | None = None,
    anti_alias: bool = True,
    wind: str = "auto",
) -> FlightData:
    """Put a flight log's channels on one uniform time base.

    Parameters
    ----------
    log : FlightLog
        From :func:`aerosid.read` on a ``.ulg`` / ``.bin`` file.
    channels : sequence of str, optional
        Standard channels (``'p'``, ``'q0'``, ``'alpha'``, …) and/or raw fields
        (``'topic.field'``, ``'topic[1].field'``; raw units, named by their key).
        Default: every standard channel the log can give.
    rate : float, optional
        New sample rate [Hz]; default the rate of the angular-velocity channel
        ``p`` (else the fastest requested continuous signal).
    t_start, t_end : float, optional
        Limits of the grid [s, log time]; default the span every requested
        continuous signal covers.
    anti_alias : bool, default True
        Low-pass signals logged faster than ``rate`` before interpolating.
    wind : {'auto', 'log', 'zero'}
        Wind used for the derived air data (see
        :func:`~aerosid.preprocess.kinematics.add_kinematics`).

    Returns
    -------
    FlightData
        Channels in SI units; each channel's ``source_name`` is its
        ``topic.field``. ``metadata['alignment']`` records the rate, the
        interpolation of each channel (``linear``, ``anti-aliased``,
        ``hold``, ``quaternion``) and the samples dropped.

    Raises
    ------
    ChannelError
        A requested channel is not in the log (naming the topics that would
        have given it).
    TimeVectorError
        The requested signals do not overlap in time.
    """
    names = list(log.channels() if channels is None else channels)
    std = log.standard_channels
    derived = [n for n in names if n in std and not std[n].sources]
    if channels is not None:
        for n in derived:
            if log.source_of(n) is None:
                raise ChannelError(log.missing_message(n))
    needed = [n for n in names if n not in derived]
    for n in derived:
        needed += [d for d in std[n].derived if d not in needed]
    if any(q in needed for q in QUATERNION):
        needed = [n for n in needed if n not in QUATERNION] + list(QUATERNION)
    series = {n: log[n] for n in needed}
    continuous = [n for n, s in series.items() if s.kind != "discrete"]
    if not continuous:
        raise ChannelError(f"{log.source}: align needs at least one continuous channel")
    cleaned, dropped = {}, {}
    for n, s in series.items():
        if n in QUATERNION:
            continue
        t, v, k = _increasing(np.asarray(s.time), np.asarray(s.values))
        cleaned[n] = (t, v)
        if k:
            dropped[n] = k
    if "q0" in series:
        quat = np.column_stack([series[q].values for q in QUATERNION])
        t, v, k = _increasing(np.asarray(series["q0"].time), quat)
        cleaned["quaternion"] = (t, align_hemisphere(v))
        if k:
            dropped["quaternion"] = k
    short = [n for n, (t, _) in cleaned.items() if t.size < 2 and
             (n == "quaternion" or series[n].kind != "discrete")]
    if short:
        raise ChannelError(f"{log.source}: channel(s) {short} have fewer than 2 valid samples")
    if rate is None:
        src = "p" if "p" in cleaned else max(
            (n for n in cleaned if n == "quaternion" or series[n].kind == "continuous"),
            key=lambda n: cleaned[n][0].size / np.ptp(cleaned[n][0]))
        t = cleaned[src][0]
        rate = (t.size - 1) / (t[-1] - t[0])
    if not np.isfinite(rate) or rate <= 0:
        raise OptionError(f"align: rate must be a positive number of Hz, got {rate!r}")
    spans = {n: (t[0], t[-1]) for n, (t, _) in cleaned.items()
             if n == "quaternion" or series[n].kind != "discrete"}
    lo = max(a for a, _ in spans.values())
    hi = min(b for _, b in spans.values())
    if t_start is not None:
        lo = max(lo, float(t_start))
    if t_end is not None:
        hi = min(hi, float(t_end))
    n_grid = int(np.floor((hi - lo) * rate + 1e-9)) + 1 if hi > lo else 0
    if n_grid < 2:
        first = max(spans, key=lambda n: spans[n][0])
        last = min(spans, key=lambda n: spans[n][1])
        raise TimeVectorError(
            f"{log.source}: the requested channels overlap in less than two samples at "
            f"{rate:g} Hz (latest start {spans[first][0]:g} s: {first}; earliest end "
            f"{spans[last][1]:g} s: {last}; window {t_start}–{t_end})"
        )
    grid = lo + np.arange(n_grid) / rate
    cols, chans, how = [], [], {}
    for n in needed:
        if n in QUATERNION:
            continue
        s = series[n]
        t, v = cleaned[n]
        if s.kind == "discrete":
            cols.append(_hold(grid, t, v))
            how[n] = "hold"
        else:
            y, filtered = (_lowpass_onto(grid, t, v[:, None], rate) if anti_alias else
                           (np.interp(grid, t, v)[:, None], False))
            cols.append(y[:, 0])
            how[n] = "anti-aliased" if filtered else "linear"
        chans.append(Channel(n, s.unit, s.source_unit, s.source, s.description))
    if "quaternion" in cleaned:
        t, v = cleaned["quaternion"]
        y, filtered = (_lowpass_onto(grid, t, v, rate) if anti_alias else
                       (np.column_stack([np.interp(grid, t, v[:, i]) for i in range(4)]), False))
        y = y / np.linalg.norm(y, axis=1, keepdims=True)
        for i, q in enumerate(QUATERNION):
            cols.append(y[:, i])
            s = series[q]
            chans.append(Channel(q, s.unit, s.source_unit, s.source, s.description))
            how[q] = "quaternion" + (" (anti-aliased)" if filtered else "")
    meta = {
        "source": log.source,
        "firmware": log.firmware,
        "version": list(log.version) if log.version else None,
        "alignment": {"rate": float(rate), "t_start": float(grid[0]),
                      "anti_alias_cutoff_hz": anti_alias_cutoff(rate) if anti_alias else None,
                      "interpolation": how, "dropped_samples": dropped},
    }
    data = FlightData(grid, np.column_stack(cols), tuple(chans), meta)
    if derived:
        data = add_kinematics(data, names=derived, wind=wind)
        order = [n for n in names] + [n for n in data.names if n not in names]
        data = data.select(order)
    return data
