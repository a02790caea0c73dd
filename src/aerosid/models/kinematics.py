"""Flight-path reconstruction: the kinematic model of the data compatibility check.

The rigid-body kinematics are exact; the only "model" is the instrument-error
description. Measured specific forces and angular rates drive the equations as
pseudo-inputs, the reconstructed air data and attitude are compared with their
measurements (Jategaonkar 2015, ch. 10; Klein & Morelli 2006, ch. 10; the
airship study, appendix C.2.3). Conventions: body axes FRD (x forward, y right,
z down), Euler angles ZYX (ψ, θ, φ), earth frame NED, SI units and radians.

Sensor models (measured = true + error)
---------------------------------------
Accelerometers (specific force at the sensor location :math:`r_a` from the CG)
and gyros:

.. math::

    a_m = a_{cg} + \\dot\\Omega \\times r_a + \\Omega \\times (\\Omega \\times r_a) + b_a,
    \\qquad \\Omega_m = \\Omega + b_\\Omega ,

so the equations use :math:`\\Omega = \\Omega_m - b_\\Omega` and
:math:`a = a_m - b_a - \\dot\\Omega \\times r_a - \\Omega \\times (\\Omega \\times r_a)`
(:math:`\\dot\\Omega` is a pseudo-input, typically the smoothed derivative of the
measured rates, needed only when :math:`r_a \\neq 0`).

State equations (kinematic velocity at the CG, Euler angles, altitude)
---------------------------------------------------------------------
.. math::

    \\dot u = r v - q w - g \\sin\\theta + a_x, \\quad
    \\dot v = p w - r u + g \\cos\\theta \\sin\\phi + a_y, \\quad
    \\dot w = q u - p v + g \\cos\\theta \\cos\\phi + a_z,

    \\dot\\phi = p + (q \\sin\\phi + r \\cos\\phi) \\tan\\theta, \\quad
    \\dot\\theta = q \\cos\\phi - r \\sin\\phi, \\quad
    \\dot\\psi = (q \\sin\\phi + r \\cos\\phi) / \\cos\\theta,

    \\dot h = u \\sin\\theta - v \\sin\\phi \\cos\\theta - w \\cos\\phi \\cos\\theta .

The longitudinal variant integrates u, w, θ (and h) only; v, φ (and p, r) are
then measured pseudo-inputs (SIDPAC's ``dcmp`` with ``ims = [0 1 0 1 0 1]``) or
zero (the airship study's eq. C.8).

Output equations
----------------
Air-relative velocity at an air-data sensor at :math:`r_s` (nose boom, vanes):
:math:`V_s = (u, v, w) - L_{bn} W_{ned} + \\Omega \\times r_s` with the constant
wind :math:`W_{ned} = (W_N, W_E, W_D)` (zero under the default wind-free
assumption) and :math:`L_{bn} = R_x(\\phi) R_y(\\theta) R_z(\\psi)`; then
:math:`V = |V_s|`, :math:`\\alpha = \\operatorname{atan2}(w_s, u_s)`,
:math:`\\beta = \\operatorname{atan2}(v_s, \\sqrt{u_s^2 + w_s^2})`, each at its own
sensor position. Every output :math:`x` (V, α, β, φ, θ, ψ, h) is measured as

.. math:: y = (1 + k_x)(x - x_{ref}) + x_{ref} + b_x

with scale factor :math:`k_x` (``<x>_scale``), bias :math:`b_x` (``<x>_bias``)
and a fixed reference :math:`x_{ref}` (``<x>_ref``, default 0: the plain
:math:`(1 + k_x) x + b_x`; SIDPAC uses the initial value, which decorrelates
scale factor and bias).

Sign convention: biases are *measurement* errors (measured = true + bias), as
in Jategaonkar and the airship study. SIDPAC's ``dcmp`` instead adds its
accelerometer and gyro "biases" to the measured signals, so SIDPAC's
``ax bias`` equals ``-ax_bias`` here; its output scale factors agree.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, ch. 10.
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA, 2006, sec. 10.2.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from aerosid.atmosphere import G0
from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.factory import model_factory
from aerosid.models.model import Model

__all__ = [
    "OUTPUT_ERRORS",
    "airdata_at",
    "body_from_ned",
    "flight_path_reconstruction",
    "sensor_acceleration",
    "sensor_velocity",
]

#: outputs that can carry a scale factor, bias and reference
OUTPUT_ERRORS = ("V", "alpha", "beta", "phi", "theta", "psi", "h")

_SENSOR_KEYS = ("acc", "V", "alpha", "beta")


def _cross(a, b):
    """Cross product of 3-vectors given as sequences of scalars (JAX or numpy)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def sensor_velocity(v_cg, omega, r):
    """Velocity of a point at ``r`` from the CG of a rigid body: :math:`v + \\Omega \\times r`.

    Parameters
    ----------
    v_cg : sequence of 3 arrays
        Velocity of the CG in body axes (u, v, w) [m/s].
    omega : sequence of 3 arrays
        Angular rates (p, q, r) [rad/s].
    r : sequence of 3 floats
        Position of the point from the CG in body axes (x fwd, y right, z down) [m].

    Returns
    -------
    tuple of 3 arrays
        Velocity at the point in body axes [m/s].
    """
    w = _cross(omega, r)
    return tuple(v_cg[i] + w[i] for i in range(3))


def sensor_acceleration(a_cg, omega, omega_dot, r):
    """Specific force sensed at ``r`` from the CG of a rigid body.

    :math:`a_r = a + \\dot\\Omega \\times r + \\Omega \\times (\\Omega \\times r)`.

    Parameters
    ----------
    a_cg : sequence of 3 arrays
        Specific force at the CG in body axes [m/s²].
    omega, omega_dot : sequence of 3 arrays
        Angular rates [rad/s] and accelerations [rad/s²] in body axes.
    r : sequence of 3 floats
        Sensor position from the CG in body axes [m].

    Returns
    -------
    tuple of 3 arrays
        Specific force sensed at ``r`` [m/s²]; subtract the extra terms to move a
        measurement to the CG.
    """
    t1 = _cross(omega_dot, r)
    t2 = _cross(omega, _cross(omega, r))
    return tuple(a_cg[i] + t1[i] + t2[i] for i in range(3))


def airdata_at(v_air):
    """True airspeed [m/s], angle of attack and sideslip [rad] of body-axis air velocity.

    :math:`V = \\sqrt{u^2+v^2+w^2}`, :math:`\\alpha = \\operatorname{atan2}(w, u)`,
    :math:`\\beta = \\operatorname{atan2}(v, \\sqrt{u^2 + w^2})` (= asin(v / V)).
    """
    u, v, w = v_air
    return (jnp.sqrt(u * u + v * v + w * w), jnp.arctan2(w, u),
            jnp.arctan2(v, jnp.sqrt(u * u + w * w)))


def body_from_ned(phi, theta, psi, vec):
    """Body-axis components of the NED vector ``vec``: :math:`L_{bn}(\\phi,\\theta,\\psi)\\,vec`.

    ZYX Euler angles [rad]; ``vec`` is a sequence of 3 NED components.
    """
    cf, sf, ct, st = jnp.cos(phi), jnp.sin(phi), jnp.cos(theta), jnp.sin(theta)
    cp, sp = jnp.cos(psi), jnp.sin(psi)
    n, e, d = vec
    return (ct * cp * n + ct * sp * e - st * d,
            (sf * st * cp - cf * sp) * n + (sf * st * sp + cf * cp) * e + sf * ct * d,
            (cf * st * cp + sf * sp) * n + (cf * st * sp - sf * cp) * e + cf * ct * d)


def _position(positions: Mapping[str, Sequence[float]] | None, key: str) -> tuple:
    r = (positions or {}).get(key, (0.0, 0.0, 0.0))
    arr = np.asarray(r, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ModelError(f"flight_path_reconstruction: sensor position {key!r} must be 3 finite "
                         f"numbers (x, y, z from the CG in body axes, m), got {r!r}")
    return tuple(float(v) for v in arr)


@model_factory
def flight_path_reconstruction(
    *,
    longitudinal: bool = False,
    lateral: bool = False,
    lateral_inputs: bool = True,
    altitude: bool = False,
    wind: bool = False,
    positions: Mapping[str, Sequence[float]] | None = None,
    g: float = G0,
    parameters: Mapping[str, float] | None = None,
) -> Model:
    """Kinematic model of the data compatibility check (flight-path reconstruction).

    Parameters
    ----------
    longitudinal : bool, default False
        States u, w, θ (outputs V, α, θ) instead of u, v, w, φ, θ, ψ
        (outputs V, α, β, φ, θ, ψ).
    lateral : bool, default False
        The lateral-directional variant: states v, φ, ψ (outputs β, φ, ψ) driven by
        ay, p, q, r with u, w (from V, α) and θ as measured pseudo-inputs.
        Excludes ``longitudinal``.
    lateral_inputs : bool, default True
        Longitudinal variant only: take p, r, v, φ as measured pseudo-inputs
        (SIDPAC); False sets them to zero (inputs ax, az, q only).
    altitude : bool, default False
        Add the state and output h [m] (positive up).
    wind : bool, default False
        Constant wind ``wind_N, wind_E, wind_D`` [m/s] (NED, the air moves *towards*
        these directions) as parameters; the default is the wind-free assumption.
        The longitudinal variant then needs ψ as a pseudo-input.
    positions : mapping, optional
        Sensor positions from the CG in body axes [m]: ``'acc'`` (accelerometer
        package), ``'V'``, ``'alpha'``, ``'beta'`` (pitot and vanes). A non-zero
        ``'acc'`` adds the pseudo-inputs pdot, qdot, rdot [rad/s²].
    g : float
        Gravitational acceleration [m/s²] (SIDPAC uses 32.174 ft/s² = 9.8066352).
    parameters : mapping, optional
        Start values of the instrument errors (default 0) and scale-factor
        references ``<output>_ref``.

    Returns
    -------
    Model
        Parameters ``<s>_bias`` for every sensor s of ax, ay, az, p, q, r in use
        [m/s², rad/s], ``<y>_scale`` [-] / ``<y>_bias`` / ``<y>_ref`` for every output,
        and the wind components. ``model.metadata`` records the structure
        (``kind = 'flight_path_reconstruction'``).

    Examples
    --------
    >>> m = flight_path_reconstruction(longitudinal=True)
    >>> m.states, m.outputs
    (('u', 'w', 'theta'), ('V', 'alpha', 'theta'))
    """
    unknown = set(positions or {}) - set(_SENSOR_KEYS)
    if unknown:
        raise ModelError(f"flight_path_reconstruction: unknown sensor position(s) "
                         f"{sorted(unknown)}; known: {list(_SENSOR_KEYS)}")
    r_acc = _position(positions, "acc")
    r_air = {k: _position(positions, k) for k in ("V", "alpha", "beta")}
    acc_offset = any(v != 0.0 for v in r_acc)
    g = float(g)

    if longitudinal and lateral:
        raise ModelError("flight_path_reconstruction: longitudinal and lateral exclude each "
                         "other (neither: the full six-state model)")
    if lateral:
        states = ["v", "phi", "psi"]
        inputs = ["ay", "p", "q", "r", "u", "w", "theta"]
        outputs = ["beta", "phi", "psi"]
        sensors = ["ay", "p", "q", "r"]
    elif longitudinal:
        states = ["u", "w", "theta"]
        inputs = ["ax", "az", "p", "q", "r", "v", "phi"] if lateral_inputs else ["ax", "az", "q"]
        if wind:
            inputs.append("psi")
        outputs = ["V", "alpha", "theta"]
        sensors = ["ax", "az", "p", "q", "r"] if lateral_inputs else ["ax", "az", "q"]
    else:
        states = ["u", "v", "w", "phi", "theta", "psi"]
        inputs = ["ax", "ay", "az", "p", "q", "r"]
        outputs = ["V", "alpha", "beta", "phi", "theta", "psi"]
        sensors = ["ax", "ay", "az", "p", "q", "r"]
    if acc_offset:
        inputs += ["pdot", "qdot", "rdot"]
    if altitude:
        states.append("h")
        outputs.append("h")
    si = {n: i for i, n in enumerate(states)}
    ui = {n: i for i, n in enumerate(inputs)}

    start = {f"{s}_bias": 0.0 for s in sensors}
    for o in outputs:
        start.update({f"{o}_scale": 0.0, f"{o}_bias": 0.0, f"{o}_ref": 0.0})
    if wind:
        start.update({"wind_N": 0.0, "wind_E": 0.0, "wind_D": 0.0})
    unknown = set(parameters or {}) - set(start)
    if unknown:
        raise ModelError(f"flight_path_reconstruction: unknown parameter(s) {sorted(unknown)}; "
                         f"the model has {sorted(start)}")
    start.update({k: float(v) for k, v in (parameters or {}).items()})

    def signal(x, u, p, name):
        """A kinematic quantity: state, corrected measured input, or zero."""
        if name in si:
            return x[si[name]]
        if name in ui:
            val = u[ui[name]]
            return val - p[f"{name}_bias"] if f"{name}_bias" in start else val
        return 0.0

    def rates(x, u, p):
        return tuple(signal(x, u, p, n) for n in ("p", "q", "r"))

    def accelerations(x, u, p, omega):
        a = [signal(x, u, p, n) for n in ("ax", "ay", "az")]
        if acc_offset:
            wdot = (u[ui["pdot"]], u[ui["qdot"]], u[ui["rdot"]])
            extra = sensor_acceleration((0.0, 0.0, 0.0), omega, wdot, r_acc)
            a = [a[i] - extra[i] for i in range(3)]
        return a

    def f(t, x, u, p):
        uu, vv, ww = (signal(x, u, p, n) for n in ("u", "v", "w"))
        phi, theta = signal(x, u, p, "phi"), signal(x, u, p, "theta")
        P, Q, R = rates(x, u, p)
        ax, ay, az = accelerations(x, u, p, (P, Q, R))
        sf, cf, st, ct = jnp.sin(phi), jnp.cos(phi), jnp.sin(theta), jnp.cos(theta)
        d = {
            "u": R * vv - Q * ww - g * st + ax,
            "v": P * ww - R * uu + g * ct * sf + ay,
            "w": Q * uu - P * vv + g * ct * cf + az,
            "phi": P + (Q * sf + R * cf) * st / ct,
            "theta": Q * cf - R * sf,
            "psi": (Q * sf + R * cf) / ct,
            "h": uu * st - vv * sf * ct - ww * cf * ct,
        }
        return jnp.stack([d[s] for s in states])

    def measured(p, name, value):
        ref = p[f"{name}_ref"]
        return (1.0 + p[f"{name}_scale"]) * (value - ref) + ref + p[f"{name}_bias"]

    def h(t, x, u, p):
        vel = [signal(x, u, p, n) for n in ("u", "v", "w")]
        phi, theta = signal(x, u, p, "phi"), signal(x, u, p, "theta")
        if wind:
            wb = body_from_ned(phi, theta, signal(x, u, p, "psi"),
                               (p["wind_N"], p["wind_E"], p["wind_D"]))
            vel = [vel[i] - wb[i] for i in range(3)]
        omega = rates(x, u, p)
        true = {}
        for i, name in enumerate(("V", "alpha", "beta")):
            if name in outputs:
                true[name] = airdata_at(sensor_velocity(vel, omega, r_air[name]))[i]
        for name in ("phi", "theta", "psi", "h"):
            if name in outputs:
                true[name] = x[si[name]]
        return jnp.stack([measured(p, o, true[o]) for o in outputs])

    variant = "longitudinal" if longitudinal else ("lateral" if lateral else "full")
    signal_units = {"u": "m/s", "v": "m/s", "w": "m/s", "V": "m/s", "h": "m", "ax": "m/s^2",
                    "ay": "m/s^2", "az": "m/s^2", "p": "rad/s", "q": "rad/s", "r": "rad/s",
                    "pdot": "rad/s^2", "qdot": "rad/s^2", "rdot": "rad/s^2"}
    units = {n: signal_units.get(n, "rad") for n in {*states, *inputs, *outputs}}
    units.update({f"{s}_bias": units[s] for s in sensors})
    for o in outputs:
        units.update({f"{o}_scale": "", f"{o}_bias": units[o], f"{o}_ref": units[o]})
    if wind:
        units.update(dict.fromkeys(("wind_N", "wind_E", "wind_D"), "m/s"))
    return Model(
        states=states, inputs=inputs, outputs=outputs, parameters=start, f=f, h=h,
        name=f"flight_path_reconstruction_{variant}",
        description="kinematic flight-path reconstruction (data compatibility check), body "
                    "axes FRD, ZYX Euler angles, NED",
        metadata={"kind": "flight_path_reconstruction", "longitudinal": longitudinal,
                  "lateral": lateral, "variant": variant,
                  "lateral_inputs": lateral_inputs, "altitude": altitude, "wind": wind,
                  "positions": {"acc": r_acc, **r_air}, "g": g,
                  "sensors": tuple(sensors)},
        units=units,
    )
