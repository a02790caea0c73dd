"""Benchmark: many HFB-320 maneuvers identified with ``aerosid batch`` (Dask), vs the serial loop.

Run from the project root::

    python benchmarks/bench_batch.py [--items 1000] [--workers 2] [--serial 40]

Simulates ``--items`` HFB-320 maneuvers (the flown elevator and thrust inputs of
``../shared/data/fvsysid/hfb320_1_10.asc``, the FVSysID estimates as truth, a
seeded white measurement noise per maneuver; 601 samples each) and writes them
as CSV. Then, side by side in this one run:

1. the serial loop: the same case, item runner and files, ``workers=0`` (one
   process, one item after another) on the first ``--serial`` items;
2. ``aerosid batch`` on a local Dask cluster of ``--workers`` processes over all
   items (cold: each worker compiles the model once; the persistent compilation
   cache is emptied first).

Prints per-item CPU, total wall time and the speed-up of the batch over the
serial loop (serial seconds per item × items / batch wall). The workers run JAX on the
CPU; when JAX also sees a GPU, the batch is run again with the workers on the GPU
(``JAX_PLATFORMS=cuda``) and the CPU/GPU ratio of the wall times is printed, otherwise
that part is skipped with JAX's reason.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "hfb320_1_10.asc"
X0 = [106.023, 0.111685, 0.104887, -0.00332659]
# FVSysID test case 4 estimates (../shared/data/README.md), used as the truth
TRUTH = {"CD0": 0.117758, "CD_V": -0.0517459, "CD_alpha": 0.234846, "CL0": -0.204711,
         "CL_V": 0.363549, "CL_alpha": 3.21232, "Cm0": 0.134413, "Cm_V": -0.0139045,
         "Cm_alpha": -1.00241, "Cm_q": -27.0570, "Cm_de": -1.43707}
# the square roots of the reference diag(R): the flight's own residual level
NOISE = {"V": 0.571, "alpha": 2.28e-3, "theta": 1.20e-2, "q": 2.63e-3, "qdot": 7.90e-3,
         "ax": 2.46e-2, "az": 0.217}


def _write_items(folder: Path, n: int) -> None:
    import numpy as np

    from aerosid import FlightData, simulate
    from aerosid.io import read
    from aerosid.io.writers import write_csv
    from aerosid.models.library import hfb320_longitudinal

    flown = read(DATA, preset="fvsysid-hfb320")
    model = hfb320_longitudinal(rho=0.792)
    u = np.column_stack([flown[name] for name in model.inputs])
    _, y = simulate(model, flown.time, u, parameters=TRUTH, x0=X0)
    sigma = np.array([NOISE[o] for o in model.outputs])
    for k in range(n):
        rng = np.random.default_rng(k)
        noisy = y + rng.standard_normal(y.shape) * sigma
        channels = {name: u[:, i] for i, name in enumerate(model.inputs)}
        channels.update({o: noisy[:, i] for i, o in enumerate(model.outputs)})
        write_csv(folder / f"m{k:04d}.csv", FlightData.from_arrays(flown.time, channels))
    start = "\n".join(f"{name} = {0.8 * v!r}" for name, v in TRUTH.items())
    (folder / "case.toml").write_text(
        f'name = "HFB-320 fleet"\n[data]\nfiles = ["m0000.csv"]\n[model]\n'
        f'source = "aerosid.models.library:hfb320_longitudinal"\noptions = {{ rho = 0.792 }}\n'
        f"[parameters]\n{start}\n[initial_state]\nvalues = {X0}\n"
        f'[method]\nname = "output_error"\nmax_iter = 30\n', encoding="utf-8")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--items", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--serial", type=int, default=40, help="items timed in the serial loop")
    args = ap.parse_args()
    if not DATA.is_file():
        print(f"skipped: {DATA} not found")
        return 0
    os.environ["AEROSID_CACHE_DIR"] = tempfile.mkdtemp(prefix="aerosid-bench-cache-")
    import jax
    from peers import visible_gpus

    gpus, reason = visible_gpus()              # before the workers are told "cpu only"
    os.environ["JAX_PLATFORMS"] = "cpu"        # the workers inherit it
    from aerosid.batch.case_items import batch_items, run_case_batch

    with (tempfile.TemporaryDirectory(prefix="aerosid-bench-batch-") as tmp,
          jax.default_device(jax.devices("cpu")[0])):   # this process too (serial loop)
        folder = Path(tmp)
        t0 = time.perf_counter()
        _write_items(folder, args.items)
        print(f"simulated and wrote {args.items} maneuvers (601 samples) in "
              f"{time.perf_counter() - t0:.1f} s")
        items = batch_items([str(folder / "m*.csv")])
        n_serial = min(args.serial, len(items))
        t0 = time.perf_counter()
        serial = run_case_batch(folder / "case.toml", items[:n_serial],
                                output=folder / "serial", workers=0)
        serial_wall = time.perf_counter() - t0
        per_item = serial_wall / n_serial
        t0 = time.perf_counter()
        batch = run_case_batch(folder / "case.toml", items, output=folder / "batch",
                               workers=args.workers)
        wall = time.perf_counter() - t0
        cpu = [o.cpu_seconds for o in batch.outcomes if o.ok]
        print(f"serial loop : {n_serial} items in {serial_wall:.1f} s wall "
              f"({per_item:.3f} s per item, first item's compilation included); "
              f"{serial.n_failed} failed")
        print(f"aerosid batch: {len(items)} items on {args.workers} workers in {wall:.1f} s wall "
              f"({batch.n_ok} identified, {batch.n_failed} failed; CPU per item median "
              f"{sorted(cpu)[len(cpu) // 2]:.3f} s, max {max(cpu):.2f} s)")
        print(f"speed-up over the serial loop: {per_item * len(items) / wall:.2f}x "
              f"(budget: {len(items)} items in < 120 s: {'met' if wall < 120 else 'NOT met'})")
        if gpus:
            _gpu_batch(folder, items, args.workers, wall, gpus[0])
        else:
            print(f"GPU batch skipped: JAX sees no GPU ({reason or 'no GPU device'})")
    return 0


def _gpu_batch(folder: Path, items, workers: int, cpu_wall: float, gpu) -> None:
    """The same batch with the workers' JAX on the GPU."""
    from aerosid.batch.case_items import run_case_batch

    os.environ["JAX_PLATFORMS"] = "cuda"
    t0 = time.perf_counter()
    batch = run_case_batch(folder / "case.toml", items, output=folder / "gpu", workers=workers)
    wall = time.perf_counter() - t0
    print(f"GPU batch: {batch.n_ok} identified, {batch.n_failed} failed in {wall:.1f} s wall "
          f"on {workers} workers sharing {gpu}; CPU/GPU wall {cpu_wall / wall:.2f}")


if __name__ == "__main__":
    sys.exit(main())
