"""The airship study's chapter 6 on simulated Lotte flights, end to end.

Run from the project root:  ``.venv/bin/python examples/airship/chapter6.py [OUT_DIR]``
(default ``out/airship``). It

1. trims and linearises the nonlinear Lotte model (the a priori model), names its
   modes and draws the root loci over speed, heaviness and CG height (figs. 3.4, 3.7, 3.8);
2. flies identification maneuvers with the nonlinear model (flap servos, sensor noise
   and offsets, Dryden turbulence in one of them): elevator 3-2-1-1s (one designed by the
   1.6/ωn rule for the pendulum mode, one with the flown 4-s steps), an elevator doublet
   for cross-validation, a rudder + aileron 3-2-1-1; writes them as CSV;
3. prefilters with the airship FIR (C.1) and identifies by output error the full
   longitudinal model (Zθ, Mθ fixed, sect. 6.2) and the reduced one with the sin θ
   pseudo-input (eqs. 6.5-6.6), by filter error (process noise on w and q) the flight in
   turbulence, and the lateral-directional model; checks the global optimum from
   scattered starts (6.5.3); predicts the doublet with only the biases re-estimated;
4. prints the a priori vs identified table with Cramér–Rao bounds corrected for the
   prefilter, 1/(2 f_c Δt), and the nondimensional coefficients (B.60-B.63) of both.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flight import DT, lateral_model, longitudinal_model, simulate_flight  # noqa: E402

import aerosid  # noqa: E402
from aerosid.analysis.airship import trim_sweep  # noqa: E402
from aerosid.analysis.derivatives import (  # noqa: E402
    AirshipMass,
    FlightCondition,
    Reference,
    airship_force_derivatives,
    to_nondimensional,
)
from aerosid.estimation.filter_error import filter_error  # noqa: E402
from aerosid.estimation.multistart import multistart  # noqa: E402
from aerosid.models.airship import lotte  # noqa: E402
from aerosid.preprocess.filters import AIRSHIP_FIR, filter_channels  # noqa: E402
from aerosid.report.airship import plot_airship_root_loci  # noqa: E402
from aerosid.report.figures import save_figure  # noqa: E402
from aerosid.validation import predict  # noqa: E402
from aerosid.validation.transforms import prefilter_bounds  # noqa: E402

LON_OUT = ["u_A", "w_A", "q", "theta", "az"]
LAT_OUT = ["v_A", "p", "r", "phi"]


def fir_cutoff(dt: float) -> float:
    """-3 dB frequency [Hz] of the airship FIR at sample interval dt."""
    f = np.linspace(0.0, 0.5 / dt, 20001)
    return float(f[np.argmax(AIRSHIP_FIR.frequency_response(f, dt) < 1 / np.sqrt(2))])


def root_loci(out: Path) -> None:
    model = lotte()
    speed = trim_sweep(model, np.linspace(4.0, 12.0, 16))   # one compiled shape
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
        if s is None:
            print(f"{n:<10}{prior[n]:>10.4f}{v:>12.4f}{'fixed':>10}")
        else:
            print(f"{n:<10}{prior[n]:>10.4f}{v:>12.4f}{s:>10.4f}{abs(v - prior[n]) / s:>10.2f}")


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
    A = np.array([[values[n] for n in row] for row in
                  (["Xu", "Xw", "Xq", "Xth"], ["Zu", "Zw", "Zq", "Zth"],
                   ["Mu", "Mw", "Mq", "Mth"])] + [[0.0, 0.0, 1.0, 0.0]])
    F, _ = airship_force_derivatives(A, mass=mass, u0=u0, w0=float(trim.x[0][2]))
    force = {"Zw": F[1, 1], "Zq": F[1, 2], "Mw": F[2, 1], "Mq": F[2, 2]}
    return to_nondimensional(force, condition=FlightCondition(airspeed=u0, density=float(rho)),
                             reference=Reference.airship(volume=vol, length=15.0))


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    root_loci(out)
    rule = simulate_flight(1, amplitude=np.radians(1.0))
    flown = simulate_flight(2, amplitude=np.radians(1.0), step_time=4.0)
    rough = simulate_flight(3, amplitude=np.radians(2.0), step_time=4.0, sigma_w=0.3)
    check = simulate_flight(4, amplitude=np.radians(1.0), step_time=4.0, shape="doublet")
    lat = simulate_flight(5, kind="lateral", amplitude=np.radians(3.0), step_time=3.0)
    print(f"\n3-2-1-1 step by 1.6/wn (pendulum): {rule.step_time:.2f} s; flown: 4 s")
    for name, f in (("lon_3211_rule", rule), ("lon_3211_flown", flown), ("lon_turbulent", rough),
                    ("lon_doublet", check), ("lat_3211", lat)):
        aerosid.write_csv(out / f"{name}.csv", f.data)
    fc = fir_cutoff(DT)
    pre = [filter_channels(f.data, LON_OUT, AIRSHIP_FIR) for f in (rule, flown)]
    prior, u0 = rule.truth, float(rule.trim.x[0][0])

    # full longitudinal model, Zθ and Mθ fixed (sect. 6.2)
    lon = longitudinal_model(prior, u0=u0)
    opts = dict(x0=np.zeros(4), output_bias=LON_OUT, fixed=["Mth", "Zth"], tol_cost=1e-10,
                max_iter=100)
    res = prefilter_bounds(aerosid.output_error(lon, pre, **opts), cutoff_hz=fc, dt=DT)
    print(f"\nairship FIR cut-off {fc:.2f} Hz: bounds x {res.extras['bound_factor']:.2f}")
    table("longitudinal, output error (prefiltered, corrected bounds)", prior, res,
          [n for n in lon.parameter_names if n in prior])
    ms = multistart(aerosid.output_error, lon, pre, n=4, spread=0.3, seed=0,
                    parameters={n: res.values[n] for n in lon.parameter_names},
                    perturb=[n for n in lon.parameter_names
                                                          if n in prior], **opts)
    print("\n" + ms.summary())

    # reduced model, surge decoupled, sin θ pseudo-input (eqs. 6.5-6.6)
    theta0 = float(rule.trim.x[0][7])
    red_data = [d.with_channels({"sin_theta": np.sin(d["theta_abs"]) - np.sin(theta0)})
                for d in pre]
    red = longitudinal_model(prior, u0=u0, reduced=True, sin_theta=True)
    rres = aerosid.output_error(red, red_data, x0=np.zeros(3), output_bias=red.outputs,
                                fixed=["Mth", "Zth"], tol_cost=1e-10, max_iter=100)
    table("reduced longitudinal (w, q, θ) with sin θ, output error", prior, rres,
          [n for n in red.parameter_names if n in prior])

    # filter error in turbulence: process noise on w and q (eq. 6.7)
    rough_pre = filter_channels(rough.data, LON_OUT, AIRSHIP_FIR)
    fres = filter_error(lon, rough_pre, process_noise={"w": 0.05, "q": 0.005},
                        x0=np.zeros(4), output_bias=LON_OUT, fixed=["Mth", "Zth"])
    oe_rough = aerosid.output_error(lon, rough_pre, **opts)
    table("turbulent flight: filter error", prior, fres, ["Zw", "Zq", "Mw", "Mq", "M_de"])
    table("turbulent flight: output error", prior, oe_rough, ["Zw", "Zq", "Mw", "Mq", "M_de"])

    # lateral-directional model
    lat_m = lateral_model(lat.truth)
    lat_pre = filter_channels(lat.data, LAT_OUT, AIRSHIP_FIR)
    lres = prefilter_bounds(aerosid.output_error(lat_m, lat_pre, x0=np.zeros(4),
                                                 output_bias=LAT_OUT, fixed=["phi_r", "Yphi"],
                                                 tol_cost=1e-10, max_iter=100),
                            cutoff_hz=fc, dt=DT)
    table("lateral-directional, output error", lat.truth, lres,
          [n for n in lat_m.parameter_names if n in lat.truth])

    # cross-validation on the doublet: only the biases re-estimated (sect. 6.4.1)
    val = predict(res, filter_channels(check.data, LON_OUT, AIRSHIP_FIR), model=lon,
                  reestimate=("biases",), x0=np.zeros(4))
    print("\ncross-validation (doublet):", val.summary() if hasattr(val, "summary") else val)

    c_prior, c_id = nondimensional(prior, rule.trim, u0), nondimensional(res.values, rule.trim,
                                                                          u0)
    print("\nnondimensional coefficients (B.60-B.63)   a priori   identified")
    for k in c_prior:
        print(f"  {k:<12}{c_prior[k]:>12.4f}{c_id[k]:>12.4f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/airship"))
