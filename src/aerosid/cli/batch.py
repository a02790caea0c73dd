"""``aerosid batch CASE.toml --data 'logs/*.csv'``: one case over many flights, on Dask.

Exit status 0 when every item was identified, 1 when some items failed (each
listed with its error; the others' results are written), 2 on bad input.
"""

from __future__ import annotations

import sys


def register(sub) -> None:
    p = sub.add_parser("batch", help="apply one case file to many data files (Dask)")
    p.add_argument("case", help="case file (TOML): model, method, options, pipeline")
    p.add_argument("--data", required=True, action="append", metavar="GLOB",
                   help="data files (a glob pattern, relative to the working directory; "
                        "repeatable)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: one per core; "
                        "0: run in this process, one item after another)")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler (e.g. tcp://host:8786)")
    p.add_argument("--output", default=None,
                   help="output folder (default: the case's output + '_batch')")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--json", action="store_true", help="print the batch summary as JSON")
    p.set_defaults(func=run)


def _progress(enabled: bool, total: int):
    """(callback, stop) showing done / failed / remaining with an ETA (rich)."""
    if not enabled:
        return None, lambda: None
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(TextColumn("batch"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("{task.fields[failed]} failed, {task.fields[left]} remaining"),
                   TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                   console=None, transient=False)
    task = bar.add_task("batch", total=total, failed=0, left=total)
    failed = 0
    bar.start()

    def update(outcome, done, total_):
        nonlocal failed
        failed += not outcome.ok
        bar.update(task, completed=done, failed=failed, left=total_ - done)

    return update, bar.stop


def run(args) -> int:
    import json
    from pathlib import Path

    from aerosid.batch.case_items import batch_items, run_case_batch
    from aerosid.report.fleet import write_fleet_report

    items = batch_items(args.data)
    update, stop = _progress(not (args.quiet or args.json), len(items))
    try:
        result = run_case_batch(args.case, items, output=args.output, workers=args.workers,
                                scheduler=args.scheduler, on_progress=update)
    finally:
        stop()
    write_fleet_report(result)
    if args.json:
        d = result.to_dict()
        d.pop("outcomes")
        d["failed_items"] = [{"item": o.label, "error": o.error} for o in result.failed]
        print(json.dumps(d))
    else:
        print(result.summary())
        out = Path(result.output)
        print(f"summary written to {out / 'summary.csv'} (and .parquet), fleet report "
              f"{out / 'fleet.html'}", file=sys.stderr)
    return 1 if result.n_failed else 0
