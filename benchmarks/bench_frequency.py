"""Frequency-domain output error on SIDPAC example 7.1 (Twin Otter, 13 lateral derivatives).

Run: ``.venv/bin/python benchmarks/bench_frequency.py [--threads 2] [--repeat 10]``. Cold
includes the Fourier transforms, JAX tracing and compilation of the transfer matrix and its
exact sensitivities; warm repeats the estimation with the compiled kernel (start values from
the frequency-domain equation error, also timed). Target: warm < 50 ms. Peer (SIDPAC
``fdoe`` under single-threaded Octave, ../shared/data/README.md): about 7 s CPU for the
output-error part; it cannot run here (no Octave/MATLAB), so its ratio uses that recorded
CPU time and is not a side-by-side measurement.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "sidpac" / "totter_f1_017_data.mat"
PEER_FDOE_CPU_S = 7.0
TERMS = {"Cn": ["beta", "phat", "rhat", "da", "dr"], "CY": ["beta", "rhat", "dr"],
         "Cl": ["beta", "phat", "rhat", "da", "dr"]}


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2, help="CPU threads for XLA (default 2)")
    ap.add_argument("--repeat", type=int, default=10, help="warm repetitions (best of)")
    args = ap.parse_args()
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                               " --xla_cpu_multi_thread_eigen=false"
                               f" intra_op_parallelism_threads={args.threads}")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, set(list(os.sched_getaffinity(0))[:args.threads]))
    if not DATA.is_file():
        print(f"reference data {DATA} not found; nothing to benchmark", file=sys.stderr)
        return 0
    import numpy as np

    from aerosid.estimation import fd_output_error, fd_regression
    from aerosid.io import read
    from aerosid.models.nondimensional import lateral_nondimensional, mean_condition

    data = read(DATA, preset="sidpac-standard")
    f = np.arange(0.1, 1.5 + 1e-9, 0.02)

    def equation_error():
        return {c: fd_regression(data, c, t, frequency=f) for c, t in TERMS.items()}

    ee, ee_wall, _ = _timed(equation_error)
    start = {"CY_beta": ee["CY"]["beta"], "CY_r": ee["CY"]["rhat"], "CY_dr": ee["CY"]["dr"]}
    for c in ("Cl", "Cn"):
        for name, term in zip(("beta", "p", "r", "da", "dr"), TERMS[c], strict=True):
            start[f"{c}_{name}"] = ee[c][term]
    model = lateral_nondimensional(**mean_condition(data))

    def run():
        return fd_output_error(model, data, frequency=f, parameters=start)

    res, cold_wall, cold_cpu = _timed(run)
    warm = [_timed(run) for _ in range(args.repeat)]
    best_wall = min(w for _, w, _ in warm)
    best_cpu = min(c for _, _, c in warm)
    print(f"SIDPAC example 7.1, frequency-domain output error: {len(res.names)} parameters, "
          f"{f.size} frequencies, {res.iterations} iterations, {res.status.value}")
    print(f"  equation error (3 regressions, cold) {1e3 * ee_wall:8.1f} ms wall")
    print(f"  output error cold                    {1e3 * cold_wall:8.1f} ms wall "
          f"{1e3 * cold_cpu:8.1f} ms CPU")
    print(f"  output error warm (best of {args.repeat:2d})        {1e3 * best_wall:8.1f} ms wall "
          f"{1e3 * best_cpu:8.1f} ms CPU   target < 50 ms: "
          f"{'met' if best_wall < 0.05 else 'NOT met'}")
    print(f"  peer fdoe ≈ {PEER_FDOE_CPU_S:g} s CPU (recorded, not side by side): "
          f"{PEER_FDOE_CPU_S / best_cpu:,.0f}x less CPU warm, "
          f"{PEER_FDOE_CPU_S / cold_cpu:,.0f}x cold")
    return 0


if __name__ == "__main__":
    sys.exit(main())
