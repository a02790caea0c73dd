"""``aerosid demo``: identify a simulated aircraft, no files needed.

Simulates the built-in short-period model excited by an elevator 3-2-1-1 with
seeded measurement noise, estimates its derivatives by output error from
start values 40 % off, and prints estimates ± Cramér–Rao std next to the truth,
with the units of the derivatives, a line saying what the columns and the fit
metrics mean, and the next command to try.
"""

from __future__ import annotations

import time


def register(sub) -> None:
    p = sub.add_parser("demo", help="identify a simulated short-period maneuver (no files needed)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.set_defaults(func=demo)


def demo(args) -> int:
    from rich.console import Console
    from rich.table import Table

    from aerosid.cli._cache import enable_compilation_cache

    enable_compilation_cache()  # before JAX loads: a second demo does not compile again
    from aerosid.estimation import output_error
    from aerosid.testing import short_period_problem

    console = Console()
    problem = short_period_problem(args.seed)
    d = problem.data[0]
    console.print(f"[bold]aerosid demo[/bold]: short-period model, elevator 3-2-1-1, "
                  f"{d.n_samples} samples at {d.dt:g} s, noise std alpha "
                  f"{problem.noise_std[0]:g} rad, q {problem.noise_std[1]:g} rad/s "
                  f"(seed {args.seed})")
    t0 = time.perf_counter()
    result = output_error(problem.model, list(problem.data), parameters=problem.start,
                          fixed=("Z0", "M0"), x0=[0.0, 0.0], progress=False)
    elapsed = time.perf_counter() - t0
    table = Table(title=f"output error: {result.status.value}, {result.iterations} iterations, "
                        f"{elapsed:.2f} s (incl. compilation)")
    for col in ("parameter", "unit", "truth", "start", "estimate", "std", "|error|/std"):
        table.add_column(col, justify="right")
    std = result.std
    for name in result.free_names:
        est, true = result.values[name], problem.truth[name]
        unit = problem.model.unit(name)
        table.add_row(name, "-" if unit == "" else (unit or "?"), f"{true:.4f}",
                      f"{problem.start[name]:.4f}", f"{est:.4f}", f"{std[name]:.4f}",
                      f"{abs(est - true) / std[name]:.2f}")
    console.print(table)
    fit = result.fit
    console.print("fit: " + ", ".join(f"{o} {m['fit_percent']:.1f} % (TIC {m['tic']:.3f})"
                                      for o, m in fit.items()))
    console.print("std: Cramér–Rao standard deviation (|error|/std below 2: truth inside the "
                  "error bars); fit % = 100 (1 − ‖z − y‖/‖z − mean z‖), 100 perfect; TIC: Theil "
                  "inequality coefficient, 0 perfect, below 0.3 adequate; units SI, angles in "
                  "rad.")
    console.print("next: [bold]aerosid run examples/hfb320_output_error.toml[/bold] identifies "
                  "the HFB-320 from flight data (see README, \"Case files\"); "
                  "[bold]aerosid models[/bold] lists the library models.")
    return 0
