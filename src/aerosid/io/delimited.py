"""CSV files with a header row of channel names and an optional row of units.

The first row names the columns. Units come from an optional second row (any row
whose cells are not all numbers) or from the names themselves (``alpha [deg]``,
``alpha (deg)``). The time column is the one named ``time`` or ``t`` (any case),
else column 1, unless the channel map's ``'time'`` entry says otherwise. Empty
cells read as NaN (reported unless ``allow_nonfinite=True``).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Mapping
from itertools import chain

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import ChannelError, DataFileError, OptionError
from aerosid.io._common import ChannelMap, assemble, check_path, resolve_columns, table_columns
from aerosid.io.presets import Preset, get_preset

__all__ = ["read_csv"]

_NAME_UNIT = re.compile(r"^\s*(.*?)\s*[\[(]\s*([^\])]*)\s*[\])]\s*$")


def _split_name(cell: str) -> tuple[str, str | None]:
    m = _NAME_UNIT.match(cell)
    if m and m.group(1):
        return m.group(1), m.group(2)
    return cell.strip(), None


def _number(cell: str) -> float:
    cell = cell.strip()
    return np.nan if cell == "" else float(cell)


def _is_numeric_row(cells) -> bool:
    try:
        [_number(c) for c in cells]
    except ValueError:
        return False
    return True


def _body_matrix(path, body: list[tuple[int, list[str]]], names: list[str]) -> np.ndarray:
    """The data rows as a float matrix; a ragged row or a bad cell is named by its line."""
    width = len(names)
    if all(len(cells) == width for _, cells in body):
        try:  # every cell a number: one pass in C (float() strips blanks as _number does)
            return np.fromiter(map(float, chain.from_iterable(cells for _, cells in body)),
                               np.float64, len(body) * width).reshape(len(body), width)
        except ValueError:
            pass  # an empty or non-numeric cell: read cell by cell below
    matrix = np.empty((len(body), width))
    for i, (number, cells) in enumerate(body):
        if len(cells) != width:
            hint = ": the file looks truncated" if i == len(body) - 1 and len(cells) < width \
                else ""
            raise DataFileError(f"{path}: ragged rows: line {number} has {len(cells)} values, "
                                f"the header has {width}{hint}")
        for j, cell in enumerate(cells):
            try:
                matrix[i, j] = _number(cell)
            except ValueError:
                raise DataFileError(
                    f"{path}: non-numeric value {cell!r} at line {number}, column {j + 1} "
                    f"({names[j]})"
                ) from None
    return matrix


def _rows(path, delimiter: str) -> list[tuple[int, list[str]]]:
    """Non-blank rows of a UTF-8 delimited file with their 1-based line numbers."""
    raw = path.read_bytes()
    if b"\0" in raw:
        raise DataFileError(f"{path}: not a text file (NUL byte at offset {raw.index(0)})")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                            f"{exc.start}); save the file as UTF-8") from None
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    try:
        return [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]
    except csv.Error as exc:
        raise DataFileError(f"{path}: malformed line {reader.line_num}: {exc}") from None


def read_csv(
    path,
    *,
    preset: str | Preset | None = None,
    channel_map: ChannelMap | None = None,
    units: Mapping[str, str] | None = None,
    allow_nonfinite: bool = False,
    delimiter: str = ",",
) -> FlightData:
    """Read a delimited text file with a header row (and optionally a units row).

    Parameters
    ----------
    path : str or Path
        The file.
    preset : str or Preset, optional
        A table preset (``'fvsysid-hfb320'``) whose column numbers apply.
    channel_map : mapping, optional
        ``name -> column`` where column is a header name or a **1-based** number,
        or ``name -> (column, unit)``; ``'time'`` picks the time column.
    units : mapping, optional
        ``name -> source unit``, overriding the file's.
    allow_nonfinite : bool, default False
        Keep NaN/inf (and empty) cells instead of raising.
    delimiter : str, default ","
        Field separator.

    Returns
    -------
    FlightData

    Raises
    ------
    DataFileError
        Missing, empty, ragged or non-numeric file (line and column named).
    ChannelError, TimeVectorError, UnitError
        Duplicate names, bad channel map, bad values or time stamps, unknown unit.
    """
    path = check_path(path)
    if not (isinstance(delimiter, str) and len(delimiter) == 1 and delimiter not in "\r\n\"'"):
        raise OptionError(f"{path}: delimiter must be one character (not a quote or newline), "
                          f"got {delimiter!r}")
    preset = None if preset is None else get_preset(preset)
    rows = _rows(path, delimiter)
    if not rows:
        raise DataFileError(f"{path}: file has no header row")
    head_line, head = rows[0]
    pairs = [_split_name(c) for c in head]
    names = [n for n, _ in pairs]
    width = len(names)
    if any(not n for n in names):
        raise DataFileError(f"{path}: header line {head_line} has an empty column name "
                            f"(column {names.index('') + 1})")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ChannelError(f"{path}: duplicate column name(s) {dup} in header line {head_line}")
    file_units = [u or "" for _, u in pairs]
    body = rows[1:]
    if body and not _is_numeric_row(body[0][1]):
        unit_line, unit_row = body[0]
        if len(unit_row) != width:
            raise DataFileError(f"{path}: units row (line {unit_line}) has {len(unit_row)} "
                                f"entries, the header has {width}")
        file_units = [u.strip() or file_units[j] for j, u in enumerate(unit_row)]
        body = body[1:]
    if not body:
        raise DataFileError(f"{path}: no data rows after the header")
    matrix = _body_matrix(path, body, names)
    cmap = dict(channel_map or {})
    if preset is None and "time" not in cmap:
        lower = [n.lower() for n in names]
        tcol = lower.index("time") + 1 if "time" in lower else (
            lower.index("t") + 1 if "t" in lower else 1)
        if channel_map is None:
            # every other column is a channel named by the header
            cmap = {n: j + 1 for j, n in enumerate(names) if j + 1 != tcol}
        cmap["time"] = tcol
    time, cols = resolve_columns(
        str(path), width, preset=preset, channel_map=cmap,
        header_names=names, header_units=file_units,
    )
    t, raw = table_columns(matrix, time, cols, lambda k: names[k - 1])
    line_numbers = [number for number, _ in body]
    return assemble(
        str(path), t, time.unit, raw, units=units, allow_nonfinite=allow_nonfinite,
        row_label=lambda i: f"line {line_numbers[i]}",
        derived=preset.derived if preset else (),
        metadata={"reader": "csv", "preset": preset.name if preset else None},
    )
