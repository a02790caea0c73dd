"""MATLAB ``.mat`` files (v4–v7, read with :func:`scipy.io.loadmat`).

Three layouts:

* **one matrix** (FVSysID ``fAttasElv1.mat``: a 626 × 45 matrix named like the
  file), read with a table preset (``'fvsysid-attas'``) or a channel map; column 1
  is time unless the map says otherwise;
* **SIDPAC standard** (``preset='sidpac-standard'``): ``fdata`` (n × ≤90) with time
  in ``t``; scalar constants (``sarea``, ``bspan``, ``cbar``, ``dt``, ``g``) are
  converted to SI and kept in ``metadata['constants']`` (units in
  ``metadata['constant_units']``), descriptive strings (``fds.aircraft`` ...) in
  ``metadata['description']``;
* **named arrays** (no preset, a ``t`` vector present, e.g. SIDPAC demo files):
  every numeric array with ``len(t)`` rows becomes channels ``name`` (vector) or
  ``name_1 .. name_k`` (matrix), **unconverted** unless ``units`` says what they
  are; numeric scalars go to ``metadata['constants']`` as stored;
* **time-less named arrays** (no preset, channel map or variable, no ``t``, and not
  exactly one matrix: tables such as SIDPAC's ``offit_demo_data.mat``): as named
  arrays, with the samples the rows of the arrays of the most common row count; the
  time vector is the sample index and ``metadata['time_less']`` is True, so that
  only methods that need no time (regression) accept the data.

MATLAB v7.3 (HDF5) files are not supported (save with ``-v7``).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import DataFileError
from aerosid.io._common import (
    ChannelMap,
    RawColumn,
    assemble,
    check_path,
    resolve_columns,
    table_columns,
)
from aerosid.io.mat5_check import check_mat5
from aerosid.io.presets import Preset, get_preset
from aerosid.units import lookup

__all__ = ["load_mat_guarded", "load_mat_variables", "read_mat"]


_LOAD_OPTIONS = {"squeeze_me": True, "struct_as_record": False}
_CHILD = (
    "import pickle, sys\n"
    "from scipy.io import loadmat\n"
    "d = loadmat(sys.argv[1], squeeze_me=True, struct_as_record=False)\n"
    "sys.stdout.buffer.write(pickle.dumps({k: v for k, v in d.items() if k[:2] != '__'}))\n"
)


def load_mat_guarded(path, *, timeout: float = 300.0) -> dict:
    """Variables of a MATLAB file read by scipy in a separate Python process.

    For files whose structure :func:`~aerosid.io.mat5_check.check_mat5` cannot
    vouch for (function handles, opaque objects): a crash of scipy's compiled
    reader then ends the child, not the caller. Costs a Python start and a scipy
    import (about 0.5 s) plus a pickle round trip.

    Raises
    ------
    DataFileError
        The child failed or was killed by a signal (named).
    """
    import pickle
    import signal
    import subprocess
    import sys

    try:
        proc = subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True,
                              timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise DataFileError(f"{path}: reading the MATLAB file took over {timeout:g} s") from None
    if proc.returncode < 0:
        name = signal.Signals(-proc.returncode).name
        raise DataFileError(f"{path}: not a readable MATLAB file: scipy's reader crashed "
                            f"({name}) on it (corrupt file?)")
    if proc.returncode:
        lines = proc.stderr.decode("utf-8", "replace").strip().splitlines()
        raise DataFileError(f"{path}: not a readable MATLAB file (truncated or corrupt?): "
                            f"{lines[-1] if lines else f'exit status {proc.returncode}'}")
    return pickle.loads(proc.stdout)  # written by our own child process above


def load_mat_variables(path) -> dict:
    """Variables of a MATLAB file (``squeeze_me``, structs as attribute objects).

    A MAT v5 file is first checked element by element
    (:func:`~aerosid.io.mat5_check.check_mat5`), so that a corrupt header cannot
    crash scipy's compiled reader and with it the process; a file holding
    elements that check does not cover is read in a separate process
    (:func:`load_mat_guarded`).

    Raises
    ------
    DataFileError
        If the file is missing, empty, truncated, corrupt, not a MAT file or v7.3 (HDF5).
    """
    path = check_path(path)
    from scipy.io import loadmat

    buf = path.read_bytes()
    if not check_mat5(path, buf):
        return load_mat_guarded(path)
    try:
        data = loadmat(io.BytesIO(buf), **_LOAD_OPTIONS)
    except NotImplementedError as exc:
        raise DataFileError(
            f"{path}: MATLAB v7.3 (HDF5) files are not supported; save with -v7 ({exc})"
        ) from None
    except Exception as exc:  # scipy raises ValueError, TypeError, OSError, MatReadError...
        raise DataFileError(
            f"{path}: not a readable MATLAB file (truncated or corrupt?): "
            f"{type(exc).__name__}: {exc}"
        ) from None
    return {k: v for k, v in data.items() if not k.startswith("__")}


def _is_numeric(v) -> bool:
    return isinstance(v, np.ndarray) and v.dtype.kind in "biuf"


def _matrices(variables: dict) -> list[str]:
    return [k for k, v in variables.items() if _is_numeric(v) and v.ndim == 2]


def _find_matrix(path: Path, variables: dict, variable: str | None) -> tuple[str, np.ndarray]:
    listing = ", ".join(f"{k} {getattr(v, 'shape', '')}" for k, v in variables.items())
    if variable is None:
        if path.stem in variables:
            variable = path.stem
        else:
            mats = _matrices(variables)
            if len(mats) != 1:
                raise DataFileError(
                    f"{path}: no variable named like the file ({path.stem!r}) and "
                    f"{len(mats)} matrices to choose from; pass variable=... "
                    f"(variables: {listing or 'none'})"
                )
            variable = mats[0]
    if variable not in variables:
        raise DataFileError(
            f"{path}: the expected variable {variable!r} is not in the file "
            f"(variables: {listing or 'none'})"
        )
    value = variables[variable]
    if not _is_numeric(value) or value.ndim != 2:
        raise DataFileError(
            f"{path}: wrong matrix shape: variable {variable!r} must be a 2-D numeric matrix "
            f"(samples × channels), got {type(value).__name__} of shape "
            f"{getattr(value, 'shape', None)}"
        )
    return variable, np.asarray(value, dtype=np.float64)


def _time_vector(path: Path, variables: dict, name: str) -> np.ndarray:
    if name not in variables:
        raise DataFileError(f"{path}: the expected time variable {name!r} is not in the file")
    t = variables[name]
    if not _is_numeric(t) or t.ndim != 1:
        raise DataFileError(
            f"{path}: wrong matrix shape: time {name!r} must be a numeric vector, got shape "
            f"{getattr(t, 'shape', None)}"
        )
    return np.asarray(t, dtype=np.float64)


def _scalars(variables: dict) -> dict:
    return {k: float(v) for k, v in variables.items()
            if isinstance(v, int | float | np.number) and not isinstance(v, bool)}


def _strings(obj) -> dict:
    """String (and integer) fields of a struct such as SIDPAC's ``fds``."""
    out = {}
    for name in getattr(obj, "_fieldnames", ()):
        v = getattr(obj, name)
        if isinstance(v, str) and v.strip():
            out[name] = v.strip()
        elif isinstance(v, int | np.integer):
            out[name] = int(v)
    return out


def _read_table(path, variables, preset, variable, channel_map, units, allow_nonfinite):
    name, matrix = _find_matrix(path, variables, variable or (preset and preset.mat_variable))
    time, cols = resolve_columns(f"{path} ({name})", matrix.shape[1], preset=preset,
                                 channel_map=channel_map)
    t, raw = table_columns(matrix, time, cols, lambda k: f"{name}(:,{k})")
    return assemble(
        str(path), t, time.unit, raw, units=units, allow_nonfinite=allow_nonfinite,
        row_label=lambda i: f"row {i + 1} of {name!r}",
        derived=preset.derived if preset else (),
        metadata={"reader": "mat", "preset": preset.name if preset else None,
                  "variable": name},
    )


def _read_sidpac(path, variables, preset, channel_map, units, allow_nonfinite):
    var = preset.mat_variable or "fdata"
    name, matrix = _find_matrix(path, variables, var)
    t = _time_vector(path, variables, "t")
    if t.size != matrix.shape[0]:
        raise DataFileError(
            f"{path}: wrong matrix shape: {name!r} has {matrix.shape[0]} rows but time 't' has "
            f"{t.size} samples"
        )
    time, cols = resolve_columns(f"{path} ({name})", matrix.shape[1], preset=preset,
                                 channel_map=channel_map)
    _, raw = table_columns(matrix, time, cols, lambda k: f"{name}(:,{k})")
    constants, constant_units = {}, {}
    for key, unit in preset.constants.items():
        if key in variables and _is_numeric(np.asarray(variables[key])) \
                and np.ndim(variables[key]) == 0:
            spec = lookup(unit, where=f"{path}, constant {key!r}")
            constants[key] = float(variables[key]) * spec.factor + spec.offset
            constant_units[key] = spec.si
    description = _strings(variables["fds"]) if "fds" in variables else {}
    description.update({k: v.strip() for k, v in variables.items()
                        if isinstance(v, str) and v.strip()})
    return assemble(
        str(path), t, "s", raw, units=units, allow_nonfinite=allow_nonfinite,
        row_label=lambda i: f"row {i + 1} of {name!r}",
        derived=preset.derived,
        metadata={"reader": "mat", "preset": preset.name, "variable": name,
                  "constants": constants, "constant_units": constant_units,
                  "description": description},
    )


def _sample_count(path: Path, variables: dict) -> int:
    """The most common row count of the numeric arrays (a time-less file's samples)."""
    rows = [v.shape[0] for v in variables.values()
            if _is_numeric(v) and v.ndim in (1, 2) and v.shape[0] > 1]
    counts = {n: rows.count(n) for n in set(rows)}
    best = sorted(counts, key=lambda n: -counts[n])
    if not best or (len(best) > 1 and counts[best[0]] == counts[best[1]]):
        sizes = ", ".join(f"{n} rows: {c} arrays" for n, c in counts.items()) or "no arrays"
        raise DataFileError(f"{path}: no time vector 't' and no most common row count of the "
                            f"arrays to take as the samples ({sizes}); pass variable=... or a "
                            "channel map")
    return best[0]


def _read_named(path, variables, units, allow_nonfinite):
    time_less = "t" not in variables
    t = np.arange(float(_sample_count(path, variables))) if time_less \
        else _time_vector(path, variables, "t")
    raw: list[RawColumn] = []
    skipped = []
    for key, v in variables.items():
        if key == "t":
            continue
        if not _is_numeric(v) or v.ndim not in (1, 2) or v.shape[0] != t.size:
            if not (_is_numeric(np.asarray(v)) and np.ndim(v) == 0):
                skipped.append(key)
            continue
        if v.ndim == 1:
            raw.append(RawColumn(key, v, "", key, "as stored (unconverted)"))
        else:
            labels = variables.get(f"{key}_names")
            labels = list(np.atleast_1d(labels)) if labels is not None else []
            for j in range(v.shape[1]):
                label = str(labels[j]).strip() if len(labels) == v.shape[1] else ""
                raw.append(RawColumn(f"{key}_{j + 1}", v[:, j], "", f"{key}(:,{j + 1})",
                                     f"{label} (unconverted)" if label else "unconverted"))
    if not raw:
        sizes = ", ".join(f"{k} {v.shape}" for k, v in variables.items()
                          if k != "t" and _is_numeric(v) and v.ndim in (1, 2)) or "none"
        raise DataFileError(
            f"{path}: wrong matrix shape: no numeric array has as many rows as time 't' "
            f"({t.size} samples); arrays: {sizes}")
    return assemble(
        str(path), t, "s", raw, units=units, allow_nonfinite=allow_nonfinite,
        row_label=lambda i: f"row {i + 1}",
        metadata={"reader": "mat", "preset": None, "constants": _scalars(variables),
                  "skipped_variables": skipped, **({"time_less": True} if time_less else {})},
    )


def read_mat(
    path,
    *,
    preset: str | Preset | None = None,
    channel_map: ChannelMap | None = None,
    units: Mapping[str, str] | None = None,
    allow_nonfinite: bool = False,
    variable: str | None = None,
) -> FlightData:
    """Read a MATLAB ``.mat`` file.

    Parameters
    ----------
    path : str or Path
        The file.
    preset : str or Preset, optional
        ``'fvsysid-attas'`` (one matrix), ``'sidpac-standard'`` (``fdata`` + ``t``),
        or any table preset.
    channel_map : mapping, optional
        ``name -> column`` or ``name -> (column, unit)``, columns **1-based**, for the
        one-matrix layout (``'time'`` picks the time column, default 1).
    units : mapping, optional
        ``name -> source unit`` overriding the preset's; for the named-array layout
        the only way to have channels converted.
    allow_nonfinite : bool, default False
        Keep NaN/inf channel values instead of raising.
    variable : str, optional
        Variable holding the matrix (default: the preset's, else the one named like
        the file, else the only 2-D matrix).

    Returns
    -------
    FlightData

    Raises
    ------
    DataFileError
        Missing, empty, truncated or corrupt file; expected variable absent; wrong
        matrix shape.
    ChannelError, TimeVectorError, UnitError, PresetError
        Bad channel map or values, bad time stamps, unknown unit or preset.

    Examples
    --------
    >>> d = read_mat("fAttasElv1.mat", preset="fvsysid-attas")  # doctest: +SKIP
    >>> d.channel("alpha").source_unit  # doctest: +SKIP
    'deg'
    """
    path = check_path(path)
    preset = None if preset is None else get_preset(preset)
    variables = load_mat_variables(path)
    if preset is not None and preset.kind == "sidpac":
        return _read_sidpac(path, variables, preset, channel_map, units, allow_nonfinite)
    if preset is None and channel_map is None and variable is None and "t" in variables \
            and path.stem not in variables:
        return _read_named(path, variables, units, allow_nonfinite)
    if preset is None and channel_map is None and variable is None and "t" not in variables \
            and path.stem not in variables and len(_matrices(variables)) != 1:
        return _read_named(path, variables, units, allow_nonfinite)   # time-less table
    return _read_table(path, variables, preset, variable, channel_map, units, allow_nonfinite)
