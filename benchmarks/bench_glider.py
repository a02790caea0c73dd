"""Benchmark: six-coefficient stepwise regression over the full Table 1 pool (glider case).

The gliding-vehicle study's run: all six in-flight coefficients (CD, CY, CL, Cl, Cm,
Cn) of 150 s of 12 Hz data (1801 samples, prepared by the fig. 8 chain from a seeded
simulated glide) by stepwise regression over the whole Table 1 regressor pool with
the Table 2 default models and the study's settings, in one
``regress_coefficients`` call. Prints the first (cold) call and the median of warm
repeats next to the time of evaluating the pool once, so the ratio is measured side
by side. Target: warm < 1 s. Then the same chain as one case file
(``examples/glider/glider_fig8.toml`` on the glide written as CSV): reading and the
pipeline (``aerosid.cases.prepare``) and the whole ``run_case`` (pipeline, clipping and
the six stepwise searches), median of warm repeats.
Run: ``python benchmarks/bench_glider.py``
(``OPENBLAS_NUM_THREADS=1`` gives the undisturbed single-core time on a loaded machine).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from aerosid.estimation.coefficients import prepare_equation_error_data, regress_coefficients
from aerosid.estimation.inflight import Inertia
from aerosid.estimation.regressors import family_pool
from aerosid.models.glider import flight_record, glider, simulate_glider

CASE = Path(__file__).resolve().parents[1] / "examples" / "glider" / "glider_fig8.toml"

COEFFICIENTS = ("CD", "CY", "CL", "Cl", "Cm", "Cn")
VARIABLES = {"p": "phat", "q": "qhat", "r": "rhat"}
STUDY = {"pool": {"families": ["alpha", "beta", "alpha_beta", "rates", "delta", "mach"],
                  "variables": VARIABLES},
         "default_model": True, "partial_correlation_limit": 0.1, "min_correlation": 0.2,
         "r2_improvement": 1e-5, "f_in": 19.25, "f_out": 19.25, "pse": False}


def main(repeats: int = 5) -> None:
    model = glider()
    g = model.metadata["geometry"]
    raw = simulate_glider(seed=2, model=model)
    data = prepare_equation_error_data(
        raw, mass=g.mass, inertia=Inertia(g.Ixx, g.Iyy, g.Izz, g.Ixz), sarea=g.S, span=g.b,
        chord=g.cbar, cutoff_hz=6.0, endpoint_cutoff_hz=None, rate_hz=12.0).data
    specs = {c: {} for c in COEFFICIENTS}
    pool = family_pool(variables=VARIABLES)
    t0 = time.perf_counter()
    X = pool.matrix(data)
    t_pool = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = regress_coefficients(data, specs, defaults=STUDY)
    t_cold = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = regress_coefficients(data, specs, defaults=STUDY)
        times.append(time.perf_counter() - t0)
    t_warm = float(np.median(times))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cores: {os.cpu_count()}, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, load average {load:.1f}")
    print(f"data: {data.n_samples} samples at {1 / data.dt:.3g} Hz "
          f"({data.time[-1] - data.time[0]:.0f} s); pool: {len(pool)} terms, X {X.shape}")
    for c in COEFFICIENTS:
        s = res.searches[c]
        print(f"  {c:<3} {len(s.steps):3d} steps, selected {len(s.selected):2d}: "
              f"{', '.join(s.selected)}")
    print(f"pool evaluation (once)            {t_pool:8.3f} s")
    print(f"six coefficients, first call      {t_cold:8.3f} s")
    print(f"six coefficients, warm (median)   {t_warm:8.3f} s   (target < 1 s)")
    print(f"ratio warm / pool evaluation      {t_warm / t_pool:8.2f}")
    t_prep, t_case = case_times(raw, repeats)
    print(f"fig. 8 case: read + pipeline      {t_prep:8.3f} s (median of {repeats})")
    print(f"fig. 8 case: run_case             {t_case:8.3f} s   (ratio to the pipeline "
          f"{t_case / t_prep:.2f})")


def case_times(raw, repeats: int) -> tuple[float, float]:
    """Median seconds of ``prepare`` and ``run_case`` of the fig. 8 case on ``raw``."""
    from aerosid.cases import load_case, prepare, run_case
    from aerosid.io.writers import write_csv

    with tempfile.TemporaryDirectory() as tmp:
        write_csv(Path(tmp) / "flight.csv", flight_record(raw))
        path = Path(tmp) / CASE.name
        path.write_text(CASE.read_text().replace('"../../out/glider/flight.csv"',
                                                 '"flight.csv"'))
        case = load_case(path)
        run_case(case)                                     # imports, first calls
        out = []
        for fn in (prepare, run_case):
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                fn(case)
                times.append(time.perf_counter() - t0)
            out.append(float(np.median(times)))
    return out[0], out[1]


if __name__ == "__main__":
    main()
