"""FlightLog: a flight-controller log as asynchronous topics, each on its own time stamps.

A PX4 ULog or ArduPilot DataFlash log is not one time vector: every topic
(message) is published at its own rate. :class:`FlightLog` keeps them apart, as
read, with the log's own time stamps (µs converted to seconds since the start of
the log, the origin in ``metadata['time_origin_us']``); nothing is resampled
here. Access:

* raw fields as :class:`Series`: ``log["vehicle_angular_velocity.xyz[0]"]``,
  ``log["battery_status[1].voltage_v"]`` (instance 1), ``log["IMU[1].GyrX"]``;
* standard channels in SI units with aerosid's names (table in
  :mod:`aerosid.io.topics`): ``log["p"]``, ``log.channel("V")``, the list of
  those this log can give with :meth:`FlightLog.channels`;
* one uniform time base for estimation: :func:`aerosid.preprocess.align`
  (interpolation, zero-order hold, anti-aliasing, quaternion interpolation),
  which returns a :class:`~aerosid.data.FlightData`.

A standard channel the log lacks raises :class:`~aerosid.errors.ChannelError`
naming the channel and the topics (with firmware versions) that would have
given it.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from aerosid.errors import ChannelError
from aerosid.io.topics import Source, StandardChannel, by_name, channel_map
from aerosid.units import lookup

__all__ = ["FlightLog", "Series", "Topic", "format_version"]

_KEY = re.compile(r"^(?P<topic>[A-Za-z0-9_]+)(\[(?P<inst>\d+)\])?\.(?P<field>.+)$")


def format_version(version) -> str:
    """``(1, 11, 2)`` -> ``'v1.11.2'``; None -> ``'unknown version'``."""
    return "unknown version" if version is None else "v" + ".".join(str(v) for v in version)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


class _Sampled:
    """Sample count and mean rate of a record with a ``time`` vector [s]."""

    time: np.ndarray

    @property
    def n_samples(self) -> int:
        return int(self.time.size)

    @property
    def rate(self) -> float:
        """Mean sample rate [Hz] ((n − 1) / duration; 0 for fewer than 2 samples)."""
        span = float(self.time[-1] - self.time[0]) if self.time.size > 1 else 0.0
        return (self.time.size - 1) / span if span > 0 else 0.0

@dataclass(frozen=True, eq=False)
class Topic(_Sampled):
    """One topic instance: time stamps [s] and raw field arrays, as logged.

    Attributes
    ----------
    name : str
        Topic (message) name.
    instance : int
        Multi-instance index (PX4 ``multi_id``; ArduPilot ``I``/``C`` or ``IMU2`` → 1).
    time : ndarray, shape (n,)
        Time stamps [s] since the start of the log (float64, as logged: not
        necessarily uniform, duplicates kept).
    fields : mapping str -> ndarray, shape (n,)
        Raw values in the logged dtype and unit.
    """

    name: str
    instance: int
    time: np.ndarray
    fields: Mapping[str, np.ndarray]

    def __post_init__(self):
        object.__setattr__(self, "time", _readonly(np.asarray(self.time, dtype=np.float64)))
        object.__setattr__(self, "fields", MappingProxyType(
            {k: _readonly(np.asarray(v)) for k, v in self.fields.items()}))

    @property
    def key(self) -> str:
        """``name`` for instance 0, else ``name[instance]``."""
        return self.name if self.instance == 0 else f"{self.name}[{self.instance}]"


@dataclass(frozen=True, eq=False)
class Series(_Sampled):
    """One signal on its own time stamps.

    Attributes
    ----------
    name : str
        Standard channel name or raw key.
    time : ndarray, shape (n,)
        [s] since the start of the log.
    values : ndarray, shape (n,)
        SI values for standard channels; raw (as logged) for raw fields.
    unit, source_unit : str
    kind : {'continuous', 'discrete', 'quaternion'}
        How :func:`aerosid.preprocess.align` interpolates it.
    source : str
        ``topic.field`` it came from.
    description : str
    """

    name: str
    time: np.ndarray
    values: np.ndarray
    unit: str
    kind: str
    source: str
    source_unit: str = ""
    description: str = ""


def _combine(src: Source, topic: Topic) -> np.ndarray:
    cols = [np.asarray(topic.fields[f], dtype=np.float64) for f in src.fields]
    if src.rule == "copy":
        return cols[0]
    if src.rule == "norm":
        return np.sqrt(np.sum(np.square(cols), axis=0))
    if src.rule == "vtol_legacy":
        rw, trans, to_fw = (c != 0 for c in cols)
        return np.where(trans, np.where(to_fw, 1.0, 2.0), np.where(rw, 3.0, 4.0))
    raise ChannelError(f"topic map: unknown rule {src.rule!r} for {src.key}")  # pragma: no cover


@dataclass(frozen=True, eq=False)
class FlightLog:
    """A flight-controller log: topics on their own time stamps, standard channels.

    Parameters
    ----------
    source : str
        File read.
    firmware : {'PX4', 'ArduPilot'}
    version : (major, minor, patch) or None
        Firmware version (selects the topic map entries, :mod:`aerosid.io.topics`).
    topics : sequence of Topic
    metadata : mapping
        ``format``, ``version_text``, ``hardware``, ``parameters``,
        ``messages`` (logged text), ``time_origin_us``, ``duration`` [s].
    rest : callable, optional
        Returns the log's other topics, parsed on first need (a topic or field
        not among ``topics``, the ``topics`` attribute, :meth:`summary`): the
        reader parses the standard-channel topics first.
    """

    source: str
    firmware: str
    version: tuple[int, int, int] | None
    topics: tuple[Topic, ...]
    metadata: Mapping[str, Any] = field(default_factory=dict)
    rest: Callable[[], Any] | None = field(default=None, repr=False)

    def __post_init__(self):
        topics = tuple(object.__getattribute__(self, "topics"))
        object.__setattr__(self, "topics", topics)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))
        object.__setattr__(self, "_topics", {t.key: t for t in topics})
        object.__setattr__(self, "_map", by_name(channel_map(self.firmware)))

    def __getattribute__(self, name: str):
        if name == "topics" and object.__getattribute__(self, "rest") is not None:
            object.__getattribute__(self, "_complete")()
        return object.__getattribute__(self, name)

    def _complete(self) -> None:
        """Parse the topics ``rest`` gives (once), after those read first."""
        rest = object.__getattribute__(self, "rest")
        if rest is None:
            return
        object.__setattr__(self, "rest", None)
        eager = object.__getattribute__(self, "topics")
        more = tuple(t for t in rest() if t.key not in self._topics)
        object.__setattr__(self, "topics", eager + more)
        self._topics.update({t.key: t for t in more})

    # ------------------------------------------------------------------ topics
    @property
    def standard_channels(self) -> Mapping[str, StandardChannel]:
        """The topic map used for this log: ``name -> StandardChannel``."""
        return MappingProxyType(self._map)

    def has_topic(self, name: str, instance: int = 0) -> bool:
        key = name if instance == 0 else f"{name}[{instance}]"
        if key not in self._topics:
            self._complete()
        return key in self._topics

    def topic(self, name: str, instance: int = 0) -> Topic:
        """Topic ``name`` (instance ``instance``); ``name`` may be a key ``'topic[1]'``."""
        m = re.match(r"^(.+)\[(\d+)\]$", name)
        if m:
            name, instance = m.group(1), int(m.group(2))
        key = name if instance == 0 else f"{name}[{instance}]"
        if key not in self._topics:
            self._complete()
        try:
            return self._topics[key]
        except KeyError:
            raise ChannelError(
                f"{self.source}: no topic {key!r} in this {self.firmware} "
                f"{format_version(self.version)} log; topics: {', '.join(sorted(self._topics))}"
            ) from None

    def field(self, key: str) -> Series:
        """Raw field ``'topic.field'`` or ``'topic[i].field'`` as logged (no unit conversion)."""
        m = _KEY.match(key)
        if not m:
            raise ChannelError(
                f"{self.source}: {key!r} is neither a standard channel nor a raw field "
                "'topic.field' / 'topic[i].field'"
            )
        topic = self.topic(m.group("topic"), int(m.group("inst") or 0))
        name = m.group("field")
        if name not in topic.fields:
            raise ChannelError(
                f"{self.source}: topic {topic.key!r} has no field {name!r}; fields: "
                f"{', '.join(topic.fields)}"
            )
        v = topic.fields[name]
        kind = "continuous" if v.dtype.kind == "f" else "discrete"
        return Series(key, topic.time, np.asarray(v, dtype=np.float64), "", kind, key)

    def __getitem__(self, key: str) -> Series:
        """A standard channel (``'p'``) or a raw field (``'topic.field'``)."""
        return self.channel(key) if key in self._map else self.field(key)

    # ------------------------------------------------------------------ channels
    def _resolve(self, name: str) -> tuple[Source, Topic] | None:
        spec = self._map[name]
        for src in spec.sources:   # the topics read first hold every topic of the map
            key = src.topic if src.instance == 0 else f"{src.topic}[{src.instance}]"
            if not src.applies_to(self.version) or key not in self._topics:
                continue
            topic = self.topic(src.topic, src.instance)
            if topic.n_samples == 0 or not all(f in topic.fields for f in src.fields):
                continue
            if not np.any(np.isfinite(np.asarray(topic.fields[src.fields[0]], float))):
                continue  # e.g. unused actuator_motors entries (all NaN)
            return src, topic
        return None

    def source_of(self, name: str) -> str | None:
        """``topic.field`` a standard channel comes from here, ``'derived'``, or None."""
        self._spec(name)
        found = self._resolve(name) if self._map[name].sources else None
        if found is not None:
            return found[0].key
        return "derived" if self._derivable(name) else None

    def _spec(self, name: str) -> StandardChannel:
        try:
            return self._map[name]
        except KeyError:
            raise ChannelError(
                f"{self.source}: {name!r} is not a standard {self.firmware} channel; standard "
                f"channels: {', '.join(self._map)}"
            ) from None

    def _derivable(self, name: str) -> bool:
        spec = self._map[name]
        return bool(spec.derived) and all(
            self._map[d].sources and self._resolve(d) is not None for d in spec.derived)

    def channels(self) -> tuple[str, ...]:
        """Standard channels this log can give (directly or derived after alignment)."""
        return tuple(n for n in self._map if self.source_of(n) is not None)

    def missing_message(self, name: str) -> str:
        """Why ``name`` cannot be built: the topics that would have given it."""
        spec = self._spec(name)
        if spec.derived:
            lacking = [d for d in spec.derived if self.source_of(d) is None]
            return (f"{self.source}: channel {name!r} is derived from {', '.join(spec.derived)}; "
                    f"this log lacks {', '.join(lacking)}")
        options = []
        for src in spec.sources:
            rng = [f"{format_version(src.since)}+" if src.since else "",
                   f"before {format_version(src.before)}" if src.before else ""]
            rng = " ".join(r for r in rng if r)
            options.append(src.key + (f" ({self.firmware} {rng})" if rng else ""))
        return (f"{self.source}: channel {name!r} ({spec.description}) is not in this "
                f"{self.firmware} {format_version(self.version)} log; it would come from "
                f"{' or '.join(options)}")

    def channel(self, name: str) -> Series:
        """Standard channel ``name`` in SI units on its topic's time stamps.

        Raises
        ------
        ChannelError
            The log lacks it (the message names the topics that would have given
            it), or it is derived (build it with :func:`aerosid.preprocess.align`).
        """
        spec = self._spec(name)
        if not spec.sources:
            if self._derivable(name):
                raise ChannelError(
                    f"{self.source}: channel {name!r} is derived from "
                    f"{', '.join(spec.derived)} after alignment: use "
                    f"aerosid.preprocess.align(log, channels=[{name!r}, ...])"
                )
            raise ChannelError(self.missing_message(name))
        found = self._resolve(name)
        if found is None:
            raise ChannelError(self.missing_message(name))
        src, topic = found
        unit = lookup(src.unit, where=f"{self.source}, {src.key}")
        values = _combine(src, topic) * src.scale * unit.factor + unit.offset
        return Series(name, topic.time, values, spec.unit, spec.kind, src.key, src.unit,
                      spec.description)

    # ------------------------------------------------------------------ summary
    @property
    def duration(self) -> float:
        """Length of the log [s] (from the log's start to its last time stamp).

        Some topics carry a stale first sample stamped before the start (the
        last value published before logging began): their times are negative.
        """
        return float(self.metadata.get("duration", 0.0))

    def summary(self) -> dict:
        """JSON-ready: firmware, version, topics (samples, rate, fields), channels (source)."""
        return {
            "file": self.source,
            "firmware": self.firmware,
            "version": format_version(self.version),
            "duration": self.duration,
            "topics": {t.key: {"n_samples": t.n_samples, "rate": t.rate,
                               "t_start": float(t.time[0]) if t.n_samples else None,
                               "t_end": float(t.time[-1]) if t.n_samples else None,
                               "fields": len(t.fields)}
                       for t in sorted(self.topics, key=lambda t: t.key)},
            "channels": {n: self.source_of(n) for n in self.channels()},
        }

    def to_dict(self) -> dict:
        return self.summary()

    def __repr__(self) -> str:
        return (f"FlightLog({self.firmware} {format_version(self.version)}, "
                f"{len(self.topics)} topics, {self.duration:.1f} s, {self.source})")


def instance_topics(name: str, time: np.ndarray, fields: Mapping[str, np.ndarray],
                    instance_field: str | None) -> list[Topic]:
    """Split one message stream into topics by the values of ``instance_field``."""
    if instance_field is None or instance_field not in fields:
        return [Topic(name, 0, time, fields)]
    ids = np.asarray(fields[instance_field])
    out = []
    for k in np.unique(ids):
        sel = ids == k
        out.append(Topic(name, int(k), time[sel], {f: v[sel] for f, v in fields.items()}))
    return out

