"""Multivariate orthogonal functions on SIDPAC's demonstration table (``offit_demo_data.mat``).

Run from the project root::

    .venv/bin/python examples/offit_demo.py [--output out/offit]

Identifies a polynomial model of the noisy table z(alpha, Mach) (orders up to 4 per
variable, total order 6) by orthogonal functions and minimum predicted squared error,
prints the ordinary-polynomial terms with their standard errors next to SIDPAC's
stored answer, and draws the fitted surface over the data (``surface.png``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.io import loadmat

from aerosid.estimation.orthogonal import orthogonal_fit
from aerosid.report.figures import save_figure
from aerosid.report.regression import plot_orthogonal_fit

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "sidpac" / "offit_demo_data.mat"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--output", default="out/offit")
    args = ap.parse_args(argv)
    m = loadmat(args.data, squeeze_me=True)
    res = orthogonal_fit(m["x"], m["z"], max_orders=m["nord"], max_total_order=int(m["maxord"]),
                         variables=["alpha", "mach"])
    print(res.summary())
    print("\nSIDPAC offit (stored):  terms", [int(c) for c in m["iap"]],
          f" PSE {float(m['pse']):.6g}")
    print("aerosid:               terms", list(res.codes), f" PSE {res.pse:.6g}")
    print("max |coefficient difference| / |SIDPAC|:",
          f"{np.max(np.abs(res.estimates - m['ap']) / np.abs(m['ap'])):.2g}")
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    print(f"figure -> {save_figure(plot_orthogonal_fit(res, m['x'], m['z']), out / 'surface.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
