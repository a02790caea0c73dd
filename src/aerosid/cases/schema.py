"""The case-file schema: a TOML file parsed into frozen, validated dataclasses.

:func:`load_case` reads a case file and checks every table and key before any
data is read or any model is built: each error is a
:class:`~aerosid.errors.CaseFileError` naming the file, the table and the key,
with the closest valid name for a misspelled one. Importing this module imports
neither numpy's heavy users nor JAX nor SciPy, so a bad case fails at once.

Paths in a case file are relative to the case file. The tables and keys are
documented in the README ("Case files"); :data:`SCHEMA` lists them for that
documentation and its test.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from aerosid.cases._check import Where
from aerosid.cases.registry import method_entry, method_names, method_tables
from aerosid.errors import CaseFileError

__all__ = ["SCHEMA", "BiasSpec", "Case", "DataFile", "InitialStateSpec", "MethodSpec",
           "ModelSpec", "ParameterSpec", "load_case", "parse_case"]

_TOP = ("name", "description", "output", "data", "validation", "model", "parameters",
        "initial_state", "biases", "method")
_FILE_KEYS = ("path", "preset", "channel_map", "units", "variable", "t_start", "t_end")
_READER_KEYS = ("preset", "channel_map", "units", "variable")
_DATA_DEFAULTS = (*_READER_KEYS, "t_start", "t_end")
_MODEL_KEYS = ("source", "options", "inputs", "outputs")
_PARAMETER_KEYS = ("value", "free", "lower", "upper")
_X0_KEYS = ("values", "free", "from_maneuver")
_X0_WORDS = ("measured", "smoothed")
_BIAS_KEYS = ("per_maneuver", "outputs")
# method options checked here for every method (the adapter checks the rest)
_TOLERANCES = ("tol_cost", "tol_param", "tol_gradient", "tol")
_COUNTS = ("max_iter",)
_MAX_BYTES = 16 * 2**20

#: table -> {key: "type, default: meaning"}: every key a case file may hold
SCHEMA: Mapping[str, Mapping[str, str]] = MappingProxyType({
    "top level": {
        "name": "string, default the file stem: title of the run",
        "description": "string, default \"\": free text",
        "output": "string, default \"out/<file stem>\": output folder for result.json and "
                  "report.html (relative to the case file; must not be an existing file)",
    },
    "data": {
        "files": "array of strings or tables, required: the maneuvers (one per file)",
        "preset": "string, optional: reader preset of every file",
        "channel_map": "table, optional: name = column or [column, unit] (1-based)",
        "units": "table, optional: channel = source unit",
        "variable": "string, optional: MATLAB variable holding the matrix",
        "t_start": "number, optional: time window start of every file [s]",
        "t_end": "number, optional: time window end of every file [s]",
    },
    "data.files[]": {
        "path": "string, required: data file",
        "preset": "string, default [data] preset",
        "channel_map": "table, default [data] channel_map",
        "units": "table, default [data] units",
        "variable": "string, default [data] variable",
        "t_start": "number, default [data] t_start: keep samples from this time [s]",
        "t_end": "number, default [data] t_end: keep samples up to this time [s]",
    },
    "validation": {
        "files": "array, optional: maneuvers predicted with the identified model (x0 and "
                 "biases re-estimated); keys as [data]",
        "preset": "string, default [data] preset",
        "channel_map": "table, default [data] channel_map",
        "units": "table, default [data] units",
        "variable": "string, default [data] variable",
        "t_start": "number, optional: time window start of every validation file [s]",
        "t_end": "number, optional: time window end of every validation file [s]",
    },
    "model": {
        "source": "string, required unless the method needs no model: "
                  "\"aerosid.models.library:NAME\", \"model.py:NAME\" or an entry point",
        "options": "table, default {}: keyword arguments of the model factory",
        "inputs": "table, default {}: model input = data channel",
        "outputs": "table, default {}: model output = data channel",
    },
    "parameters": {
        "<name>": "number (free start value) or table {value, free, lower, upper}",
        "<name>.value": "number, default the model's value",
        "<name>.free": "boolean, default true",
        "<name>.lower": "number, default -inf",
        "<name>.upper": "number, default +inf",
    },
    "initial_state": {
        "values": "\"measured\", \"smoothed\", array of numbers or table state = value, "
                  "default \"measured\"",
        "free": "boolean or array of state names, default false (compatibility: true)",
        "from_maneuver": "integer, optional: take maneuver k's measured x0 for every maneuver",
    },
    "biases": {
        "per_maneuver": "array of strings, default []: parameters estimated per maneuver",
        "outputs": "array of strings, default []: free additive output biases per maneuver",
    },
    "method": {
        "name": "string, required: " + ", ".join(method_names()),
        "<option>": "the estimator's keyword options (tolerances finite and positive, "
                    "max_iter a positive integer)",
    },
    "regression": {
        "output": "string, required: dependent channel",
        "terms": "array of strings: least_squares model terms",
        "constant": "boolean, default true: least_squares appends 'const'",
        "pool": "table {families, variables, extra}: stepwise candidate pool",
        "channels": "table, default {}: term variable = data channel",
    },
})


# ----------------------------------------------------------------------------- types
@dataclass(frozen=True)
class DataFile:
    """One data file of a case with its reader options and time window (path absolute)."""

    path: Path
    preset: str | None = None
    channel_map: Mapping[str, Any] | None = None
    units: Mapping[str, str] | None = None
    variable: str | None = None
    t_start: float | None = None
    t_end: float | None = None


@dataclass(frozen=True)
class ModelSpec:
    """The ``[model]`` table."""

    source: str
    options: Mapping[str, Any] = field(default_factory=dict)
    inputs: Mapping[str, str] = field(default_factory=dict)
    outputs: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class ParameterSpec:
    """One entry of ``[parameters]``: start value (None: the model's), free flag, bounds."""

    name: str
    value: float | None = None
    free: bool = True
    lower: float | None = None
    upper: float | None = None

    @property
    def bounded(self) -> bool:
        return self.lower is not None or self.upper is not None


@dataclass(frozen=True)
class InitialStateSpec:
    """The ``[initial_state]`` table (None: the method's default)."""

    values: str | tuple[float, ...] | Mapping[str, Any] | None = None
    free: bool | tuple[str, ...] | None = None
    from_maneuver: int | None = None


@dataclass(frozen=True)
class BiasSpec:
    """The ``[biases]`` table."""

    per_maneuver: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()


@dataclass(frozen=True)
class MethodSpec:
    """A ``[method]`` table: the method name and its options."""

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    """A parsed and validated case file (all paths absolute).

    ``tables`` holds the method-specific tables (for example ``regression``),
    checked by the method's adapter; ``raw`` the whole parsed TOML document.
    """

    path: Path
    name: str
    output: Path
    data: tuple[DataFile, ...]
    method: MethodSpec
    model: ModelSpec | None = None
    parameters: tuple[ParameterSpec, ...] = ()
    initial_state: InitialStateSpec = InitialStateSpec()
    biases: BiasSpec = BiasSpec()
    validation: tuple[DataFile, ...] = ()
    description: str = ""
    tables: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    raw: Mapping[str, Any] = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        """The folder of the case file (base of its relative paths)."""
        return self.path.parent

    def summary_dict(self) -> dict:
        """The ``case`` entry of result.json."""
        return {"name": self.name, "file": str(self.path),
                "data": [str(d.path) for d in self.data],
                "validation_data": [str(d.path) for d in self.validation],
                "model": None if self.model is None else self.model.source,
                "model_options": {} if self.model is None else dict(self.model.options)}


# ----------------------------------------------------------------------------- parsing
def _read_toml(path: Path) -> dict:
    where = Where(path)
    if not path.is_file():
        raise CaseFileError(f"{path}: case file not found")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CaseFileError(f"{path}: cannot read case file ({exc.strerror})") from None
    if len(raw) > _MAX_BYTES:
        raise where.error(None, f"case file is {len(raw)} bytes; a case file is at most "
                                f"{_MAX_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise where.error(None, f"not UTF-8 text (byte {exc.start}: "
                                f"{raw[exc.start:exc.start + 1]!r})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise where.error(None, f"invalid TOML: {exc}") from None
    except RecursionError:
        raise where.error(None, "invalid TOML: nested too deeply") from None


def _data_file(entry, base: Path, where: Where, key: str, defaults: dict) -> DataFile:
    if isinstance(entry, str):
        entry = {"path": entry}
    elif not isinstance(entry, Mapping):
        raise where.error(key, f"must be a path string or a table {{path, ...}}, got "
                               f"{type(entry).__name__} {entry!r}")
    where.keys(entry, _FILE_KEYS)
    if "path" not in entry:
        raise where.error(key, "has no 'path'")
    opts = {**defaults, **entry}
    path = where.string(opts["path"], f"{key}.path")
    kw: dict[str, Any] = {}
    for name in ("preset", "variable"):
        if opts.get(name) is not None:
            kw[name] = where.string(opts[name], f"{key}.{name}")
    if opts.get("channel_map") is not None:
        kw["channel_map"] = _channel_map(opts["channel_map"], where, f"{key}.channel_map")
    if opts.get("units") is not None:
        kw["units"] = where.string_table(opts["units"], f"{key}.units")
    for name in ("t_start", "t_end"):
        if name in opts:
            kw[name] = where.number(opts[name], f"{key}.{name}")
    if "t_start" in kw and "t_end" in kw and not kw["t_end"] > kw["t_start"]:
        raise where.error(f"{key}.t_end", f"{kw['t_end']:g} s is not after t_start = "
                                          f"{kw['t_start']:g} s")
    return DataFile(path=(base / path).resolve(), **kw)


def _channel_map(value, where: Where, key: str) -> dict:
    table = where.mapping(value, key)
    for name, col in table.items():
        ok = (isinstance(col, str | int) and not isinstance(col, bool)) or (
            isinstance(col, list) and len(col) == 2
            and isinstance(col[0], str | int) and not isinstance(col[0], bool)
            and isinstance(col[1], str))
        if not ok:
            raise where.error(f"{key}.{name}", "must be a column (1-based integer or header "
                                               f"name) or [column, \"unit\"], got {col!r}")
    return table


def _data_files(table: dict, base: Path, where: Where, defaults: dict) -> tuple[DataFile, ...]:
    entries = table.get("files")
    if entries is None:
        raise where.error("files", "missing: give files = [\"maneuver.asc\", ...]")
    if isinstance(entries, str | Mapping):
        entries = [entries]
    if not isinstance(entries, list) or not entries:
        raise where.error("files", "must be a non-empty array of paths or tables")
    return tuple(_data_file(e, base, where, f"files[{i + 1}]", defaults)
                 for i, e in enumerate(entries))


def _model(doc: dict, where: Where) -> ModelSpec | None:
    if "model" not in doc:
        return None
    table = _subtable(doc, "model", where)
    w = where.at("model")
    w.keys(table, _MODEL_KEYS)
    if "source" not in table:
        raise w.error("source", "missing: give source = \"module:function\" (e.g. "
                                "\"aerosid.models.library:hfb320_longitudinal\") or "
                                "\"model.py:function\"")
    source = w.string(table["source"], "source")
    if source.count(":") > 1 or source.startswith(":") or source.endswith(":") \
            or not source.strip():
        raise w.error("source", f"{source!r} must look like 'module:function' or "
                                "'model.py:function' (or name a registered model entry point)")
    return ModelSpec(source=source,
                     options=w.mapping(table.get("options", {}), "options"),
                     inputs=w.string_table(table.get("inputs", {}), "inputs"),
                     outputs=w.string_table(table.get("outputs", {}), "outputs"))


def _subtable(doc: dict, key: str, where: Where) -> dict:
    value = doc[key]
    if not isinstance(value, Mapping):
        raise where.error(key, f"must be a table [{key}], got {type(value).__name__}")
    return dict(value)


def parse_parameters(table: Mapping, where: Where) -> tuple[ParameterSpec, ...]:
    """The entries of a ``[parameters]``-style table."""
    out = []
    for name, spec in table.items():
        if not isinstance(spec, Mapping):
            out.append(ParameterSpec(name, where.number(spec, name)))
            continue
        where.keys({f"{name}.{k}": v for k, v in spec.items()},
                   [f"{name}.{k}" for k in _PARAMETER_KEYS])
        value = where.number(spec["value"], f"{name}.value") if "value" in spec else None
        free = where.boolean(spec["free"], f"{name}.free") if "free" in spec else True
        lower = where.number(spec["lower"], f"{name}.lower", finite=False) \
            if "lower" in spec else None
        upper = where.number(spec["upper"], f"{name}.upper", finite=False) \
            if "upper" in spec else None
        if lower is not None and upper is not None and not lower < upper:
            raise where.error(f"{name}.upper", f"{upper:g} is not above lower = {lower:g}")
        if value is not None and ((lower is not None and value < lower)
                                  or (upper is not None and value > upper)):
            raise where.error(f"{name}.value", f"{value:g} is outside [{lower}, {upper}]")
        out.append(ParameterSpec(name, value, free, lower, upper))
    return tuple(out)


def _initial_state(table: dict, where: Where) -> InitialStateSpec:
    where.keys(table, _X0_KEYS)
    values = table.get("values")
    if values is not None:
        if isinstance(values, str):
            where.string(values, "values", choices=_X0_WORDS)
        elif isinstance(values, list):
            values = tuple(where.number(v, f"values[{i + 1}]") for i, v in enumerate(values))
        elif isinstance(values, Mapping):
            for k, v in values.items():
                if not isinstance(v, str):
                    where.number(v, f"values.{k}")
            values = dict(values)
        else:
            raise where.error("values", "must be \"measured\", \"smoothed\", an array of "
                                        f"numbers or a table state = value, got {values!r}")
    free = table.get("free")
    if free is not None and not isinstance(free, bool):
        free = where.strings(free, "free") if isinstance(free, list) else where.boolean(
            free, "free")
    k = table.get("from_maneuver")
    if k is not None:
        k = where.integer(k, "from_maneuver", minimum=1)
    return InitialStateSpec(values, free, k)


def check_method_options(options: Mapping, where: Where) -> None:
    """Common checks of method options: tolerances finite and positive, counts positive."""
    for key in _TOLERANCES:
        if key in options:
            where.number(options[key], key, positive=True)
    for key in _COUNTS:
        if key in options:
            where.integer(options[key], key, minimum=1)


def _method(doc: dict, where: Where) -> MethodSpec:
    if "method" not in doc:
        raise where.error("method", "missing [method] table (name = \"output_error\" or another "
                                    f"method: {', '.join(method_names())})")
    table = _subtable(doc, "method", where)
    w = where.at("method")
    if "name" not in table:
        raise w.error("name", "missing: give name = \"output_error\" (or another method: "
                              f"{', '.join(method_names())})")
    name = w.string(table.pop("name"), "name")
    try:
        method_entry(name)
    except CaseFileError as exc:
        raise w.error("name", str(exc)) from None
    check_method_options(table, w)
    return MethodSpec(name, table)


def parse_case(doc: Mapping, path) -> Case:
    """Validate a parsed TOML document ``doc`` of the case file ``path``."""
    path = Path(path).resolve()
    where = Where(path)
    if not isinstance(doc, Mapping):
        raise where.error(None, "a case file is a TOML table")
    extra = method_tables()
    where.keys(doc, (*_TOP, *extra))
    for key in ("name", "description", "output"):
        if key in doc:
            where.string(doc[key], key)
    method = _method(doc, where)
    entry = method_entry(method.name)
    for key in sorted(extra - set(entry.tables)):
        if key in doc:
            raise where.error(key, f"table [{key}] does not apply to method {method.name!r}")
    base = path.parent
    if "data" not in doc:
        raise where.error("data", "missing [data] table with files = [...]")
    data_table = _subtable(doc, "data", where)
    w = where.at("data")
    w.keys(data_table, ("files", *_DATA_DEFAULTS))
    defaults = {k: data_table[k] for k in _DATA_DEFAULTS if k in data_table}
    data = _data_files(data_table, base, w, defaults)
    validation: tuple[DataFile, ...] = ()
    if "validation" in doc:
        vt = _subtable(doc, "validation", where)
        wv = where.at("validation")
        wv.keys(vt, ("files", *_DATA_DEFAULTS))
        if "files" in vt:
            vdefaults = {**{k: v for k, v in defaults.items() if k in _READER_KEYS},
                         **{k: vt[k] for k in _DATA_DEFAULTS if k in vt}}
            validation = _data_files(vt, base, wv, vdefaults)
    model = _model(doc, where)
    if model is None and entry.needs_model:
        raise where.error("model", f"missing [model] table: method {method.name!r} needs "
                                   "source = \"module:function\"")
    parameters = parse_parameters(_subtable(doc, "parameters", where), where.at("parameters")) \
        if "parameters" in doc else ()
    x0 = _initial_state(_subtable(doc, "initial_state", where), where.at("initial_state")) \
        if "initial_state" in doc else InitialStateSpec()
    biases = BiasSpec()
    if "biases" in doc:
        bt = _subtable(doc, "biases", where)
        wb = where.at("biases")
        wb.keys(bt, _BIAS_KEYS)
        biases = BiasSpec(*(wb.strings(bt.get(k, []), k) for k in _BIAS_KEYS))
    output = (base / str(doc.get("output", f"out/{path.stem}"))).resolve()
    if output.exists() and not output.is_dir():
        raise where.error("output", f"{output} is an existing file, not a folder")
    return Case(path=path, name=str(doc.get("name", path.stem)), output=output, data=data,
                method=method, model=model, parameters=parameters, initial_state=x0,
                biases=biases, validation=validation,
                description=str(doc.get("description", "")),
                tables={k: _subtable(doc, k, where) for k in entry.tables if k in doc},
                raw=doc)


def load_case(path) -> Case:
    """Read, parse and validate a TOML case file.

    Raises
    ------
    CaseFileError
        Missing or unreadable file, not UTF-8, TOML syntax error (with line),
        unknown table or key (with the closest valid one), a value of the wrong
        type or range; every message names the file, table and key.
    """
    path = Path(path).resolve()
    return parse_case(_read_toml(path), path)

