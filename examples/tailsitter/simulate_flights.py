"""Simulated tail-sitter flights for the 7-stage identification (UAV study, Tables 2-4).

The study's airframe (:func:`aerosid.models.tailsitter.tailsitter`: servos with
τ = 13 ms, ESC, Hammerstein motor, propeller) with the study's estimated
coefficients (Table 4) as truth flies from a steady level trim at 15 m/s
(rudder zero, the propeller torque balanced by aileron and sideslip) while
3-level step inputs (3-2-1-1) are added to the pitch and then the roll command,
as in sec. 4.2, under a light sampled stabilising pilot (:func:`_fly`). What is
logged:

* the surface commands ``da, de, dr`` **τ_a = 33 ms before** the servos act on
  them (the servo/loop delay of Table 2), the throttle ``dt`` and the battery
  voltage ``V_bat``;
* the rates ``p, q, r``, the body inertial accelerations ``ax_i, ay_i, az_i``
  (specific force + gravity), ``V, alpha, beta`` (from u, v, w) and ``phi, theta``,
  each with seeded white sensor noise (:data:`NOISE`).

Run ``python examples/tailsitter/simulate_flights.py [OUT_DIR]`` to write
``tailsitter_id.csv`` and ``tailsitter_val.csv`` (default ``out/tailsitter``).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from aerosid import FlightData
from aerosid.analysis.trim import trim
from aerosid.design.signals import three_two_one_one
from aerosid.io.writers import write_csv
from aerosid.models.simulate import rk4_step
from aerosid.models.tailsitter import TABLE2, VARIABLES, tailsitter, tailsitter_airframe

#: white sensor-noise standard deviations (SI)
NOISE = {"p": 0.005, "q": 0.005, "r": 0.005, "ax_i": 0.05, "ay_i": 0.05, "az_i": 0.05,
         "V": 0.05, "alpha": 0.002, "beta": 0.002, "phi": 0.002, "theta": 0.002,
         "V_bat": 0.01}
LOGGED = ("p", "q", "r", "ax_i", "ay_i", "az_i", "V", "alpha", "beta", "phi", "theta")
V0 = 15.0
DT = 0.011                      # tau_a = 3 DT: the logged delay is whole samples


def trim_point(V: float = V0):
    """Steady level flight at airspeed ``V`` with the rudder at zero.

    Solves the full airframe for α, θ, β, φ, δa, δe and thrust (all eight
    derivatives steady, γ = 0), with the propeller torque and motor speed of
    that thrust (eqs. 18-19; two fixed-point passes), then the throttle from
    eq. 11 at the battery voltage of Table 2.
    """
    k = TABLE2
    frame = tailsitter_airframe(dynamic=VARIABLES)
    rho = frame.metadata["constants"]["rho"]
    x = dict(V=V, alpha=0.2, beta=0.0, p=0.0, q=0.0, r=0.0, phi=0.0, theta=0.2)
    u = dict(da=0.0, de=0.0, dr=0.0, T=3.0, Q_prop=0.0, Omega=0.0, Omega_dot=0.0)
    for _ in range(3):
        omega = 2 * np.pi * np.sqrt(u["T"] / (rho * 0.2032**4 * k["C_T"]))
        u.update(Omega=omega, Q_prop=u["T"] * 0.2032 * k["C_Q"] / k["C_T"])
        res = trim(frame, x, u, free=["alpha", "theta", "beta", "phi", "da", "de", "T"],
                   steady=["V", "alpha", "beta", "p", "q", "r"], flight_path_angle=0.0)
        x, u = dict(res.states), dict(res.inputs)
    a, b = k["a_esc"], k["b_esc"]
    u_m = (-b + np.sqrt(b * b + 4 * a * u["Omega"])) / (2 * a)     # smaller root of eq. 11
    return {**x, "da": u["da"], "de": u["de"], "dt": u_m / k["V_bat"], "Omega": u["Omega"]}


@functools.cache
def _flyer():
    """(trim point, jitted flight function), built once per process."""
    plant, tr = tailsitter(), trim_point()
    return tr, jax.jit(functools.partial(_fly, plant, tr))


def _fly(plant, tr: dict, t, excitation, V_bat):
    """Integrate the plant under a sampled pilot (one ``lax.scan``).

    The pilot (roll, pitch and airspeed hold) computes the command of sample
    k + 1 from the state at sample k (a one-sample computation delay), so the
    command is known at both ends of every RK4 step and varies linearly in
    between, exactly as the estimator interpolates the logged commands:
    da = da0 + e_a + 0.5 (φ − φ0) + 0.1 p (C_lδa < 0), de = de0 + e_e + 0.8 (θ0 − θ) − 0.1 q,
    dr = 0, dt = dt0 + 0.05 (V0 − V). Every term is a deviation from the trim
    point (φ0 is the trim bank angle), so the flight starts steady: the commands
    logged before the first sample the servos see (τ_a) are then the trim ones,
    and the initial state is the level-flight mean.
    """
    ix = {s: i for i, s in enumerate(plant.states)}
    p = {k: jnp.asarray(v) for k, v in plant.parameters.items()}

    def pilot(x, e, vb):
        return jnp.stack([tr["da"] + e[0] + 0.5 * (x[ix["phi"]] - tr["phi"]) + 0.1 * x[ix["p"]],
                          tr["de"] + e[1] + 0.8 * (tr["theta"] - x[ix["theta"]])
                          - 0.1 * x[ix["q"]],
                          0.0,
                          jnp.clip(tr["dt"] + 0.05 * (V0 - x[ix["V"]]), 0.0, 1.0), vb])

    def step(carry, k):
        x, c = carry
        c1 = pilot(x, excitation[k + 1], V_bat[k + 1])
        x1 = rk4_step(plant.f, t[k], t[k + 1] - t[k], x, c, c1, p)
        return (x1, c1), (x, c, plant.h(t[k], x, c, p))

    x0 = jnp.array([tr.get(s, 0.0) for s in plant.states])
    c0 = jnp.array([tr["da"], tr["de"], 0.0, tr["dt"], V_bat[0]])
    _, (_, c, y) = jax.lax.scan(step, (x0, c0), jnp.arange(t.size - 1))
    return c, y


def simulate_flight(seed: int, *, duration: float = 24.0, pitch_start: float = 2.0,
                    roll_start: float = 12.0, amplitude: float = 0.05,
                    step_time: float = 0.5) -> FlightData:
    """One seeded flight (see the module docstring); time step 11 ms (τ_a = 3 steps)."""
    rng = np.random.default_rng(seed)
    tr, fly = _flyer()
    t = np.arange(0.0, duration + TABLE2["tau_a"] + 3 * DT, DT)
    excitation = np.column_stack([
        three_two_one_one(step_time, amplitude=amplitude, t_start=roll_start)(t),
        three_two_one_one(step_time, amplitude=amplitude, t_start=pitch_start)(t)])
    V_bat = TABLE2["V_bat"] - 0.002 * t                      # slowly discharging
    c, y = (np.asarray(a) for a in fly(jnp.asarray(t), jnp.asarray(excitation),
                                        jnp.asarray(V_bat)))
    out = dict(zip(tailsitter().outputs, y.T, strict=True))
    n = int(round(duration / DT)) + 1                        # samples kept
    lead = int(round(TABLE2["tau_a"] / DT))                  # tau_a in whole samples
    tk = t[:n]
    chans = {}
    for i, name in enumerate(("da", "de", "dr")):   # logged tau_a before the servo sees them
        chans[name] = c[lead:n + lead, i]
    chans["dt"] = c[:n, 3]
    chans["V_bat"] = V_bat[:n] + NOISE["V_bat"] * rng.standard_normal(n)
    for name in LOGGED:
        chans[name] = out[name][:n] + NOISE[name] * rng.standard_normal(n)
    units = {"p": "rad/s", "q": "rad/s", "r": "rad/s", "ax_i": "m/s^2", "ay_i": "m/s^2",
             "az_i": "m/s^2", "V": "m/s", "alpha": "rad", "beta": "rad", "phi": "rad",
             "theta": "rad", "V_bat": "V"}
    return FlightData.from_arrays(tk, chans, units=units,
                                  metadata={"source": f"simulated tail-sitter, seed {seed}"})


def flights():
    """(identification, validation) flights: seeds 1 and 2, different timing and size."""
    return (simulate_flight(1),
            simulate_flight(2, pitch_start=3.0, roll_start=13.0, amplitude=0.06,
                            step_time=0.6))


def main(out_dir: str = "out/tailsitter") -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in zip(("tailsitter_id.csv", "tailsitter_val.csv"), flights(), strict=True):
        write_csv(out / name, data)
        print(f"wrote {out / name}: {data.n_samples} samples, {data.duration:g} s")


if __name__ == "__main__":
    main(*sys.argv[1:])
