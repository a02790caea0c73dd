"""The gliding-vehicle study's tool chain (AIAA 2009-5724, fig. 8) on a simulated glide.

Run from the project root::

    .venv/bin/python examples/glider/run_glider.py [--seed 2] [--output out/glider]

1. a seeded 150 s glide of the 6-DoF glider under its attitude-hold AFCS, 50 Hz
   sensors with noise (aerosid.models.glider; the study's fig. 2), also written as
   ``flight.csv`` (body velocities u, v, w and altitude h in place of the air data)
   for the case file ``examples/glider/glider_fig8.toml``, which runs the same chain
   from the flight data (``aerosid run examples/glider/glider_fig8.toml``);
2. Fourier differentiation of the rates, global Fourier smoothing (6 Hz, chosen from
   the sine-coefficient plot written as ``smoothing.png``: study figs. 6 and 7),
   in-flight coefficients, nondimensional rates, resampling to 12 Hz;
3. collinearity diagnostics of the whole record and clipping to the portions with
   dynamic content (``psd.svg``: study figs. 3 and 5);
4. stepwise regression of all six coefficients over the full Table 1 pool with the
   Table 2 default models and the study's settings; one table in the layout of its
   Tables 3–8 with the percent error against the simulation's truth
   (``report.md``, ``fits.svg``: study figs. 10–15).

Where a true term is left out because a collinear candidate entered first (under
the AFCS α is nearly constant, so α·δr carries the information of δr), the notes
under each table name the stand-in, as in the study's Cn model (α³β, α²δa, αδr).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from aerosid.estimation.coefficients import prepare_equation_error_data, regress_coefficients
from aerosid.estimation.collinearity import coefficient_psd, collinearity_diagnostics
from aerosid.estimation.inflight import Inertia
from aerosid.io.results import write_bytes
from aerosid.io.writers import write_csv
from aerosid.models.glider import flight_record, glider, simulate_glider
from aerosid.preprocess import fourier_smooth
from aerosid.report import svgregression
from aerosid.report.figures import save_figure
from aerosid.report.regression import plot_sine_coefficients, plot_smoothed

COEFFICIENTS = ("CD", "CY", "CL", "Cl", "Cm", "Cn")
#: the study's Table 1 pool (rates nondimensional) and its stepwise settings (§V)
STUDY = {
    "pool": {"families": ["alpha", "beta", "alpha_beta", "rates", "delta", "mach"],
             "variables": {"p": "phat", "q": "qhat", "r": "rhat"}},
    "default_model": True, "partial_correlation_limit": 0.1, "min_correlation": 0.2,
    "r2_improvement": 1e-5, "f_in": 19.25, "f_out": 19.25, "pse": False,
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--cutoff", type=float, default=6.0, help="smoothing cut-off [Hz]")
    ap.add_argument("--output", default="out/glider")
    args = ap.parse_args(argv)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)

    model = glider()
    g = model.metadata["geometry"]
    raw = simulate_glider(seed=args.seed, model=model)
    print(f"flight data -> {write_csv(out / 'flight.csv', flight_record(raw))}")
    # the cut-off by eye: sine coefficients of p and their Wiener filter (figs. 6, 7)
    sm = fourier_smooth(raw.time, raw.matrix(["p", "alpha"]), cutoff_hz=args.cutoff,
                        endpoint_cutoff_hz=None)
    save_figure(plot_sine_coefficients(sm, names=["p", "alpha"]), out / "smoothing.png")
    save_figure(plot_smoothed(raw.time, raw.matrix(["p", "alpha"]), sm.smoothed,
                              names=["p", "alpha"]), out / "smoothed.png")

    prep = prepare_equation_error_data(
        raw, mass=g.mass, inertia=Inertia(g.Ixx, g.Iyy, g.Izz, g.Ixz), sarea=g.S, span=g.b,
        chord=g.cbar, cutoff_hz=args.cutoff, endpoint_cutoff_hz=None, rate_hz=12.0,
        clip_channels=("phat", "qhat", "rhat", "alpha", "beta"),
        clip_options={"threshold": 1.0, "window": 3.0})
    whole, segments = prep.data, list(prep.segments)

    cols = ["alpha", "beta", "phat", "qhat", "rhat", "de", "da", "dr"]
    diag_all = collinearity_diagnostics(whole.matrix(cols), cols)
    diag_clip = collinearity_diagnostics(np.vstack([s.matrix(cols) for s in segments]), cols)
    psd_all = dict(zip(COEFFICIENTS, _psd(whole.time, whole.matrix(list(COEFFICIENTS))),
                       strict=True))
    longest = max(segments, key=lambda s: s.n_samples)
    psd_clip = dict(zip(COEFFICIENTS, _psd(longest.time, longest.matrix(list(COEFFICIENTS))),
                        strict=True))
    psd = svgregression.coefficient_psd({"whole record": psd_all,
                                         "clipped (longest portion)": psd_clip})
    write_bytes(out / "psd.svg", psd.svg("coefficient spectra, whole record and clipped").encode())

    truth = whole.metadata["truth"]
    res = regress_coefficients(segments, {c: {"reference": truth[c]} for c in COEFFICIENTS},
                               defaults=STUDY)
    fits = svgregression.coefficient_fits(res)
    write_bytes(out / "fits.svg", fits.svg("coefficients against the identified models").encode())

    report = [
        "# Gliding vehicle under an AFCS: equation error as in AIAA 2009-5724",
        "", f"seed {args.seed}; preparation:", *[f"- {s}" for s in prep.steps], "",
        "## Collinearity (whole record, then clipped)", "", "```",
        diag_all.summary(), "", diag_clip.summary(), "", prep.clip.summary(), "```", "",
        "## Six coefficients (Tables 3–8 layout; reference = the simulation's truth)", "",
        "```", res.summary(), "```", "",
        "Figures: smoothing.png, smoothed.png (figs. 6, 7), psd.svg (figs. 3, 5), "
        "fits.svg (figs. 10–15).",
    ]
    (out / "report.md").write_text("\n".join(report) + "\n")
    print(res.summary())
    print(f"\nreport -> {out / 'report.md'}")
    return 0


def _psd(time, values):
    f, p = coefficient_psd(time, values)
    return [(f, p[:, j]) for j in range(p.shape[1])]


if __name__ == "__main__":
    raise SystemExit(main())
