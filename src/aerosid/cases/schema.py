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
from aerosid.cases.pipeline import step_entry, step_names
from aerosid.cases.registry import method_entry, method_names, method_tables
from aerosid.errors import AerosidError, CaseFileError

__all__ = ["SCHEMA", "BiasSpec", "Case", "DataFile", "InitialStateSpec", "MethodSpec",
           "ModelSpec", "ParameterSpec", "PipelineStep", "StageSpec", "load_case", "parse_case",
           "schema_markdown"]

_TOP = ("name", "description", "output", "data", "validation", "model", "parameters",
        "initial_state", "biases", "method", "stage", "stage_passes", "pipeline", "constants",
        "reference")
_FILE_KEYS = ("path", "preset", "channel_map", "units", "variable", "t_start", "t_end",
              "label", "segments")
_STAGE_KEYS = ("name", "method", "free", "assign", "outputs", "weights", "pseudo_inputs",
               "options", "regression")
_READER_KEYS = ("preset", "channel_map", "units", "variable")
_DATA_DEFAULTS = (*_READER_KEYS, "t_start", "t_end")
_VALIDATION_KEYS = ("files", "reestimate", *_DATA_DEFAULTS)
_MODEL_KEYS = ("source", "options", "inputs", "outputs")
_PARAMETER_KEYS = ("value", "free", "lower", "upper")
_X0_KEYS = ("values", "free", "from_maneuver")
_X0_WORDS = ("measured", "smoothed")
_BIAS_KEYS = ("per_maneuver", "outputs")
#: what ``[validation] reestimate`` may name: :data:`aerosid.validation.prediction.REESTIMABLE`
#: (repeated here: importing that module imports numpy)
VALIDATION_REESTIMABLE = ("x0", "biases")
# method options checked here for every method (the adapter checks the rest)
_TOLERANCES = ("tol_cost", "tol_param", "tol_gradient", "tol")
_COUNTS = ("max_iter",)
#: keys of ``[method] multistart = { ... }`` and the methods that take it
MULTISTART_KEYS = ("n", "spread", "seed", "tol_std", "rtol_cost")
MULTISTART_METHODS = ("output_error", "filter_error")
_MAX_BYTES = 16 * 2**20

#: table -> {key: (type and default, meaning)}: every key a case file may hold
SCHEMA: Mapping[str, Mapping[str, tuple[str, str]]] = MappingProxyType({
    "top level": {
        "name": ("string, default the file stem", "title of the run"),
        "description": ("string, default \"\"", "free text"),
        "output": ("string, default \"out/<file stem>\"",
                   "output folder of result.json and report.html, relative to the case file "
                   "(not an existing file)"),
        "stage_passes": ("integer, default 1", "times the [[stage]] sequence runs, each pass "
                                               "from the values the previous one left"),
    },
    "data": {
        "files": ("array of strings or tables, required", "the maneuvers, one per file"),
        "preset": ("string, optional", "reader preset of every file"),
        "channel_map": ("table, optional", "name = column or [column, unit] (1-based)"),
        "units": ("table, optional", "channel = source unit"),
        "variable": ("string, optional", "MATLAB variable holding the matrix"),
        "t_start": ("number, optional", "time window start of every file [s]"),
        "t_end": ("number, optional", "time window end of every file [s]"),
    },
    "data.files[]": {
        "path": ("string, required", "data file"),
        "preset": ("string, default [data] preset", "reader preset"),
        "channel_map": ("table, default [data] channel_map", "channel map"),
        "units": ("table, default [data] units", "source units"),
        "variable": ("string, default [data] variable", "MATLAB variable"),
        "t_start": ("number, default [data] t_start", "keep samples from this time [s]"),
        "t_end": ("number, default [data] t_end", "keep samples up to this time [s]"),
        "label": ("string, default the file name", "name of the maneuver in tables"),
        "segments": ("table, optional", "segment = [t_start, t_end]: one maneuver per segment, "
                                        "labelled \"<label>:<segment>\""),
    },
    "validation": {
        "files": ("array of strings or tables, optional",
                  "maneuvers predicted with the final model (what reestimate names is "
                  "estimated again on them); entries as in [data] files"),
        "reestimate": ("array of \"x0\", \"biases\", default [\"x0\", \"biases\"]",
                       "estimated again on the validation maneuvers with the derivatives "
                       "frozen; [] predicts with nothing re-estimated (x0 as [initial_state] "
                       "gives it, or measured)"),
        "preset": ("string, default [data] preset", "reader preset"),
        "channel_map": ("table, default [data] channel_map", "channel map"),
        "units": ("table, default [data] units", "source units"),
        "variable": ("string, default [data] variable", "MATLAB variable"),
        "t_start": ("number, optional", "time window start of every validation file [s]"),
        "t_end": ("number, optional", "time window end of every validation file [s]"),
    },
    "model": {
        "source": ("string, required unless no method needs a model",
                   "\"aerosid.models.library:NAME\", \"model.py:NAME\" or an entry point"),
        "options": ("table, default {}", "keyword arguments of the model factory"),
        "inputs": ("table, default {}", "model input = data channel"),
        "outputs": ("table, default {}", "model output = data channel"),
    },
    "parameters": {
        "<name>": ("number or table", "a number: free, with this start value"),
        "<name>.value": ("number, default the model's", "start value (SI)"),
        "<name>.free": ("boolean, default true", "estimated (true) or held (false); a "
                                                 "delay_<input> entry fixes a time delay"),
        "<name>.lower": ("number, default -inf", "lower bound"),
        "<name>.upper": ("number, default +inf", "upper bound"),
    },
    "initial_state": {
        "values": ("\"measured\", \"smoothed\", array or table, default \"measured\"",
                   "x0 of every maneuver (table: state = value or channel)"),
        "free": ("boolean or array of states, default false (compatibility: true)",
                 "x0 estimated per maneuver"),
        "from_maneuver": ("integer, optional", "maneuver k's measured x0 for every maneuver"),
    },
    "biases": {
        "per_maneuver": ("array of strings, default []", "parameters estimated per maneuver"),
        "outputs": ("array of strings, default []", "free additive output biases per maneuver"),
    },
    "constants": {
        "<name>": ("number or table {value, unit}", "constant of the [[pipeline]] expressions, "
                                                    "converted to SI"),
    },
    "pipeline[]": {
        "step": ("string, required", "a registered step: " + ", ".join(step_names())),
        "<option>": ("as the step function", "its keyword options"),
    },
    "reference": {
        "<name>": ("number", "reference value (wind tunnel, CFD, handbook): estimate, reference, "
                             "absolute and relative error are shown"),
    },
    "stage[]": {
        "name": ("string, default \"stage <k>\"", "name in tables and the report"),
        "method": ("string, required", "a registered method"),
        "free": ("array of strings, default the [parameters] free flags",
                 "parameters estimated in this stage; all others fixed at their current values"),
        "assign": ("table, default {}", "model parameter = name in this stage's result "
                                        "(Cm_alpha = \"alpha\" after a regression)"),
        "outputs": ("array of strings, default all", "model outputs fitted in this stage"),
        "weights": ("table, optional", "model output = weight of the Nelder-Mead cost "
                                       "(others 0)"),
        "pseudo_inputs": ("table, default {}", "model state = data channel: the measured "
                                               "signal replaces the state in this stage"),
        "options": ("table, default {}", "the method's keyword options"),
        "regression": ("table, optional", "the [regression] table of an equation-error stage"),
    },
    "method": {
        "name": ("string, required without [[stage]]", "one of " + ", ".join(method_names())),
        "<option>": ("as the estimator", "its keyword options; tolerances (tol_*) finite and "
                                         "positive, max_iter a non-negative integer"),
        "prefilter_bounds": ("table {cutoff_hz}, optional",
                             "output_error, filter_error: Cramér–Rao std times 1/(2 f_c Δt) for "
                             "data low-passed at cutoff_hz [Hz] (airship study eq. 4.38)"),
        "multistart": ("table {n, spread, seed, tol_std, rtol_cost}, optional",
                       "output_error, filter_error: after the estimate, n more runs from the "
                       "free parameters' start values scattered by θ₀(1 + spread·N(0, 1)) "
                       "(spread default 0.3, seed default 0): do they reach the same optimum "
                       "(cost within rtol_cost, default 1e-6; parameters within tol_std std, "
                       "default 0.1)? "
                       "(airship study 6.5.3)"),
    },
    "regression": {
        "output": ("string, required", "dependent channel"),
        "terms": ("array of strings", "least_squares: the model terms (alpha^2*de, "
                                      "(alpha-0.1)+)"),
        "constant": ("boolean, default true", "least_squares: append the term 'const'"),
        "pool": ("table {families, variables, extra}", "stepwise: the candidate pool"),
        "channels": ("table, default {}", "term variable = data channel"),
        "coefficients": ("table of tables", "coefficients: NAME = {terms or pool, reference, "
                                            "options} per coefficient"),
        "defaults": ("table, default {}", "coefficients: options (or pool) shared by all"),
        "variables": ("array of strings", "orthogonal: the independent variables (one entry "
                                          "each in [method] max_orders)"),
    },
})


def schema_markdown() -> str:
    """:data:`SCHEMA` as the README's Markdown tables (the README is checked against it)."""
    parts = []
    for table, keys in SCHEMA.items():
        if table == "top level":
            title = "top level"
        elif table == "data.files[]":
            title = "[data] files = [{ ... }] (and [validation] files)"
        elif table.endswith("[]"):
            title = f"[[{table[:-2]}]]"
        else:
            title = f"[{table}]"
        rows = "\n".join(f"| `{k}` | {kind} | {meaning} |" for k, (kind, meaning) in keys.items())
        parts.append(f"**{title}**\n\n| key | type, default | meaning |\n|---|---|---|\n{rows}")
    return "\n\n".join(parts) + "\n"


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
    label: str = ""
    segments: tuple[tuple[str, float, float], ...] = ()


@dataclass(frozen=True)
class PipelineStep:
    """One ``[[pipeline]]`` step: its registered name and keyword options."""

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"step": self.name, "options": dict(self.options)}


@dataclass(frozen=True)
class StageSpec:
    """One ``[[stage]]``: a method run on the current parameter values."""

    name: str
    method: MethodSpec
    free: tuple[str, ...] | None = None
    assign: Mapping[str, str] = field(default_factory=dict)
    weights: Mapping[str, float] = field(default_factory=dict)
    regression: Mapping[str, Any] | None = None
    outputs: tuple[str, ...] | None = None
    pseudo_inputs: Mapping[str, str] = field(default_factory=dict)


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
    validation_reestimate: tuple[str, ...] = VALIDATION_REESTIMABLE
    description: str = ""
    stages: tuple[StageSpec, ...] = ()
    stage_passes: int = 1
    pipeline: tuple[PipelineStep, ...] = ()
    constants: Mapping[str, float] = field(default_factory=dict)
    reference: Mapping[str, float] = field(default_factory=dict)
    tables: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    raw: Mapping[str, Any] = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        """The folder of the case file (base of its relative paths)."""
        return self.path.parent

    def summary_dict(self) -> dict:
        """The ``case`` entry of result.json."""
        out = {"name": self.name, "file": str(self.path),
               "data": [str(d.path) for d in self.data],
               "validation_data": [str(d.path) for d in self.validation],
               "model": None if self.model is None else self.model.source,
               "model_options": {} if self.model is None else dict(self.model.options)}
        if self.validation:
            out["validation_reestimate"] = list(self.validation_reestimate)
        if self.pipeline:
            out["pipeline"] = [p.to_dict() for p in self.pipeline]
        if self.constants:
            out["constants"] = dict(self.constants)
        return out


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


def _path_string(where: Where, value, key: str) -> str:
    """A path string of the case file (no NUL byte, which no file system accepts)."""
    text = where.string(value, key)
    if "\x00" in text:
        raise where.error(key, f"is not a usable path (it contains a NUL byte): {text!r}")
    return text


def _data_file(entry, base: Path, where: Where, key: str, defaults: dict) -> DataFile:
    if isinstance(entry, str):
        entry = {"path": entry}
    elif not isinstance(entry, Mapping):
        raise where.error(key, f"must be a path string or a table {{path, ...}}, got "
                               f"{type(entry).__name__} {entry!r}")
    where.keys({f"{key}.{k}": v for k, v in entry.items()}, [f"{key}.{k}" for k in _FILE_KEYS])
    if "path" not in entry:
        raise where.error(key, "has no 'path'")
    opts = {**defaults, **entry}
    path = _path_string(where, opts["path"], f"{key}.path")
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
    file = (base / path).resolve()
    kw["label"] = where.string(entry["label"], f"{key}.label") if "label" in entry \
        else file.name
    if "segments" in entry:
        kw["segments"] = _segments(entry["segments"], where, f"{key}.segments")
    return DataFile(path=file, **kw)


def _segments(value, where: Where, key: str) -> tuple[tuple[str, float, float], ...]:
    table = where.mapping(value, key)
    if not table:
        raise where.error(key, "must name at least one segment = [t_start, t_end]")
    out = []
    for name, span in table.items():
        if not isinstance(span, list) or len(span) != 2:
            raise where.error(f"{key}.{name}", f"must be [t_start, t_end], got {span!r}")
        t0 = where.number(span[0], f"{key}.{name}[1]")
        t1 = where.number(span[1], f"{key}.{name}[2]")
        if not t1 > t0:
            raise where.error(f"{key}.{name}", f"t_end = {t1:g} s is not after t_start = "
                                               f"{t0:g} s")
        out.append((name, t0, t1))
    return tuple(out)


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


def check_method_options(options: Mapping, where: Where, method: str | None = None, *,
                         prefix: str = "") -> None:
    """Common checks of method options: tolerances finite and positive, counts positive,
    the ``multistart`` table."""
    for key in _TOLERANCES:
        if key in options:
            where.number(options[key], prefix + key, positive=True)
    for key in _COUNTS:
        if key in options:
            where.integer(options[key], prefix + key, minimum=0)
    if "multistart" in options:
        if method is not None and method not in MULTISTART_METHODS:
            raise where.error(prefix + "multistart", f"does not apply to method {method!r} "
                                                     f"(only {', '.join(MULTISTART_METHODS)})")
        multistart_options(options["multistart"], where, prefix + "multistart")


def multistart_options(value, where: Where, key: str = "multistart") -> dict:
    """The checked ``multistart = { n, spread, seed, tol_std, rtol_cost }`` table with its
    defaults (keywords of :func:`aerosid.estimation.multistart.multistart`)."""
    table = where.mapping(value, key)
    where.keys({f"{key}.{k}": v for k, v in table.items()},
               [f"{key}.{k}" for k in MULTISTART_KEYS])
    if "n" not in table:
        raise where.error(key, "needs n = <number of scattered starts>")
    return {"n": where.integer(table["n"], f"{key}.n", minimum=1),
            "spread": where.number(table.get("spread", 0.3), f"{key}.spread", positive=True),
            "seed": where.integer(table.get("seed", 0), f"{key}.seed", minimum=0),
            "tol_std": where.number(table.get("tol_std", 0.1), f"{key}.tol_std", positive=True),
            "rtol_cost": where.number(table.get("rtol_cost", 1e-6), f"{key}.rtol_cost",
                                      positive=True)}


def _method_name(value, w: Where, key: str) -> str:
    name = w.string(value, key)
    try:
        method_entry(name)
    except CaseFileError as exc:
        raise w.error(key, str(exc)) from None
    return name


def _method(doc: dict, where: Where) -> MethodSpec:
    if "method" not in doc:
        raise where.error("method", "missing [method] table (name = \"output_error\" or another "
                                    f"method: {', '.join(method_names())}) or [[stage]] tables")
    table = _subtable(doc, "method", where)
    w = where.at("method")
    if "name" not in table:
        raise w.error("name", "missing: give name = \"output_error\" (or another method: "
                              f"{', '.join(method_names())})")
    name = _method_name(table.pop("name"), w, "name")
    check_method_options(table, w, name)
    return MethodSpec(name, table)


def _array_of_tables(doc: dict, key: str, where: Where) -> list[dict]:
    value = doc[key]
    if isinstance(value, Mapping):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
        raise where.error(key, f"must be an array of tables [[{key}]]")
    return [dict(v) for v in value]


def _stages(doc: dict, where: Where) -> tuple[StageSpec, ...]:
    out = []
    for k, table in enumerate(_array_of_tables(doc, "stage", where)):
        w = where.at(f"stage {k + 1}")
        w.keys(table, _STAGE_KEYS)
        if "method" not in table:
            raise w.error("method", f"missing: give method = \"output_error\" (or another: "
                                    f"{', '.join(method_names())})")
        name = w.string(table.get("name", f"stage {k + 1}"), "name")
        method = _method_name(table["method"], w, "method")
        options = w.mapping(table.get("options", {}), "options")
        check_method_options(options, w, method, prefix="options.")
        free = w.strings(table["free"], "free") if "free" in table else None
        weights = {o: w.number(v, f"weights.{o}")
                   for o, v in w.mapping(table.get("weights", {}), "weights").items()}
        regression = w.mapping(table["regression"], "regression") \
            if "regression" in table else None
        if regression is not None and "regression" not in method_entry(method).tables:
            raise w.error("regression", f"does not apply to method {method!r}")
        outputs = w.strings(table["outputs"], "outputs", allow_empty=False) \
            if "outputs" in table else None
        out.append(StageSpec(name, MethodSpec(method, options), free,
                             w.string_table(table.get("assign", {}), "assign"), weights,
                             regression, outputs,
                             w.string_table(table.get("pseudo_inputs", {}), "pseudo_inputs")))
    if not out:
        raise where.error("stage", "holds no stage")
    names = [s.name for s in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise where.error("stage", f"stage names must differ: {dup} repeated")
    return tuple(out)


def _reestimate(value, where: Where, has_files: bool) -> tuple[str, ...]:
    """``[validation] reestimate``: distinct names of :data:`VALIDATION_REESTIMABLE`."""
    names = where.strings(value, "reestimate")
    for i, name in enumerate(names):
        where.string(name, f"reestimate[{i + 1}]", choices=VALIDATION_REESTIMABLE)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise where.error("reestimate", f"names {dup} more than once")
    if not has_files:
        raise where.error("reestimate", "applies to validation files: give files = [...]")
    return names


def _pipeline(doc: dict, where: Where) -> tuple[PipelineStep, ...]:
    out = []
    for k, table in enumerate(_array_of_tables(doc, "pipeline", where)):
        w = where.at(f"pipeline {k + 1}")
        if "step" not in table:
            raise w.error("step", f"missing: give step = \"derive\" (or another: "
                                  f"{', '.join(step_names())})")
        name = w.string(table.pop("step"), "step")
        try:
            step_entry(name)
        except CaseFileError as exc:
            raise w.error("step", str(exc)) from None
        out.append(PipelineStep(name, table))
    return tuple(out)


def _constants(table: dict, where: Where) -> dict[str, float]:
    from aerosid.units import to_si

    out = {}
    for name, spec in table.items():
        if not name.isidentifier():
            raise where.error(name, "a constant name must be an identifier")
        if isinstance(spec, Mapping):
            where.keys({f"{name}.{k}": v for k, v in spec.items()},
                       [f"{name}.value", f"{name}.unit"])
            value = where.number(spec.get("value"), f"{name}.value")
            unit = where.string(spec.get("unit", ""), f"{name}.unit")
            try:
                out[name] = float(to_si(value, unit)) if unit else value
            except AerosidError as exc:
                raise where.error(f"{name}.unit", str(exc)) from None
        else:
            out[name] = where.number(spec, name)
    return out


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
    stages = _stages(doc, where) if "stage" in doc else ()
    if stages and "method" in doc:
        raise where.error("method", "give either [method] or [[stage]] tables, not both")
    passes = where.integer(doc.get("stage_passes", 1), "stage_passes", minimum=1)
    if passes > 1 and not stages:
        raise where.error("stage_passes", "applies to [[stage]] tables only")
    method = _method(doc, where) if not stages else stages[-1].method
    entry = method_entry(method.name)
    for key in sorted(extra - set(entry.tables)):
        if key in doc and not stages:
            raise where.error(key, f"table [{key}] does not apply to method {method.name!r}")
    needs_model = any(method_entry(s.method.name).needs_model for s in stages) \
        if stages else entry.needs_model
    base = path.parent
    if "data" not in doc:
        raise where.error("data", "missing [data] table with files = [...]")
    data_table = _subtable(doc, "data", where)
    w = where.at("data")
    w.keys(data_table, ("files", *_DATA_DEFAULTS))
    defaults = {k: data_table[k] for k in _DATA_DEFAULTS if k in data_table}
    data = _data_files(data_table, base, w, defaults)
    validation: tuple[DataFile, ...] = ()
    reestimate = VALIDATION_REESTIMABLE
    if "validation" in doc:
        vt = _subtable(doc, "validation", where)
        wv = where.at("validation")
        wv.keys(vt, _VALIDATION_KEYS)
        if "files" in vt:
            vdefaults = {**{k: v for k, v in defaults.items() if k in _READER_KEYS},
                         **{k: vt[k] for k in _DATA_DEFAULTS if k in vt}}
            validation = _data_files(vt, base, wv, vdefaults)
        if "reestimate" in vt:
            reestimate = _reestimate(vt["reestimate"], wv, bool(validation))
    model = _model(doc, where)
    if model is None and needs_model:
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
    output = (base / _path_string(where, doc.get("output", f"out/{path.stem}"), "output")
              ).resolve()
    if output.exists() and not output.is_dir():
        raise where.error("output", f"{output} is an existing file, not a folder")
    reference = {}
    if "reference" in doc:
        wr = where.at("reference")
        reference = {k: wr.number(v, k) for k, v in _subtable(doc, "reference", where).items()}
    return Case(path=path, name=str(doc.get("name", path.stem)), output=output, data=data,
                method=method, model=model, parameters=parameters, initial_state=x0,
                biases=biases, validation=validation, validation_reestimate=reestimate,
                description=str(doc.get("description", "")), stages=stages,
                stage_passes=passes,
                pipeline=_pipeline(doc, where) if "pipeline" in doc else (),
                constants=_constants(_subtable(doc, "constants", where),
                                     where.at("constants")) if "constants" in doc else {},
                reference=reference,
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

