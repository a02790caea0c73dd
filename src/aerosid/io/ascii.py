"""Column ASCII files: whitespace-separated numbers, with or without a header.

Two layouts are read by :func:`read_ascii`:

* headerless columns (``hfb320_1_10.asc``): column 1 is time unless a channel map
  or preset says otherwise;
* the FVSysID header (``hfb320_1_10_withHeader.asc``): a title line, a line
  ``"19 Variables plus time, with 601 values each"``, a line of channel names and
  a line of their units, then the data. Names and units come from the header;
  the announced counts are checked, so a truncated file is reported as such.

Blank lines and lines starting with ``#`` or ``%`` are skipped; Fortran ``D``
exponents (``1.0D-03``) are accepted.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import DataFileError
from aerosid.io._common import ChannelMap, assemble, check_path, resolve_columns, table_columns
from aerosid.io.presets import Preset, get_preset

__all__ = ["read_ascii"]

_FVSYSID_COUNTS = re.compile(
    r"(\d+)\s+variables\s+plus\s+time\s*,\s*with\s+(\d+)\s+values", re.IGNORECASE
)
_MAX_DIGITS = 12  # an announced count longer than this cannot match any file


def _is_number(token: str) -> bool:
    try:
        float(token.replace("D", "E").replace("d", "e"))
    except ValueError:
        return False
    return True


def _split_lines(path: Path) -> tuple[list[tuple[int, str]], list[tuple[int, list[str]]]]:
    """Header lines and data rows (with 1-based line numbers) of a text file."""
    raw = path.read_bytes()
    if b"\0" in raw[:4096]:
        raise DataFileError(f"{path}: not a text file (binary content); is it a .mat file?")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    header: list[tuple[int, str]] = []
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped[0] in "#%":
            continue
        tokens = stripped.split()
        if rows or all(_is_number(t) for t in tokens):
            rows.append((number, tokens))
        else:
            header.append((number, stripped))
    return header, rows


def _check_widths(path: Path, rows: list[tuple[int, list[str]]]) -> int:
    width = len(rows[0][1])
    for k, (number, tokens) in enumerate(rows):
        if len(tokens) == width:
            continue
        if k == len(rows) - 1 and len(tokens) < width:
            raise DataFileError(
                f"{path}: line {number} (the last) has {len(tokens)} of {width} values: the "
                "file looks truncated"
            )
        raise DataFileError(
            f"{path}: ragged rows: line {number} has {len(tokens)} values, but line "
            f"{rows[0][0]} (the first data row) has {width}"
        )
    return width


def _to_matrix(path: Path, rows: list[tuple[int, list[str]]], header_names) -> np.ndarray:
    cells = [tokens for _, tokens in rows]
    try:
        return np.array(cells, dtype=np.float64)
    except ValueError:
        pass
    out = np.empty((len(cells), len(cells[0])))
    for i, (number, tokens) in enumerate(rows):
        for j, token in enumerate(tokens):
            try:
                out[i, j] = float(token.replace("D", "E").replace("d", "e"))
            except ValueError:
                name = f" ({header_names[j]})" if header_names else ""
                raise DataFileError(
                    f"{path}: non-numeric value {token!r} at line {number}, column {j + 1}{name}"
                ) from None
    return out


def _parse_header(path: Path, header: list[tuple[int, str]], width: int, n_rows: int):
    """Channel names and units from the header lines; checks FVSysID's announced counts."""
    if not header:
        return None, None
    for number, text in header:
        m = _FVSYSID_COUNTS.search(text)
        if m is None:
            continue
        if max(len(m.group(1)), len(m.group(2))) > _MAX_DIGITS:
            raise DataFileError(f"{path}: header line {number} announces an impossible count "
                                f"({m.group(0)[:40]}…)")
        n_cols, n_vals = int(m.group(1)) + 1, int(m.group(2))
        if n_cols != width:
            raise DataFileError(
                f"{path}: header line {number} announces {n_cols} columns (time plus "
                f"{n_cols - 1} variables), but the data rows have {width}"
            )
        if n_vals != n_rows:
            hint = ": the file looks truncated" if n_rows < n_vals else ""
            raise DataFileError(
                f"{path}: header line {number} announces {n_vals} values per variable, but "
                f"the file has {n_rows} data rows{hint}"
            )
    last = header[-1][1].split()
    if len(header) >= 2 and len(header[-2][1].split()) == width and len(last) == width:
        return header[-2][1].split(), last
    if len(last) == width:
        return last, None
    number = header[-1][0]
    raise DataFileError(
        f"{path}: header line {number} has {len(last)} entries, but the data rows have "
        f"{width} columns"
    )


def read_ascii(
    path,
    *,
    preset: str | Preset | None = None,
    channel_map: ChannelMap | None = None,
    units: Mapping[str, str] | None = None,
    allow_nonfinite: bool = False,
) -> FlightData:
    """Read a whitespace-separated column ASCII file (headerless or FVSysID header).

    Parameters
    ----------
    path : str or Path
        The file.
    preset : str or Preset, optional
        Known layout (``'fvsysid-hfb320'``); see :mod:`aerosid.io.presets`.
    channel_map : mapping, optional
        ``name -> column`` or ``name -> (column, unit)``, columns **1-based** (or a
        header name); the entry ``'time'`` picks the time column (default column 1,
        seconds). Adds to or replaces the preset's channels; without a preset only
        the mapped columns are read.
    units : mapping, optional
        ``name -> source unit``, overriding the preset's or header's unit.
    allow_nonfinite : bool, default False
        Keep NaN/inf channel values instead of raising.

    Returns
    -------
    FlightData
        Channels in SI units and radians; each :class:`~aerosid.data.Channel` keeps
        its source unit and column/header name; ``metadata['header']`` holds the
        header lines.

    Raises
    ------
    DataFileError
        Missing, empty, ragged, truncated or non-numeric file (line and column named).
    ChannelError, TimeVectorError, UnitError, PresetError
        Bad channel map or values, bad time stamps, unknown unit or preset.

    Examples
    --------
    >>> from aerosid.io import read_ascii
    >>> d = read_ascii("hfb320_1_10.asc", preset="fvsysid-hfb320")  # doctest: +SKIP
    >>> d["V"][0]  # doctest: +SKIP
    106.0321
    """
    path = check_path(path)
    preset = None if preset is None else get_preset(preset)
    header, rows = _split_lines(path)
    if not rows:
        raise DataFileError(f"{path}: no data rows (only {len(header)} header line(s))")
    width = _check_widths(path, rows)
    names, header_units = _parse_header(path, header, width, len(rows))
    matrix = _to_matrix(path, rows, names)
    time, cols = resolve_columns(
        str(path), width, preset=preset, channel_map=channel_map,
        header_names=names, header_units=header_units,
    )
    t, raw = table_columns(
        matrix, time, cols, lambda k: names[k - 1] if names else f"column {k}"
    )
    line_numbers = [number for number, _ in rows]
    return assemble(
        str(path), t, time.unit, raw, units=units, allow_nonfinite=allow_nonfinite,
        row_label=lambda i: f"line {line_numbers[i]}",
        derived=preset.derived if preset else (),
        metadata={
            "reader": "ascii",
            "preset": preset.name if preset else None,
            "header": [text for _, text in header],
        },
    )
