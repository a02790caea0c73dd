"""Readers of flight-data files; the only layer of aerosid that touches files.

:func:`read` is the front door: it picks the reader by file extension (or by
preset) and returns one :class:`~aerosid.data.FlightData` in SI units and
radians, each channel keeping its source unit and name. The individual readers
are :func:`read_ascii` (column ASCII, headerless or with the FVSysID header),
:func:`read_mat` (MATLAB: one matrix, SIDPAC ``fdata``, or named arrays) and
:func:`read_csv`. Flight-controller logs (PX4 ULog ``.ulg``, ArduPilot DataFlash
``.bin``) are read by :func:`read_ulog` and :func:`read_dataflash` into a
:class:`FlightLog` of asynchronous topics (standard channels, raw ``topic.field``
access; :func:`aerosid.preprocess.align` puts them on one time base). Known
layouts are named presets (:data:`PRESETS`):
``'fvsysid-hfb320'``, ``'fvsysid-attas'``, ``'sidpac-standard'``.

Examples
--------
>>> from aerosid.io import read
>>> d = read("../shared/data/fvsysid/hfb320_1_10.asc", preset="fvsysid-hfb320")  # doctest: +SKIP
>>> d.n_samples, d.dt, d.channel("V").unit  # doctest: +SKIP
(601, 0.1, 'm/s')
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from aerosid.data import FlightData
from aerosid.errors import DataFileError, OptionError, PresetError
from aerosid.io._common import ChannelMap, check_path
from aerosid.io.ascii import read_ascii
from aerosid.io.dataflash import read_dataflash
from aerosid.io.delimited import read_csv
from aerosid.io.flightlog import FlightLog, Series, Topic
from aerosid.io.matlab import read_mat
from aerosid.io.presets import PRESETS, Column, Derived, Preset, get_preset
from aerosid.io.ulog import read_ulog

__all__ = [
    "PRESETS",
    "Column",
    "Derived",
    "FlightLog",
    "Preset",
    "Series",
    "Topic",
    "get_preset",
    "is_flight_log",
    "read",
    "read_ascii",
    "read_csv",
    "read_dataflash",
    "read_mat",
    "read_ulog",
]

# file extension -> reader format
_EXTENSIONS: Mapping[str, str] = {
    ".asc": "ascii", ".txt": "ascii", ".dat": "ascii", ".out": "ascii",
    ".csv": "csv", ".tsv": "tsv",
    ".mat": "mat",
    ".ulg": "ulog",
    ".bin": "dataflash",
}
_LOG_READERS = {"ulog": read_ulog, "dataflash": read_dataflash}


def _format_of(path: Path) -> str:
    """Reader format: the file's magic bytes (MATLAB, ULog) first, then its extension."""
    with open(path, "rb") as fh:
        head = fh.read(7)
    if head[:6] == b"MATLAB":
        return "mat"
    if head == b"ULog\x01\x12\x35":
        return "ulog"
    fmt = _EXTENSIONS.get(path.suffix.lower())
    if fmt is not None:
        return fmt
    raise DataFileError(
        f"{path}: unknown file type {path.suffix!r}; known extensions: "
        f"{', '.join(sorted(_EXTENSIONS))}"
    )


def is_flight_log(path) -> bool:
    """True when :func:`read` returns a :class:`FlightLog` for ``path`` (.ulg, .bin)."""
    return _format_of(check_path(path)) in _LOG_READERS


def read(
    path,
    *,
    preset: str | Preset | None = None,
    channel_map: ChannelMap | None = None,
    units: Mapping[str, str] | None = None,
    allow_nonfinite: bool = False,
    variable: str | None = None,
    topics=None,
) -> FlightData | FlightLog:
    """Read one flight-data file into a :class:`~aerosid.data.FlightData`.

    A flight-controller log (``.ulg`` PX4 ULog via pyulog, ``.bin`` ArduPilot
    DataFlash via pymavlink, the extra ``[mavlink]``) is returned as a
    :class:`FlightLog` instead: topics on their own time stamps, never
    resampled; put them on one time base with :func:`aerosid.preprocess.align`.

    Parameters
    ----------
    path : str or Path
        ``.asc``/``.txt``/``.dat`` (column ASCII), ``.csv``/``.tsv``, ``.mat``,
        ``.ulg``, ``.bin``.
    preset : str or Preset, optional
        Named layout: ``'fvsysid-hfb320'``, ``'fvsysid-attas'``, ``'sidpac-standard'``.
    channel_map : mapping, optional
        ``name -> column`` or ``name -> (column, unit)``, columns **1-based** (or a
        header name); ``'time'`` picks the time column (default column 1, seconds).
    units : mapping, optional
        ``name -> source unit``, overriding the preset's or the file's.
    allow_nonfinite : bool, default False
        Keep NaN/inf channel values (for later gap handling) instead of raising.
    variable : str, optional
        MATLAB variable holding the matrix (``.mat`` only).
    topics : sequence of str, 'standard' or 'all', optional
        PX4 ULog only: parse just these topics (``'standard'``: those of the
        standard-channel map; ``'all'``: every topic at once). Default: the
        standard-channel topics at once, the others on first access.

    Returns
    -------
    FlightData or FlightLog
        SI units and radians; ``metadata['source']`` is the file.

    Raises
    ------
    DataFileError, ChannelError, TimeVectorError, UnitError, PresetError, OptionError
        Every message names the file and the line, row, column or channel at fault.
    """
    path = check_path(path)
    preset_obj = None if preset is None else get_preset(preset)
    fmt = _format_of(path)
    if fmt in _LOG_READERS:
        given = [k for k, v in (("preset", preset), ("channel_map", channel_map),
                                ("units", units), ("variable", variable)) if v is not None]
        if given:
            raise OptionError(f"{path}: {', '.join(given)} {'does' if len(given) == 1 else 'do'} "
                              "not apply to flight-controller logs (their topic maps give "
                              "names and units)")
        if topics is not None:
            if fmt != "ulog":
                raise OptionError(f"{path}: topics= applies to PX4 ULog files only")
            return read_ulog(path, topics=topics)
        return _LOG_READERS[fmt](path)
    if topics is not None:
        raise OptionError(f"{path}: topics= applies to PX4 ULog files only")
    if variable is not None and fmt != "mat":
        raise OptionError(f"{path}: variable={variable!r} applies to .mat files only")
    if preset_obj is not None and preset_obj.kind == "sidpac" and fmt != "mat":
        raise PresetError(
            f"{path}: preset {preset_obj.name!r} is for MATLAB .mat files (fdata and t)"
        )
    common = dict(preset=preset_obj, channel_map=channel_map, units=units,
                  allow_nonfinite=allow_nonfinite)
    if fmt == "mat":
        return read_mat(path, variable=variable, **common)
    if fmt == "csv":
        return read_csv(path, **common)
    if fmt == "tsv":
        return read_csv(path, delimiter="\t", **common)
    return read_ascii(path, **common)

