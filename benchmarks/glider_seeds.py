"""Where the glider's estimates scatter: chain bias against sensor noise, over many seeds.

Run from the project root::

    python benchmarks/glider_seeds.py [N_SEEDS]      # default 16 seeds (about 40 s)

For seeds 100 ... 100 + N - 1 the seeded glide (``simulate_glider``) is prepared by the
study's fig. 8 chain (Fourier differentiation and smoothing at 6 Hz, in-flight
coefficients, 12 Hz, clipping) twice: with sensor noise and without (the same
disturbances: a noise-free twin). Each coefficient's true model is fitted by least
squares on both. Per term, in units of the noisy fit's coloured-residual std:

* the noise part (noisy − twin): its sd is 1 when the coloured std is right;
* the chain part (twin − truth): the bias of the data preparation (no sensor noise);
* the total (noisy − truth): rms, and the chance that one of the terms of a seed lies
  beyond 3 std.

Statistics, not speed: this is the analysis behind the README's paragraph on seeds 0 and 1.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from aerosid.estimation.coefficients import prepare_equation_error_data
from aerosid.estimation.inflight import Inertia
from aerosid.estimation.regression import least_squares_data
from aerosid.models.glider import glider, simulate_glider, true_terms


def main(n_seeds: int = 16) -> int:
    model = glider()
    g = model.metadata["geometry"]
    truth = true_terms()
    chain = dict(mass=g.mass, inertia=Inertia(g.Ixx, g.Iyy, g.Izz, g.Ixz), sarea=g.S,
                 span=g.b, chord=g.cbar, cutoff_hz=6.0, endpoint_cutoff_hz=None, rate_hz=12.0,
                 clip_channels=("phat", "qhat", "rhat", "alpha", "beta"),
                 clip_options={"threshold": 1.0, "window": 3.0})
    z: dict[str, list[tuple[float, float, float]]] = {}
    for seed in range(100, 100 + n_seeds):
        noisy = list(prepare_equation_error_data(simulate_glider(seed=seed, model=model),
                                                 **chain).segments)
        twin = list(prepare_equation_error_data(
            simulate_glider(seed=seed, model=model, noise=False), **chain).segments)
        for coef, terms in truth.items():
            regressors = [t for t in terms if t != "const"]
            f = least_squares_data(noisy, coef, regressors, colored=True)
            r = least_squares_data(twin, coef, regressors)
            for j, name in enumerate(f.names):
                sd, true = f.std_colored[j], terms.get(name, 0.0)
                z.setdefault(f"{coef}:{name}", []).append(
                    ((f.estimates[j] - r.estimates[j]) / sd, (r.estimates[j] - true) / sd,
                     (f.estimates[j] - true) / sd))
    print(f"{n_seeds} seeds; in units of the noisy fit's coloured std")
    print(f"{'term':<14} {'noise sd':>9} {'chain mean':>11} {'chain sd':>9} {'total rms':>10}")
    for key, rows in z.items():
        a = np.array(rows)
        print(f"{key:<14} {a[:, 0].std(ddof=1):>9.2f} {a[:, 1].mean():>+11.2f} "
              f"{a[:, 1].std(ddof=1):>9.2f} {np.sqrt(np.mean(a[:, 2] ** 2)):>10.2f}")
    a = np.vstack([np.array(r) for r in z.values()])
    rms = float(np.sqrt(np.mean(a[:, 2] ** 2)))
    per_term = math.erfc(3.0 / rms / math.sqrt(2.0))
    print(f"pooled: noise sd {a[:, 0].std():.3f}, chain rms {np.sqrt(np.mean(a[:, 1] ** 2)):.3f},"
          f" total rms {rms:.3f}; P(|z| > 3) per term {100 * per_term:.2g} %, for one of the "
          f"{len(z)} terms of a seed {100 * (1 - (1 - per_term) ** len(z)):.0f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 16))
