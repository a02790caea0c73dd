"""PX4 ULog reader (pyulog): every topic instance on the log's own time stamps.

:func:`read_ulog` parses the file with ``pyulog.ULog`` and returns a
:class:`~aerosid.io.flightlog.FlightLog`: one :class:`~aerosid.io.flightlog.Topic`
per (topic, ``multi_id``), time = (``timestamp`` − log start) · 1e-6 s, fields as
logged. The firmware version comes from ``ver_sw_release`` (``0xMMmmpptt``:
major, minor, patch, release type) and selects the version-dependent entries of
the topic map (:mod:`aerosid.io.topics`).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

from aerosid.errors import DataFileError, OptionError
from aerosid.io.flightlog import FlightLog, Topic
from aerosid.io.topics import PX4_CHANNELS

__all__ = ["px4_version", "read_ulog"]


def px4_version(info) -> tuple[int, int, int] | None:
    """(major, minor, patch) from the ULog info ``ver_sw_release``, or None when absent/zero."""
    rel = info.get("ver_sw_release")
    if not isinstance(rel, int) or rel <= 0:
        return None
    return (rel >> 24) & 0xFF, (rel >> 16) & 0xFF, (rel >> 8) & 0xFF


def _parse(path: Path, names):
    from pyulog import ULog

    try:
        return ULog(str(path), None if names is None else list(names))
    except Exception as exc:  # pyulog raises bare exceptions on corrupt files
        raise DataFileError(f"{path}: not a readable PX4 ULog file ({exc})") from None


def _topics(ulog, t0: int) -> tuple[Topic, ...]:
    out = []
    for d in ulog.data_list:
        stamps = d.data["timestamp"]
        fields = {k: v for k, v in d.data.items() if k != "timestamp"}
        out.append(Topic(d.name, int(d.multi_id), (stamps.astype("int64") - t0) * 1e-6, fields))
    return tuple(out)


def _other_topics(path: Path, names: tuple[str, ...], t0: int) -> tuple[Topic, ...]:
    """The topics ``names`` of the log (a second pass over the file, on first need)."""
    return _topics(_parse(path, names), t0)


def read_ulog(path, *, topics: Sequence[str] | str | None = None) -> FlightLog:
    """Read a PX4 ULog file.

    Parameters
    ----------
    path : str or Path
    topics : sequence of str, 'standard' or 'all', optional
        Parse only these topics (pyulog's message filter: faster on large logs);
        ``'standard'`` = the topics of the standard-channel map
        (:data:`~aerosid.io.topics.PX4_CHANNELS`); ``'all'``: every topic at once.
        Default: the standard topics at once and the others on first access
        (``log["other_topic.field"]``, ``log.topics``, ``summary()``: one more
        pass over the file, then kept).

    Returns
    -------
    FlightLog
        ``metadata``: ``format='ulog'``, ``version_text`` (``ver_sw_branch`` or
        the git hash), ``hardware``, ``parameters`` (initial parameters),
        ``messages`` (``(t [s], level, text)``), ``dropouts`` (count, total
        duration [s]), ``time_origin_us``.

    Raises
    ------
    DataFileError
        The file is not a readable ULog.
    """
    path = Path(path)
    standard = sorted({src.topic for c in PX4_CHANNELS for src in c.sources})
    if topics is None or topics == "standard":
        names = standard
    elif topics == "all":
        names = None
    elif isinstance(topics, str):
        raise OptionError(f"{path}: topics must be a list of topic names, 'standard' or "
                          f"'all', got {topics!r}")
    else:
        names = list(topics)
    ulog = _parse(path, names)
    t0 = int(ulog.start_timestamp)
    others = sorted(set(ulog.message_formats) - set(standard)) if topics is None else ()
    rest = functools.partial(_other_topics, path, tuple(others), t0) if others else None
    info = ulog.msg_info_dict
    meta = {
        "format": "ulog",
        "version_text": str(info.get("ver_sw_branch", info.get("ver_sw", ""))),
        "hardware": str(info.get("ver_hw", "")),
        "parameters": dict(ulog.initial_parameters),
        "messages": tuple(((m.timestamp - t0) * 1e-6, m.log_level_str(), m.message)
                          for m in ulog.logged_messages),
        "dropouts": (len(ulog.dropouts), sum(x.duration for x in ulog.dropouts) * 1e-3),
        "time_origin_us": t0,
        "duration": (int(ulog.last_timestamp) - t0) * 1e-6,
    }
    return FlightLog(str(path), "PX4", px4_version(info), _topics(ulog, t0), meta, rest)
