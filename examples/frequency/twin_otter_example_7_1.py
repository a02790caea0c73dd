"""SIDPAC example 7.1 (Klein & Morelli 2006): Twin Otter lateral, frequency domain.

Equation error for Cn, CY and Cl (complex least squares on Fourier transforms,
0.1-1.5 Hz every 0.02 Hz), then output error in the frequency domain for the 13
nondimensional lateral derivatives, started from the equation-error values. Reads
the reference data from ../shared/data (not shipped with aerosid) and writes the
frequency-domain fit figure to out/frequency/.

Run: ``python examples/frequency/twin_otter_example_7_1.py``
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aerosid.estimation import fd_output_error, fd_regression
from aerosid.io import read
from aerosid.models.nondimensional import lateral_nondimensional, mean_condition
from aerosid.report.figures import save_figure
from aerosid.report.frequency import plot_fd_fit

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data" / "sidpac" / "totter_f1_017_data.mat"
FREQUENCY = np.arange(0.1, 1.5 + 1e-9, 0.02)          # Hz
TERMS = {"Cn": ["beta", "phat", "rhat", "da", "dr"], "CY": ["beta", "rhat", "dr"],
         "Cl": ["beta", "phat", "rhat", "da", "dr"]}


def main() -> None:
    data = read(DATA, preset="sidpac-standard")
    ee = {c: fd_regression(data, c, terms, frequency=FREQUENCY) for c, terms in TERMS.items()}
    for fit in ee.values():
        print(fit.summary(), end="\n\n")
    start = {"CY_beta": ee["CY"]["beta"], "CY_r": ee["CY"]["rhat"], "CY_dr": ee["CY"]["dr"]}
    for c in ("Cl", "Cn"):
        for name, term in zip(("beta", "p", "r", "da", "dr"), TERMS[c], strict=True):
            start[f"{c}_{name}"] = ee[c][term]
    model = lateral_nondimensional(**mean_condition(data))
    oe = fd_output_error(model, data, frequency=FREQUENCY, parameters=start)
    print(oe.summary())
    out = ROOT / "out" / "frequency"
    out.mkdir(parents=True, exist_ok=True)
    print("->", save_figure(plot_fd_fit(oe, title="Twin Otter, example 7.1"),
                            out / "example_7_1_fd_fit.png"))


if __name__ == "__main__":
    main()
