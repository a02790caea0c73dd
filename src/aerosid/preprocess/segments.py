"""Segments of a flight record: time windows, flight-mode runs, excitation manoeuvres.

A :class:`Segment` is a time window with a label; ``segment.apply(data)``
slices a :class:`~aerosid.data.FlightData` to it. Three ways to get them:

* :func:`time_window` — by hand;
* :func:`segments_by_value` — runs of constant value of a discrete channel
  (``mode``, ``vtol_state``), e.g. the fixed-wing parts of a VTOL flight;
* :func:`detect_excitation` — proposed identification manoeuvres: intervals
  where the *input energy* (the short-time mean square of an input's deviation
  from its slowly varying trim) rises ``threshold`` times above its surrounding
  level (the running median of that energy over a longer window).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter, uniform_filter1d

from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError
from aerosid.preprocess._checks import positive

__all__ = ["Segment", "detect_excitation", "segments_by_value", "time_window"]


@dataclass(frozen=True)
class Segment:
    """A time window [t_start, t_end] (s) with a label and, for proposals, a score.

    ``score`` is the mean ratio of input energy to its surrounding level for
    :func:`detect_excitation` (NaN otherwise).
    """

    t_start: float
    t_end: float
    label: str = ""
    score: float = float("nan")

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def apply(self, data: FlightData) -> FlightData:
        """``data`` sliced to this window (inclusive)."""
        return data.slice(self.t_start, self.t_end)

    def to_dict(self) -> dict:
        return {"t_start": self.t_start, "t_end": self.t_end, "label": self.label,
                "score": None if np.isnan(self.score) else self.score}


def time_window(t_start: float, t_end: float, label: str = "") -> Segment:
    """A segment from ``t_start`` to ``t_end`` [s]."""
    if not t_end > t_start:
        raise OptionError(f"time_window: t_end ({t_end}) must be after t_start ({t_start})")
    return Segment(float(t_start), float(t_end), label)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def segments_by_value(data: FlightData, channel: str, *, values: Sequence[float] | None = None,
                      labels: dict | None = None, min_duration: float = 0.0) -> list[Segment]:
    """Runs of constant value of a discrete channel.

    Parameters
    ----------
    data : FlightData
    channel : str
        E.g. ``'mode'`` or ``'vtol_state'`` (4 = fixed wing).
    values : sequence of float, optional
        Keep only runs of these values.
    labels : mapping value -> str, optional
        Label of each value (default ``'<channel> = <value>'``).
    min_duration : float
        Drop runs shorter than this [s].
    """
    v = data[channel]
    t = data.time
    out = []
    for value in np.unique(v):
        if values is not None and value not in values:
            continue
        for i, j in _runs(v == value):
            if t[j] - t[i] >= min_duration and j > i:
                name = (labels or {}).get(value, f"{channel} = {value:g}")
                out.append(Segment(float(t[i]), float(t[j]), name))
    return sorted(out, key=lambda s: s.t_start)


def detect_excitation(
    data: FlightData,
    inputs: Sequence[str] = ("da", "de", "dr"),
    *,
    window: float = 0.5,
    trim_window: float = 10.0,
    background: float = 20.0,
    threshold: float = 4.0,
    min_duration: float = 1.0,
    pad: float = 0.5,
    merge_gap: float = 2.0,
    floor: float = 0.01,
) -> list[Segment]:
    """Propose excitation manoeuvres: input energy above its surrounding level.

    For each input u: the trim ū is a running median over ``trim_window``; the
    energy E(t) is the running mean of (u − ū)² over ``window``; the surrounding
    level L(t) is the running median of E over ``background``, floored at
    ``floor`` times the largest energy of that input (so that sensor noise on an
    otherwise constant input is not proposed). Samples
    with E > ``threshold`` · L form candidate intervals, which are padded by
    ``pad``, merged when they overlap or are less than ``merge_gap`` apart (over
    all inputs) and kept when at least ``min_duration`` long.

    Parameters
    ----------
    data : FlightData
        Uniformly sampled (after :func:`aerosid.preprocess.align`).
    inputs : sequence of str
        Input channels searched; those absent from ``data`` are skipped (at least
        one must be present).
    window, trim_window, background, min_duration, pad, merge_gap : float
        [s].
    threshold : float
        Energy ratio.
    floor : float
        Lowest surrounding level, as a fraction of the input's largest energy.

    Returns
    -------
    list of Segment
        Labelled with the input(s) excited (the one with the largest energy ratio
        first), scored by the mean energy ratio of the leading input.
    """
    for name, val in (("window", window), ("trim_window", trim_window),
                      ("background", background), ("threshold", threshold)):
        positive(val, "detect_excitation", name)
    present = [u for u in inputs if u in data]
    if not present:
        raise ChannelError(
            f"detect_excitation: none of the inputs {list(inputs)} is in the data; channels: "
            f"{', '.join(data.names)}"
        )
    t = data.time
    dt = data.dt

    def samples(seconds):
        return max(1, int(round(seconds / dt)) | 1)

    ratios = {}
    for u in present:
        x = data[u]
        trim = median_filter(x, size=samples(trim_window), mode="nearest")
        energy = uniform_filter1d((x - trim) ** 2, samples(window), mode="nearest")
        level = median_filter(energy, size=samples(background), mode="nearest")
        lowest = max(floor * float(energy.max()), 1e-300)
        ratios[u] = energy / np.maximum(level, lowest)
    active = np.zeros(t.size, bool)
    for r in ratios.values():
        active |= r > threshold
    grow = int(round(pad / dt))
    if grow:
        active = uniform_filter1d(active.astype(float), 2 * grow + 1, mode="constant") > 0
    for i, j in _runs(~active):
        if 0 < i and j < t.size - 1 and t[j] - t[i] < merge_gap:
            active[i:j + 1] = True
    out = []
    for i, j in _runs(active):
        if t[j] - t[i] < min_duration:
            continue
        mean_ratio = {u: float(np.mean(r[i:j + 1])) for u, r in ratios.items()}
        ranked = sorted((u for u in present if np.any(ratios[u][i:j + 1] > threshold)),
                        key=lambda u: -mean_ratio[u])
        out.append(Segment(float(t[i]), float(t[j]), "excitation: " + ", ".join(ranked),
                           mean_ratio[ranked[0]]))
    return out
