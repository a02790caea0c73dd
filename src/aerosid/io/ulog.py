"""PX4 ULog reader (pyulog): every topic instance on the log's own time stamps.

:func:`read_ulog` parses the file with ``pyulog.ULog`` and returns a
:class:`~aerosid.io.flightlog.FlightLog`: one :class:`~aerosid.io.flightlog.Topic`
per (topic, ``multi_id``), time = (``timestamp`` − log start) · 1e-6 s, fields as
logged. The firmware version comes from ``ver_sw_release`` (``0xMMmmpptt``:
major, minor, patch, release type) and selects the version-dependent entries of
the topic map (:mod:`aerosid.io.topics`).
"""

from __future__ import annotations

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


def read_ulog(path, *, topics: Sequence[str] | str | None = None) -> FlightLog:
    """Read a PX4 ULog file.

    Parameters
    ----------
    path : str or Path
    topics : sequence of str or 'standard', optional
        Parse only these topics (pyulog's message filter: faster on large logs);
        ``'standard'`` = the topics of the standard-channel map
        (:data:`~aerosid.io.topics.PX4_CHANNELS`). Default: all.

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
    from pyulog import ULog

    path = Path(path)
    if topics == "standard":
        topics = sorted({src.topic for c in PX4_CHANNELS for src in c.sources})
    elif isinstance(topics, str):
        raise OptionError(f"{path}: topics must be a list of topic names or 'standard', "
                          f"got {topics!r}")
    try:
        ulog = ULog(str(path), None if topics is None else list(topics))
    except Exception as exc:  # pyulog raises bare exceptions on corrupt files
        raise DataFileError(f"{path}: not a readable PX4 ULog file ({exc})") from None
    t0 = int(ulog.start_timestamp)
    topics = []
    for d in ulog.data_list:
        stamps = d.data["timestamp"]
        fields = {k: v for k, v in d.data.items() if k != "timestamp"}
        topics.append(Topic(d.name, int(d.multi_id), (stamps.astype("int64") - t0) * 1e-6,
                            fields))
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
    return FlightLog(str(path), "PX4", px4_version(info), tuple(topics), meta)
