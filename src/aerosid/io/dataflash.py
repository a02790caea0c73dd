"""ArduPilot DataFlash (``.bin``) reader (pymavlink, optional extra ``[mavlink]``).

:func:`read_dataflash` walks the log with pymavlink's DataFlash parser and
collects each message type's numeric fields into a
:class:`~aerosid.io.flightlog.Topic` on the message's own time stamps
(``TimeUS`` · 1e-6 s, or ``TimeMS`` · 1e-3 s in old logs, minus the log's first
time stamp). Instances: old logs number them in the name (``IMU2`` → ``IMU[1]``),
new ones in a field (``I`` for sensors, ``C`` for the EKF cores ``XKF*``,
``Instance`` for batteries); both become ``topic[i]``. ``PARM`` goes to
``metadata['parameters']``, ``MSG`` to ``metadata['messages']``; the vehicle and
version come from the first ``MSG`` naming the firmware (``ArduPlane V3.8.2``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from aerosid.errors import DataFileError, DependencyError
from aerosid.io.flightlog import FlightLog, Topic, instance_topics

__all__ = ["read_dataflash"]

# messages whose instance is a field, by name prefix
_INSTANCE_FIELDS = {"IMU": "I", "GPS": "I", "GPA": "I", "BARO": "I", "MAG": "I", "ARSP": "I",
                    "XKF": "C", "XKQ": "C", "XKV": "C", "BAT": "Instance", "BCL": "Instance"}
_NUMBERED = re.compile(r"^(IMU|GPS|GPA|BARO|MAG|ARSP|BAT)(\d)$")
_VERSION = re.compile(r"(Ardu\w+|Rover|ArduSub|Blimp)\s+V(\d+)\.(\d+)\.(\d+)")
_SKIP = {"FMT", "FMTU", "UNIT", "MULT", "PARM", "MSG"}


def _mavutil():
    try:
        from pymavlink import mavutil
    except ImportError:
        raise DependencyError(
            "reading ArduPilot DataFlash logs needs pymavlink, the optional extra 'mavlink': "
            "pip install 'aerosid[mavlink]'"
        ) from None
    return mavutil


def _instance_field(name: str) -> str | None:
    for prefix, fld in _INSTANCE_FIELDS.items():
        if name.startswith(prefix):
            return fld
    return None


def read_dataflash(path) -> FlightLog:
    """Read an ArduPilot DataFlash binary log.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    FlightLog
        ``firmware='ArduPilot'``; ``metadata``: ``format='dataflash'``,
        ``vehicle``, ``version_text``, ``parameters``, ``messages``,
        ``time_origin_us``, ``duration``.

    Raises
    ------
    DependencyError
        pymavlink is not installed (extra ``[mavlink]``).
    DataFileError
        The file is not a readable DataFlash log.
    """
    mavutil = _mavutil()
    path = Path(path)
    try:
        conn = mavutil.mavlink_connection(str(path))
    except Exception as exc:  # pymavlink raises bare exceptions on bad files
        raise DataFileError(f"{path}: not a readable ArduPilot DataFlash log ({exc})") from None
    rows: dict[str, list] = {}
    columns: dict[str, list[str]] = {}
    params: dict[str, float] = {}
    messages = []
    while True:
        try:
            msg = conn.recv_msg()
        except Exception as exc:
            raise DataFileError(f"{path}: corrupt DataFlash record ({exc})") from None
        if msg is None:
            break
        kind = msg.get_type()
        if kind == "PARM":
            params[str(msg.Name)] = float(msg.Value)
            continue
        if kind == "MSG":
            messages.append((getattr(msg, "TimeUS", 0), str(msg.Message)))
            continue
        if kind in _SKIP or kind == "BAD_DATA":
            continue
        if kind not in columns:
            names = [f for f in msg.get_fieldnames()
                     if isinstance(getattr(msg, f, None), int | float)]
            columns[kind] = names
            rows[kind] = []
        rows[kind].append(tuple(getattr(msg, f) for f in columns[kind]))
    if not rows:
        raise DataFileError(f"{path}: no DataFlash messages found")
    stamps = {}
    for kind, data in rows.items():
        arr = np.asarray(data, dtype=np.float64)
        names = columns[kind]
        if "TimeUS" in names:
            stamps[kind] = (arr, names, arr[:, names.index("TimeUS")] * 1e-6)
        elif "TimeMS" in names:
            stamps[kind] = (arr, names, arr[:, names.index("TimeMS")] * 1e-3)
    if not stamps:
        raise DataFileError(f"{path}: no time-stamped DataFlash messages (TimeUS/TimeMS)")
    t0 = min(float(t.min()) for _, _, t in stamps.values())
    t1 = max(float(t.max()) for _, _, t in stamps.values())
    topics: list[Topic] = []
    for kind, (arr, names, t) in stamps.items():
        fields = {n: arr[:, i] for i, n in enumerate(names) if n not in ("TimeUS", "TimeMS")}
        numbered = _NUMBERED.match(kind)
        if numbered:
            topics.append(Topic(numbered.group(1), int(numbered.group(2)) - 1, t - t0, fields))
        else:
            topics.extend(instance_topics(kind, t - t0, fields, _instance_field(kind)))
    text = next((m for _, m in messages if _VERSION.search(m)), "")
    found = _VERSION.search(text)
    version = tuple(int(found.group(i)) for i in (2, 3, 4)) if found else None
    meta = {
        "format": "dataflash",
        "vehicle": found.group(1) if found else "",
        "version_text": text,
        "parameters": params,
        "messages": tuple(((ts * 1e-6 - t0) if ts else 0.0, "INFO", m) for ts, m in messages),
        "time_origin_us": int(round(t0 * 1e6)),
        "duration": t1 - t0,
    }
    return FlightLog(str(path), "ArduPilot", version, tuple(topics), meta)
