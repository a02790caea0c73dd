"""Shared front-door checks of the readers: paths, channel maps, unit conversion.

Every reader parses its file into a raw matrix (or named arrays) plus a list of
:class:`RawColumn`; :func:`assemble` then converts to SI, checks time and
finiteness with messages naming the file and the line/row at fault, adds derived
channels and builds the :class:`~aerosid.data.FlightData`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerosid.data import Channel, FlightData, time_defect
from aerosid.errors import ChannelError, DataFileError, TimeVectorError
from aerosid.io.presets import COMBINE, Column, Preset
from aerosid.units import lookup

ChannelMap = Mapping[str, "int | str | tuple[int | str, str]"]


@dataclass(frozen=True)
class RawColumn:
    """A channel as read from the file, before conversion."""

    name: str
    values: np.ndarray
    unit: str
    source_name: str
    description: str = ""


def check_path(path) -> Path:
    """Return ``path`` as a Path; raise DataFileError if it is missing, a folder or empty."""
    p = Path(path)
    if not p.exists():
        raise DataFileError(f"{p}: file not found")
    if not p.is_file():
        raise DataFileError(f"{p}: not a file")
    if p.stat().st_size == 0:
        raise DataFileError(f"{p}: file is empty (0 bytes)")
    return p


def _column_number(spec, name: str, source: str, n_cols: int, header: Sequence[str] | None):
    """1-based column of a channel-map entry given as a number or a header name."""
    if isinstance(spec, str):
        if header is None:
            raise ChannelError(
                f"{source}: channel map entry {name!r} names column {spec!r}, but the file "
                "has no header; give a 1-based column number"
            )
        if spec not in header:
            raise ChannelError(
                f"{source}: channel map entry {name!r} names column {spec!r}, which is not in "
                f"the header ({', '.join(header)})"
            )
        return list(header).index(spec) + 1
    if isinstance(spec, bool) or not isinstance(spec, int | np.integer):
        raise ChannelError(
            f"{source}: channel map entry {name!r} must be a 1-based column number, a header "
            f"name or (column, unit), got {spec!r}"
        )
    col = int(spec)
    if col < 1:
        raise ChannelError(
            f"{source}: channel map entry {name!r} points at column {col}; columns are "
            "numbered from 1"
        )
    if col > n_cols:
        raise ChannelError(
            f"{source}: channel map entry {name!r} points at column {col}, past the last "
            f"column ({n_cols})"
        )
    return col


def resolve_columns(
    source: str,
    n_cols: int,
    *,
    preset: Preset | None,
    channel_map: ChannelMap | None,
    header_names: Sequence[str] | None = None,
    header_units: Sequence[str] | None = None,
) -> tuple[Column, list[Column]]:
    """Time column and channel columns of a matrix of ``n_cols`` columns.

    Precedence: ``channel_map`` entries (name -> column or (column, unit)) add to or
    replace the preset's; without a preset or map every column is a channel named
    after the header (or ``col<k>``), column 1 being time. Header units apply where
    neither map nor preset gives one.
    """
    def header_unit(col: int) -> str:
        return header_units[col - 1] if header_units is not None else ""

    def header_name(col: int) -> str:
        return header_names[col - 1] if header_names is not None else ""

    if preset is not None:
        why = preset.check_width(n_cols)
        if why:
            raise DataFileError(f"{source}: wrong matrix shape: {n_cols} columns, but {why}")
        time = preset.time
        cols = {c.name: c for c in preset.columns if c.column <= n_cols}
    elif channel_map is None:
        names = header_names or [f"col{k}" for k in range(1, n_cols + 1)]
        time = Column(1, "time", header_unit(1) or "s", header_name(1))
        cols = {names[k - 1]: Column(k, names[k - 1], header_unit(k), header_name(k))
                for k in range(2, n_cols + 1)}
        if len(cols) != n_cols - 1:
            dup = sorted({n for n in names if list(names).count(n) > 1})
            raise ChannelError(f"{source}: duplicate column name(s) {dup} in the header")
    else:
        time = Column(1, "time", header_unit(1) or "s", header_name(1))
        cols = {}
    for name, spec in (channel_map or {}).items():
        unit = None
        if isinstance(spec, tuple | list):
            if len(spec) != 2 or not isinstance(spec[1], str):
                raise ChannelError(
                    f"{source}: channel map entry {name!r} must be column or (column, unit), "
                    f"got {spec!r}"
                )
            spec, unit = spec
        col = _column_number(spec, name, source, n_cols, header_names)
        if unit is None:
            unit = header_unit(col)
        entry = Column(col, str(name), unit, header_name(col))
        if name == "time":
            time = entry if unit else Column(col, "time", "s", entry.description)
        else:
            cols[str(name)] = entry
    return time, list(cols.values())


def _apply_units(columns: Sequence[RawColumn], time_unit: str, units, source: str):
    units = dict(units or {})
    known = {c.name for c in columns} | {"time"}
    unknown = sorted(set(units) - known)
    if unknown:
        raise ChannelError(
            f"{source}: units given for unknown channel(s) {unknown}; channels: "
            f"{', '.join(sorted(known))}"
        )
    time_unit = units.pop("time", time_unit)
    out = [
        RawColumn(c.name, c.values, units[c.name], c.source_name, c.description)
        if c.name in units else c
        for c in columns
    ]
    return out, time_unit


def _check_time(t: np.ndarray, source: str, row_label: Callable[[int], str]) -> None:
    defect = time_defect(t)
    if defect is not None:
        kind, i = defect
        if kind == "not finite":
            raise TimeVectorError(f"{source}: time is not finite ({t[i]!r}) at {row_label(i)}")
        raise TimeVectorError(
            f"{source}: time is not strictly increasing: {kind} time stamp {t[i]:g} s at "
            f"{row_label(i)} (previous {t[i - 1]:g} s at {row_label(i - 1)})"
        )
    if t.size < 2:
        raise TimeVectorError(f"{source}: only {t.size} sample; need at least 2")


def assemble(
    source: str,
    time_values: np.ndarray,
    time_unit: str,
    columns: Sequence[RawColumn],
    *,
    units: Mapping[str, str] | None,
    allow_nonfinite: bool,
    row_label: Callable[[int], str],
    derived=(),
    metadata: Mapping[str, Any] | None = None,
) -> FlightData:
    """Convert raw columns to SI, check them, add derived channels, build FlightData."""
    columns, time_unit = _apply_units(columns, time_unit, units, source)
    spec = lookup(time_unit, where=f"{source}, time")
    if spec.si != "s":
        raise TimeVectorError(f"{source}: time unit {time_unit!r} is not a time unit")
    t = np.asarray(time_values, dtype=np.float64) * spec.factor + spec.offset
    _check_time(t, source, row_label)

    chans: list[Channel] = []
    values: list[np.ndarray] = []
    for c in columns:
        u = lookup(c.unit, where=f"{source}, channel {c.name!r} ({c.source_name})")
        v = np.asarray(c.values, dtype=np.float64) * u.factor + u.offset
        if not allow_nonfinite:
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                raise ChannelError(
                    f"{source}: channel {c.name!r} ({c.source_name}) has {bad.size} NaN/inf "
                    f"value(s), first at {row_label(bad[0])} (t = {t[bad[0]]:g} s); cut the "
                    "gap out with t_start/t_end (a case file's [data] entry "
                    "{path, t_start, t_end}) or fill it in the file"
                )
        chans.append(Channel(c.name, u.si, c.unit, c.source_name, c.description))
        values.append(v)
    index = {c.name: i for i, c in enumerate(chans)}
    for d in derived:
        if d.name in index or not all(n in index for n in d.inputs):
            continue
        v = COMBINE[d.rule](*(values[index[n]] for n in d.inputs))
        index[d.name] = len(chans)
        chans.append(Channel(d.name, d.unit, "", " ".join(d.inputs), d.description))
        values.append(v)
    matrix = np.column_stack(values) if values else np.empty((t.size, 0))
    md = {"source": source}
    md.update(metadata or {})
    md["time_source_unit"] = time_unit
    return FlightData(t, matrix, tuple(chans), md, allow_nonfinite)


def table_columns(
    matrix: np.ndarray, time: Column, cols: Sequence[Column], label: Callable[[int], str]
) -> tuple[np.ndarray, list[RawColumn]]:
    """Time vector and RawColumns of a matrix for resolved (1-based) columns.

    ``label(column)`` names the column in the source (header name, ``column 5``).
    """
    raw = [
        RawColumn(c.name, matrix[:, c.column - 1], c.unit, label(c.column), c.description)
        for c in cols
    ]
    return matrix[:, time.column - 1], raw
