"""The vehicle model library.

Ready-made models used by the examples, the tests and ``aerosid demo``:

* :func:`hfb320_longitudinal` — HFB-320 nonlinear longitudinal model (FVSysID test case 4).
* :func:`short_period` — linear short-period model with state biases (FVSysID test case 11, ATTAS).
* :func:`lateral_directional` — linear lateral-directional model, β as input or as a state.
* :func:`rigid_body_6dof` — generic nonlinear rigid-body 6-DoF model with a user-supplied
  aerodynamic coefficient function.
* :func:`lotte` — nonlinear flight mechanics of the research airship Lotte
  (:mod:`aerosid.models.airship`).

Case files refer to these as ``"aerosid.models.library:NAME"``; a library
function takes only keyword arguments with defaults, so it can be called with
none, and is declared a :func:`~aerosid.models.factory.model_factory`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from aerosid.atmosphere import G0
from aerosid.models._jax import jnp
from aerosid.models.airship import lotte
from aerosid.models.factory import model_factory
from aerosid.models.linear import LinearModel
from aerosid.models.model import Model

__all__ = ["hfb320_longitudinal", "lateral_directional", "lotte", "rigid_body_6dof",
           "short_period"]

#: SI units of the signals the library models use (states, inputs, outputs)
SIGNAL_UNITS = {
    "V": "m/s", "u": "m/s", "v": "m/s", "w": "m/s", "alpha": "rad", "beta": "rad",
    "theta": "rad", "phi": "rad", "psi": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "qdot": "rad/s^2", "ax": "m/s^2", "ay": "m/s^2", "az": "m/s^2", "de": "rad", "da": "rad",
    "dr": "rad", "thrust": "N",
}


def _units(*names: str, **parameters: str) -> dict[str, str]:
    """Units of the named signals plus explicit parameter units."""
    return {**{n: SIGNAL_UNITS[n] for n in names if n in SIGNAL_UNITS}, **parameters}


HFB320_START = {
    "CD0": 5.67516e-3, "CD_V": 7.72612e-3, "CD_alpha": 0.674256,
    "CL0": -0.318267, "CL_V": 0.260317, "CL_alpha": 5.37576,
    "Cm0": 4.98218e-2, "Cm_V": 1.89182e-2, "Cm_alpha": -0.498586, "Cm_q": -25.8439,
    "Cm_de": -0.990687,
}


@model_factory
def hfb320_longitudinal(*, rho: float = 0.792, parameters: Mapping[str, float] | None = None):
    """HFB-320 longitudinal nonlinear model (Jategaonkar 2015, FVSysID test case 4).

    States V [m/s], alpha [rad], theta [rad], q [rad/s]; inputs de [rad] (elevator),
    thrust [N]; outputs V, alpha, theta, q, qdot [rad/s²], ax, az [m/s²].

    .. math::

        \\dot V = -\\frac{S}{m}\\bar q C_D + \\frac{F\\cos(\\alpha+\\sigma_T)}{m}
                  + g\\sin(\\alpha-\\theta), \\quad
        \\dot\\alpha = -\\frac{S}{mV}\\bar q C_L - \\frac{F\\sin(\\alpha+\\sigma_T)}{mV} + q
                  + \\frac{g}{V}\\cos(\\alpha-\\theta),

        \\dot\\theta = q, \\quad
        \\dot q = \\frac{S\\bar c}{I_y}\\bar q C_m + \\frac{\\ell_F}{I_y} F,

    with :math:`C_D = C_{D0} + C_{DV} V/V_0 + C_{D\\alpha}\\alpha`,
    :math:`C_L = C_{L0} + C_{LV} V/V_0 + C_{L\\alpha}\\alpha`,
    :math:`C_m = C_{m0} + C_{mV} V/V_0 + C_{m\\alpha}\\alpha + C_{mq} q\\bar c/V_0
    + C_{m\\delta e}\\delta_e` and :math:`\\bar q = \\rho V^2/2`.

    Parameters
    ----------
    rho : float
        Air density [kg/m³] (0.792 in the reference case).
    parameters : mapping, optional
        Start values overriding the FVSysID start values.
    """
    S_m, Sc_Iy, lF_Iy = 4.028e-3, 8.0027e-4, -7.0153e-6
    V0, m, sigma_T, cbar = 104.67, 7472.0, 0.0524, 1.215

    def coefficients(x, u, p):
        V, alpha, _, q = x[0], x[1], x[2], x[3]
        qbar = 0.5 * rho * V**2
        CD = p["CD0"] + p["CD_V"] * V / V0 + p["CD_alpha"] * alpha
        CL = p["CL0"] + p["CL_V"] * V / V0 + p["CL_alpha"] * alpha
        Cm = (p["Cm0"] + p["Cm_V"] * V / V0 + p["Cm_alpha"] * alpha
              + p["Cm_q"] * q * cbar / V0 + p["Cm_de"] * u[0])
        return qbar, CD, CL, Cm

    def f(t, x, u, p):
        V, alpha, theta, q = x[0], x[1], x[2], x[3]
        F = u[1]
        qbar, CD, CL, Cm = coefficients(x, u, p)
        Vdot = -S_m * qbar * CD + F * jnp.cos(alpha + sigma_T) / m + G0 * jnp.sin(alpha - theta)
        adot = (-S_m * qbar / V * CL - F * jnp.sin(alpha + sigma_T) / (m * V) + q
                + G0 * jnp.cos(alpha - theta) / V)
        qdot = Sc_Iy * qbar * Cm + lF_Iy * F
        return jnp.stack([Vdot, adot, q, qdot])

    def h(t, x, u, p):
        V, alpha, theta, q = x[0], x[1], x[2], x[3]
        F = u[1]
        qbar, CD, CL, Cm = coefficients(x, u, p)
        qdot = Sc_Iy * qbar * Cm + lF_Iy * F
        ax = S_m * qbar * (CL * jnp.sin(alpha) - CD * jnp.cos(alpha)) + F * jnp.cos(sigma_T) / m
        az = S_m * qbar * (-CL * jnp.cos(alpha) - CD * jnp.sin(alpha)) - F * jnp.sin(sigma_T) / m
        return jnp.stack([V, alpha, theta, q, qdot, ax, az])

    start = dict(HFB320_START)
    start.update(parameters or {})
    return Model(
        states=["V", "alpha", "theta", "q"], inputs=["de", "thrust"],
        outputs=["V", "alpha", "theta", "q", "qdot", "ax", "az"],
        parameters=start, f=f, h=h, name="hfb320_longitudinal",
        description="HFB-320 longitudinal nonlinear model, FVSysID test case 4",
        units=_units("V", "alpha", "theta", "q", "qdot", "ax", "az", "de", "thrust",
                     **{n: ("1/rad" if n.endswith(("_alpha", "_q", "_de")) else "")
                        for n in HFB320_START}),
    )


@model_factory
def short_period(*, parameters: Mapping[str, float] | None = None, biases: bool = True):
    """Linear short-period model (FVSysID test case 11 form).

    .. math::

        \\dot\\alpha = Z_0 + Z_\\alpha\\alpha + (1 + Z_q) q + Z_{\\delta e}\\delta_e, \\qquad
        \\dot q = M_0 + M_\\alpha\\alpha + M_q q + M_{\\delta e}\\delta_e

    States alpha [rad], q [rad/s]; input de [rad]; outputs alpha, q.
    ``Z_q`` is the dimensionless part of the α̇ pitch-rate coefficient (Zq/V in
    dimensional form), ``Z_*`` in 1/s, ``M_*`` in 1/s².

    Parameters
    ----------
    parameters : mapping, optional
        Start values (defaults: the ATTAS start values of the reference case).
    biases : bool
        Include the state biases Z0, M0.
    """
    start = {"Z0": -2.52504e-3, "Z_alpha": -0.213832, "Z_q": 2.78189e-2, "Z_de": 0.166147,
             "M0": 0.271618, "M_alpha": -2.73646, "M_q": -1.08034, "M_de": -3.18940}
    if not biases:
        start.pop("Z0"), start.pop("M0")
    start.update(parameters or {})
    return LinearModel(
        states=["alpha", "q"], inputs=["de"], outputs=["alpha", "q"],
        A=[["Z_alpha", "1 + Z_q"], ["M_alpha", "M_q"]], B=[["Z_de"], ["M_de"]],
        C=[[1, 0], [0, 1]], state_bias=["Z0", "M0"] if biases else None,
        parameters=start, name="short_period",
        description="linear short-period model, FVSysID test case 11 form",
        units=_units("alpha", "q", "de"),
    )


LATERAL_START = {
    "Y_beta": -0.15, "Y_p": 0.0, "Y_r": 0.0, "Y_dr": 0.03,
    "L_beta": -4.0, "L_p": -1.5, "L_r": 0.6, "L_da": -6.0, "L_dr": 0.4,
    "N_beta": 2.0, "N_p": -0.1, "N_r": -0.3, "N_da": -0.1, "N_dr": -1.5,
    "L0": 0.0, "N0": 0.0,
}


@model_factory
def lateral_directional(*, beta_as: str = "input", V0: float = 100.0,
                        parameters: Mapping[str, float] | None = None):
    """Linear lateral-directional model, β as a measured input or as a state.

    ``beta_as='input'`` (roll and yaw equations only; β a pseudo-input):

    .. math::

        \\dot p = L_0 + L_\\beta\\beta + L_p p + L_r r + L_{\\delta a}\\delta_a
                + L_{\\delta r}\\delta_r, \\quad
        \\dot r = N_0 + N_\\beta\\beta + N_p p + N_r r + N_{\\delta a}\\delta_a
                + N_{\\delta r}\\delta_r

    with states p, r [rad/s], inputs beta, da, dr [rad], outputs p, r.
    ``beta_as='state'`` adds the side-force and bank equations,
    :math:`\\dot\\beta = Y_\\beta\\beta + Y_p p + (Y_r - 1) r + Y_{\\delta r}\\delta_r
    + (g/V_0)\\phi`, :math:`\\dot\\phi = p`, states beta, p, r, phi, inputs da, dr and
    outputs beta, p, r, phi and the lateral acceleration
    :math:`a_y = V_0 (Y_\\beta\\beta + Y_p p + Y_r r + Y_{\\delta r}\\delta_r)` [m/s²].

    Parameters
    ----------
    beta_as : {'input', 'state'}
    V0 : float
        Trim airspeed [m/s] (only with β as a state).
    parameters : mapping, optional
        Start values overriding the library defaults.
    """
    start = dict(LATERAL_START)
    if beta_as == "input":
        for k in ("Y_beta", "Y_p", "Y_r", "Y_dr"):
            start.pop(k)
        start.update(parameters or {})
        return LinearModel(
            states=["p", "r"], inputs=["beta", "da", "dr"], outputs=["p", "r"],
            A=[["L_p", "L_r"], ["N_p", "N_r"]],
            B=[["L_beta", "L_da", "L_dr"], ["N_beta", "N_da", "N_dr"]],
            C=[[1, 0], [0, 1]], state_bias=["L0", "N0"], parameters=start,
            name="lateral_directional_beta_input",
            description="linear roll/yaw model with measured sideslip as pseudo-input",
            units=_units("p", "r", "beta", "da", "dr"),
        )
    if beta_as != "state":
        from aerosid.errors import ModelError

        raise ModelError(
            f"lateral_directional: beta_as must be 'input' or 'state', got {beta_as!r}")
    start.update(parameters or {})
    g_V = G0 / V0
    return LinearModel(
        states=["beta", "p", "r", "phi"], inputs=["da", "dr"],
        outputs=["beta", "p", "r", "phi", "ay"],
        A=[["Y_beta", "Y_p", "Y_r - 1", g_V], ["L_beta", "L_p", "L_r", 0.0],
           ["N_beta", "N_p", "N_r", 0.0], [0.0, 1.0, 0.0, 0.0]],
        B=[[0.0, "Y_dr"], ["L_da", "L_dr"], ["N_da", "N_dr"], [0.0, 0.0]],
        C=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1],
           [f"{V0!r} * Y_beta", f"{V0!r} * Y_p", f"{V0!r} * Y_r", 0.0]],
        D=[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, f"{V0!r} * Y_dr"]],
        state_bias={"p": "L0", "r": "N0"}, parameters=start,
        name="lateral_directional_beta_state",
        description="linear lateral-directional model with sideslip as a state",
        units=_units("beta", "p", "r", "phi", "ay", "da", "dr"),
    )


@model_factory
def rigid_body_6dof(
    *,
    coefficients: Callable | None = None,
    parameters: Mapping[str, float] | None = None,
    controls: tuple[str, ...] = ("de", "da", "dr"),
    mass: float = 1000.0,
    inertia: tuple[float, float, float, float] = (1000.0, 3000.0, 3500.0, 0.0),
    S: float = 10.0, b: float = 10.0, cbar: float = 1.0, rho: float = 1.225,
    thrust_axis: tuple[float, float, float] = (1.0, 0.0, 0.0),
):
    """Generic nonlinear rigid-body 6-DoF model (body axes FRD, Euler angles ZYX, NED).

    States u, v, w [m/s], p, q, r [rad/s], phi, theta, psi [rad]; inputs the
    ``controls`` [rad] and ``thrust`` [N] along ``thrust_axis`` through the CG;
    outputs V, alpha, beta, p, q, r, phi, theta, psi and the body accelerations
    ax, ay, az [m/s²] (specific force, as an accelerometer at the CG measures).

    Parameters
    ----------
    coefficients : callable ``(air, controls, p) -> (CX, CY, CZ, Cl, Cm, Cn)``
        Body-axis force and moment coefficients. ``air`` is a dict with
        ``V, alpha, beta, p_hat, q_hat, r_hat`` (rates nondimensional:
        ``p b/2V``, ``q cbar/2V``, ``r b/2V``), ``controls`` maps control names to
        values, ``p`` the parameters. Default: a linear stability-derivative set
        using ``parameters``.
    parameters : mapping
        Parameter start values used by ``coefficients``.
    mass : float
        Mass [kg].
    inertia : (Ixx, Iyy, Izz, Ixz)
        Inertia [kg m²].
    S, b, cbar : float
        Reference area [m²], span [m], chord [m].
    rho : float
        Air density [kg/m³].
    """
    Ixx, Iyy, Izz, Ixz = inertia
    gam = Ixx * Izz - Ixz**2
    if coefficients is None:
        coefficients, defaults = _linear_coefficients, dict(_LINEAR_6DOF)
    else:
        defaults = {}
    defaults.update(parameters or {})
    tx, ty, tz = thrust_axis

    def air_data(x):
        u, v, w = x[0], x[1], x[2]
        V = jnp.sqrt(u**2 + v**2 + w**2)
        alpha = jnp.arctan2(w, u)
        beta = jnp.arcsin(v / V)
        air = {"V": V, "alpha": alpha, "beta": beta, "p_hat": x[3] * b / (2 * V),
               "q_hat": x[4] * cbar / (2 * V), "r_hat": x[5] * b / (2 * V)}
        return air, 0.5 * rho * V**2

    def forces(x, u_in, p):
        air, qbar = air_data(x)
        ctrl = {name: u_in[i] for i, name in enumerate(controls)}
        CX, CY, CZ, Cl, Cm, Cn = coefficients(air, ctrl, p)
        T = u_in[len(controls)]
        F = qbar * S * jnp.stack([CX, CY, CZ]) + T * jnp.array([tx, ty, tz])
        Mom = qbar * S * jnp.stack([b * Cl, cbar * Cm, b * Cn])
        return air, F / mass, Mom

    def f(t, x, u_in, p):
        u, v, w, P, Q, R, phi, theta, _ = (x[i] for i in range(9))
        _, a, (L, M, N) = forces(x, u_in, p)
        sphi, cphi, sth, cth = jnp.sin(phi), jnp.cos(phi), jnp.sin(theta), jnp.cos(theta)
        udot = a[0] + R * v - Q * w - G0 * sth
        vdot = a[1] + P * w - R * u + G0 * cth * sphi
        wdot = a[2] + Q * u - P * v + G0 * cth * cphi
        Pdot = (Izz * L + Ixz * N + Ixz * (Ixx - Iyy + Izz) * P * Q
                - (Izz * (Izz - Iyy) + Ixz**2) * Q * R) / gam
        Qdot = (M - (Ixx - Izz) * P * R - Ixz * (P**2 - R**2)) / Iyy
        Rdot = (Ixz * L + Ixx * N - Ixz * (Ixx - Iyy + Izz) * Q * R
                + (Ixx * (Ixx - Iyy) + Ixz**2) * P * Q) / gam
        phidot = P + jnp.tan(theta) * (Q * sphi + R * cphi)
        thedot = Q * cphi - R * sphi
        psidot = (Q * sphi + R * cphi) / cth
        return jnp.stack([udot, vdot, wdot, Pdot, Qdot, Rdot, phidot, thedot, psidot])

    def h(t, x, u_in, p):
        air, a, _ = forces(x, u_in, p)
        return jnp.stack([air["V"], air["alpha"], air["beta"], x[3], x[4], x[5], x[6], x[7],
                          x[8], a[0], a[1], a[2]])

    return Model(
        states=["u", "v", "w", "p", "q", "r", "phi", "theta", "psi"],
        inputs=[*controls, "thrust"],
        outputs=["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az"],
        parameters=defaults, f=f, h=h, name="rigid_body_6dof",
        description="nonlinear rigid-body 6-DoF model with user aerodynamic coefficients",
        units=_units("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "V", "alpha", "beta",
                     "ax", "ay", "az", *controls, "thrust",
                     **({} if coefficients is not _linear_coefficients else
                        {n: ("1/rad" if n.endswith(("_alpha", "_beta", "_de", "_da", "_dr"))
                             else "") for n in _LINEAR_6DOF})),
    )


_LINEAR_6DOF = {
    "CX0": -0.03, "CX_alpha": 0.2, "CY_beta": -0.6, "CY_dr": 0.15, "CZ0": -0.3,
    "CZ_alpha": -5.0, "CZ_q": -5.0, "CZ_de": -0.4, "Cl_beta": -0.08, "Cl_p": -0.45,
    "Cl_r": 0.1, "Cl_da": 0.15, "Cl_dr": 0.01, "Cm0": 0.02, "Cm_alpha": -0.8, "Cm_q": -15.0,
    "Cm_de": -1.5, "Cn_beta": 0.08, "Cn_p": -0.03, "Cn_r": -0.15, "Cn_da": -0.01,
    "Cn_dr": -0.08,
}


def _linear_coefficients(air, c, p):
    a, bt = air["alpha"], air["beta"]
    ph, qh, rh = air["p_hat"], air["q_hat"], air["r_hat"]
    de, da, dr = c.get("de", 0.0), c.get("da", 0.0), c.get("dr", 0.0)
    CX = p["CX0"] + p["CX_alpha"] * a
    CY = p["CY_beta"] * bt + p["CY_dr"] * dr
    CZ = p["CZ0"] + p["CZ_alpha"] * a + p["CZ_q"] * qh + p["CZ_de"] * de
    Cl = p["Cl_beta"] * bt + p["Cl_p"] * ph + p["Cl_r"] * rh + p["Cl_da"] * da + p["Cl_dr"] * dr
    Cm = p["Cm0"] + p["Cm_alpha"] * a + p["Cm_q"] * qh + p["Cm_de"] * de
    Cn = p["Cn_beta"] * bt + p["Cn_p"] * ph + p["Cn_r"] * rh + p["Cn_da"] * da + p["Cn_dr"] * dr
    return CX, CY, CZ, Cl, Cm, Cn
