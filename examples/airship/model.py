"""The case files' models: the airship study's linear models started at the a priori model.

``[model] source = "model.py:longitudinal"`` (options ``reduced``, ``sin_theta``, ``u0``,
``heaviness``) or ``"model.py:lateral"``: the linear models of
:mod:`aerosid.models.airship` with every derivative starting at the linearisation of the
nominal nonlinear Lotte model at that trim (the study's a priori model, Table C.2);
``"model.py:sensors"``: the kinematic model of the compatibility check.
"""

from __future__ import annotations

import jax.numpy as jnp

from aerosid import Model, model_factory
from aerosid.analysis.airship import lotte_a_priori, study_derivatives
from aerosid.atmosphere import G0
from aerosid.models.airship import airship_lateral, airship_longitudinal
from aerosid.models.blocks import delay_outputs


@model_factory
def longitudinal(*, u0: float = 9.5, heaviness: float = 0.98, reduced: bool = False,
                 sin_theta: bool = False):
    """Longitudinal model (full, or ``reduced`` with surge decoupled; ``sin_theta``: eq. 6.5)."""
    trim = lotte_a_priori(float(u0), float(heaviness))
    return airship_longitudinal(study_derivatives(trim), u0=float(trim.x[0][0]),
                                reduced=reduced, sin_theta=sin_theta,
                                name="Lotte longitudinal" + (" (reduced)" if reduced else ""))


@model_factory
def lateral(*, u0: float = 9.5, heaviness: float = 0.98):
    """Lateral-directional model (eqs. 3.13-3.16)."""
    trim = lotte_a_priori(float(u0), float(heaviness))
    return airship_lateral(study_derivatives(trim, 0, "lateral"),
                           name="Lotte lateral-directional")


@model_factory
def sensors(*, r_CI=(0.11, 0.0, 1.88), r_CS=(8.13, 0.0, -0.2), r_GPS=(0.11, 0.0, 1.88),
            g: float = G0, pade_order: int = 2):
    """Longitudinal kinematics of Lotte's sensors for the compatibility check (eqs. 2.30-2.34).

    States: ``u, w`` [m/s] inertial velocity of the hull centre CR in body axes, ``theta``
    [rad], then the Padé states of the GPS delay (``vn_pade0, vn_pade1, vd_pade0,
    vd_pade1``: :func:`aerosid.models.blocks.delay_outputs`; in trim ``*_pade0`` is the
    velocity, the others zero). Inputs: the measured specific force ``ax, az`` [m/s²] of the
    IMU at ``r_CI``, the pitch rate ``q`` [rad/s] and its derivative ``q_dot`` [rad/s²] (the
    IMU's lever arm). Outputs: the nose-boom anemometer ``u_A`` (scale factor ``uA_scale``),
    ``w_A`` (bias ``wA_bias``) at ``r_CS`` in calm air, the pitch attitude (bias
    ``theta_bias``) and the GPS velocity ``vn, vd`` [m/s] of the antenna at ``r_GPS``,
    both delayed by the receiver's latency ``gps_delay`` [s] (start 0.1 s; Padé order
    ``pade_order``). Instrument errors: ``ax_bias, az_bias, q_bias`` of the IMU.
    """
    x_ci, _, z_ci = map(float, r_CI)
    x_cs, _, z_cs = map(float, r_CS)
    x_g, _, z_g = map(float, r_GPS)

    def rates(u, p):
        return u[2] - p["q_bias"], u[3]

    def f(t, x, u, p):
        q, qdot = rates(u, p)
        # specific force at CR: the IMU's less the lever-arm terms q' x r and q x (q x r)
        a_x = u[0] - p["ax_bias"] - (qdot * z_ci - q * q * x_ci)
        a_z = u[1] - p["az_bias"] - (-qdot * x_ci - q * q * z_ci)
        return jnp.stack([a_x - q * x[1] - g * jnp.sin(x[2]),
                          a_z + q * x[0] + g * jnp.cos(x[2]), q])

    def h(t, x, u, p):
        q, _ = rates(u, p)
        ub, wb = x[0] + q * z_g, x[1] - q * x_g            # GPS antenna velocity, body axes
        st, ct = jnp.sin(x[2]), jnp.cos(x[2])
        return jnp.stack([(1.0 + p["uA_scale"]) * (x[0] + q * z_cs),
                          x[1] - q * x_cs + p["wA_bias"], x[2] + p["theta_bias"],
                          ct * ub + st * wb, -st * ub + ct * wb])

    errors = ("ax_bias", "az_bias", "q_bias", "theta_bias", "uA_scale", "wA_bias")
    kinematics = Model(states=["u", "w", "theta"], inputs=["ax", "az", "q", "q_dot"],
                 outputs=["u_A", "w_A", "theta", "vn", "vd"],
                 parameters=dict.fromkeys(errors, 0.0), f=f, h=h, name="Lotte sensor kinematics",
                 units={"u": "m/s", "w": "m/s", "theta": "rad", "ax": "m/s^2",
                        "az": "m/s^2", "q": "rad/s", "q_dot": "rad/s^2", "u_A": "m/s",
                        "w_A": "m/s", "vn": "m/s", "vd": "m/s", "ax_bias": "m/s^2",
                        "az_bias": "m/s^2", "q_bias": "rad/s", "theta_bias": "rad",
                        "uA_scale": "", "wA_bias": "m/s"})
    return delay_outputs(kinematics, {"vn": "gps_delay", "vd": "gps_delay"},
                         {"gps_delay": 0.1}, order=int(pade_order),
                         name="Lotte sensors")
