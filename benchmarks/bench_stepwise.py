"""Benchmark: automatic stepwise regression over a >= 100-term pool on 10,000 samples.

Seeded synthetic data (alpha, beta, rates, controls, Mach; a 7-term true model),
the gliding-vehicle study's regressor families (94 terms) plus spline terms of alpha.
Prints the wall-clock seconds of ``stepwise_data`` (median of repeats) next to the
time of evaluating the pool, so the ratio is measured side by side in one run.
Target: under 1 s on 2 cores. Run: ``python benchmarks/bench_stepwise.py``. On a loaded
machine OpenBLAS threads spin against each other (small products then take
milliseconds); ``OPENBLAS_NUM_THREADS=1`` gives the undisturbed single-core time.
"""

from __future__ import annotations

import os
import time

import numpy as np

from aerosid.data import FlightData
from aerosid.estimation.regressors import family_pool, spline_terms
from aerosid.estimation.stepwise import stepwise_data


def make_data(n: int = 10_000, seed: int = 0) -> FlightData:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    smooth = lambda s: np.convolve(rng.normal(size=n), np.ones(25) / 25, mode="same") * s
    ch = {"alpha": 0.08 + smooth(0.3), "beta": smooth(0.2), "p": smooth(1.0), "q": smooth(0.6),
          "r": smooth(0.5), "da": smooth(0.3), "de": smooth(0.3), "dr": smooth(0.3),
          "mach": 0.6 + smooth(0.05)}
    a = ch["alpha"]
    ch["CL"] = (0.2 + 4.5 * a - 3.0 * a ** 2 + 0.4 * ch["de"] + 2.0 * ch["q"] * 0.02
                + 0.8 * np.maximum(a - 0.12, 0) + 0.1 * ch["alpha"] * ch["de"]
                + 0.3 * ch["mach"] + 0.004 * rng.normal(size=n))
    return FlightData.from_arrays(t, ch)


def main(repeats: int = 5) -> None:
    data = make_data()
    pool = family_pool(extra=spline_terms("alpha", [-0.06, 0.0, 0.06, 0.12, 0.18, 0.24]))
    t0 = time.perf_counter()
    X = pool.matrix(data)
    t_pool = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = stepwise_data(data, "CL", pool)
        times.append(time.perf_counter() - t0)
    t_sw = float(np.median(times))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cores: {os.cpu_count()}, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, load average {load:.1f}")
    print(f"pool: {len(pool)} terms, data: {data.n_samples} samples, X {X.shape}")
    print(f"selected ({len(res.selected)}): {', '.join(res.selected)}")
    print(f"steps: {len(res.steps)}; stop: {res.stop_reason}")
    print(f"pool evaluation          {t_pool:8.3f} s")
    print(f"stepwise_data (median)   {t_sw:8.3f} s   (target < 1 s on 2 cores)")
    print(f"ratio stepwise / pool    {t_sw / t_pool:8.2f}")


if __name__ == "__main__":
    main()
