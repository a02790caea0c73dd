"""FlightData: one maneuver of recorded flight data.

A :class:`FlightData` holds a float64 time vector, strictly increasing, and named
channels in SI units and radians, stored column-wise in one read-only array of
shape ``(n_samples, n_channels)``. It is immutable: every operation (slicing,
selection, resampling, adding channels) returns a new object. A multi-maneuver
data set is simply a list of FlightData.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.errors import ChannelError, OptionError, SamplingError, TimeVectorError

__all__ = [
    "GAP_FACTOR",
    "JITTER_TOL",
    "Channel",
    "FlightData",
    "StepDefect",
    "check_uniform_time",
    "frozen_array",
    "step_defect",
    "time_defect",
]

#: A sample interval longer than ``GAP_FACTOR`` times the median interval is a gap.
GAP_FACTOR = 1.5
#: Largest deviation of a sample interval from the median interval, relative to the
#: median, that still counts as a uniform step (0.1 %: the HFB-320 reference data,
#: stored with 7 significant digits, deviate by 1e-4).
JITTER_TOL = 1e-3


@dataclass(frozen=True)
class Channel:
    """Metadata of one channel.

    Attributes
    ----------
    name : str
        Channel name used throughout aerosid (``'alpha'``, ``'q'``, ``'de'``).
    unit : str
        SI unit of the stored values (``'rad'``, ``'m/s'``).
    source_unit : str
        Unit in the source file before conversion.
    source_name : str
        Name or column of the channel in the source file.
    description : str
        Free text.
    """

    name: str
    unit: str = ""
    source_unit: str = ""
    source_name: str = ""
    description: str = ""


def time_defect(t: np.ndarray) -> tuple[str, int] | None:
    """First defect of a 1-D time vector, or None when finite and strictly increasing.

    Returns ``('not finite', i)``, ``('duplicate' | 'decreasing', i)`` where sample
    ``i`` is not later than sample ``i − 1``, or ``('span not finite', n − 1)`` when
    ``t[-1] − t[0]`` overflows (so that no step or ``dt`` can be inf). Callers word
    the message (readers name file lines, FlightData names samples).
    """
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        return "not finite", int(bad[0])
    with np.errstate(over="ignore"):  # an overflowing span is reported, not warned about
        dt = np.diff(t)
        span = t[-1] - t[0] if t.size else 0.0
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        k = int(bad[0])
        return ("duplicate" if dt[k] == 0.0 else "decreasing"), k + 1
    if not np.isfinite(span):
        return "span not finite", t.size - 1
    return None


@dataclass(frozen=True)
class StepDefect:
    """The first sample interval that breaks a uniform step (see :func:`step_defect`).

    Attributes
    ----------
    kind : {'gap', 'jitter'}
    index : int
        The interval from sample ``index`` to sample ``index + 1``.
    step : float
        Its length [s].
    median : float
        The median sample interval [s].
    count : int
        How many intervals are defective in the same way.
    """

    kind: str
    index: int
    step: float
    median: float
    count: int

    def describe(self, t: np.ndarray, gap_factor: float, jitter_tol: float) -> str:
        """A message naming the time, the size and the remedy."""
        k, a, b = self.index, float(t[self.index]), float(t[self.index + 1])
        if self.kind == "gap":
            return (f"gap in the time vector: {self.step:g} s from t = {a:g} s to "
                    f"t = {b:g} s (samples {k} and {k + 1}), {self.step / self.median:.4g} "
                    f"times the median step {self.median:g} s ({self.count} gap(s) longer than "
                    f"{gap_factor:g} times the median step); split the record into maneuvers "
                    "with FlightData.split_at_gaps()")
        dev = abs(self.step - self.median) / self.median
        return (f"time step not uniform: the step {self.step:.9g} s at t = {a:g} s (sample "
                f"{k}) deviates {100 * dev:.3g} % from the median step {self.median:g} s "
                f"({self.count} step(s) beyond the tolerance {100 * jitter_tol:g} %); regrid "
                "onto a uniform step with FlightData.regrid()")


def _sampling_options(gap_factor, jitter_tol) -> tuple[float, float]:
    g, j = float(gap_factor), float(jitter_tol)
    if not (math.isfinite(g) and g > 1.0):
        raise OptionError(f"gap_factor must be a finite number above 1, got {gap_factor!r}")
    if not (math.isfinite(j) and 0.0 < j < g - 1.0):
        raise OptionError(f"jitter_tol must be positive and below gap_factor − 1, "
                          f"got {jitter_tol!r}")
    return g, j


def step_defect(t, *, gap_factor: float = GAP_FACTOR,
                jitter_tol: float = JITTER_TOL) -> StepDefect | None:
    """First gap, else the largest jitter, of a finite increasing time vector; None if uniform.

    A *gap* is an interval longer than ``gap_factor`` times the median interval;
    *jitter* is an interval deviating from the median by more than ``jitter_tol``
    times the median.
    """
    gap_factor, jitter_tol = _sampling_options(gap_factor, jitter_tol)
    dt = np.diff(np.asarray(t, dtype=np.float64))
    if dt.size == 0:
        return None
    med = float(np.median(dt))
    gaps = np.flatnonzero(dt > gap_factor * med)
    if gaps.size:
        k = int(gaps[0])
        return StepDefect("gap", k, float(dt[k]), med, int(gaps.size))
    dev = np.abs(dt - med) / med
    k = int(np.argmax(dev))
    if dev[k] > jitter_tol:
        return StepDefect("jitter", k, float(dt[k]), med, int(np.sum(dev > jitter_tol)))
    return None


def check_uniform_time(t, where: str = "time vector", *, gap_factor: float = GAP_FACTOR,
                       jitter_tol: float = JITTER_TOL) -> float:
    """Raise :class:`SamplingError` unless ``t`` has a uniform step; return that step [s].

    The check every integrating method (output error, filter error, data
    compatibility, :func:`aerosid.models.simulate.simulate`) makes before it
    integrates on the sample grid: no gap (an interval over ``gap_factor`` = 1.5
    times the median) and no jitter beyond ``jitter_tol`` = 0.1 % of the median.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s]; not finite or not strictly increasing raises
        :class:`~aerosid.errors.TimeVectorError`.
    where : str
        What to name in the message (the file).

    Returns
    -------
    float
        The median sample interval [s].
    """
    t = _check_time(t, where)
    defect = step_defect(t, gap_factor=gap_factor, jitter_tol=jitter_tol)
    if defect is not None:
        raise SamplingError(f"{where}: {defect.describe(t, gap_factor, jitter_tol)}")
    return float(np.median(np.diff(t)))


def _check_time(time, where: str) -> np.ndarray:
    t = np.asarray(time, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise TimeVectorError(f"{where}: time must be a 1-D vector of at least 2 samples")
    defect = time_defect(t)
    if defect is None:
        return t
    kind, i = defect
    if kind == "not finite":
        raise TimeVectorError(f"{where}: time is not finite at sample {i} (row {i + 1})")
    if kind == "span not finite":
        raise TimeVectorError(f"{where}: the time span {float(t[0])!r} … {float(t[i])!r} s "
                              "overflows (not finite)")
    raise TimeVectorError(
        f"{where}: time is not strictly increasing ({kind} time stamp {float(t[i])!r} "
        f"at sample {i}, row {i + 1}, after {float(t[i - 1])!r})"
    )


def _freeze(value):
    """Read-only copy of metadata: mappings become mapping proxies, lists become tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({str(k): _freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, np.ndarray):
        return frozen_array(value) if value.dtype.kind in "biuf" else value.copy()
    return value


def _thaw(value):
    """Inverse of :func:`_freeze` (plain dicts), used for pickling and copying."""
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return tuple(_thaw(v) for v in value)
    return value


def frozen_array(a) -> np.ndarray:
    """A float64 (complex128 if ``a`` is complex) copy of ``a`` that cannot be written to."""
    a = np.array(a, dtype=np.complex128 if np.iscomplexobj(a) else np.float64, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class FlightData:
    """One maneuver: time, channels (SI units, radians) and metadata.

    Parameters
    ----------
    time : array_like, shape (n,)
        Time [s], float64, finite, strictly increasing.
    values : array_like, shape (n, m)
        Channel values in SI units and radians.
    channels : sequence of Channel or str
        Channel metadata (names must be unique), one per column of ``values``.
    metadata : mapping, optional
        Provenance: ``source`` (file), ``notes``, reader options, constants.
    allow_nonfinite : bool, default False
        Keep NaN/inf samples (for later gap handling) instead of raising.

    Examples
    --------
    >>> import numpy as np
    >>> d = FlightData.from_arrays(np.arange(3) * 0.1, {"q": [0.0, 0.1, 0.2]}, units={"q": "rad/s"})
    >>> d["q"][1]
    0.1
    """

    time: np.ndarray
    values: np.ndarray
    channels: tuple[Channel, ...]
    metadata: Mapping[str, Any] = field(default_factory=dict)
    allow_nonfinite: bool = False

    def __post_init__(self):
        where = str(self.metadata.get("source", "FlightData")) if self.metadata else "FlightData"
        t = _check_time(self.time, where)
        v = np.asarray(self.values, dtype=np.float64)
        if v.ndim == 1:
            v = v[:, None]
        chans = tuple(c if isinstance(c, Channel) else Channel(str(c)) for c in self.channels)
        if v.ndim != 2 or v.shape[0] != t.size:
            raise ChannelError(
                f"{where}: values must have shape (n_samples={t.size}, n_channels), got {v.shape}"
            )
        if v.shape[1] != len(chans):
            raise ChannelError(
                f"{where}: {v.shape[1]} value columns but {len(chans)} channel names"
            )
        names = [c.name for c in chans]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ChannelError(f"{where}: duplicate channel name(s) {dup}")
        if not self.allow_nonfinite:
            bad = ~np.isfinite(v)
            if bad.any():
                row, col = np.argwhere(bad)[0]
                raise ChannelError(
                    f"{where}: channel {names[col]!r} has {int(bad[:, col].sum())} non-finite "
                    f"value(s), first at sample {row} (t = {t[row]:g} s); pass "
                    "allow_nonfinite=True to keep them for gap handling"
                )
        object.__setattr__(self, "time", frozen_array(t))
        object.__setattr__(self, "values", frozen_array(v))
        object.__setattr__(self, "channels", chans)
        object.__setattr__(self, "metadata", _freeze(dict(self.metadata)))
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(names)})

    def __reduce__(self):
        # mapping proxies cannot be pickled: rebuild from plain containers (Dask, copy)
        return (
            type(self),
            (np.array(self.time), np.array(self.values), self.channels,
             _thaw(self.metadata), self.allow_nonfinite),
        )

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_arrays(
        cls,
        time,
        channels: Mapping[str, Any],
        *,
        units: Mapping[str, str] | None = None,
        metadata: Mapping[str, Any] | None = None,
        allow_nonfinite: bool = False,
    ) -> FlightData:
        """Build from a time vector and a mapping ``name -> values`` (already SI)."""
        units = dict(units or {})
        names = list(channels)
        cols = [np.asarray(channels[n], dtype=np.float64).reshape(-1) for n in names]
        values = np.column_stack(cols) if cols else np.empty((np.size(time), 0))
        chans = tuple(Channel(n, units.get(n, "")) for n in names)
        return cls(time, values, chans, dict(metadata or {}), allow_nonfinite)

    @classmethod
    def from_pandas(cls, frame, *, units: Mapping[str, str] | None = None, metadata=None):
        """Build from a DataFrame whose index is time [s] and whose columns are channels.

        Units default to ``frame.attrs["units"]`` (written by :meth:`to_pandas`), so that
        ``FlightData.from_pandas(d.to_pandas())`` keeps names, units and values.
        """
        if units is None:
            units = dict(frame.attrs.get("units", {}))
        if metadata is None:
            metadata = dict(frame.attrs.get("metadata", {}))
        return cls.from_arrays(
            np.asarray(frame.index, dtype=np.float64),
            {str(c): frame[c].to_numpy() for c in frame.columns},
            units=units,
            metadata=metadata,
        )

    def to_pandas(self):
        """Return a :class:`pandas.DataFrame` indexed by time (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on environment
            raise ImportError("to_pandas needs pandas: pip install 'aerosid[pandas]'") from exc
        frame = pd.DataFrame(self.values, index=pd.Index(self.time, name="time"),
                             columns=list(self.names))
        frame.attrs["units"] = dict(zip(self.names, self.units, strict=True))
        frame.attrs["metadata"] = _thaw(self.metadata)
        return frame

    # ------------------------------------------------------------------ access
    @property
    def names(self) -> tuple[str, ...]:
        """Channel names in column order."""
        return tuple(c.name for c in self.channels)

    @property
    def units(self) -> tuple[str, ...]:
        """SI units of the channels in column order."""
        return tuple(c.unit for c in self.channels)

    @property
    def n_samples(self) -> int:
        return int(self.time.size)

    @property
    def dt(self) -> float:
        """Mean sample interval [s]."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def duration(self) -> float:
        """Record length t[-1] − t[0] [s]."""
        return float(self.time[-1] - self.time[0])

    @property
    def is_uniform(self) -> bool:
        """True when every sample interval equals the median interval to :data:`JITTER_TOL`.

        The tolerance (0.1 %) admits the rounding of stored time stamps (the HFB-320
        reference data, stored with about 7 significant digits, deviate by 1e-4) while
        any dropped sample (a 100 % deviation) or gap makes the record non-uniform.
        """
        return step_defect(self.time) is None

    def check_uniform(self, *, gap_factor: float = GAP_FACTOR,
                      jitter_tol: float = JITTER_TOL) -> float:
        """Raise :class:`~aerosid.errors.SamplingError` unless the step is uniform.

        Parameters
        ----------
        gap_factor : float, default 1.5
            An interval longer than this multiple of the median interval is a gap.
        jitter_tol : float, default 1e-3
            Largest deviation of an interval from the median, relative to the median.

        Returns
        -------
        float
            The median sample interval [s].

        Raises
        ------
        SamplingError
            Naming the source file, the time of the first gap (or the worst jitter),
            its size and the remedy (:meth:`split_at_gaps`, :meth:`regrid`).
        """
        return check_uniform_time(self.time, str(self.metadata.get("source", "FlightData")),
                                  gap_factor=gap_factor, jitter_tol=jitter_tol)

    def split_at_gaps(self, *, gap_factor: float = GAP_FACTOR) -> list[FlightData]:
        """The record cut at every gap into maneuvers (pieces of at least 2 samples).

        Each piece records ``metadata['segment']`` = ``{'index', 'of', 'gap_factor'}``
        (1-based index among the kept pieces); a piece of a single sample between two
        gaps is dropped and counted in ``metadata['segment']['dropped_samples']``.

        Examples
        --------
        >>> d = FlightData.from_arrays([0.0, 0.1, 0.2, 5.0, 5.1], {"q": [0, 1, 2, 3, 4]})
        >>> [p.n_samples for p in d.split_at_gaps()]
        [3, 2]
        """
        gap_factor, _ = _sampling_options(gap_factor, JITTER_TOL)
        dt = np.diff(self.time)
        cuts = np.flatnonzero(dt > gap_factor * np.median(dt)) + 1
        bounds = np.r_[0, cuts, self.n_samples]
        pieces = [(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b - a >= 2]
        dropped = self.n_samples - sum(b - a for a, b in pieces)
        return [self._replace(self.time[a:b], self.values[a:b], self.channels,
                              segment={"index": k + 1, "of": len(pieces),
                                       "gap_factor": gap_factor,
                                       "dropped_samples": int(dropped)})
                for k, (a, b) in enumerate(pieces)]

    def regrid(self, dt: float | None = None, *, method: str = "linear",
               across_gaps: bool = False, gap_factor: float = GAP_FACTOR) -> FlightData:
        """Interpolate onto a uniform step (for jittered time stamps), recorded in metadata.

        Parameters
        ----------
        dt : float, optional
            The new step [s] (default: the median sample interval).
        method : {'linear', 'cubic'}
            As :meth:`resample`.
        across_gaps : bool, default False
            Interpolate across gaps too (invents samples inside them); by default a
            gap raises :class:`~aerosid.errors.SamplingError` (split first).
        gap_factor : float, default 1.5

        Returns
        -------
        FlightData
            ``metadata['regrid']`` holds the step, the method and the median step and
            largest relative step deviation before regridding.
        """
        steps = np.diff(self.time)
        med = float(np.median(steps))
        if not across_gaps:
            defect = step_defect(self.time, gap_factor=gap_factor)
            if defect is not None and defect.kind == "gap":
                raise SamplingError(f"{self.metadata.get('source', 'FlightData')}: regrid: "
                                    f"{defect.describe(self.time, gap_factor, JITTER_TOL)} "
                                    "(or pass across_gaps=True)")
        step = med if dt is None else dt
        out = self.resample(step, method=method)
        return out._replace(out.time, out.values, out.channels,
                            regrid={"dt": float(step), "method": method,
                                    "median_step_before": med,
                                    "max_step_deviation_before":
                                        float(np.max(np.abs(steps - med)) / med),
                                    "samples_before": self.n_samples})

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return self.n_samples

    def _col(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            src = self.metadata.get("source", "FlightData")
            raise ChannelError(
                f"{src}: no channel {name!r}; available: {', '.join(self.names)}"
            ) from None

    def __getitem__(self, name: str) -> np.ndarray:
        """Values of channel ``name`` (read-only view, SI units)."""
        return self.values[:, self._col(name)]

    def channel(self, name: str) -> Channel:
        """Metadata of channel ``name``."""
        return self.channels[self._col(name)]

    def matrix(self, names: Sequence[str]) -> np.ndarray:
        """Columns ``names`` stacked into an array of shape (n, len(names))."""
        return self.values[:, [self._col(n) for n in names]]

    # ------------------------------------------------------------------ new objects
    def _replace(self, time, values, channels, **meta) -> FlightData:
        md = dict(self.metadata)
        md.update(meta)
        return FlightData(time, values, tuple(channels), md, self.allow_nonfinite)

    def select(self, names: Iterable[str]) -> FlightData:
        """Keep only channels ``names`` (in that order)."""
        idx = [self._col(n) for n in names]
        return self._replace(self.time, self.values[:, idx], [self.channels[i] for i in idx])

    def rename(self, mapping: Mapping[str, str]) -> FlightData:
        """Rename channels: ``mapping`` old -> new."""
        for old in mapping:
            self._col(old)
        chans = [
            Channel(mapping.get(c.name, c.name), c.unit, c.source_unit, c.source_name,
                    c.description) for c in self.channels
        ]
        return self._replace(self.time, self.values, chans)

    def with_channels(self, channels: Mapping[str, Any], *, units=None) -> FlightData:
        """Add (or replace) channels given as ``name -> values`` in SI units."""
        units = dict(units or {})
        values = self.values.copy()
        chans = list(self.channels)
        added = []
        for name, col in channels.items():
            col = np.asarray(col, dtype=np.float64).reshape(-1)
            if col.size != self.n_samples:
                raise ChannelError(
                    f"channel {name!r} has {col.size} samples, data has {self.n_samples}"
                )
            ch = Channel(name, units.get(name, ""))
            if name in self._index:
                values[:, self._index[name]] = col
                chans[self._index[name]] = ch
            else:
                added.append(col)
                chans.append(ch)
        if added:                           # one copy for all new columns
            values = np.column_stack([values, *added])
        return self._replace(self.time, values, chans)

    def slice(self, t_start: float | None = None, t_end: float | None = None) -> FlightData:
        """Samples with ``t_start <= t <= t_end`` (inclusive; None = record end)."""
        lo = -np.inf if t_start is None else t_start
        hi = np.inf if t_end is None else t_end
        sel = (self.time >= lo - 1e-9 * abs(self.dt)) & (self.time <= hi + 1e-9 * abs(self.dt))
        if sel.sum() < 2:
            raise TimeVectorError(
                f"slice [{t_start}, {t_end}] keeps fewer than 2 samples of the record "
                f"[{self.time[0]:g}, {self.time[-1]:g}] s"
            )
        return self._replace(self.time[sel], self.values[sel], self.channels)

    def resample(self, dt: float, *, method: str = "linear") -> FlightData:
        """Interpolate onto the uniform grid ``t0, t0 + dt, ...`` within the record.

        Parameters
        ----------
        dt : float
            New sample interval [s].
        method : {'linear', 'cubic'}
            Linear interpolation or a cubic spline (scipy ``CubicSpline``). No
            anti-alias filtering is applied here: filter first when decimating.
        """
        if not np.isfinite(dt) or dt <= 0:
            raise TimeVectorError(f"resample: dt must be positive and finite, got {dt!r}")
        n = int(np.floor(self.duration / dt + 1e-9)) + 1
        if n < 2:
            raise TimeVectorError(
                f"resample: dt = {dt:g} s exceeds the record length {self.duration:g} s"
            )
        t_new = self.time[0] + dt * np.arange(n)
        if method == "linear":
            cols = [np.interp(t_new, self.time, col) for col in self.values.T]
            v = np.column_stack(cols) if cols else np.empty((n, 0))
        elif method == "cubic":
            from scipy.interpolate import CubicSpline

            v = CubicSpline(self.time, self.values, axis=0)(t_new)
        else:
            raise OptionError(f"resample: method must be 'linear' or 'cubic', got {method!r}")
        return self._replace(t_new, v, self.channels)

    def __repr__(self) -> str:
        src = self.metadata.get("source", "")
        return (
            f"FlightData({self.n_samples} samples, dt={self.dt:g} s, "
            f"{len(self.channels)} channels{', ' + str(src) if src else ''})"
        )
