"""TOML case files: one identification described in a file, loaded into a :class:`Case`.

Paths in a case file are relative to the case file. Nothing in a case file is
ever evaluated as code: the model is named either as ``"package.module:NAME"``
(for example ``"aerosid.models.library:hfb320_longitudinal"``) or as
``"model.py:function"`` for a Python file next to the case; the function is
called with the keyword arguments of ``[model] options`` and must return a
model. The complete format is documented in the README ("Case files").
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import sys
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aerosid.data import FlightData
from aerosid.errors import CaseFileError

__all__ = ["Case", "DataSpec", "load_case", "load_model", "read_case_data"]

_TOP_KEYS = {"name", "description", "output", "data", "model", "parameters", "initial_state",
             "biases", "method", "validation", "regression"}
# methods that need no [model] table (equation error: the regression is in [regression])
_MODEL_FREE = {"least_squares", "stepwise"}


@dataclass(frozen=True)
class DataSpec:
    """One data file of a case with its reader options and time window."""

    path: Path
    preset: str | None = None
    channel_map: Mapping[str, Any] | None = None
    units: Mapping[str, str] | None = None
    variable: str | None = None
    t_start: float | None = None
    t_end: float | None = None


@dataclass(frozen=True)
class Case:
    """A parsed case file (all paths absolute)."""

    path: Path
    name: str
    data: tuple[DataSpec, ...]
    model: str | None
    model_options: Mapping[str, Any]
    method: str
    method_options: Mapping[str, Any]
    output: Path
    inputs: Mapping[str, str] = field(default_factory=dict)
    outputs: Mapping[str, str] = field(default_factory=dict)
    parameters: Mapping[str, Any] = field(default_factory=dict)
    initial_state: Mapping[str, Any] = field(default_factory=dict)
    biases: Mapping[str, Any] = field(default_factory=dict)
    validation: tuple[DataSpec, ...] = ()
    raw: Mapping[str, Any] = field(default_factory=dict)


def _table(doc, key, path, *, required=False) -> dict:
    value = doc.get(key, {})
    if required and key not in doc:
        raise CaseFileError(f"{path}: missing [{key}] table")
    if not isinstance(value, dict):
        raise CaseFileError(f"{path}: '{key}' must be a table")
    return value


def _data_specs(entries, base: Path, path: Path, key: str, defaults: dict) -> tuple[DataSpec, ...]:
    if isinstance(entries, str | dict):
        entries = [entries]
    if not isinstance(entries, list) or not entries:
        raise CaseFileError(f"{path}: [{key}] files must be a non-empty list of paths or tables")
    specs = []
    allowed = {"path", "preset", "channel_map", "units", "variable", "t_start", "t_end"}
    for i, e in enumerate(entries):
        e = {"path": e} if isinstance(e, str) else dict(e)
        unknown = set(e) - allowed
        if unknown:
            raise CaseFileError(f"{path}: [{key}] file {i + 1} has unknown keys {sorted(unknown)}")
        if "path" not in e:
            raise CaseFileError(f"{path}: [{key}] file {i + 1} has no 'path'")
        opts = {**defaults, **e}
        specs.append(DataSpec(path=(base / opts["path"]).resolve(), preset=opts.get("preset"),
                              channel_map=opts.get("channel_map"), units=opts.get("units"),
                              variable=opts.get("variable"), t_start=opts.get("t_start"),
                              t_end=opts.get("t_end")))
    return tuple(specs)


def load_case(path) -> Case:
    """Parse and validate a TOML case file.

    Raises
    ------
    CaseFileError
        Missing file, TOML syntax error (with line), unknown keys or missing tables.
    """
    path = Path(path).resolve()
    if not path.is_file():
        raise CaseFileError(f"{path}: case file not found")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(f"{path}: invalid TOML: {exc}") from None
    unknown = set(doc) - _TOP_KEYS
    if unknown:
        raise CaseFileError(f"{path}: unknown top-level keys {sorted(unknown)} "
                            f"(allowed: {sorted(_TOP_KEYS)})")
    base = path.parent
    data = _table(doc, "data", path, required=True)
    defaults = {k: data[k] for k in ("preset", "channel_map", "units", "variable") if k in data}
    if "files" not in data:
        raise CaseFileError(f"{path}: [data] needs 'files'")
    method = dict(_table(doc, "method", path, required=True))
    name = method.pop("name", None)
    if not isinstance(name, str):
        raise CaseFileError(f"{path}: [method] needs name = \"output_error\" (or another method)")
    model = _table(doc, "model", path, required=name not in _MODEL_FREE)
    if (model or name not in _MODEL_FREE) and not isinstance(model.get("source"), str):
        raise CaseFileError(f"{path}: [model] needs source = \"module:function\"")
    validation = _table(doc, "validation", path)
    return Case(
        path=path, name=str(doc.get("name", path.stem)), data=_data_specs(
            data["files"], base, path, "data", defaults),
        model=model.get("source"), model_options=dict(model.get("options", {})),
        method=name, method_options=method,
        output=(base / str(doc.get("output", f"out/{path.stem}"))).resolve(),
        inputs=dict(model.get("inputs", {})), outputs=dict(model.get("outputs", {})),
        parameters=_table(doc, "parameters", path),
        initial_state=_table(doc, "initial_state", path),
        biases=_table(doc, "biases", path),
        validation=_data_specs(validation["files"], base, path, "validation", defaults)
        if "files" in validation else (),
        raw=doc,
    )


def read_case_data(specs) -> list[FlightData]:
    """Read the data files of a case, each sliced to its time window."""
    from aerosid.io import read

    out = []
    for s in specs:
        d = read(s.path, preset=s.preset, channel_map=s.channel_map, units=s.units,
                 variable=s.variable)
        if s.t_start is not None or s.t_end is not None:
            d = d.slice(s.t_start, s.t_end)
        out.append(d)
    return out


_MODELS: dict[tuple, Any] = {}


def load_model(source: str, *, base_dir, options: Mapping[str, Any] | None = None):
    """Return the model named by ``source`` (``"pkg.module:NAME"`` or ``"file.py:NAME"``).

    The named object is called with ``options`` as keyword arguments. Within one
    process the same source, options (and model-file modification time) give the
    same model object, so its compiled simulation is reused by every step of a
    run (estimation, validation, coloured-residual bounds, report).
    """
    where = source.split(":")[0]
    file = (Path(base_dir) / where).resolve() if where.endswith(".py") else None
    key = (source, str(file), file.stat().st_mtime_ns if file and file.is_file() else None,
           json.dumps(dict(options or {}), sort_keys=True, default=repr))
    if key not in _MODELS:
        _MODELS[key] = _build_model(source, base_dir, options)
    return _MODELS[key]


def _build_model(source: str, base_dir, options):
    if source.count(":") != 1:
        raise CaseFileError(f"model source {source!r} must look like 'module:function' or "
                            "'model.py:function'")
    where, name = source.split(":")
    if where.endswith(".py"):
        file = (Path(base_dir) / where).resolve()
        if not file.is_file():
            raise CaseFileError(f"model file {file} not found")
        spec = importlib.util.spec_from_file_location(f"aerosid_case_model_{file.stem}", file)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            raise CaseFileError(f"model file {file} failed to import: {exc}") from exc
    else:
        try:
            module = importlib.import_module(where)
        except ImportError as exc:
            raise CaseFileError(f"model module {where!r} cannot be imported: {exc}") from None
    factory = getattr(module, name, None)
    if not callable(factory):
        raise CaseFileError(f"model source {source!r}: {name!r} is not a function in {where}")
    try:
        return factory(**dict(options or {}))
    except TypeError as exc:
        raise CaseFileError(f"model source {source!r}: bad [model] options: {exc}") from None
