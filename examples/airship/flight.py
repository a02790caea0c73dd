"""Simulated Lotte identification flights and the study's linear models (chapter 6).

Importable by the chapter-6 script and the tests: :func:`simulate_flight` flies the
nonlinear airship model (flap servos, Dryden turbulence, sensor noise and offsets)
through a 3-2-1-1 designed by the 1.6/ωn rule from the a priori (linearised) model;
:func:`longitudinal_model`, :func:`lateral_model` are the study's linear models
(eqs. 3.8-3.27, reduced form eq. 3.31, sin θ pseudo-input eqs. 6.5-6.6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import aerosid
from aerosid.analysis.airship import trim_sweep
from aerosid.design import design_3211
from aerosid.models.airship import lotte
from aerosid.models.turbulence import dryden, dryden_scales

DT = 0.05                      # Lotte's data acquisition: 20 Hz (sect. 5.3)
NOISE = {"u_A": 0.05, "v_A": 0.05, "w_A": 0.05, "p": np.radians(0.1), "q": np.radians(0.1),
         "r": np.radians(0.1), "phi": np.radians(0.1), "theta": np.radians(0.1),
         "ax": 0.02, "ay": 0.02, "az": 0.02, "vn": 0.05, "ve": 0.05, "vd": 0.05}
OFFSETS = {"q": np.radians(0.05), "theta": np.radians(0.3), "w_A": 0.05, "az": 0.03,
           "p": np.radians(-0.05), "r": np.radians(0.04), "v_A": -0.04, "phi": np.radians(0.2)}
LON = ("u", "w", "q", "theta")
LAT = ("v", "p", "r", "phi")
LON_NAMES = [["Xu", "Xw", "Xq", "Xth"], ["Zu", "Zw", "Zq", "Zth"],
             ["Mu", "Mw", "Mq", "Mth"]]
LAT_NAMES = [["Yv", "Yp", "Yr", "Yphi"], ["Lv", "Lp", "Lr", "Lphi"],
             ["Nv", "Np", "Nr", "Nphi"]]


@dataclass(frozen=True)
class Flight:
    """One simulated maneuver: measured data (deviations from trim) and the truth."""

    data: aerosid.FlightData
    truth: dict            # derivatives of the linearised model at the trim
    trim: object           # AirshipSweep with the one trim point
    step_time: float       # 3-2-1-1 unit step [s]


def a_priori(u0=9.5, heaviness=0.98):
    """Trim and linearise the nominal nonlinear model (the study's a priori model)."""
    return trim_sweep(lotte(), np.array([float(u0)]), parameters={"heaviness": heaviness})


def derivatives(sweep, which="longitudinal") -> dict:
    """The linear model's derivatives under the names of the study (Table C.2)."""
    sub = sweep.subsystem(0, which)
    names = LON_NAMES if which == "longitudinal" else LAT_NAMES
    ctrl = ("de",) if which == "longitudinal" else ("dr", "da")
    d = {n: float(sub.A[i, j]) for i, row in enumerate(names) for j, n in enumerate(row)}
    axis = "XZM" if which == "longitudinal" else "YLN"
    for c in ctrl:
        k = sub.inputs.index(c)
        for i, a in enumerate(axis):
            d[f"{a}_{c}"] = float(sub.B[i, k])
    if which == "lateral":
        d["phi_r"] = float(sub.A[3, 2])
    return d


def simulate_flight(seed=0, *, kind="longitudinal", u0=9.5, heaviness=0.98, duration=60.0,
                    amplitude=0.07, sigma_w=0.0, step_time=None,
                    shape="3211", design_mode=None) -> Flight:
    """Fly one identification maneuver with the nonlinear model.

    Parameters
    ----------
    seed : int
        Seeds the turbulence and the sensor noise.
    amplitude : float
        Flap command amplitude [rad] (default 0.07 rad, 4°).
    kind : {'longitudinal', 'lateral'}
        Elevator 3-2-1-1 (lon.), or rudder then aileron 3-2-1-1 (lat.).
    sigma_w : float
        Vertical Dryden intensity [m/s] (0: calm air).
    step_time : float, optional
        3-2-1-1 unit step [s]; default 1.6/ωn of the a priori model's ``design_mode``.
    shape : {'3211', 'doublet'}
    design_mode : str, optional
        Named mode of the a priori model the input is designed for (default: the
        longitudinal or the roll pendulum).
    """
    rng = np.random.default_rng(seed)
    sw = a_priori(u0, heaviness)
    mode = design_mode or ("longitudinal pendulum" if kind == "longitudinal"
                           else "roll pendulum")
    wn = sw.modes(0, kind).mode(mode).omega_n
    dt3 = step_time or aerosid.design.three_two_one_one_step_time(wn)
    t = np.arange(0.0, duration, DT)
    model = lotte(actuators=True)
    n_in = model.n_inputs
    u = np.tile(np.concatenate([sw.u[0][:4], np.zeros(3)]), (t.size, 1))
    if shape == "doublet":
        sig = aerosid.doublet(dt3, amplitude=amplitude, t_start=3.0)
    else:
        sig = design_3211(1.6 / dt3, amplitude=amplitude, t_start=3.0)
    if kind == "longitudinal":
        u[:, model.inputs.index("de_cmd")] += sig(t)
    else:
        u[:, model.inputs.index("dr_cmd")] += sig(t)
        later = design_3211(1.6 / dt3, amplitude=amplitude, t_start=3.0 + 8 * dt3)
        u[:, model.inputs.index("da_cmd")] += later(t)
    if sigma_w > 0:
        L, s = dryden_scales(200.0, sigma_w)
        u[:, -3:] = dryden(t, airspeed=u0, sigma=s, length_scales=L, seed=rng)
    x0 = np.concatenate([sw.x[0], sw.u[0][:3]])
    assert n_in == u.shape[1]
    _, y = aerosid.simulate(model, t, u, x0=x0)
    y0 = {o: float(v) for o, v in zip(model.outputs, y[0], strict=True)}
    channels = {}
    for c in ("de", "da", "dr"):                     # flap angles from the servo model
        channels[c] = y[:, model.outputs.index(c)] - sw.u[0][sw.inputs.index(c)]
    for o, std in NOISE.items():
        k = model.outputs.index(o)
        channels[o] = (y[:, k] - y0[o] + OFFSETS.get(o, 0.0)
                       + std * rng.standard_normal(t.size))
    theta0 = sw.x[0][sw.states.index("theta")]
    channels["theta_abs"] = channels["theta"] + theta0
    # accelerometers less the gravity of the measured attitude: the kinematic
    # accelerations of the study's observation equations (3.19), a_z = w' - u0 q - x_CI q'
    g = aerosid.atmosphere.G0
    phi_m, theta_m = channels["phi"], channels["theta_abs"]
    channels["az"] = channels["az"] + g * (np.cos(theta_m) * np.cos(phi_m) - np.cos(theta0))
    channels["ax"] = channels["ax"] - g * (np.sin(theta_m) - np.sin(theta0))
    channels["ay"] = channels["ay"] + g * np.sin(phi_m) * np.cos(theta_m)
    data = aerosid.FlightData.from_arrays(t, channels, metadata={
        "source": f"simulated Lotte {kind} {shape}, seed {seed}, sigma_w {sigma_w} m/s"})
    return Flight(data, derivatives(sw, kind), sw, float(dt3))


def longitudinal_model(start: dict, *, u0: float, r_CS=(8.13, 0.0, -0.2),
                       r_CI=(0.11, 0.0, 1.88), reduced=False,
                       sin_theta=False) -> aerosid.LinearModel:
    """The study's longitudinal model; ``reduced``: surge decoupled (eq. 3.31/6.2).

    Outputs the nose-boom ``u_A`` (full model only), ``w_A``, ``q``, ``theta`` and the
    IMU's vertical kinematic acceleration ``az`` (eqs. 3.17-3.23, 6.6):
    a_z = w' - u0 q - x_CI q' (the data's ``az`` has the measured attitude's gravity
    removed, see :func:`simulate_flight`).
    """
    x_cs, _, z_cs = r_CS
    x_ci, u0 = float(r_CI[0]), float(u0)
    if reduced:
        states = ["w", "q", "theta"]
        A = [["Zw", "Zq", 0.0 if sin_theta else "Zth"], ["Mw", "Mq", 0.0 if sin_theta else "Mth"],
             [0.0, 1.0, 0.0]]
        C = {("w_A", "w"): 1.0, ("w_A", "q"): -x_cs, ("q", "q"): 1.0, ("theta", "theta"): 1.0}
        outputs = ["w_A", "q", "theta"]
    else:
        states = list(LON)
        A = [LON_NAMES[0], LON_NAMES[1], LON_NAMES[2], [0.0, 0.0, 1.0, 0.0]]
        C = {("u_A", "u"): 1.0, ("u_A", "q"): z_cs, ("w_A", "w"): 1.0, ("w_A", "q"): -x_cs,
             ("q", "q"): 1.0, ("theta", "theta"): 1.0}
        outputs = ["u_A", "w_A", "q", "theta"]
    inputs = ["de", "sin_theta"] if sin_theta else ["de"]
    B = {(s, "de"): f"{a}_de" for s, a in zip(states, "ZM" if reduced else "XZM", strict=False)}
    if sin_theta:               # eq. 6.5: the gravity terms on the measured sin θ
        B.update({("w", "sin_theta"): "Zth", ("q", "sin_theta"): "Mth"})
    outputs.append("az")
    C.update({("az", "w"): f"Zw - {x_ci!r}*Mw", ("az", "q"): f"Zq - {u0!r} - {x_ci!r}*Mq"})
    if not reduced:
        C[("az", "u")] = f"Zu - {x_ci!r}*Mu"
    theta_row = f"Zth - {x_ci!r}*Mth"
    D = {("az", "de"): f"Z_de - {x_ci!r}*M_de"}
    if sin_theta:
        D[("az", "sin_theta")] = theta_row
    else:
        C[("az", "theta")] = theta_row
    names = {e for e in (*np.ravel(np.array(A, dtype=object)), *B.values())
             if isinstance(e, str)}
    # the measured sin θ carries the attitude sensor's offset: state biases absorb its
    # constant forcing (the bias column of eq. 6.5)
    bias = {"w": "bx_w", "q": "bx_q"} if sin_theta else None
    names |= set(bias.values()) if bias else set()
    return aerosid.LinearModel(states=states, inputs=inputs, outputs=outputs, A=A, B=B, C=C,
                               D=D, state_bias=bias,
                               parameters={n: start.get(n, 0.0) for n in sorted(names)},
                               name="Lotte longitudinal" + (" (reduced)" if reduced else ""))


def lateral_model(start: dict, *, r_CS=(8.13, 0.0, -0.2)) -> aerosid.LinearModel:
    """The study's lateral-directional model (eqs. 3.13-3.16, 3.24-3.27)."""
    x_cs, _, z_cs = r_CS
    A = [LAT_NAMES[0], LAT_NAMES[1], LAT_NAMES[2], [0.0, 1.0, "phi_r", 0.0]]
    B = {("v", "dr"): "Y_dr", ("p", "dr"): "L_dr", ("r", "dr"): "N_dr",
         ("v", "da"): "Y_da", ("p", "da"): "L_da", ("r", "da"): "N_da"}
    C = {("v_A", "v"): 1.0, ("v_A", "r"): x_cs, ("v_A", "p"): -z_cs, ("p", "p"): 1.0,
         ("r", "r"): 1.0, ("phi", "phi"): 1.0}
    names = {e for row in A for e in row if isinstance(e, str)} | set(B.values())
    return aerosid.LinearModel(states=list(LAT), inputs=["dr", "da"],
                               outputs=["v_A", "p", "r", "phi"], A=A, B=B, C=C,
                               parameters={n: start.get(n, 0.0) for n in sorted(names)},
                               name="Lotte lateral-directional")
