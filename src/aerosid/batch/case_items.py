"""A case file applied to many data files: the items, their runner and the written summary.

:func:`run_case_batch` reads the case once (errors in it stop the batch before
anything runs), makes one item per data file (or segment), runs them with
:func:`aerosid.batch.run_batch` and writes, atomically, under the output folder:

``items/<key>.json``
    every finished item's result record (as ``aerosid run`` writes it) and outcome;
``summary.csv``, ``summary.parquet``, ``summary.json``
    the fleet table (:func:`aerosid.batch.fleet_rows`): one row per item;

The fleet report (``fleet.html``) is drawn by the report layer:
:func:`aerosid.report.fleet.write_fleet_report` (``aerosid batch`` writes it).

Each item replaces the case's ``[data] files`` by its own file (with the case's
reader options: preset, channel map, units) and, for a segment, its time window;
``[validation]`` files do not apply to a batch.
"""

from __future__ import annotations

import glob
import hashlib
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import numpy as np

from aerosid.batch.fleet import CONDITIONS, ItemOutcome, fleet_rows
from aerosid.batch.run import BatchItem, BatchResult, run_batch
from aerosid.errors import BatchError

__all__ = ["CaseItemRunner", "batch_items", "case_digest", "flight_conditions",
           "run_case_batch", "segment_items"]

#: data channels read as airspeed and altitude, first found wins
_AIRSPEED = ("V", "V_a", "Vt", "vt", "airspeed", "TAS")
_ALTITUDE = ("h", "alt", "altitude", "z_ned_up")
_MASS_OPTIONS = ("mass", "m")


def batch_items(patterns: Sequence[str]) -> list[BatchItem]:
    """One item per file matched by the glob ``patterns`` (sorted, duplicates dropped)."""
    seen: dict[Path, None] = {}
    for pattern in patterns:
        matches = sorted(glob.glob(str(Path(pattern).expanduser())))
        if not matches:
            raise BatchError(f"--data {pattern!r} matches no file")
        for m in matches:
            if Path(m).is_file():
                seen.setdefault(Path(m).resolve(), None)
    return [BatchItem(p) for p in seen]


def segment_items(case_path, items: Sequence[BatchItem], *,
                  inputs: Sequence[str] = ("da", "de", "dr")) -> list[BatchItem]:
    """One item per excitation manoeuvre proposed in each item's file (``--segments auto``).

    Each file is read with the case's reader options (a flight log aligned onto one
    time base) and searched by :func:`aerosid.preprocess.segments.detect_excitation`
    for input energy above its surrounding level in ``inputs`` (the case's
    ``[model] inputs`` channels when it maps them). A file that cannot be read, or
    holds no proposal, stays one item (it then fails, or runs whole, on its own).
    """
    from aerosid.cases import load_case
    from aerosid.cases.data import read_case_data
    from aerosid.errors import AerosidError
    from aerosid.preprocess.segments import detect_excitation

    case = load_case(case_path)
    if case.model is not None and case.model.inputs:
        inputs = tuple(case.model.inputs.values())
    out = []
    for item in items:
        spec = replace(case.data[0], path=item.path, t_start=item.t_start, t_end=item.t_end)
        try:
            (data,) = read_case_data([spec])
            found = detect_excitation(data, inputs)
        except AerosidError:
            found = []
        out += [BatchItem(item.path, s.t_start, s.t_end) for s in found] or [item]
    return out


def case_digest(case) -> str:
    """Hash of what defines the case's identification: its tables and its model file."""
    h = hashlib.sha256(json.dumps(case.raw, sort_keys=True, default=str).encode())
    file = case.model.source.split(":")[0] if case.model is not None else ""
    if file.endswith(".py") and (case.folder / file).is_file():
        h.update((case.folder / file).read_bytes())
    return h.hexdigest()


def flight_conditions(data, model_options) -> dict[str, float]:
    """Mean airspeed [m/s], mean altitude [m] and mass [kg] of an item (NaN where unknown)."""
    def mean_of(names):
        for n in names:
            vals = [d[n] for d in data if n in d]
            if vals:
                return float(np.nanmean(np.concatenate(vals)))
        return math.nan

    mass = next((float(model_options[k]) for k in _MASS_OPTIONS
                 if isinstance(model_options.get(k), int | float)), math.nan)
    return dict(zip(CONDITIONS, (mean_of(_AIRSPEED), mean_of(_ALTITUDE), mass), strict=True))


@cache
def _load(path: str):
    from aerosid.cases import load_case

    return load_case(path)


@dataclass(frozen=True)
class CaseItemRunner:
    """Identify one batch item with the case in ``case_path`` (picklable for Dask)."""

    case_path: str

    def __call__(self, item: BatchItem, key: str):
        from aerosid.cases import run_case

        case = _load(self.case_path)
        spec = replace(case.data[0], path=item.path, t_start=item.t_start, t_end=item.t_end)
        case = replace(case, data=(spec,), validation=())
        run = run_case(case, colored_bounds=False, progress=False)
        result = run.result
        record = run.to_dict()
        record["case"]["segment"] = [item.t_start, item.t_end]
        free = [p for p in getattr(result, "parameters", ()) if p.free]
        std = result.std
        fit = {o: m["fit_percent"] for o, m in result.fit.items()}
        options = {} if case.model is None else case.model.options
        conditions = flight_conditions(run.data, options)
        outcome = ItemOutcome(key=key, label=item.label, status="ok",
                              converged=bool(result.converged), iterations=int(result.iterations),
                              cost=float(result.cost), estimates={p.name: p.value for p in free},
                              std={p.name: std[p.name] for p in free}, fit_percent=fit,
                              conditions=conditions)
        return record, outcome


def _write_summary(result: BatchResult) -> None:
    from aerosid.io.results import write_bytes, write_json, write_text

    rows = fleet_rows(result.outcomes)
    try:
        import pandas as pd
    except ImportError:
        raise BatchError("the batch summary table needs pandas: pip install "
                         "'aerosid[dask]'") from None
    frame = pd.DataFrame(rows)
    out = result.output
    write_text(out / "summary.csv", frame.to_csv(index=False, float_format="%.10g"))
    try:
        import pyarrow  # noqa: F401  (pandas' Parquet engine)
    except ImportError:
        raise BatchError("the Parquet summary needs pyarrow: pip install 'aerosid[dask]'"
                         ) from None
    buf = io.BytesIO()
    frame.to_parquet(buf, index=False, engine="pyarrow")
    write_bytes(out / "summary.parquet", buf.getvalue())
    write_json(out / "summary.json", result.to_dict())


def run_case_batch(case_path, items: Sequence[BatchItem], *, output=None, workers=None,
                   scheduler=None, client=None, on_progress=None) -> BatchResult:
    """Apply the case in ``case_path`` to every item and write the summary tables.

    Parameters
    ----------
    case_path : path-like
        The case file; it is validated before any item runs.
    items : sequence of BatchItem
    output : path-like, optional
        Output folder (default: the case's ``output`` with ``_batch`` appended).
    workers, scheduler, client, on_progress
        As :func:`aerosid.batch.run_batch`.

    Returns
    -------
    BatchResult
    """
    from aerosid.cases import load_case

    case = load_case(case_path)
    folder = Path(output) if output else case.output.with_name(case.output.name + "_batch")
    result = run_batch(CaseItemRunner(str(case.path)), items, folder,
                       case_digest=case_digest(case), workers=workers, scheduler=scheduler,
                       client=client, on_progress=on_progress)
    _write_summary(result)
    return result
