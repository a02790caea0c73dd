"""``aerosid run CASE.toml``: run one identification described by a case file."""

from __future__ import annotations

import json
import sys

_BULKY = ("maneuvers", "parameter_history", "covariance", "validation", "stages", "figures")


#: --units -> (angles, system) of the console tables
_UNITS = {"rad": ("rad", "si"), "deg": ("deg", "si"), "us": ("rad", "us"),
          "us-deg": ("deg", "us")}


def register(sub) -> None:
    p = sub.add_parser("run", help="run the identification described by a TOML case file")
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--output", help="output folder (default: the case file's 'output')")
    p.add_argument("--no-report", action="store_true",
                   help="do not write report.html (the HTML report) next to result.json")
    p.add_argument("--units", choices=tuple(_UNITS), default="rad",
                   help="console table: SI with radians (default) or degrees; 'us', "
                        "'us-deg': lengths, masses, forces in ft, slug, lbf")
    p.add_argument("--allow-external-model", action="store_true",
                   help="allow [model] source to name a model.py outside the case folder")
    p.set_defaults(func=run)


def compact(result_dict: dict) -> dict:
    """The ``--json`` view of a result: everything but the bulky time histories."""
    out = {k: v for k, v in result_dict.items() if k not in _BULKY}
    out["parameters"] = {n: {k: v for k, v in p.items()}
                         for n, p in result_dict.get("parameters", {}).items()}
    if "stages" in result_dict:
        out["stages"] = [{"name": s["name"], "method": s["method"], "free": s["free"],
                          "converged": s["result"].get("converged"),
                          "iterations": s["result"].get("iterations")}
                         for s in result_dict["stages"]]
    return out


def run(args) -> int:
    from pathlib import Path

    from aerosid.cases import load_case, run_case, write_outputs
    from aerosid.cases.run import StageFailed
    from aerosid.cli._cache import enable_compilation_cache

    case = load_case(args.case)
    out_dir = Path(args.output).resolve() if args.output else case.output
    enable_compilation_cache()
    try:
        outcome = run_case(case, allow_external_model=args.allow_external_model,
                           colored_bounds=not args.no_report,  # shown in the report only
                           progress=False if (args.quiet or args.json) else None)
    except StageFailed as exc:  # a late stage failed: keep what finished, then exit 2
        if exc.partial.result is not None:
            written = write_outputs(out_dir, exc.partial.to_dict())
            print(f"finished stages written to {written['result.json']}", file=sys.stderr)
        raise
    for note in outcome.notes:
        print(note, file=sys.stderr)
    from aerosid.estimation.results import EstimationResult

    record = outcome.to_dict()
    result = outcome.result
    report = None
    regression = type(result).__name__ in ("CoefficientsResult", "OrthogonalFitResult")
    if not isinstance(result, EstimationResult) and not regression:  # recursive results
        print(f"no HTML report for {case.method.name} results (result.json only)",
              file=sys.stderr)
    elif not args.no_report:
        from aerosid.cli.report import write_run_report
        from aerosid.report.regression import pipeline_sections, write_regression_report

        def report(path):
            sections = pipeline_sections(case)
            if regression:
                return write_regression_report(path, result, case=record.get("case"),
                                               sections=sections)
            return write_run_report(record, path, result=result, validation=outcome.validation,
                                    sections=sections)

        if not regression:
            from aerosid.estimation.results import jsonable
            from aerosid.report.html import figure_data

            # stored, so that `aerosid report` redraws the figures without the model or JAX
            record["figures"] = jsonable(figure_data(result, outcome.model))

    written = write_outputs(out_dir, record, report=report)
    if "report.html" in written:
        print(f"report written to {written['report.html']}", file=sys.stderr)
    if args.json:
        print(json.dumps(compact(record)))
    else:
        angles, system = _UNITS[args.units]
        print(outcome.summary(angles=angles, system=system))
        print(f"\nresult written to {written['result.json']}", file=sys.stderr)
    return 0
