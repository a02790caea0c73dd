"""Benchmark: every example case from the command line, cold and cached, CPU and wall.

Run from the project root::

    .venv/bin/python benchmarks/bench_cli.py [--repeat 3] [--cases hfb320_output_error ...]
        [--against OLD/src] [--no-report]

For each example case, ``examples/*.toml`` and the studies' ``examples/*/*.toml`` (named
``airship/lon_output_error`` and so on; a study's simulated flights are written first by its
own script, :data:`STUDY_DATA`, when they are missing), it runs, each in a fresh process with
``AEROSID_CACHE_DIR`` pointing at a new temporary folder:

1. ``aerosid run CASE --no-report`` with the compilation cache empty (cold),
2. the same with the cache filled by run 1 (cold, cache filled),
3. ``aerosid run CASE`` (with the HTML report) with the cache filled, by the runs above and a
   first run with the report (which compiles the report's linearisation),
4. ``aerosid report result.json`` (rebuilding the report from the saved result),
5. warm: the case run again inside one process after a first run (the estimate alone).

CPU is user + system time of the child process (all its threads), wall the elapsed
time; each entry is the median of ``--repeat`` runs (the cold one gets a new empty
cache each time). It also times ``aerosid --help``, a case file with a typo and one whose
data file is missing.
``--no-report`` leaves out runs 3 and 4 (the report's columns show "–"). After the
table it names the cases whose CPU seconds exceed the command-line budgets (``BUDGET_S``;
the report's extra over ``--no-report``, ``REPORT_EXTRA_S``; ``aerosid report``, ``REBUILD_S``).

Peers: with ``AEROSID_FVSYSID`` naming the FVSysID folder, FVSysID's ``ml_oem2`` on the
HFB-320 case is run under single-threaded Octave in the same run (the driver of
``bench_output_error.py``) and its CPU seconds stand in the table; the other peer numbers are
those recorded in ``../shared/data/README.md`` (marked "rec."). The last lines are the
Markdown table of the README's "Speed" section.

``--against SRC`` times another aerosid source folder (an older checkout's ``src/``) case by
case in the same run and compares the two trees' result.json, every number they share
(:func:`compare_records`). Two differences are printed: the plain relative one,
``|x - y| / max(|x|, |y|)``, and the one relative to the number's scale, which decides (a
larger one than 1e-10 fails the run). A scalar (an estimate, a standard deviation, a fit
metric) is its own scale; a number in a list or matrix is measured against the largest
magnitude of its list or column (a spectrum's bin against the spectrum, a sample against its
channel's history), a covariance entry against ``sqrt(C_ii C_jj)``, its bounds' product, and
the numbers in standard deviations or fractions of the cost (:data:`UNIT_SCALED`) against
at least one: an estimate's steps (``step_in_std``), the multi-start runs' deviations from
the best estimate (``deviation_std``, ``max_deviation_std``) and their relative cost spread
(``cost_spread``, (max - min) / min of costs that are compared on their own scale). Such
numbers near zero are differences of large terms and carry rounding of that size (the two
mirror entries of one covariance differ by it; a converged step of 1e-7 std is the rounding
of the gradient; a cost spread of 1e-12 is the rounding of the costs).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
#: peer CPU seconds recorded in ../shared/data/README.md
PEER_CPU_S = {
    "hfb320_output_error": ("FVSysID", 26.0),
    "hfb320_filter_error": ("FVSysID", 79.0),
    "attas_short_period": ("FVSysID", 28.0),
    "dca_lon_compatibility": ("SIDPAC", 50.0),
}
#: CPU budgets [s] of a fresh ``aerosid run CASE --no-report``: (empty cache, cache filled);
#: the filter-error cases (a filter-error stage) have their own, the regressions one
BUDGET_S = {"default": (3.0, 1.5), "filter_error": (6.0, 3.0), "regression": (1.0, 1.0)}
#: CPU budgets [s] of the report: ``aerosid run CASE`` over ``--no-report`` (cache filled),
#: and ``aerosid report result.json``
REPORT_EXTRA_S, REBUILD_S = 1.5, 2.0
#: methods without JAX-compiled estimation: a case of these alone has the regression budget
REGRESSION_METHODS = {"least_squares", "stepwise", "orthogonal", "coefficients"}
#: study folder -> (script that writes its simulated flights, a file it writes)
STUDY_DATA = {
    "airship": ("examples/airship/generate_data.py", "examples/airship/data/lon_3211_a.csv"),
    "glider": ("examples/glider/run_glider.py", "out/glider/flight.csv"),
    "tailsitter": ("examples/tailsitter/simulate_flights.py",
                   "out/tailsitter/tailsitter_id.csv"),
}
#: largest relative difference allowed between the trees' reported numbers
RTOL = 1e-10
# keys of result.json that differ between runs by nature (none are estimates)
_VOLATILE = {"elapsed", "elapsed_s", "file", "source", "generated"}
#: keys of result.json whose numbers (and those below them) are in standard deviations or
#: fractions of the cost: their scale is at least one
UNIT_SCALED = {"step_in_std", "deviation_std", "max_deviation_std", "cost_spread"}

# The warm run: one process runs the case, then again; prints the best repeat's CPU/wall.
_WARM = """
import sys, time
from aerosid.cases import load_case, run_case
case = load_case(sys.argv[1])
c0 = time.process_time()
run_case(case, progress=False, colored_bounds=False)
first = time.process_time() - c0
best = None
for _ in range(int(sys.argv[2]) if first < 10.0 else 1):  # long cases: one timed run
    c0, w0 = time.process_time(), time.perf_counter()
    run_case(case, progress=False, colored_bounds=False)
    c, w = time.process_time() - c0, time.perf_counter() - w0
    best = (c, w) if best is None or w < best[1] else best
print(f"{best[0]!r} {best[1]!r}")
"""


def _timed(args, env) -> tuple[float, float, subprocess.CompletedProcess]:
    """(CPU s, wall s, process) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(args, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode not in (0, 2):
        raise RuntimeError(f"{' '.join(map(str, args))} failed:\n{proc.stderr[-3000:]}")
    return cpu, wall, proc


def _aerosid(*args) -> list[str]:
    return [sys.executable, "-m", "aerosid", *map(str, args)]


def _median(pairs):
    return (statistics.median(p[0] for p in pairs), statistics.median(p[1] for p in pairs))


def case_name(case: Path) -> str:
    """``stem`` of a top-level example, ``study/stem`` of a study's case."""
    rel = case.relative_to(ROOT / "examples").with_suffix("")
    return rel.as_posix()


def budget_kind(case: Path) -> str:
    """Key of :data:`BUDGET_S` for a case file: by the methods of its estimate or stages."""
    with case.open("rb") as fh:
        spec = tomllib.load(fh)
    methods = {spec.get("method", {}).get("name")}
    methods |= {stage.get("method") for stage in spec.get("stage", [])}
    methods.discard(None)
    if "filter_error" in methods:
        return "filter_error"
    return "regression" if methods <= REGRESSION_METHODS else "default"


def ensure_study_data(cases: list[Path]) -> None:
    """Write the simulated flights of each study among ``cases`` whose files are missing."""
    for study in sorted({c.parent.name for c in cases} & STUDY_DATA.keys()):
        script, sentinel = STUDY_DATA[study]
        if not (ROOT / sentinel).is_file():
            print(f"writing the {study} study's flights: {script}", flush=True)
            subprocess.run([sys.executable, script], cwd=ROOT, check=True,
                           capture_output=True, text=True)


def bench_case(case: Path, repeat: int, base_env: dict, report: bool = True) -> tuple[dict, dict]:
    """Medians of (CPU, wall) per scenario for one case file, and its result.json record."""
    runs: dict[str, list] = {k: [] for k in ("cold", "cached", "report", "rebuild", "warm")}
    record = {}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            env = dict(base_env, AEROSID_CACHE_DIR=cache)
            run = _aerosid("run", case, "--quiet", "--output", out)
            runs["cold"].append(_timed([*run, "--no-report"], env)[:2])
            runs["cached"].append(_timed([*run, "--no-report"], env)[:2])
            if report:
                _timed(run, env)  # fills the cache with what the report compiles (linearisation)
                runs["report"].append(_timed(run, env)[:2])
            result = Path(out) / "result.json"
            record = json.loads(result.read_text()) if result.is_file() else {}
            if (Path(out) / "report.html").is_file():
                runs["rebuild"].append(_timed(_aerosid("report", result, "-o",
                                                       Path(out) / "again.html"), env)[:2])
    with tempfile.TemporaryDirectory() as cache:
        env = dict(base_env, AEROSID_CACHE_DIR=cache)
        _, _, proc = _timed([sys.executable, "-c", _WARM, str(case), str(max(repeat, 3))], env)
        cpu, wall = map(float, proc.stdout.split())
        runs["warm"].append((cpu, wall))
    return {k: _median(v) if v else None for k, v in runs.items()}, record


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _matrix_scales(rows: list[list[float]], covariance: bool) -> list[list[float]]:
    """Scale of each entry of a matrix: ``sqrt(|C_ii C_jj|)`` for a covariance, else the
    largest magnitude of its column (a channel, a parameter over iterations)."""
    if covariance:
        d = [math.sqrt(abs(rows[i][i])) for i in range(len(rows))]
        return [[d[i] * d[j] for j in range(len(row))] for i, row in enumerate(rows)]
    columns = [max(abs(r[j]) for r in rows) for j in range(len(rows[0]))]
    return [columns[: len(r)] for r in rows]


def _numbers(tree, path=""):
    """``(path, value, scale)`` of every number in a JSON tree (volatile keys left out).

    The scale is the number's own magnitude for a scalar, the largest magnitude of its list
    for a list of numbers (a spectrum, a time history of one channel, the steps in std),
    of its column for a matrix, and ``sqrt(C_ii C_jj)`` for an entry of a covariance matrix
    (a key ending in ``covariance``, or ``R``); the numbers under a key of
    :data:`UNIT_SCALED` (in standard deviations, or a fraction of the cost) have at least
    one as their scale.
    """
    if isinstance(tree, dict):
        for k, v in tree.items():
            if k not in _VOLATILE:
                yield from _numbers(v, f"{path}/{k}")
    elif isinstance(tree, list) and tree and all(_is_number(v) for v in tree):
        scale = max(_unit_floor(path), *(abs(float(v)) for v in tree))
        for i, v in enumerate(tree):
            yield f"{path}[{i}]", float(v), scale
    elif (isinstance(tree, list) and tree and all(isinstance(r, list) and r for r in tree)
          and all(_is_number(v) for r in tree for v in r)):
        key = path.rsplit("/", 1)[-1]
        square = all(len(r) == len(tree) for r in tree)
        scales = _matrix_scales(tree, square and (key.endswith("covariance") or key == "R"))
        for i, (row, srow) in enumerate(zip(tree, scales, strict=True)):
            for j, (v, sc) in enumerate(zip(row, srow, strict=True)):
                yield f"{path}[{i}][{j}]", float(v), sc
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _numbers(v, f"{path}[{i}]")
    elif _is_number(tree):
        yield path, float(tree), max(abs(float(tree)), _unit_floor(path))


def _unit_floor(path: str) -> float:
    """Least scale of the numbers at ``path``: 1 below a key of :data:`UNIT_SCALED`, else 0."""
    keys = {re.sub(r"\[\d+\]", "", part) for part in path.split("/")}
    return 1.0 if keys & UNIT_SCALED else 0.0


def compare_records(a: dict, b: dict) -> tuple[int, tuple[float, str], tuple[float, str]]:
    """(numbers compared, (largest relative difference, where), (largest difference relative
    to the number's scale, where)) over the numbers both share.

    The relative difference of a pair is ``|x - y| / max(|x|, |y|)``, the scaled one
    ``|x - y| / max(|x|, |y|, scale_a, scale_b)`` (scales of :func:`_numbers`); values below
    1e-300 in magnitude on both sides count as equal.
    """
    na = {p: (v, sc) for p, v, sc in _numbers(a)}
    nb = {p: (v, sc) for p, v, sc in _numbers(b)}
    worst = {"rel": (0.0, ""), "scaled": (0.0, "")}
    n = 0
    for key in na.keys() & nb.keys():
        (x, sx), (y, sy) = na[key], nb[key]
        n += 1
        for kind, scale in (("rel", max(abs(x), abs(y))), ("scaled", max(abs(x), abs(y), sx, sy))):
            d = 0.0 if scale < 1e-300 else abs(x - y) / scale
            if d > worst[kind][0] or math.isnan(d):
                worst[kind] = (d, key)
    return n, worst["rel"], worst["scaled"]


def _fmt(pair) -> str:
    return "–" if pair is None else f"{pair[0]:.2f} / {pair[1]:.2f}"


def _startup(label: str, base_env: dict, repeat: int) -> None:
    """Print the times of ``aerosid --help``, of a case file with a typo and of one whose
    data file is missing."""
    helps = [_timed(_aerosid("--help"), base_env)[:2] for _ in range(repeat)]
    print(f"[{label}] aerosid --help                 {_fmt(_median(helps))}")
    text = (ROOT / "examples" / "hfb320_output_error.toml").read_text()
    bad_cases = {"CASE-WITH-TYPO  ": text.replace("[method]", "[methdo]"),
                 "CASE-NO-DATAFILE": re.sub(r'files = \[".*"\]', 'files = ["missing.asc"]',
                                            text, count=1)}
    for what, body in bad_cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            bad = Path(tmp) / "bad.toml"
            bad.write_text(body)
            runs = [_timed(_aerosid("run", bad, "--quiet"), base_env) for _ in range(repeat)]
        if not all(t[2].returncode == 2 for t in runs):
            raise RuntimeError(f"aerosid run {what.strip()} must exit with status 2")
        print(f"[{label}] aerosid run {what}   {_fmt(_median([t[:2] for t in runs]))}")


def measured_peers() -> dict[str, tuple[str, float]]:
    """Case name -> (peer, CPU s) of the peers run here (FVSysID ml_oem2 on HFB-320)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_output_error import run_fvsysid

    peer, why = run_fvsysid()
    if peer is None:
        print(f"peer FVSysID not run: {why}")
        return {}
    print(f"peer FVSysID ml_oem2 (octave-cli {peer.octave}) on HFB-320: "
          f"{peer.values['cpu'][0]:.1f} s CPU ({peer.process_cpu_s:.1f} s for the process)")
    return {"hfb320_output_error": ("FVSysID", peer.values["cpu"][0])}


def _row(case: Path, r: dict, peers: dict) -> str:
    """The Markdown table row of one case."""
    measured = peers.get(case_name(case))
    peer = measured or PEER_CPU_S.get(case_name(case))
    ratio = (f"{peer[1] / r['cached'][0]:.0f}× / {peer[1] / r['warm'][0]:,.0f}×" if peer
             else "–")
    peer_text = f"{peer[0]} {peer[1]:.1f}{'' if measured else ' (rec.)'}" if peer else "–"
    return (f"| `{case_name(case)}` | {_fmt(r['cold'])} | {_fmt(r['cached'])} | "
            f"{_fmt(r['report'])} | {_fmt(r['rebuild'])} | "
            f"{r['warm'][0] * 1e3:.0f} / {r['warm'][1] * 1e3:.0f} ms | {peer_text} | {ratio} |")


def _over_budget(case: Path, r: dict) -> list[str]:
    """``case (scenario CPU > budget)`` for each budget the case exceeds: those of
    :data:`BUDGET_S`, the report's extra over ``--no-report`` (:data:`REPORT_EXTRA_S`) and
    ``aerosid report`` (:data:`REBUILD_S`)."""
    kind = budget_kind(case)
    spent = {"cold": r["cold"][0], "cached": r["cached"][0]}
    limits = dict(zip(("cold", "cached"), BUDGET_S[kind], strict=True))
    if r["report"] is not None:
        spent["report extra"] = r["report"][0] - r["cached"][0]
        limits["report extra"] = REPORT_EXTRA_S
    if r["rebuild"] is not None:
        spent["aerosid report"], limits["aerosid report"] = r["rebuild"][0], REBUILD_S
    return [f"{case_name(case)} ({scenario} {spent[scenario]:.2f} s > {limit:g} s)"
            for scenario, limit in limits.items() if spent[scenario] > limit]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per scenario (median)")
    ap.add_argument("--cases", nargs="*",
                    help="case names, e.g. hfb320_output_error airship/lon_output_error "
                         "(default: every example case)")
    ap.add_argument("--no-report", action="store_true",
                    help="leave out the runs with the HTML report and `aerosid report`")
    ap.add_argument("--against", metavar="SRC",
                    help="another aerosid source folder (e.g. an older checkout's src/) timed "
                         "in the same run, case by case, its results compared with these")
    args = ap.parse_args()
    if not SHARED.is_dir():
        print(f"skipped: {SHARED} not found (the example cases read the reference data)")
        return 0
    cases = sorted((ROOT / "examples").glob("*.toml")) + sorted(
        (ROOT / "examples").glob("*/*.toml"))
    if args.cases:
        cases = [c for c in cases if case_name(c) in args.cases]
    ensure_study_data(cases)
    print(f"machine: {os.cpu_count()} CPUs; medians of {args.repeat} runs, CPU / wall [s]")
    trees = [("this", dict(os.environ, PYTHONPATH=str(ROOT / "src")))]
    if args.against:
        trees.append(("against", dict(os.environ, PYTHONPATH=str(Path(args.against).resolve()))))
    for label, env in trees:
        _startup(label, env, args.repeat)
    peers = measured_peers() if any(case_name(c) in PEER_CPU_S for c in cases) else {}
    tables = {label: [] for label, _ in trees}
    over = {label: [] for label, _ in trees}
    failed = []
    for case in cases:  # case by case, the trees alternating, so load changes hit both
        records = {}
        for label, env in trees:
            r, records[label] = bench_case(case, args.repeat, env, not args.no_report)
            tables[label].append(_row(case, r, peers))
            over[label].extend(_over_budget(case, r))
            print(f"[{label}] {tables[label][-1]}", flush=True)
        if args.against:
            n, (rel, rel_at), (scaled, scaled_at) = compare_records(records["this"],
                                                                     records["against"])
            verdict = "ok" if scaled <= RTOL else "DIFFERENT"
            print(f"  result.json: {n} shared numbers; largest relative difference {rel:.2e} "
                  f"at {rel_at or '–'}; relative to its scale {scaled:.2e} at "
                  f"{scaled_at or '–'} ({verdict})", flush=True)
            if scaled > RTOL or n == 0:
                failed.append(case_name(case))
    head = ("| case | `run --no-report`, empty cache | cache filled | with report, cached "
            "| `aerosid report` | warm estimate | peer CPU [s] | peer / aerosid CPU "
            "(cache filled / warm) |\n|---|---|---|---|---|---|---|---|")
    for label, rows in tables.items():
        print(f"\n[{label}]\n{head}\n" + "\n".join(rows))
        print(f"[{label}] over the CPU budgets: {', '.join(over[label]) or 'none'}")
    if failed:
        print(f"\nresults differ beyond {RTOL:g} relative: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
