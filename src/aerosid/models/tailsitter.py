"""The PX4 VTOL tail-sitter of the UAV study (fixed-wing flight), eqs. 2–20, Table 2.

Airframe (:func:`tailsitter_airframe`): rigid body with the translational
dynamics in wind axes (eqs. 7–9)

.. math::

    \\dot V_a = \\tfrac1m(\\cos\\alpha\\cos\\beta X + \\sin\\beta Y + \\sin\\alpha\\cos\\beta Z)

    \\dot\\alpha = -\\tan\\beta\\cos\\alpha\\,p + q - \\tan\\beta\\sin\\alpha\\,r
        + \\tfrac{1}{mV_a}\\left(-\\tfrac{\\sin\\alpha}{\\cos\\beta}X
        + \\tfrac{\\cos\\alpha}{\\cos\\beta}Z\\right)

    \\dot\\beta = \\sin\\alpha\\,p - \\cos\\alpha\\,r
        + \\tfrac{1}{mV_a}(-\\cos\\alpha\\sin\\beta X + \\cos\\beta Y - \\sin\\alpha\\sin\\beta Z)

the rotational dynamics with the full inertia tensor (eq. 6)
:math:`\\dot\\omega = I^{-1}(M - \\omega\\times I\\omega)`, and the ZYX Euler
kinematics for φ, θ (gravity). Forces: gravity (eq. 13), aerodynamics in wind
axes (eq. 14, with the side force along :math:`+j^w`, :math:`Y_w = \\bar q S C_Y`,
the convention of the study's CFD :math:`C_{Y\\beta} < 0`), propeller thrust
``T`` along :math:`i^b` (eq. 18); moments: aerodynamic (eq. 15), propeller
torque ``Q_prop`` about :math:`i^b` (eq. 19) and the gyroscopic moment
:math:`I_{pr}(-\\dot\\Omega, -\\Omega r, \\Omega q)` (eq. 20). Coefficients
(eqs. 16–17):

.. math::

    C_D = C_{D0} + C_{D\\alpha^2}\\alpha^2 + \\tfrac{c}{2V_a}C_{Dq}q + C_{D\\delta_e}\\delta_e,
    \\quad C_L = C_{L0} + C_{L\\alpha}\\alpha + \\tfrac{c}{2V_a}C_{Lq}q + C_{L\\delta_e}\\delta_e,

    C_m = C_{m0} + C_{m\\alpha}\\alpha + \\tfrac{c}{2V_a}C_{mq}q + C_{m\\delta_e}\\delta_e,

    C_{Y,l,n} = C_{\\cdot 0} + C_{\\cdot\\beta}\\beta + \\tfrac{b}{2V_a}(C_{\\cdot p}p
        + C_{\\cdot r}r) + C_{\\cdot\\delta_a}\\delta_a + C_{\\cdot\\delta_r}\\delta_r

(:math:`C_{Y0} = 0`). Frames: body FRD, NED; angles in radians; control
deflections ``da, de, dr`` are the normalised PX4 torque commands the study
used as inputs.

Sub-models (Table 3): any of the variables V, alpha, beta, p, q, r, phi,
theta not listed in ``dynamic`` is an input (the measured signal substituted
for the state), so one factory builds every stage's sub-model.

:func:`tailsitter` composes the airframe with the servo, ESC, motor and
propeller blocks of :mod:`aerosid.models.blocks`.

References
----------
The UAV study, ``../shared/seeds/002_b7fd2bf8c981ce9a.txt`` (Tables 2–4).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType

import numpy as np

from aerosid.atmosphere import G0, isa
from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.blocks import compose, esc, hammerstein_motor, propeller, servo
from aerosid.models.factory import model_factory
from aerosid.models.model import Model

__all__ = [
    "CFD",
    "COEFFICIENTS",
    "FIXED_ZERO",
    "TABLE2",
    "VARIABLES",
    "tailsitter",
    "tailsitter_airframe",
]

#: Table 2: predetermined system parameters (SI)
TABLE2 = MappingProxyType({
    "m": 0.750, "x_cg": -0.21, "I11": 0.00909, "I22": 0.00729, "I33": 0.0157,
    "I13": -0.000458, "b": 0.80, "c": 0.25, "S": 0.20, "V_bat": 16.0, "tau": 0.013,
    "tau_a": 0.033, "a_esc": -14.35, "b_esc": 287.85, "omega0": 17.94, "zeta": 1.86,
    "C_T": 0.146, "C_Q": 0.066,
})

#: aerodynamic coefficients with the study's estimates (Table 4) as defaults; CD_alpha2
#: (not identifiable from the flights, "obtained through CFD", value not given) is set to
#: the induced-drag estimate CL_alpha² / (π e AR) with e = 0.8, AR = b²/S = 3.2
COEFFICIENTS = MappingProxyType({
    "CL0": 0.005, "CL_alpha": 1.186, "CL_q": 0.0, "CL_de": 0.350,
    "CD0": 0.125, "CD_alpha2": 0.175, "CD_q": 0.000, "CD_de": 0.001,
    "CY_beta": -0.006, "CY_p": 0.0, "CY_r": 0.0, "CY_da": 0.005, "CY_dr": 0.0,
    "Cl0": -0.004, "Cl_beta": -0.005, "Cl_p": -0.091, "Cl_r": 0.0, "Cl_da": -0.054,
    "Cl_dr": 0.0,
    "Cm0": 0.036, "Cm_alpha": -0.193, "Cm_q": -3.427, "Cm_de": 0.243,
    "Cn0": 0.0, "Cn_beta": 0.100, "Cn_p": 0.0, "Cn_r": -0.085, "Cn_da": 0.026, "Cn_dr": 0.0,
})

#: coefficients the study fixes to zero (negligible, or no yaw input: the δr terms)
FIXED_ZERO = ("CL_q", "Cn0", "CY_p", "CY_r", "Cl_r", "Cn_p", "CY_dr", "Cl_dr", "Cn_dr")

#: CFD values of Table 4 (DLR TAU, steady RANS)
CFD = MappingProxyType({"CL0": 0.026, "CL_alpha": 3.449, "CD0": 0.021, "CY_beta": -0.929,
                        "Cl0": 0.000, "Cl_beta": -0.003, "Cm0": 0.000, "Cm_alpha": -0.196,
                        "Cn_beta": 0.169})

#: the airframe's variables, in state order when dynamic
VARIABLES = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta")
#: the airframe's outputs: rates, body inertial accelerations F/m (incl. gravity), air data
OUTPUTS = ("p", "q", "r", "ax_i", "ay_i", "az_i", "V", "alpha", "beta", "phi", "theta")
_POWER = ("T", "Q_prop", "Omega", "Omega_dot")


def _coefficients(z, ctrl, p, b, c):
    V, alpha, beta = z["V"], z["alpha"], z["beta"]
    ph, qh, rh = z["p"] * b / (2 * V), z["q"] * c / (2 * V), z["r"] * b / (2 * V)
    da, de, dr = ctrl
    CD = p["CD0"] + p["CD_alpha2"] * alpha**2 + p["CD_q"] * qh + p["CD_de"] * de
    CL = p["CL0"] + p["CL_alpha"] * alpha + p["CL_q"] * qh + p["CL_de"] * de
    Cm = p["Cm0"] + p["Cm_alpha"] * alpha + p["Cm_q"] * qh + p["Cm_de"] * de

    def lat(k, zero):
        return (zero + p[f"{k}_beta"] * beta + p[f"{k}_p"] * ph + p[f"{k}_r"] * rh
                + p[f"{k}_da"] * da + p[f"{k}_dr"] * dr)

    return CD, lat("CY", 0.0), CL, lat("Cl", p["Cl0"]), Cm, lat("Cn", p["Cn0"])


def tailsitter_airframe(
    *,
    dynamic: Sequence[str] = VARIABLES,
    outputs: Sequence[str] = OUTPUTS,
    parameters: Mapping[str, float] | None = None,
    rho: float | None = None,
    altitude: float = 0.0,
    I_pr: float = 2.0e-5,
    constants: Mapping[str, float] | None = None,
) -> Model:
    """The tail-sitter airframe (eqs. 7–9, 6, 13–20) with a chosen set of dynamic variables.

    Parameters
    ----------
    dynamic : sequence of str
        Variables of :data:`VARIABLES` integrated as states; the others are
        model inputs (measured signals substituted, Table 3).
    outputs : sequence of str
        Subset of :data:`OUTPUTS`: ``p, q, r`` [rad/s], ``ax_i, ay_i, az_i``
        [m/s²] (body inertial acceleration F/m including gravity, the study's
        :math:`a_{BE}^b`, = specific force + gravity), ``V`` [m/s], ``alpha``,
        ``beta``, ``phi``, ``theta`` [rad].
    parameters : mapping, optional
        Aerodynamic coefficients overriding :data:`COEFFICIENTS`.
    rho : float, optional
        Air density [kg/m³]; default ISA at ``altitude`` [m].
    I_pr : float
        Rotor and propeller inertia [kg m²] (not in Table 2; estimate for an
        APC 8×8E on a 30-size motor).
    constants : mapping, optional
        Overrides of :data:`TABLE2` (``m, I11, I22, I33, I13, b, c, S``).

    Returns
    -------
    Model
        Inputs ``da, de, dr`` (deflections), ``T`` [N], ``Q_prop`` [N m],
        ``Omega`` [rad/s], ``Omega_dot`` [rad/s²], then the non-dynamic variables.
    """
    bad = [v for v in dynamic if v not in VARIABLES]
    if bad:
        raise ModelError(f"tailsitter: unknown dynamic variable(s) {bad}; choose from "
                         f"{', '.join(VARIABLES)}")
    bad = [o for o in outputs if o not in OUTPUTS]
    if bad:
        raise ModelError(f"tailsitter: unknown output(s) {bad}; choose from {', '.join(OUTPUTS)}")
    k = dict(TABLE2)
    k.update(constants or {})
    coef = dict(COEFFICIENTS)
    unknown = set(parameters or {}) - set(coef)
    if unknown:
        raise ModelError(f"tailsitter: unknown coefficient(s) {sorted(unknown)}")
    coef.update(parameters or {})
    dens = float(isa(altitude).density) if rho is None else float(rho)
    m, S, b, c = k["m"], k["S"], k["b"], k["c"]
    inertia = np.array([[k["I11"], 0.0, k["I13"]], [0.0, k["I22"], 0.0],
                        [k["I13"], 0.0, k["I33"]]])
    I_j, I_inv = jnp.asarray(inertia), jnp.asarray(np.linalg.inv(inertia))
    states = [v for v in VARIABLES if v in dynamic]
    measured = [v for v in VARIABLES if v not in dynamic]
    inputs = ["da", "de", "dr", *_POWER, *measured]

    def variables(x, u):
        z = {s: x[i] for i, s in enumerate(states)}
        z.update({n: u[i] for i, n in enumerate(inputs)})
        return z

    def loads(z, p):
        V, alpha, beta, phi, theta = z["V"], z["alpha"], z["beta"], z["phi"], z["theta"]
        qbar_S = 0.5 * dens * V**2 * S
        CD, CY, CL, Cl, Cm, Cn = _coefficients(z, (z["da"], z["de"], z["dr"]), p, b, c)
        ca, sa, cb, sb = jnp.cos(alpha), jnp.sin(alpha), jnp.cos(beta), jnp.sin(beta)
        Dw, Yw, Lw = -qbar_S * CD, qbar_S * CY, -qbar_S * CL   # wind-axis force components
        X = ca * cb * Dw - ca * sb * Yw - sa * Lw + z["T"] - m * G0 * jnp.sin(theta)
        Y = sb * Dw + cb * Yw + m * G0 * jnp.sin(phi) * jnp.cos(theta)
        Z = sa * cb * Dw - sa * sb * Yw + ca * Lw + m * G0 * jnp.cos(phi) * jnp.cos(theta)
        omega = jnp.stack([z["p"], z["q"], z["r"]])
        M = (qbar_S * jnp.stack([b * Cl, c * Cm, b * Cn])
             + jnp.stack([z["Q_prop"], 0.0, 0.0])
             + I_pr * jnp.stack([-z["Omega_dot"], -z["Omega"] * z["r"], z["Omega"] * z["q"]]))
        return (X, Y, Z), omega, M

    def f(t, x, u, p):
        z = variables(x, u)
        (X, Y, Z), omega, M = loads(z, p)
        V, alpha, beta, phi, theta = z["V"], z["alpha"], z["beta"], z["phi"], z["theta"]
        ca, sa, cb, sb = jnp.cos(alpha), jnp.sin(alpha), jnp.cos(beta), jnp.sin(beta)
        P, Q, R = omega[0], omega[1], omega[2]
        omega_dot = I_inv @ (M - jnp.cross(omega, I_j @ omega))
        d = {
            "V": (ca * cb * X + sb * Y + sa * cb * Z) / m,
            "alpha": (-jnp.tan(beta) * (ca * P + sa * R) + Q
                      + (-sa / cb * X + ca / cb * Z) / (m * V)),
            "beta": sa * P - ca * R + (-ca * sb * X + cb * Y - sa * sb * Z) / (m * V),
            "p": omega_dot[0], "q": omega_dot[1], "r": omega_dot[2],
            "phi": P + jnp.tan(theta) * (Q * jnp.sin(phi) + R * jnp.cos(phi)),
            "theta": Q * jnp.cos(phi) - R * jnp.sin(phi),
        }
        return jnp.stack([d[s] for s in states])

    def h(t, x, u, p):
        z = variables(x, u)
        (X, Y, Z), _, _ = loads(z, p)
        y = dict(z, ax_i=X / m, ay_i=Y / m, az_i=Z / m)
        return jnp.stack([y[o] for o in outputs])

    return Model(
        states=states, inputs=inputs, outputs=list(outputs), parameters=coef,
        f=f if states else None, h=h, name="tailsitter",
        description="PX4 VTOL tail-sitter, fixed-wing flight (UAV study eqs. 2-20)",
        metadata={"constants": {**k, "rho": dens, "I_pr": I_pr}, "measured": measured},
    )


@model_factory
def tailsitter(
    *,
    dynamic: Sequence[str] = VARIABLES,
    outputs: Sequence[str] = OUTPUTS,
    parameters: Mapping[str, float] | None = None,
    servos: bool = True,
    rho: float | None = None,
    altitude: float = 0.0,
    D_prop: float = 0.2032,
    I_pr: float = 2.0e-5,
    constants: Mapping[str, float] | None = None,
) -> Model:
    """Airframe composed with servos, ESC, Hammerstein motor and propeller (Table 2 values).

    Inputs of the result: ``da_cmd, de_cmd, dr_cmd`` (normalised torque
    commands, each through a first-order servo lag τ; the servo delay τ_a is in
    ``metadata['input_delay']``), or ``da, de, dr`` directly with
    ``servos=False``; ``dt`` (throttle [0, 1]) and ``V_bat`` [V] (measured
    battery voltage) through the ESC (eq. 10), motor (eqs. 11–12) and propeller
    (eqs. 18–19); then the measured non-dynamic variables. Extra states
    ``Omega, Omega_dot`` (and ``da, de, dr`` with servos) come first.

    Parameters are as in :func:`tailsitter_airframe`; ``D_prop`` [m] is the
    propeller diameter (APC 8×8E: 0.2032 m).
    """
    k = dict(TABLE2)
    k.update(constants or {})
    frame = tailsitter_airframe(dynamic=dynamic, outputs=outputs, parameters=parameters,
                                rho=rho, altitude=altitude, I_pr=I_pr, constants=constants)
    blocks = []
    if servos:
        blocks += [servo(s, f"{s}_cmd", tau=k["tau"], delay=k["tau_a"])
                   for s in ("da", "de", "dr")]
    blocks += [esc(), hammerstein_motor(a_esc=k["a_esc"], b_esc=k["b_esc"],
                                        omega0=k["omega0"], zeta=k["zeta"]),
               propeller(D=D_prop, C_T=k["C_T"], C_Q=k["C_Q"],
                         rho=frame.metadata["constants"]["rho"])]
    return compose(frame, blocks, name="tailsitter")
