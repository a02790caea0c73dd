"""``aerosid compat CASE.toml``: data compatibility check writing the cleaned data set.

Runs the case (``[method] name = "compatibility"``, see
:mod:`aerosid.estimation.compatibility`), writes ``result.json`` and, for each
data file, ``<file stem>_cleaned.csv`` (instrument errors removed, sensors moved
to the CG) into the output folder, and prints the parameter table with the
plausibility verdict (or one JSON object with ``--json``). Exit status 0 when
every maneuver passes the plausibility criterion, 1 when it does not.
"""

from __future__ import annotations

import json
import sys


def register(sub) -> None:
    p = sub.add_parser("compat", help="data compatibility check (flight-path reconstruction); "
                                      "writes the cleaned data set")
    p.add_argument("case", help="case file (TOML) with [method] name = \"compatibility\"")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--output", help="output folder (default: the case file's 'output')")
    p.add_argument("--no-cg", action="store_true",
                   help="remove instrument errors only; do not move sensors to the CG")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from aerosid.cli._cache import enable_compilation_cache
    from aerosid.cli.run import compact
    from aerosid.errors import CaseFileError
    from aerosid.estimation.compatibility import case_check, corrected_data
    from aerosid.io.case import load_case
    from aerosid.io.results import write_json
    from aerosid.io.writers import write_csv

    case = load_case(args.case)
    if case.method != "compatibility":
        raise CaseFileError(f"{case.path}: aerosid compat needs [method] name = "
                            f"\"compatibility\", got {case.method!r} (use aerosid run)")
    enable_compilation_cache()
    result, data, channels = case_check(case, progress=False if args.json else None)
    out_dir = Path(args.output).resolve() if args.output else case.output
    cleaned = []
    for spec, d in zip(case.data, data, strict=True):
        clean = corrected_data(d, result, channels=channels, to_cg=not args.no_cg)
        cleaned.append(str(write_csv(out_dir / f"{spec.path.stem}_cleaned.csv", clean)))
    record = result.estimation.to_dict()
    record["compatibility"] = {k: v for k, v in result.to_dict().items() if k != "estimation"}
    record["compatibility"]["cleaned_data"] = cleaned
    record["case"] = {"name": case.name, "file": str(case.path),
                      "data": [str(d.path) for d in case.data], "model": case.model,
                      "model_options": dict(case.model_options)}
    write_json(out_dir / "result.json", record)
    if args.json:
        view = compact(record)
        view["compatibility"] = record["compatibility"]
        print(json.dumps(view))
    else:
        print(f"case: {case.name}")
        print(result.summary())
        for path in cleaned:
            print(f"cleaned data written to {path}", file=sys.stderr)
        print(f"result written to {out_dir / 'result.json'}", file=sys.stderr)
    return 0 if result.accepted else 1
