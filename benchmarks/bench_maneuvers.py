"""Benchmark: one estimate over 10 equal-length maneuvers, vectorised vs one by one.

Run from the project root::

    python benchmarks/bench_maneuvers.py [--maneuvers 10]

Ten short-period maneuvers of 601 samples (``aerosid.testing``), per-maneuver
biases. Side by side in this one run, warm (compiled first): the Gauss–Newton
moments of all maneuvers from one vectorised pass (``Simulator.output_moments_batch``,
what ``output_error`` does for maneuvers of equal length: the moments summed inside
the pass, the maneuvers' arrays kept on the device) against one pass per maneuver in a
Python loop (what it did before, each maneuver's moments added on the host), and the
whole ``output_error`` estimate. Single-threaded XLA (unless ``XLA_FLAGS`` is set);
prints milliseconds (the fastest of 50 repeats; of 5 for the estimate) and the ratio.
Then, when JAX sees a GPU, a joint estimate over ``--gpu-maneuvers`` maneuvers on the
CPU and on the GPU with the CPU/GPU ratio; without a GPU that part is skipped with the
reason printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

#: one thread, so that the ratio does not depend on what else the machine runs
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false "
                                   "intra_op_parallelism_threads=1")


def _best_ms(fn, repeat: int = 20) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maneuvers", type=int, default=10)
    ap.add_argument("--gpu-maneuvers", type=int, default=100,
                    help="maneuvers of the joint estimate timed on CPU and GPU")
    args = ap.parse_args()
    import numpy as np

    from aerosid.estimation.output_error import output_error
    from aerosid.estimation.problem import build_problem
    from aerosid.testing import short_period_problem

    n = args.maneuvers
    sp = short_period_problem(0, n_maneuvers=n, dt=0.02,
                              biases=[(0.001 * k, -0.002 * k) for k in range(n)])
    data = list(sp.data)
    problem = build_problem(sp.model, data, parameters=sp.start, x0=[[0.0, 0.0]] * n,
                            per_maneuver=["Z0", "M0"])
    theta, sim, ms = problem.theta0, problem.simulator, problem.maneuvers
    n_free = len(problem.free)

    def one_by_one():
        JtJ, Jte = np.zeros((2, n_free, n_free)), np.zeros((2, n_free))
        for m in ms:
            _, A, b = sim.output_moments(theta[m.theta_index], m.full, m.time, m.inputs,
                                         m.measured, m.positions)
            ix = m.theta_index
            np.add.at(JtJ, (slice(None), ix[:, None], ix[None, :]), A)
            np.add.at(Jte, (slice(None), ix), b)

    def vectorised():
        problem.output_moments(theta)

    loop = _best_ms(one_by_one, repeat=50)
    batch = _best_ms(vectorised, repeat=50)
    t0 = time.perf_counter()
    res = output_error(sp.model, data, parameters=sp.start, x0=[[0.0, 0.0]] * n,
                       per_maneuver=["Z0", "M0"], progress=False)
    first = time.perf_counter() - t0
    est = _best_ms(lambda: output_error(sp.model, data, parameters=sp.start,
                                          x0=[[0.0, 0.0]] * n, per_maneuver=["Z0", "M0"],
                                          progress=False), repeat=5)
    print(f"{n} maneuvers x {data[0].n_samples} samples, {len(problem.free)} free parameters")
    print(f"Gauss-Newton moments, one pass per maneuver: {loop:8.2f} ms")
    print(f"Gauss-Newton moments, one vectorised pass : {batch:8.2f} ms  "
          f"(speed-up {loop / batch:.1f}x; target >= 4x)")
    print(f"output_error estimate: {res.iterations} iterations, warm {est:.1f} ms (best of 5) "
          f"(first call incl. compilation {first:.1f} s)")
    _gpu_check(args.gpu_maneuvers)
    return 0


def _gpu_check(n: int) -> None:
    """A joint estimate over ``n`` maneuvers on the CPU and, when JAX sees one, the GPU."""
    import jax
    from peers import visible_gpus

    from aerosid.estimation.output_error import output_error
    from aerosid.testing import short_period_problem

    gpus, reason = visible_gpus()
    if not gpus:
        print(f"GPU check skipped: JAX sees no GPU ({reason or 'no GPU device'}); "
              f"devices: {jax.devices()}")
        return
    sp = short_period_problem(0, n_maneuvers=n)
    data, x0 = list(sp.data), [[0.0, 0.0]] * n
    times = {}
    for label, device in (("CPU", jax.devices("cpu")[0]), ("GPU", gpus[0])):
        with jax.default_device(device):
            def run():
                return output_error(sp.model, data, parameters=sp.start, x0=x0,
                                    progress=False)

            times[label] = _best_ms(run, repeat=3)
    print(f"joint estimate over {n} maneuvers: CPU {times['CPU']:.1f} ms, "
          f"GPU {times['GPU']:.1f} ms, CPU/GPU {times['CPU'] / times['GPU']:.2f}")


if __name__ == "__main__":
    sys.exit(main())
