"""Readers of flight-data files; the only layer of aerosid that touches files.

:func:`read` is the front door: it picks the reader by file extension (or by
preset) and returns one :class:`~aerosid.data.FlightData` in SI units and
radians, each channel keeping its source unit and name. The individual readers
are :func:`read_ascii` (column ASCII, headerless or with the FVSysID header),
:func:`read_mat` (MATLAB: one matrix, SIDPAC ``fdata``, or named arrays) and
:func:`read_csv`. Known layouts are named presets (:data:`PRESETS`):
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
from aerosid.io.delimited import read_csv
from aerosid.io.matlab import read_mat
from aerosid.io.presets import PRESETS, Column, Derived, Preset, get_preset

__all__ = [
    "PRESETS",
    "Column",
    "Derived",
    "Preset",
    "get_preset",
    "read",
    "read_ascii",
    "read_csv",
    "read_mat",
]

# file extension -> reader format
_EXTENSIONS: Mapping[str, str] = {
    ".asc": "ascii", ".txt": "ascii", ".dat": "ascii", ".out": "ascii",
    ".csv": "csv", ".tsv": "tsv",
    ".mat": "mat",
}


def _format_of(path: Path) -> str:
    fmt = _EXTENSIONS.get(path.suffix.lower())
    if fmt is not None:
        return fmt
    with open(path, "rb") as fh:
        if fh.read(6) == b"MATLAB":
            return "mat"
    raise DataFileError(
        f"{path}: unknown file type {path.suffix!r}; known extensions: "
        f"{', '.join(sorted(_EXTENSIONS))}"
    )


def read(
    path,
    *,
    preset: str | Preset | None = None,
    channel_map: ChannelMap | None = None,
    units: Mapping[str, str] | None = None,
    allow_nonfinite: bool = False,
    variable: str | None = None,
) -> FlightData:
    """Read one flight-data file into a :class:`~aerosid.data.FlightData`.

    Parameters
    ----------
    path : str or Path
        ``.asc``/``.txt``/``.dat`` (column ASCII), ``.csv``/``.tsv``, ``.mat``.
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

    Returns
    -------
    FlightData
        SI units and radians; ``metadata['source']`` is the file.

    Raises
    ------
    DataFileError, ChannelError, TimeVectorError, UnitError, PresetError, OptionError
        Every message names the file and the line, row, column or channel at fault.
    """
    path = check_path(path)
    preset_obj = None if preset is None else get_preset(preset)
    fmt = _format_of(path)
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

