"""``aerosid report RESULT.json [-o OUT.html]``: rebuild the HTML report of a saved run.

``aerosid run`` writes ``result.json`` (the result, its case summary and the
predictions of any validation data) and, from it, ``report.html``; this command
redoes the report from the JSON alone, without estimating again. The figures'
eigenvalues, residual statistics and spectra are those the run stored in
result.json (``figures``); for a result.json without them (``--no-report``, older
versions) the model is re-created from the case's ``[model] source`` when it can
be (for the eigenvalue figure); otherwise the report says why that figure is missing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from aerosid.errors import AerosidError, DataFileError


def register(sub) -> None:
    p = sub.add_parser("report", help="rebuild the HTML report from a result.json")
    p.add_argument("result", help="result.json written by 'aerosid run'")
    p.add_argument("-o", "--output", help="HTML file (default: report.html next to the JSON)")
    p.set_defaults(func=run)


#: result kinds with their own report (aerosid.report.regression)
_REGRESSION_KINDS = ("CoefficientsResult", "OrthogonalFitResult")


def load_record(path) -> dict:
    """The JSON record of a run; DataFileError naming the file when unreadable."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(f"{path}: result file not found")
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{path}: not a JSON result file ({exc})") from None
    if isinstance(record, dict) and record.get("kind") in _REGRESSION_KINDS:
        return record
    if not isinstance(record, dict) or "parameters" not in record or "maneuvers" not in record:
        raise DataFileError(f"{path}: not an aerosid result (no 'parameters'/'maneuvers'); "
                            "give the result.json written by 'aerosid run'")
    return record


def model_of(case: dict):
    """The case's model re-created from its source, or None when that is not possible.

    The source is resolved as in a case file (:mod:`aerosid.cases.models`): a
    result.json cannot make the report run code a case file could not.
    """
    from aerosid.cases import load_model
    from aerosid.cases._check import Where

    source = case.get("model")
    if not source or not isinstance(source, str):
        return None
    file = Path(str(case.get("file", "case.toml")))
    options = case.get("model_options") or {}
    try:
        return load_model(source, base_dir=file.parent, where=Where(file),
                          options=options if isinstance(options, dict) else {})
    except AerosidError:
        return None


def write_run_report(record: dict, path, *, result=None, validation=None, model=None,
                     sections=()) -> Path:
    """Write the report of a run record (as in result.json) to ``path``; ``sections``:
    further HTML sections (the smoothing figures of the case's pipeline)."""
    from aerosid.estimation.results import EstimationResult
    from aerosid.report.html import write_report

    result = result if result is not None else EstimationResult.from_dict(record)
    if validation is None:
        validation = validation_results(record)
    case = dict(record.get("case") or {})
    figures = record.get("figures")  # written by `aerosid run` with its report
    if model is None and figures is None:
        model = model_of(case)
    return write_report(path, result, case=case, model=model, validation=validation,
                        reference=record.get("reference"),
                        corrected=colored_bounds_of(record), stages=record.get("stages"),
                        estimates=record.get("estimates"), sections=sections,
                        figures=figures)


def validation_results(record: dict) -> dict:
    """The validation flights' results stored in a run record, by file name."""
    from aerosid.estimation.results import EstimationResult

    return {k: EstimationResult.from_dict(v) for k, v in (record.get("validation") or {}).items()}


def colored_bounds_of(record: dict):
    """The coloured-residual bounds stored in a run record, or None."""
    stored = record.get("colored_bounds")
    if not stored:
        return None
    from aerosid.validation import CorrectedBounds

    return CorrectedBounds.from_dict(stored)


def run(args) -> int:
    from aerosid.estimation.results import EstimationResult

    src = Path(args.result)
    record = load_record(src)
    out = Path(args.output) if args.output else src.parent / "report.html"
    if record.get("kind") in _REGRESSION_KINDS:
        path = _regression_report(record, out, src)
        print(f"report written to {path}", file=sys.stderr)
        return 0
    try:
        result = EstimationResult.from_dict(record)
        validation = validation_results(record)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFileError(f"{src}: result record is incomplete or malformed ({exc!r})") from None
    path = write_run_report(record, out, result=result, validation=validation)
    print(f"report written to {path}", file=sys.stderr)
    return 0


def _regression_report(record: dict, out: Path, src: Path) -> Path:
    """The report of a ``coefficients`` or ``orthogonal`` record; the pipeline's smoothing
    and clipping sections when the case file and its data are still there."""
    from aerosid.estimation.coefficients import CoefficientsResult
    from aerosid.estimation.orthogonal import OrthogonalFitResult
    from aerosid.report.regression import pipeline_sections, write_regression_report

    kind = {"CoefficientsResult": CoefficientsResult, "OrthogonalFitResult": OrthogonalFitResult}
    try:
        result = kind[record["kind"]].from_dict(record)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFileError(f"{src}: result record is incomplete or malformed ({exc!r})") from None
    case = dict(record.get("case") or {})
    sections = []
    if case.get("file") and Path(case["file"]).is_file():
        from aerosid.cases import load_case

        try:
            sections = pipeline_sections(load_case(case["file"]))
        except AerosidError:      # the data moved: the report without those sections
            sections = []
    return write_regression_report(out, result, case=case, sections=sections)
