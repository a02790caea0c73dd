"""``aerosid run CASE.toml``: run one identification described by a case file."""

from __future__ import annotations

import json
import sys

_BULKY = ("maneuvers", "parameter_history", "covariance", "validation")
# output-error settings that define the estimation problem (for the coloured-residual bounds)
_PROBLEM_SETTINGS = ("inputs", "outputs", "fixed", "bounds", "x0", "x0_free", "per_maneuver",
                     "output_bias", "input_delay", "output_delay", "integrator", "stabilization")


def register(sub) -> None:
    p = sub.add_parser("run", help="run the identification described by a TOML case file")
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--output", help="output folder (default: the case file's 'output')")
    p.add_argument("--no-report", action="store_true",
                   help="do not write report.html (the HTML report) next to result.json")
    p.set_defaults(func=run)


def compact(result_dict: dict) -> dict:
    """The ``--json`` view of a result: everything but the bulky time histories."""
    out = {k: v for k, v in result_dict.items() if k not in _BULKY}
    out["parameters"] = {n: {k: v for k, v in p.items()}
                         for n, p in result_dict.get("parameters", {}).items()}
    return out


def _validate(case, result):
    """The case's model and the predictions of its [validation] files (x0, biases re-estimated).

    Each validation file is predicted on its own with the identified derivatives
    frozen (:func:`aerosid.validation.predict`); labels are the file names.
    """
    if not case.validation:
        return None, {}
    from aerosid.io.case import load_model, read_case_data
    from aerosid.validation import predict

    model = load_model(case.model, base_dir=case.path.parent, options=case.model_options)
    out = {}
    for spec, d in zip(case.validation, read_case_data(case.validation), strict=True):
        out[spec.path.name] = predict(result, d, model=model, inputs=case.inputs or None,
                                      outputs=case.outputs or None)
    return model, out


def _colored_bounds(case, result):
    """Coloured-residual Cramér–Rao bounds of an output-error run (Morelli–Klein), or None."""
    if case.method != "output_error":
        return None
    from aerosid.errors import AerosidError
    from aerosid.estimation.runner import case_keywords
    from aerosid.io.case import load_model, read_case_data
    from aerosid.validation.bounds import corrected_bounds

    model = load_model(case.model, base_dir=case.path.parent, options=case.model_options)
    data = read_case_data(case.data)
    settings = {k: v for k, v in case_keywords(case, model, data).items()
                if k in _PROBLEM_SETTINGS}
    try:
        return corrected_bounds(result, model, data, **settings)
    except AerosidError as exc:  # an unusual setting: the run stands, the column is left out
        print(f"coloured-residual bounds not computed: {exc}", file=sys.stderr)
        return None


def run(args) -> int:
    from pathlib import Path

    from aerosid.cli._cache import enable_compilation_cache
    from aerosid.estimation.runner import run_case
    from aerosid.io.case import load_case
    from aerosid.io.results import write_json

    case = load_case(args.case)
    enable_compilation_cache()
    result = run_case(case, progress=False if (args.quiet or args.json) else None)
    out_dir = Path(args.output).resolve() if args.output else case.output
    record = result.to_dict()
    record["case"] = {"name": case.name, "file": str(case.path),
                      "data": [str(d.path) for d in case.data],
                      "validation_data": [str(d.path) for d in case.validation],
                      "model": case.model, "model_options": dict(case.model_options)}
    model, validation = _validate(case, result)
    if validation:
        record["validation"] = {k: v.to_dict() for k, v in validation.items()}
    colored = None if args.no_report else _colored_bounds(case, result)  # shown in the report
    if colored is not None:
        record["colored_bounds"] = {"names": list(colored.names), "std": colored.std.tolist(),
                                    "std_corrected": colored.std_corrected.tolist(),
                                    "covariance": colored.covariance.tolist()}
    write_json(out_dir / "result.json", record)
    from aerosid.estimation.results import EstimationResult

    if not isinstance(result, EstimationResult):  # recursive results: parameter histories only
        print(f"no HTML report for {case.method} results (result.json only)", file=sys.stderr)
    elif not args.no_report:
        from aerosid.cli.report import write_run_report

        report = write_run_report(record, out_dir / "report.html", result=result,
                                  validation=validation, model=model)
        print(f"report written to {report}", file=sys.stderr)
    if args.json:
        print(json.dumps(compact(record)))
    else:
        print(f"case: {case.name}")
        print(result.summary())
        print(f"\nresult written to {out_dir / 'result.json'}", file=sys.stderr)
    return 0
