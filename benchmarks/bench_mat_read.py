"""Benchmark: the cost of guarding MAT-file reads against corrupt element headers.

Side by side in one run, for the SIDPAC Twin Otter file (1.5 MB) and the FVSysID ATTAS
file (225 kB) from ``../shared/data``: the structural check alone
(:func:`aerosid.io.mat5_check.check_mat5`), ``scipy.io.loadmat`` alone, aerosid's
``load_mat_variables`` (check + loadmat) and the guarded subprocess reader
(:func:`aerosid.io.matlab.load_mat_guarded`, used only for files holding elements the
check does not cover). Medians of repeats; prints ratios to ``loadmat``.
Run: ``python benchmarks/bench_mat_read.py``.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from scipy.io import loadmat

from aerosid.io.mat5_check import check_mat5
from aerosid.io.matlab import load_mat_guarded, load_mat_variables

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
FILES = ["sidpac/totter_f1_017_data.mat", "fvsysid/fAttasElv1.mat"]


def median_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    for rel in FILES:
        path = DATA / rel
        if not path.is_file():
            print(f"{path} not found; skipped")
            continue
        buf = path.read_bytes()
        base = median_seconds(lambda p=path: loadmat(p, squeeze_me=True,
                                                     struct_as_record=False), 20)
        rows = [("check_mat5", median_seconds(lambda p=path, b=buf: check_mat5(p, b), 20)),
                ("scipy loadmat", base),
                ("load_mat_variables", median_seconds(lambda p=path: load_mat_variables(p), 20)),
                ("load_mat_guarded", median_seconds(lambda p=path: load_mat_guarded(p), 3))]
        print(f"{rel} ({len(buf) / 1e6:.2f} MB)")
        for name, sec in rows:
            print(f"  {name:<20}{1e3 * sec:10.2f} ms  {sec / base:8.2f} x loadmat")


if __name__ == "__main__":
    main()
