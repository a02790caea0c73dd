"""The airship study's chapter 6 on simulated Lotte flights: the report over the case files.

Run from the project root:  ``.venv/bin/python examples/airship/chapter6.py [OUT_DIR]``
(default ``out/airship``). It

1. trims and linearises the nonlinear Lotte model (the a priori model), names its
   modes and draws the root loci over speed, heaviness and CG height (figs. 3.4, 3.7, 3.8);
2. writes the simulated flights (``generate_data.py``) when ``data/`` lacks them and runs
   the case files of this folder (each also runs alone: ``aerosid run CASE.toml``):
   the full longitudinal model with cross-validation on a doublet, the reduced model with
   the sin θ pseudo-input, filter error in turbulence and the lateral-directional model;
3. prints, per case, the a priori against the identified derivatives with the Cramér–Rao
   bounds corrected for the prefilter (1/(2 f_c Δt)) and draws them (``*_a_priori.png``),
   the a priori and identified eigenvalues (named modes), the nondimensional coefficients
   (B.60-B.63) of both, and the full model's multi-start check of the global optimum
   (6.5.3, ``[method] multistart`` in ``lon_output_error.toml``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from flight import FLIGHTS, write_flights  # noqa: E402

from aerosid.analysis import modal_analysis  # noqa: E402
from aerosid.analysis.airship import lotte_a_priori, study_derivatives, trim_sweep  # noqa: E402
from aerosid.analysis.derivatives import (  # noqa: E402
    AirshipMass,
    FlightCondition,
    Reference,
    airship_force_derivatives,
    to_nondimensional,
)
from aerosid.cases import load_case, run_case  # noqa: E402
from aerosid.models.airship import LONGITUDINAL_NAMES, airship_longitudinal, lotte  # noqa: E402
from aerosid.report.airship import plot_a_priori_comparison, plot_airship_root_loci  # noqa: E402
from aerosid.report.figures import save_figure  # noqa: E402

CASES = ("lon_output_error", "lon_reduced_sin_theta", "lon_filter_error",
         "lateral_output_error")


def root_loci(out: Path) -> None:
    model = lotte()
    speed = trim_sweep(model, np.linspace(4.0, 12.0, 16))
    heavy = trim_sweep(model, np.full(16, 8.0), parameters={"heaviness": np.linspace(0.85, 1, 16)})
    cg = trim_sweep(model, np.full(16, 8.0), parameters={"z_cg": 4.6 * np.linspace(0.2, 0.5, 16)})
    for sw, key, label, name in ((speed, "u0", "u0 [m/s]", "fig3_4_speed"),
                                 (heavy, "heaviness", "B/G", "fig3_7_heaviness"),
                                 (cg, "z_cg", "z_CG [m]", "fig3_8_cg_height")):
        save_figure(plot_airship_root_loci(sw, swept=key, label=label), out / f"{name}.png")
    print(speed.modes(11).summary())          # 9.87 m/s


def table(title, prior, result, names):
    print(f"\n{title}\n{'parameter':<10}{'a priori':>10}{'identified':>12}{'CR bound':>10}"
          f"{'|diff|/CR':>10}")
    for n in names:
        v, s = result.values[n], result.std.get(n)
        if n not in result.free_names:
            print(f"{n:<10}{prior[n]:>10.4f}{v:>12.4f}{'fixed':>10}")
        else:
            print(f"{n:<10}{prior[n]:>10.4f}{v:>12.4f}{s:>10.4f}{abs(v - prior[n]) / s:>10.2f}")


def eigenvalues(model, prior, values):
    """Named modes of the a priori and of the identified linear model."""
    print(f"  {'mode':<28}{'a priori':>22}{'identified':>22}")
    ma = [modal_analysis(np.asarray(model.matrices({n: p[n] for n in model.parameter_names
                                                    if n in p})[0]),
                         states=list(model.states), vehicle="airship") for p in (prior, values)]
    for mode in ma[0].modes:
        other = next((x for x in ma[1].modes if x.name == mode.name), None)
        fmt = (lambda z: f"{z.real:.3f}{z.imag:+.3f}j")
        print(f"  {mode.name:<28}{fmt(mode.eigenvalue):>22}"
              f"{fmt(other.eigenvalue) if other else '-':>22}")


def nondimensional(values, trim, u0):
    """C_Z_alpha, C_Z_q, C_m_alpha, C_m_q (B.60-B.63) from the longitudinal derivatives."""
    model = lotte()
    p = {k: np.asarray(v) for k, v in model.parameters.items()}
    _, m, r_cg, inertia, rho = (np.asarray(a) for a in model.metadata["generalised_mass"](
        np.asarray(200.0), p))
    vol = model.metadata["geometry"]["volume"]
    I_v = model.metadata["apparent_volume_inertia"]
    mass = AirshipMass(mass=float(m), Ixx=float(inertia[0, 0]), Iyy=float(inertia[1, 1]),
                       Izz=float(inertia[2, 2]), Ixz=float(inertia[0, 2]), z_cg=float(r_cg[2]),
                       X_udot=-p["k1"] * rho * vol, Z_wdot=-p["k2"] * rho * vol,
                       Y_vdot=-p["k2"] * rho * vol, M_qdot=-p["k_prime"] * rho * I_v,
                       N_rdot=-p["k_prime"] * rho * I_v)
    A = np.array([[values[n] for n in row] for row in LONGITUDINAL_NAMES]
                 + [[0.0, 0.0, 1.0, 0.0]])
    F, _ = airship_force_derivatives(A, mass=mass, u0=u0, w0=float(trim.x[0][2]))
    force = {"Zw": F[1, 1], "Zq": F[1, 2], "Mw": F[2, 1], "Mq": F[2, 2]}
    return to_nondimensional(force, condition=FlightCondition(airspeed=u0, density=float(rho)),
                             reference=Reference.airship(volume=vol, length=15.0))


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    root_loci(out)
    data = HERE / "data"
    missing = [n for n in FLIGHTS if not (data / f"{n}.csv").is_file()]
    if missing:
        write_flights(data, missing)
    runs = {}
    for name in CASES:
        case = load_case(HERE / f"{name}.toml")
        run = runs[name] = run_case(case, colored_bounds=False)
        opts = case.model.options
        trim = lotte_a_priori(opts["u0"], opts["heaviness"])
        which = "lateral" if name.startswith("lat") else "longitudinal"
        prior = study_derivatives(trim, 0, which)
        names = [n for n in run.model.parameter_names if n in prior]
        table(f"{case.name}: a priori vs identified (bounds x "
              f"{run.result.extras['bound_factor']:.2f} for the prefilter)", prior, run.result,
              names)
        free = [n for n in names if n in run.result.free_names]
        save_figure(plot_a_priori_comparison(prior, run.result.values, run.result.std, free,
                                             title=case.name), out / f"{name}_a_priori.png")
        modal = run.model
        if "sin_theta" in modal.inputs:        # gravity back on θ for the modes (eq. 3.31)
            modal = airship_longitudinal(u0=float(trim.x[0][0]), reduced=True)
        eigenvalues(modal, prior, {n: run.result.values[n] for n in modal.parameter_names})
        if run.validation:
            print(run.summary().split("\n\n")[-1])
    full = runs["lon_output_error"]
    trim = lotte_a_priori(9.5, 0.98)
    prior = study_derivatives(trim)
    u0 = float(trim.x[0][0])
    c_prior, c_id = nondimensional(prior, trim, u0), nondimensional(full.result.values, trim, u0)
    print("\nnondimensional coefficients (B.60-B.63)   a priori   identified")
    for k in c_prior:
        print(f"  {k:<12}{c_prior[k]:>12.4f}{c_id[k]:>12.4f}")
    ms = full.result.extras["multistart"]        # [method] multistart of the case file
    print(f"\nmulti-start (6.5.3): {ms['n_reached']} of {ms['n_runs']} runs at the best optimum"
          f" ({'same optimum' if ms['same_optimum'] else 'DIFFERENT optima'}); costs "
          + ", ".join(f"{c:.6e}" for c in ms["costs"])
          + f"; largest parameter deviation {ms['max_deviation_std']:.3g} std")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/airship"))
