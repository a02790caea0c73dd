"""Simulated Lotte identification flights (airship study chapter 6).

Importable by the data-generation script, the chapter-6 report and the tests:
:func:`simulate_flight` flies the nonlinear airship model (flap servos, Dryden
turbulence, sensor noise and offsets) through a 3-2-1-1 designed by the 1.6/ωn rule
from the a priori (linearised) model; :func:`write_flights` writes the chapter's
flights as CSV for the case files of this folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

import aerosid
from aerosid.analysis.airship import lotte_a_priori, study_derivatives
from aerosid.design import design_3211
from aerosid.models.airship import airship_lateral as lateral_model
from aerosid.models.airship import airship_longitudinal as longitudinal_model
from aerosid.models.airship import lotte
from aerosid.models.turbulence import dryden, dryden_scales

__all__ = ["DT", "FLIGHTS", "Flight", "a_priori", "derivatives", "lateral_model",
           "longitudinal_model", "simulate_flight", "write_flights"]

DT = 0.05                      # Lotte's data acquisition: 20 Hz (sect. 5.3)
NOISE = {"u_A": 0.05, "v_A": 0.05, "w_A": 0.05, "p": np.radians(0.1), "q": np.radians(0.1),
         "r": np.radians(0.1), "phi": np.radians(0.1), "theta": np.radians(0.1),
         "ax": 0.02, "ay": 0.02, "az": 0.02, "vn": 0.05, "ve": 0.05, "vd": 0.05}
OFFSETS = {"q": np.radians(0.05), "theta": np.radians(0.3), "w_A": 0.05, "az": 0.03, "ax": 0.02,
           "p": np.radians(-0.05), "r": np.radians(0.04), "v_A": -0.04, "phi": np.radians(0.2)}

SCALE = {"u_A": 0.03}      # nose-boom anemometer scale factor error (measured = (1 + k) u_A)
GPS_DELAY = 0.2            # s: the GPS velocity lags the other channels


@dataclass(frozen=True)
class Flight:
    """One simulated maneuver: measured data (deviations from trim) and the truth."""

    data: aerosid.FlightData
    truth: dict            # derivatives of the linearised model at the trim
    trim: object           # AirshipSweep with the one trim point
    step_time: float       # 3-2-1-1 unit step [s]


@cache
def _flyer():
    """Lotte with flap servos, built once so that every flight shares its compiled simulation."""
    return lotte(actuators=True)


def a_priori(u0=9.5, heaviness=0.98):
    """Trim and linearise the nominal nonlinear model (the study's a priori model)."""
    return lotte_a_priori(float(u0), float(heaviness))


def derivatives(sweep, which="longitudinal") -> dict:
    """The linear model's derivatives under the names of the study (Table C.2)."""
    return study_derivatives(sweep, 0, which)


def simulate_flight(seed=0, *, kind="longitudinal", u0=9.5, heaviness=0.98, duration=60.0,
                    amplitude=0.07, sigma_w=0.0, step_time=None,
                    shape="3211", design_mode=None, gusts="uvw", noise=True,
                    absolute=False) -> Flight:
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
    gusts : str
        The Dryden components flown ("uvw", or "w": vertical gusts only).
    noise : bool
        False: no sensor noise (offsets kept).
    absolute : bool
        Write the sensors' absolute readings for the compatibility check (specific force
        at the IMU, rates, Euler angles, nose-boom u_A, v_A, w_A with the scale factor
        :data:`SCALE`, GPS velocity delayed by :data:`GPS_DELAY`; all with :data:`OFFSETS`
        and noise) instead of deviations from the trim.
    """
    rng = np.random.default_rng(seed)
    sw = a_priori(u0, heaviness)
    mode = design_mode or ("longitudinal pendulum" if kind == "longitudinal"
                           else "roll pendulum")
    wn = sw.modes(0, kind).mode(mode).omega_n
    dt3 = step_time or aerosid.design.three_two_one_one_step_time(wn)
    t = np.arange(0.0, duration, DT)
    model = _flyer()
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
        gust = dryden(t, airspeed=u0, sigma=s, length_scales=L, seed=rng)
        for k, c in enumerate("uvw"):
            if c in gusts:
                u[:, n_in - 3 + k] = gust[:, k]
    x0 = np.concatenate([sw.x[0], sw.u[0][:3]])
    _, y = aerosid.simulate(model, t, u, x0=x0, parameters={"heaviness": float(heaviness)})
    y0 = {o: float(v) for o, v in zip(model.outputs, y[0], strict=True)}
    channels = {}
    for c in ("de", "da", "dr"):                     # flap angles from the servo model
        channels[c] = y[:, model.outputs.index(c)] - sw.u[0][sw.inputs.index(c)]
    for o, std in NOISE.items():
        k = model.outputs.index(o)
        true = y[:, k] * (1.0 + SCALE.get(o, 0.0)) if absolute else y[:, k] - y0[o]
        if absolute and o in ("vn", "ve", "vd"):
            true = np.interp(t - GPS_DELAY, t, true)
        channels[o] = true + OFFSETS.get(o, 0.0) + noise * std * rng.standard_normal(t.size)
    if absolute:
        channels["psi"] = y[:, model.outputs.index("psi")]
        return Flight(aerosid.FlightData.from_arrays(t, channels, metadata={
            "source": f"simulated Lotte sensors, {kind} {shape}, seed {seed}"}),
            derivatives(sw, kind), sw, float(dt3))
    theta0 = sw.x[0][sw.states.index("theta")]
    channels["theta_abs"] = channels["theta"] + theta0
    channels["sin_theta"] = np.sin(channels["theta_abs"])      # pseudo-input of eq. 6.5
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


#: the chapter's flights: file stem -> keywords of :func:`simulate_flight`
FLIGHTS = {
    "lon_3211_a": dict(seed=1, amplitude=np.radians(1.0), step_time=4.0),
    "lon_3211_b": dict(seed=2, amplitude=np.radians(1.0), step_time=4.0),
    "lon_reduced_a": dict(seed=6, amplitude=np.radians(1.0), step_time=4.0, heaviness=1.0),
    "lon_reduced_b": dict(seed=7, amplitude=np.radians(1.0), step_time=4.0, heaviness=1.0),
    "lon_doublet": dict(seed=4, amplitude=np.radians(1.0), step_time=4.0, shape="doublet"),
    "lon_turbulent": dict(seed=3, amplitude=np.radians(2.0), step_time=4.0, sigma_w=0.3,
                          gusts="w"),
    "lat_3211": dict(seed=5, kind="lateral", amplitude=np.radians(3.0), step_time=3.0),
    "sensors_3211": dict(seed=8, amplitude=np.radians(2.0), step_time=4.0, absolute=True),
}


def write_flights(folder, names=None, *, noise_free=False) -> dict:
    """Fly the chapter's flights (:data:`FLIGHTS`) and write each as ``folder/<name>.csv``.

    ``noise_free=True`` flies them without sensor noise (offsets kept; the turbulence stays
    too): the linear model fitted to such a flight is the linearisation that a maneuver of
    that amplitude sees, which the estimate from the noisy flight is compared with when its
    bounds are checked (README: the maneuver linearisation). Returns name -> :class:`Flight`.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name in names or FLIGHTS:
        out[name] = simulate_flight(**{**FLIGHTS[name], **({"noise": False} if noise_free
                                                             else {})})
        aerosid.write_csv(folder / f"{name}.csv", out[name].data)
    return out
