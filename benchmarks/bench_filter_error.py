"""HFB-320 filter error (FVSysID ml_fem test case 4): cold and warm wall time and iterations.

Run: ``.venv/bin/python benchmarks/bench_filter_error.py [--threads 2]``. Cold includes JAX
tracing and compilation of the innovation filter, its exact sensitivities and the Riccati
kernel (the persistent compilation cache is not used here); warm repeats the same estimation
with the compiled functions. Output error on the same data runs side by side for the ratio.
Peer (FVSysID, single-threaded Octave): about 77-79 s CPU for the filter error, 26 s for OE.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from peers import limit_threads

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "hfb320_1_10.asc"
X0 = [106.023, 0.111685, 0.104887, -0.00332659]
F0 = {"V": 0.02, "alpha": 0.002, "theta": 0.02, "q": 0.02}
PEER_FE_S = 77.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2, help="CPU threads for XLA (default 2)")
    ap.add_argument("--repeat", type=int, default=5, help="warm repetitions (best of)")
    args = ap.parse_args()
    limit_threads(args.threads)
    if not DATA.is_file():
        print(f"reference data {DATA} not found; nothing to benchmark", file=sys.stderr)
        return 0
    from aerosid.estimation.filter_error import filter_error
    from aerosid.estimation.output_error import output_error
    from aerosid.io import read
    from aerosid.models.library import hfb320_longitudinal

    data = read(DATA, preset="fvsysid-hfb320")
    rows = []
    for label, run in (
        ("filter error", lambda m: filter_error(m, data, x0=X0, process_noise=F0, max_iter=15,
                                                progress=False)),
        ("output error", lambda m: output_error(m, data, x0=X0, progress=False)),
    ):
        model = hfb320_longitudinal()
        t0 = time.perf_counter()
        res = run(model)
        cold = time.perf_counter() - t0
        warm = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = run(model)
            warm.append(time.perf_counter() - t0)
        rows.append((label, cold, min(warm), res.iterations, res.cost))
    print(f"HFB-320 longitudinal, {args.threads} CPU thread(s)")
    print(f"{'method':<14}{'cold [s]':>10}{'warm [s]':>10}{'iter':>6}{'det R':>13}")
    for label, cold, warm, it, cost in rows:
        print(f"{label:<14}{cold:>10.3f}{warm:>10.4f}{it:>6d}{cost:>13.4e}")
    fe, oe = rows[0], rows[1]
    print(f"filter error / output error (warm): {fe[2] / oe[2]:.1f}x")
    print(f"FVSysID filter error ~{PEER_FE_S:.0f} s CPU -> warm speed-up ~{PEER_FE_S / fe[2]:.0f}x "
          "(peer timing from the data README, not measured here)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
