"""Benchmark: HFB-320 output error (FVSysID test case 4), cold and warm, in one process.

Run from the project root::

    python benchmarks/bench_output_error.py

Prints iterations and seconds for (1) the first estimate in a fresh process
(JAX compilation included), (2) repeated warm estimates (median of 20), and
(3) the CLI: a cold ``aerosid run --no-report`` of
``examples/hfb320_output_error.toml`` with an empty persistent compilation cache,
again with the cache filled, and once more with the HTML report written.
The peer's CPU time (FVSysID under Octave, ≈ 26 s, from ../shared/data/README.md)
is printed only as context: it was not measured here.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "hfb320_1_10.asc"
CASE = ROOT / "examples" / "hfb320_output_error.toml"
X0 = [106.023, 0.111685, 0.104887, -0.00332659]
PEER_CPU_S = 26.0


def _cli_seconds(cache_dir: str, out_dir: str, *extra: str) -> float:
    env = dict(os.environ, AEROSID_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "aerosid", "run", str(CASE), "--json", "--output",
                    out_dir, *extra], check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    if not DATA.is_file():
        print(f"skipped: {DATA} not found")
        return 0
    t0 = time.perf_counter()
    from aerosid import output_error
    from aerosid.io import read
    from aerosid.models.library import hfb320_longitudinal

    data = read(DATA, preset="fvsysid-hfb320")
    model = hfb320_longitudinal()
    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = output_error(model, data, x0=X0, progress=False)
    cold = time.perf_counter() - t0
    warm = []
    for _ in range(20):
        t0 = time.perf_counter()
        output_error(model, data, x0=X0, progress=False)
        warm.append(time.perf_counter() - t0)
    warm_s = statistics.median(warm)
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        cli_cold = _cli_seconds(cache, out, "--no-report")
        cli_cached = _cli_seconds(cache, out, "--no-report")
        cli_report_first = _cli_seconds(cache, out)  # compiles the report's linearisation
        cli_report = _cli_seconds(cache, out)
    print(f"HFB-320 output error: {result.iterations} iterations, det R = {result.cost:.5e}, "
          f"{result.status.value}")
    print(f"  import + read data          {t_import:8.3f} s")
    print(f"  first estimate (compiling)  {cold:8.3f} s")
    print(f"  warm estimate (median/20)   {warm_s * 1e3:8.1f} ms   "
          f"({warm_s / result.iterations * 1e3:.1f} ms per iteration)")
    print(f"  aerosid run --no-report, empty cache    {cli_cold:8.3f} s")
    print(f"  aerosid run --no-report, cache filled   {cli_cached:8.3f} s   "
          f"(cold/cached = {cli_cold / cli_cached:.1f}x)")
    print(f"  aerosid run with HTML report, first     {cli_report_first:8.3f} s")
    print(f"  aerosid run with HTML report, cached    {cli_report:8.3f} s   "
          f"(report adds {cli_report - cli_cached:.1f} s)")
    print(f"  context: FVSysID CPU ≈ {PEER_CPU_S:.0f} s for the same estimate "
          f"(README, not measured here) -> warm ratio ≈ {PEER_CPU_S / warm_s:.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
