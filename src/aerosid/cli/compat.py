"""``aerosid compat CASE.toml``: data compatibility check writing the cleaned data set.

Runs the case (``[method] name = "compatibility"``, see
:mod:`aerosid.cases.methods.compatibility`), writes ``result.json`` and, for each
data file, ``<file stem>_cleaned.csv`` (instrument errors removed, sensors moved
to the CG) into the folder ``compat/`` below the case's output folder (so the
result of ``aerosid run`` of the same case is not overwritten; ``--output`` names
the folder itself), and prints the parameter table with the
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
    p.add_argument("--output", help="output folder (default: 'compat' below the case file's "
                                    "'output')")
    p.add_argument("--no-cg", action="store_true",
                   help="remove instrument errors only; do not move sensors to the CG")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from aerosid.cases import load_case, prepare, write_outputs
    from aerosid.cases._check import Where
    from aerosid.cases.methods.compatibility import check
    from aerosid.cli._cache import enable_compilation_cache
    from aerosid.cli.run import compact
    from aerosid.estimation.compatibility import corrected_data
    from aerosid.io.writers import write_csv

    case = load_case(args.case)
    if case.method.name != "compatibility":
        raise Where(case.path, "method").error(
            "name", f"aerosid compat needs name = \"compatibility\", got "
                    f"{case.method.name!r} (use aerosid run)")
    out_dir = Path(args.output).resolve() if args.output else case.output / "compat"
    enable_compilation_cache()
    job = prepare(case)
    result, channels = check(job, progress=False if args.json else None)
    writers = {}
    for spec, d in zip(case.data, job.data, strict=True):
        clean = corrected_data(d, result, channels=channels, to_cg=not args.no_cg)
        writers[f"{spec.path.stem}_cleaned.csv"] = lambda path, clean=clean: write_csv(path,
                                                                                       clean)
    record = result.estimation.to_dict()
    record["compatibility"] = {k: v for k, v in result.to_dict().items() if k != "estimation"}
    record["compatibility"]["cleaned_data"] = [str(out_dir / name) for name in writers]
    record["case"] = case.summary_dict()
    written = write_outputs(out_dir, record, extra=writers)
    if args.json:
        view = compact(record)
        view["compatibility"] = record["compatibility"]
        print(json.dumps(view))
    else:
        print(f"case: {case.name}")
        print(result.summary())
        for name in writers:
            print(f"cleaned data written to {written[name]}", file=sys.stderr)
        print(f"result written to {written['result.json']}", file=sys.stderr)
    return 0 if result.accepted else 1
