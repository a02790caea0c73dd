"""Airship benchmarks: trim + linearisation at 50 speeds, and a 100-s 50-Hz turbulent flight.

Targets (issue 13, warm): trim + linearise at 50 speeds < 1 s; a 100-s flight at 50 Hz with
Dryden turbulence < 0.5 s. Printed, not asserted. Run:
``.venv/bin/python benchmarks/bench_airship.py``.
"""

from __future__ import annotations

import time

import numpy as np

import aerosid
from aerosid.analysis.airship import trim_sweep
from aerosid.models.airship import lotte
from aerosid.models.turbulence import dryden, dryden_scales


def _timed(fn, repeats=3):
    t0 = time.perf_counter()
    fn()
    cold = time.perf_counter() - t0
    warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        warm.append(time.perf_counter() - t0)
    return cold, min(warm)


def main() -> None:
    model = lotte()
    speeds = np.linspace(4.0, 12.0, 50)
    sweep = []
    cold, warm = _timed(lambda: sweep.append(trim_sweep(model, speeds)))
    print(f"trim + linearise, 50 speeds : first {cold:7.2f} s, warm {warm * 1e3:7.1f} ms "
          f"(target < 1 s; {1.0 / warm:6.0f}x under), {int(sweep[-1].success.sum())}/50 trimmed")

    flyer = lotte(actuators=True)
    trim = trim_sweep(model, np.array([9.5]))
    t = np.arange(0.0, 100.0, 0.02)
    L, s = dryden_scales(200.0, 0.5)

    def flight():
        u = np.tile(np.concatenate([trim.u[0][:4], np.zeros(3)]), (t.size, 1))
        u[:, 0] += aerosid.design_3211(0.235, amplitude=np.radians(2.0), t_start=5.0)(t)
        u[:, -3:] = dryden(t, airspeed=9.5, sigma=s, length_scales=L, seed=1)
        return aerosid.simulate(flyer, t, u, x0=np.concatenate([trim.x[0], trim.u[0][:3]]))

    cold, warm = _timed(flight)
    t0 = time.perf_counter()
    dryden(t, airspeed=9.5, sigma=s, length_scales=L, seed=1)
    gust = time.perf_counter() - t0
    print(f"100-s 50-Hz turbulent flight: first {cold:7.2f} s, warm {warm * 1e3:7.1f} ms "
          f"(target < 0.5 s; {0.5 / warm:6.1f}x under; Dryden part {gust * 1e3:.1f} ms)")


if __name__ == "__main__":
    main()
