"""Benchmark: memory of the Gauss–Newton moments of a long 100 Hz 6-DoF record.

Run from the project root::

    python benchmarks/bench_memory.py [--minutes 6 60] [--unchunked-up-to 6]

The nonlinear rigid-body 6-DoF model of the library (9 states, 12 outputs, its 22
aerodynamic derivatives free) on a record of gentle control inputs sampled at
100 Hz (60 minutes: 360 000 samples). For each record length, in a fresh process,
the compiled pass that forms the per-output moments ``(JᵀJ)_i``, ``(Jᵀe)_i``
(``Simulator.output_moments``, what output error does every iteration) is
compiled first; then the peak resident memory is reset (``/proc/self/clear_refs``)
and the pass run once: printed is the peak memory the pass itself added [MB] and
its time, for the chunked pass (stretches of ``CHUNK`` steps, the state and its
sensitivity carried across) and, up to ``--unchunked-up-to`` minutes, side by side
for the whole sensitivity trajectory at once (``chunk=None``), with the largest
difference of their moments relative to the sum of the absolute terms.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _record(minutes: float):
    import numpy as np

    t = np.arange(int(round(minutes * 60 * 100))) * 0.01
    u = np.column_stack([-0.023 + 0.01 * np.sin(0.5 * t), 0.01 * np.sin(0.7 * t + 1.0),
                         0.01 * np.sin(0.3 * t + 2.0), np.full(t.size, 1500.0)])
    x0 = np.array([50.0, 0.0, 3.4, 0.0, 0.0, 0.0, 0.0, 0.068, 0.0])
    return t, u, x0


def _status_mb(field: str) -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"{field} not in /proc/self/status")


def _one(minutes: float, chunked: bool, out: str) -> None:
    """Child process: compile, reset the peak, run the moments pass once, save the result."""
    import numpy as np

    from aerosid.models.library import rigid_body_6dof
    from aerosid.models.simulate import _NO_WEIGHT, CHUNK, Layout, Simulator, _device, _per_output

    model = rigid_body_6dof()
    t, u, x0 = _record(minutes)
    layout = Layout(model.parameter_names, model.states, model.outputs)
    sim = Simulator(model, layout, chunk=CHUNK if chunked else None)
    full = np.concatenate([list(model.parameters.values()), x0, np.zeros(model.n_outputs)])
    positions = tuple(range(len(model.parameters)))
    z = np.asarray(sim.outputs(full, t, u, np.zeros((t.size, model.n_outputs))))
    z = z + 0.01 * np.random.default_rng(0).standard_normal(z.shape)
    theta = full[list(positions)] * 1.05
    args = (*_device(theta, full, t, u, z), _NO_WEIGHT)
    compiled = sim._mom.lower(*args, positions=positions, contract=_per_output).compile()
    base = _status_mb("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # peak RSS := current RSS
    t0 = time.perf_counter()
    y, (JtJ, Jte) = compiled(*args)
    JtJ, Jte = np.asarray(JtJ), np.asarray(Jte)
    seconds = time.perf_counter() - t0
    peak = _status_mb("VmHWM")
    np.savez(out, JtJ=JtJ, Jte=Jte)
    print(json.dumps({"base_mb": base, "pass_mb": peak - base, "seconds": seconds,
                      "samples": int(t.size), "free": len(positions), "finite":
                      bool(np.all(np.isfinite(y)) and np.all(np.isfinite(JtJ)))}))


def _run(minutes: float, chunked: bool, out: str) -> dict:
    proc = subprocess.run([sys.executable, __file__, "--one", str(minutes),
                           "chunked" if chunked else "unchunked", out],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return {"error": (proc.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[6.0, 60.0])
    ap.add_argument("--unchunked-up-to", type=float, default=6.0,
                    help="longest record [min] also run with the whole trajectory at once")
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        _one(float(args.one[0]), args.one[1] == "chunked", args.one[2])
        return 0
    import numpy as np

    from aerosid.models.simulate import CHUNK

    print(f"rigid-body 6-DoF, 100 Hz, 22 free parameters; per-output moments in one pass "
          f"(chunks of {CHUNK} steps)")
    with tempfile.TemporaryDirectory() as tmp:
        for minutes in args.minutes:
            runs = {"chunked": _run(minutes, True, f"{tmp}/c.npz")}
            if minutes <= args.unchunked_up_to:
                runs["unchunked"] = _run(minutes, False, f"{tmp}/u.npz")
            for label, r in runs.items():
                if "error" in r:
                    print(f"  {minutes:5.1f} min {label:9s}: failed ({r['error']})")
                    continue
                print(f"  {minutes:5.1f} min ({r['samples']:7d} samples) {label:9s}: pass adds "
                      f"{r['pass_mb']:8.1f} MB (process {r['base_mb'] + r['pass_mb']:7.1f} MB), "
                      f"{r['seconds']:6.2f} s{'' if r['finite'] else ', NOT FINITE'}")
            if "error" not in runs.get("unchunked", {"error": ""}) and "error" not in runs[
                    "chunked"]:
                c, u = np.load(f"{tmp}/c.npz"), np.load(f"{tmp}/u.npz")
                diff = max(float(np.max(np.abs(c[k] - u[k])) / np.max(np.abs(u[k])))
                           for k in ("JtJ", "Jte"))
                ratio = runs["unchunked"]["pass_mb"] / max(runs["chunked"]["pass_mb"], 1e-9)
                print(f"  {minutes:5.1f} min: unchunked/chunked memory {ratio:.1f}x; moments "
                      f"differ by {diff:.1e} (relative to the largest)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
