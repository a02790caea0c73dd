"""Benchmark: every example case from the command line, cold and cached, CPU and wall.

Run from the project root::

    .venv/bin/python benchmarks/bench_cli.py [--repeat 3] [--cases hfb320_output_error ...]

For each ``examples/*.toml`` it runs, each in a fresh process with
``AEROSID_CACHE_DIR`` pointing at a new temporary folder:

1. ``aerosid run CASE --no-report`` with the compilation cache empty,
2. the same with the cache filled (by run 1),
3. ``aerosid run CASE`` (with the HTML report) with the cache filled,
4. ``aerosid report result.json`` (rebuilding the report from the saved result),
5. warm: the case run again inside one process after a first run (the estimate alone).

CPU is user + system time of the child process (all its threads), wall the elapsed
time; each entry is the median of ``--repeat`` runs (the cold one gets a new empty
cache each time). It also times ``aerosid --help`` and a case file with a typo.
The peers' CPU seconds are those of ``../shared/data/README.md`` (FVSysID and
SIDPAC under single-threaded Octave), printed only as context: they were not
measured here, so the ratio column is indicative. The last lines are the
Markdown table of the README's "Benchmarks" section.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
#: peer CPU seconds from ../shared/data/README.md (None: not given there)
PEER_CPU_S = {
    "hfb320_output_error": ("FVSysID", 26.0),
    "hfb320_filter_error": ("FVSysID", 79.0),
    "attas_short_period": ("FVSysID", 28.0),
    "dca_lon_compatibility": ("SIDPAC", 50.0),
}

# The warm run: one process runs the case twice and reports the second run's CPU/wall.
_WARM = """
import sys, time
from aerosid.io.case import load_case
try:
    from aerosid.cases import run_case
except ImportError:
    from aerosid.estimation.runner import run_case
case = load_case(sys.argv[1])
run_case(case, progress=False)
best = None
for _ in range(int(sys.argv[2])):
    c0, w0 = time.process_time(), time.perf_counter()
    run_case(case, progress=False)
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


def bench_case(case: Path, repeat: int, base_env: dict) -> dict:
    """Medians of (CPU, wall) per scenario for one case file."""
    runs: dict[str, list] = {k: [] for k in ("cold", "cached", "report", "rebuild", "warm")}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            env = dict(base_env, AEROSID_CACHE_DIR=cache)
            run = _aerosid("run", case, "--quiet", "--output", out)
            runs["cold"].append(_timed([*run, "--no-report"], env)[:2])
            runs["cached"].append(_timed([*run, "--no-report"], env)[:2])
            runs["report"].append(_timed(run, env)[:2])
            result = Path(out) / "result.json"
            if (Path(out) / "report.html").is_file():
                runs["rebuild"].append(_timed(_aerosid("report", result, "-o",
                                                       Path(out) / "again.html"), env)[:2])
    with tempfile.TemporaryDirectory() as cache:
        env = dict(base_env, AEROSID_CACHE_DIR=cache)
        _, _, proc = _timed([sys.executable, "-c", _WARM, str(case), str(max(repeat, 3))], env)
        cpu, wall = map(float, proc.stdout.split())
        runs["warm"].append((cpu, wall))
    return {k: _median(v) if v else None for k, v in runs.items()}


def _fmt(pair) -> str:
    return "–" if pair is None else f"{pair[0]:.2f} / {pair[1]:.2f}"


def _startup(label: str, base_env: dict, repeat: int) -> None:
    """Print the times of ``aerosid --help`` and of a case file with a typo."""
    helps = [_timed(_aerosid("--help"), base_env)[:2] for _ in range(repeat)]
    with tempfile.TemporaryDirectory() as tmp:
        bad = Path(tmp) / "typo.toml"
        bad.write_text((ROOT / "examples" / "hfb320_output_error.toml").read_text()
                       .replace("[method]", "[methdo]"))
        typo = [_timed(_aerosid("run", bad, "--quiet"), base_env) for _ in range(repeat)]
    if not all(t[2].returncode == 2 for t in typo):
        raise RuntimeError("the case file with a typo must exit with status 2")
    print(f"[{label}] aerosid --help                 {_fmt(_median(helps))}")
    print(f"[{label}] aerosid run CASE-WITH-TYPO     {_fmt(_median([t[:2] for t in typo]))}")


def _row(label: str, base_env: dict, case: Path, repeat: int) -> str:
    """Time one case with one source tree, print and return its Markdown table row."""
    r = bench_case(case, repeat, base_env)
    peer = PEER_CPU_S.get(case.stem)
    ratio = f"{peer[1] / r['cached'][0]:.0f}× / {peer[1] / r['warm'][0]:.0f}×" if peer else "–"
    row = (f"| `{case.stem}` | {_fmt(r['cold'])} | {_fmt(r['cached'])} | "
           f"{_fmt(r['report'])} | {_fmt(r['rebuild'])} | "
           f"{r['warm'][0] * 1e3:.0f} / {r['warm'][1] * 1e3:.0f} ms | "
           f"{f'{peer[0]} {peer[1]:g}' if peer else '–'} | {ratio} |")
    print(f"[{label}] {row}", flush=True)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per scenario (median)")
    ap.add_argument("--cases", nargs="*", help="case names (default: every examples/*.toml)")
    ap.add_argument("--against", metavar="SRC",
                    help="another aerosid source folder (e.g. an older checkout's src/) timed "
                         "in the same run, case by case, for before/after ratios")
    args = ap.parse_args()
    if not SHARED.is_dir():
        print(f"skipped: {SHARED} not found (the example cases read the reference data)")
        return 0
    cases = sorted((ROOT / "examples").glob("*.toml"))
    if args.cases:
        cases = [c for c in cases if c.stem in args.cases]
    print(f"machine: {os.cpu_count()} CPUs; medians of {args.repeat} runs, CPU / wall [s]")
    trees = [("this", dict(os.environ))]
    if args.against:
        trees.append(("against", dict(os.environ, PYTHONPATH=str(Path(args.against).resolve()))))
    for label, env in trees:
        _startup(label, env, args.repeat)
    tables = {label: [] for label, _ in trees}
    for case in cases:  # case by case, the trees alternating, so load changes hit both
        for label, env in trees:
            tables[label].append(_row(label, env, case, args.repeat))
    head = ("| case | `run --no-report`, empty cache | cache filled | with report, cached "
            "| `aerosid report` | warm estimate | peer CPU [s] | peer / aerosid CPU "
            "(cached / warm) |\n|---|---|---|---|---|---|---|---|")
    for label, rows in tables.items():
        print(f"\n[{label}]\n{head}\n" + "\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
