"""Identify the simulated tail-sitter with the study's 7-stage output error (Table 3).

``python examples/tailsitter/run_tailsitter.py [ID.csv VAL.csv] [--nelder-mead] [--twice]``:
reads the flights written by ``simulate_flights.py`` (or simulates them when no
files are given), runs the seven stages starting 10 % off the truth (Gauss–Newton,
or Nelder–Mead on the study's weighted squared errors), and prints each stage's
estimates with Cramér–Rao bounds, the estimates against the truth (z with each
stage's own bounds and with the uncertainty of the held values propagated) and against the
study's CFD values (Table 4: absolute and relative errors), and the fit % (eq. 24)
of every output on the identification and validation flights. ``--twice`` runs
the sequence a second time from the first pass's values (each stage then holds
the other coefficients at their estimates instead of their start values).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from simulate_flights import flights  # noqa: E402
from stages import STAGES, against_cfd, run_stages, stage_fits, stage_model  # noqa: E402

import aerosid  # noqa: E402
from aerosid.models.tailsitter import COEFFICIENTS  # noqa: E402


def main(argv: list[str]) -> None:
    optimizer = "nelder-mead" if "--nelder-mead" in argv else "gauss-newton"
    passes = 2 if "--twice" in argv else 1
    files = [a for a in argv if not a.startswith("--")]
    ident, valid = ([aerosid.read(f) for f in files] if files else flights())
    start = {n: 1.1 * COEFFICIENTS[n] for st in STAGES for n in st.free}   # the 19 estimated
    models = {st.number: stage_model(st) for st in STAGES}
    t0 = time.perf_counter()
    staged = run_stages(ident, start=start, optimizer=optimizer, models=models, passes=passes)
    print(f"7 stages x {passes} ({optimizer}) in {time.perf_counter() - t0:.1f} s\n")
    print(staged.summary())
    std, cond = staged.std(), staged.stage_std()
    print(f"\n{'coef':10s} {'truth':>9s} {'estimate':>9s} {'stage std':>9s} {'z':>6s} "
          f"{'prop. std':>9s} {'z':>6s}")
    for n in cond:
        e = staged.values[n] - COEFFICIENTS[n]
        print(f"{n:10s} {COEFFICIENTS[n]:9.4f} {staged.values[n]:9.4f} {cond[n]:9.2e} "
              f"{e / cond[n]:6.2f} {std[n]:9.2e} {e / std[n]:6.2f}")
    print(f"\n{'coef':10s} {'estimate':>9s} {'CFD':>7s} {'abs err':>8s} {'rel err':>8s}")
    for n, est, ref, abs_err, rel in against_cfd(staged.values):
        print(f"{n:10s} {est:9.3f} {ref:7.3f} {abs_err:8.3f} {rel:7.1f} %")
    fit_id = stage_fits(staged, ident, models=models)
    fit_val = stage_fits(staged, valid, models=models)
    print("\nfit %  " + "  ".join(f"{o:>6s}" for o in fit_id))
    print("ident  " + "  ".join(f"{fit_id[o]:6.1f}" for o in fit_id))
    print("valid  " + "  ".join(f"{fit_val[o]:6.1f}" for o in fit_val))


if __name__ == "__main__":
    main(sys.argv[1:])
