"""Nonlinear flight mechanics of a conventional airship (the research airship *Lotte*).

The model follows chapter 2 and appendix B of the airship study. Axes are body
fixed FRD with the origin at the hull's centre of reference CR (the volumetric
centre, which is also the centre of buoyancy CB); the earth frame is NED, Euler
angles ZYX. The state is

``u, v, w`` [m/s] flight-path velocity at CR, ``p, q, r`` [rad/s], ``phi, theta,
psi`` [rad], ``x, y, z`` [m] NED position of CR (altitude ``H = -z``), and, with
``actuators=True``, the flap deflections ``de, da, dr`` [rad].

**Equations of motion (eqs. 2.12, 2.29, B.16-B.18).** With
:math:`\\nu = (V_K, \\Omega)` and the generalised mass matrix

.. math::

    \\mathcal M = \\begin{bmatrix} mE + \\rho F_{11} & -m\\tilde r_{CG} \\\\
                    m\\tilde r_{CG} & I + \\rho F_{22}\\end{bmatrix},\\quad
    F_{11} = \\mathcal V\\,\\mathrm{diag}(k_1, k_2, k_2),\\quad
    F_{22} = \\mathrm{diag}(0, k' I_{\\mathcal V}, k' I_{\\mathcal V})

(eq. 2.28; :math:`I_{\\mathcal V} = \\mathcal V (L^2 + D^2)/20` is the volume's moment of
inertia of the ellipsoid, :math:`F_{12} = F_{21} = 0` for a hull symmetric about CR),

.. math::

    \\mathcal M\\dot\\nu = \\begin{bmatrix} -m[\\Omega\\times V_K + \\Omega\\times(\\Omega\\times
    r_{CG})] \\\\ -\\Omega\\times(I\\Omega) - m r_{CG}\\times(\\Omega\\times V_K)\\end{bmatrix}
    + F^G + F^B + F^T + F^A(V_A, \\Omega),

with gravity :math:`F^G = m g T_{fg} e_z` at the CG, buoyancy
:math:`F^B = -\\rho g \\mathcal V T_{fg} e_z` at CB (eqs. 2.19-2.23), thrust along x at
``r_T`` (eqs. 2.24-2.25) and the airstream velocity :math:`V_A = V_K - V_W`
(wind ``V_W`` given in body axes as inputs, eq. 2.1). The apparent-mass terms due to
wind acceleration (eq. B.29-B.31) are not modelled.

**Mass with altitude (eqs. 2.16-2.18).** The helium mass is fixed; the gas is kept
at the ambient ISA pressure plus a constant overpressure ΔP (eq. 2.17) at ambient
temperature, so its volume changes with altitude and two air ballonets (fore and
aft, fixed shares) fill the rest of the hull. Mass, CG and inertia therefore
change with altitude: :math:`m(H) = m_{He} + m_B(H) + m_s`. The structural mass is
chosen so that the heaviness :math:`B/G` (``heaviness``) and the CG
(``x_cg``, ``z_cg``) hold at the reference altitude ``altitude`` (200 m, appendix A).

**Aerodynamics (appendix B.4).**

* Hull potential flow (B.19-B.24), slender-body form: per unit length
  :math:`dZ/dx = \\rho (k_2 - k_1) u_A\\,d[A(x)(w_A - qx)]/dx` and
  :math:`dY/dx = \\rho (k_2 - k_1) u_A\\,d[A(x)(v_A + rx)]/dx`, integrated from the
  fins' leading edge to the nose (B.33-B.35, Fig. B.4); integrated over the whole hull
  this is the Munk moment :math:`(k_2 - k_1)\\rho\\mathcal V u_A w_A`. Scaled by the
  hull-fin interference factor ``eta_k`` (B.4.4).
* Hull viscous flow: axial drag :math:`X = -\\tfrac12\\rho u_A|u_A| C_{D0}\\mathcal V^{2/3}`
  (B.36) and cross-flow drag :math:`dY, dZ = -\\tfrac12\\rho (v, w)\\sqrt{v^2 + w^2}
  C_{dc} 2r(x)\\,dx` of the local segment velocities (B.37-B.38) over the same interval.
* Fins, four in a "+" (B.39-B.48): each a lifting line at its aerodynamic centre with
  the local flow angle of :math:`V_A + \\Omega\\times r_f` plus the flap efficiency
  times the flap angle; normal force :math:`q_f S_f \\eta_f (c_{L\\alpha}\\sin\\alpha_e
  \\cos\\alpha_e + c_{dc}\\sin\\alpha_e|\\sin\\alpha_e|)`, axial force
  :math:`-q_f S_f (c_{D0} + c_{L\\alpha}^2\\sin^2\\alpha_e/(\\pi\\Lambda))`,
  :math:`c_{L\\alpha}` from the lifting-line (Helmbold) slope of the aspect ratio Λ;
  moments :math:`r_f\\times F_f` (pitch, yaw and the roll damping of B.44-B.46).
  Flap signs: positive ``de`` gives a nose-down, positive ``dr`` a nose-left and
  positive ``da`` a right-wing-down (positive) rolling moment.

**Observations (eqs. 2.30-2.34).** The accelerometers at ``r_CI`` measure the
specific force :math:`\\dot V_K + \\Omega\\times V_K + \\dot\\Omega\\times r_{CI} +
\\Omega\\times(\\Omega\\times r_{CI}) - g T_{fg} e_z` (at level rest ``az = -g``); the
nose-boom anemometer at ``r_CS`` measures :math:`V_K + \\Omega\\times r_{CS} - V_W`
(``u_A, v_A, w_A``); GPS gives the NED velocity :math:`T_{gf}(V_K + \\Omega\\times
r_{GPS})`; rates and Euler angles are measured directly (eqs. 2.31-2.32).

**Flap actuators (sect. 2.5.4).** With ``actuators=True`` the deflections follow
the pilot commands ``de_cmd, da_cmd, dr_cmd`` through first-order servos of time
constant ``T_servo``.

Defaults are Lotte's technical data of appendix A (length 15 m, thickness 4.6 m,
hull volume 107.42 m³, fin area 2.88 m², Ixx, Iyy, Izz, Ixz = 213, 3310, 3211, -88 kg·m²,
CG 0.45 m below CR, IMU at (0.11, 0, 1.88) m, nose-boom sensor at (8.13, 0, -0.2) m,
maximum thrust 120 N) with the study's nominal heaviness B/G = 0.98 (sect. 3.3.2).
The fin, ballonet and aerodynamic coefficients that appendix A does not give are
plausible values for a hull of this size; all are parameters of the model.

References
----------
Airship study (seed 000), chapter 2, appendix A, appendix B.1-B.4.
Lamb, H., *Hydrodynamics*, 6th ed., Cambridge 1932, §373 (ellipsoid inertia coefficients).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from aerosid.atmosphere import G0, R_AIR, isa
from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.factory import model_factory
from aerosid.models.linear import LinearModel
from aerosid.models.model import Model

__all__ = ["LOTTE", "TABLE_C2_INTERFERENCE", "airship", "airship_lateral", "airship_longitudinal",
           "lamb_factors", "lotte"]

R_HELIUM = 2077.1  # J/(kg K)
_N_QUAD = 16

BODY_STATES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "x", "y", "z")
#: SI unit of every signal of the airship models (states, inputs, outputs)
SIGNAL_UNITS: Mapping[str, str] = {
    **dict.fromkeys(("u", "v", "w", "u_A", "v_A", "w_A", "vn", "ve", "vd", "u_wind", "v_wind",
                     "w_wind"), "m/s"),
    **dict.fromkeys(("x", "y", "z", "H"), "m"),
    **dict.fromkeys(("p", "q", "r"), "rad/s"),
    **dict.fromkeys(("phi", "theta", "psi", "de", "da", "dr", "de_cmd", "da_cmd", "dr_cmd"),
                    "rad"), "sin_theta": "",
    **dict.fromkeys(("ax", "ay", "az"), "m/s^2"), "thrust": "N"}
#: SI units of the nonlinear model's parameters
PARAMETER_UNITS: Mapping[str, str] = {
    "heaviness": "", "x_cg": "m", "z_cg": "m", "x_cb": "m", "z_cb": "m", "x_T": "m", "z_T": "m",
    **dict.fromkeys(("Ixx", "Iyy", "Izz", "Ixz"), "kg*m^2"),
    **dict.fromkeys(("CD0_hull", "Cdc_hull", "eta_k", "CD0_fin", "Cdc_fin", "eta_f", "tau_de",
                     "tau_da", "tau_dr", "k1", "k2", "k_prime", "aspect_fin"), ""),
    "CLa_fin": "1/rad", "T_servo": "s"}
CONTROLS = ("de", "da", "dr")
WIND = ("u_wind", "v_wind", "w_wind")

LOTTE: Mapping[str, float] = {
    # geometry (appendix A; fin positions and ballonets assumed)
    "length": 15.0, "diameter": 4.6, "volume": 107.42, "fin_area": 2.88,
    "fin_span": 1.6, "x_fin": -5.9, "x_fin_le": -4.6, "r_fin": 2.0,
    "x_ballonet_fore": 3.0, "x_ballonet_aft": -3.0, "z_ballonet": 1.4,
    "ballonet_share_fore": 0.5,
}
"""Lotte geometry (appendix A, Fig. A.2) used by :func:`lotte`; lengths in m, areas in m²."""

LOTTE_PARAMETERS: Mapping[str, float] = {
    "heaviness": 0.98, "x_cg": 0.0, "z_cg": 0.45,
    "Ixx": 213.0, "Iyy": 3310.0, "Izz": 3211.0, "Ixz": -88.0,
    "x_cb": 0.0, "z_cb": 0.0, "x_T": -7.5, "z_T": 0.0,
    "CD0_hull": 0.03, "Cdc_hull": 0.5, "eta_k": 1.0,
    "CD0_fin": 0.01, "Cdc_fin": 1.2, "eta_f": 0.8,
    "tau_de": 0.5, "tau_da": 0.5, "tau_dr": 0.5, "T_servo": 0.15,
}
"""Default model parameters (mass data of appendix A, aerodynamic parameters of B.4)."""

TABLE_C2_INTERFERENCE: Mapping[str, float] = {"eta_f": 0.465, "eta_k": 0.689}
"""Hull-fin interference factors that reproduce the study's a priori model (Table C.2).

The study gives no values for the interference factors η_k (fins on the hull's potential
flow) and η_f (hull on the fins), only that they were fitted to wind-tunnel curves (B.4.4).
With these two fitted by least squares to the Table C.2 model column's Zw, Zq, Mw, Mq at
9.5 m/s, B/G 0.98 (Mw 0.108, Mq -0.632, Zw -0.36, Zq 3.59 for the printed 0.108, -0.620,
-0.390, 3.937; Mθ = -0.139 follows from the CG height alone) the linearised model has the
study's unstable longitudinal pendulum, +0.030 ± 0.214i for the printed +0.042 ± 0.2i.
The defaults (η_k = 1, η_f = 0.8) give a stable one, -0.070 ± 0.225i: the fins then damp
the pendulum more than the hull's Munk moment destabilises it.
"""


def lamb_factors(length: float, diameter: float) -> tuple[float, float, float]:
    """Lamb's inertia coefficients k1, k2, k' of a prolate ellipsoid (eqs. 2.28, B.19).

    With the eccentricity :math:`e = \\sqrt{1 - (D/L)^2}`,

    .. math::

        \\alpha_0 = \\frac{2(1 - e^2)}{e^3}\\Big(\\tfrac12\\ln\\frac{1 + e}{1 - e} - e\\Big),
        \\quad
        \\beta_0 = \\frac1{e^2} - \\frac{1 - e^2}{2e^3}\\ln\\frac{1 + e}{1 - e},

        k_1 = \\frac{\\alpha_0}{2 - \\alpha_0},\\quad k_2 = \\frac{\\beta_0}{2 - \\beta_0},\\quad
        k' = \\frac{e^4(\\beta_0 - \\alpha_0)}{(2 - e^2)[2e^2 - (2 - e^2)(\\beta_0 - \\alpha_0)]}.

    Parameters
    ----------
    length, diameter : float
        Length L and maximum diameter D [m] of the hull, L > D.

    Returns
    -------
    (k1, k2, k_prime) : tuple of float
        Axial, transverse and rotational apparent-mass factors.

    Examples
    --------
    >>> [round(k, 3) for k in lamb_factors(4.0, 1.0)]
    [0.082, 0.86, 0.608]
    """
    L, D = _positive(length, "length"), _positive(diameter, "diameter")
    if not L > D:
        raise ModelError(f"lamb_factors: a prolate hull needs length > diameter, got "
                         f"L = {L} m, D = {D} m")
    e = math.sqrt(1.0 - (D / L) ** 2)
    log = math.log((1.0 + e) / (1.0 - e))
    a0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log - e)
    b0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e**3) * log
    k1 = a0 / (2.0 - a0)
    k2 = b0 / (2.0 - b0)
    kp = e**4 * (b0 - a0) / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (b0 - a0)))
    return k1, k2, kp


def _positive(v, name) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ModelError(f"airship: {name} must be a number, got {v!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ModelError(f"airship: {name} must be positive and finite, got {v!r}")
    return x


def _skew(a, xp=jnp):
    return xp.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _point_inertia(r):
    return np.dot(r, r) * np.eye(3) - np.outer(r, r)


def _t_fg(phi, theta, psi, xp=jnp):
    """Direction cosine matrix geodetic -> body (eqs. 2.3-2.4)."""
    cf, sf, ct, st, cp, sp = (xp.cos(phi), xp.sin(phi), xp.cos(theta), xp.sin(theta),
                              xp.cos(psi), xp.sin(psi))
    return xp.array([
        [ct * cp, ct * sp, -st],
        [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
        [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]])


@model_factory
def airship(*, geometry: Mapping[str, float] | None = None,
            parameters: Mapping[str, float] | None = None,
            altitude: float = 200.0, ballonet_fraction: float = 0.15,
            overpressure: float = 300.0, r_CI=(0.11, 0.0, 1.88), r_CS=(8.13, 0.0, -0.2),
            r_GPS=(0.11, 0.0, 1.88), actuators: bool = False, ballonets: bool = True,
            name: str = "airship") -> Model:
    """Nonlinear 6-DoF airship model (airship study ch. 2, app. B; see the module docstring).

    Parameters
    ----------
    geometry : mapping, optional
        Overrides of :data:`LOTTE` (hull ``length``, ``diameter`` [m], ``volume`` [m³];
        ``fin_area`` [m²] per fin, ``fin_span`` [m] per fin, ``x_fin`` fin aerodynamic
        centre and ``x_fin_le`` fin leading edge [m] (negative: aft), ``r_fin`` [m] radius
        of the fin aerodynamic centre from the hull axis, ballonet centroids
        ``x_ballonet_fore``, ``x_ballonet_aft``, ``z_ballonet`` [m] and the fore ballonet's
        share of the ballonet air ``ballonet_share_fore``).
    parameters : mapping, optional
        Overrides of the model parameters: :data:`LOTTE_PARAMETERS` and the Munk factors
        ``k1``, ``k2``, ``k_prime`` (default: :func:`lamb_factors` of the hull), the fin
        lift slope ``CLa_fin`` [1/rad] (default: Helmbold's lifting-line slope) and the
        fin aspect ratio ``aspect_fin``.
    altitude : float
        Reference altitude H_ref [m] at which ``heaviness``, ``x_cg``, ``z_cg`` and the
        inertias hold (appendix A: 200 m).
    ballonet_fraction : float
        Share of the hull volume filled by the ballonets at ``altitude`` (0..1).
    overpressure : float
        Constant gas overpressure ΔP [Pa] (eq. 2.17).
    r_CI, r_CS, r_GPS : sequence of 3 float
        IMU, nose-boom anemometer and GPS antenna positions [m] w.r.t. CR (appendix A).
    actuators : bool
        Add first-order flap servos: states ``de, da, dr``, inputs ``de_cmd, da_cmd,
        dr_cmd``.
    ballonets : bool
        False freezes mass, CG, inertia and air density at ``altitude`` (no ISA variation).
    name : str

    Returns
    -------
    Model
        Inputs ``de, da, dr`` [rad] (or the commands), ``thrust`` [N], ``u_wind, v_wind,
        w_wind`` [m/s] (body axes); outputs ``u_A, v_A, w_A`` [m/s] (nose boom), ``p, q, r``
        [rad/s], ``phi, theta, psi`` [rad], ``ax, ay, az`` [m/s²] (IMU specific force),
        ``vn, ve, vd`` [m/s] (GPS), ``H`` [m], and with actuators ``de, da, dr``.
        ``metadata['generalised_mass']`` is the function ``(H, p) -> (M, m, r_CG, I, rho)``
        giving the 6x6 generalised mass matrix (rigid body + apparent masses), the mass
        [kg], CG [m], inertia about CR [kg·m²] and air density [kg/m³] at altitude H [m].
        ``f(t, x, u, p, xp=jax.numpy)`` and ``h`` (and ``generalised_mass``) compute with
        the array namespace ``xp``: NumPy evaluates the model without JAX, also on complex
        arrays given a namespace whose ``abs`` keeps the imaginary part a derivative
        (the complex-step derivatives of :func:`aerosid.analysis.airship.trim_sweep`).
    """
    geo = dict(LOTTE)
    unknown = set(geometry or {}) - set(geo)
    if unknown:
        raise ModelError(f"{name}: unknown geometry {sorted(unknown)}; known: {sorted(geo)}")
    geo.update({k: float(v) for k, v in (geometry or {}).items()})
    L, D, vol = (_positive(geo[k], k) for k in ("length", "diameter", "volume"))
    S_f, b_f = _positive(geo["fin_area"], "fin_area"), _positive(geo["fin_span"], "fin_span")
    if not 0.0 <= ballonet_fraction < 1.0:
        raise ModelError(f"{name}: ballonet_fraction must lie in [0, 1), got {ballonet_fraction}")
    if not -L / 2 < geo["x_fin_le"] < L / 2:
        raise ModelError(f"{name}: x_fin_le = {geo['x_fin_le']} m lies outside the hull")
    vectors = {}
    for key, v in (("r_CI", r_CI), ("r_CS", r_CS), ("r_GPS", r_GPS)):
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ModelError(f"{name}: {key} must be 3 finite numbers [m], got {v!r}")
        vectors[key] = a

    k1, k2, kp = lamb_factors(L, D)
    aspect = 2.0 * b_f**2 / (2.0 * S_f)  # a fin pair as one wing, hull gap ignored
    cla = 2.0 * math.pi * aspect / (2.0 + math.sqrt(aspect**2 + 4.0))
    params = {**LOTTE_PARAMETERS, "k1": k1, "k2": k2, "k_prime": kp, "CLa_fin": cla,
              "aspect_fin": aspect}
    unknown = set(parameters or {}) - set(params)
    if unknown:
        raise ModelError(f"{name}: unknown parameter(s) {sorted(unknown)}; known: "
                         f"{sorted(params)}")
    params.update({k: float(v) for k, v in (parameters or {}).items()})

    I_vol = vol * (L**2 + D**2) / 20.0          # volume moment of inertia [m^5]
    # hull radius profile on the integration interval [x_fin_le, L/2] (Gauss-Legendre)
    xg, wg = np.polynomial.legendre.leggauss(_N_QUAD)
    a_, b_ = geo["x_fin_le"], L / 2
    xq = 0.5 * (b_ - a_) * xg + 0.5 * (b_ + a_)
    wq = 0.5 * (b_ - a_) * wg
    ell = 1.0 - (2.0 * xq / L) ** 2
    r_q = 0.5 * D * np.sqrt(ell)
    A_q = np.pi * r_q**2
    dA_q = -2.0 * np.pi * D**2 * xq / L**2       # dA/dx of the ellipsoid
    # fins: position, normal, flap mixing (de, da, dr), roll lever sign
    xf, rf = geo["x_fin"], geo["r_fin"]
    fins = (  # r_f, normal n, (elevator, aileron, rudder) mixing of the flap angle
        ((xf, rf, 0.0), (0.0, 0.0, 1.0), (1.0, -1.0, 0.0)),    # right horizontal fin
        ((xf, -rf, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0)),    # left horizontal fin
        ((xf, 0.0, -rf), (0.0, 1.0, 0.0), (0.0, -1.0, -1.0)),  # upper vertical fin
        ((xf, 0.0, rf), (0.0, 1.0, 0.0), (0.0, 1.0, -1.0)),    # lower vertical fin
    )
    fin_r = np.array([f[0] for f in fins])
    fin_n = np.array([f[1] for f in fins])
    fin_mix = np.array([f[2] for f in fins])
    eps = 1e-6  # m/s: keeps the flow angles differentiable at rest
    ref = isa(float(altitude))
    p_gas_ref = float(ref.pressure) + overpressure
    m_he = p_gas_ref * (1.0 - ballonet_fraction) * vol / (R_HELIUM * float(ref.temperature))
    share = geo["ballonet_share_fore"]
    r_bf = np.array([geo["x_ballonet_fore"], 0.0, geo["z_ballonet"]])
    r_ba = np.array([geo["x_ballonet_aft"], 0.0, geo["z_ballonet"]])
    r_b = share * r_bf + (1.0 - share) * r_ba
    I_b = share * _point_inertia(r_bf) + (1.0 - share) * _point_inertia(r_ba)

    def ballonet_mass(temperature, pressure, xp):
        p_gas = pressure + overpressure
        v_he = m_he * R_HELIUM * temperature / p_gas
        return p_gas * xp.maximum(vol - v_he, 0.0) / (R_AIR * temperature)

    # the constants in NumPy: building the model compiles no JAX operation
    m_b_ref = ballonet_mass(float(ref.temperature), float(ref.pressure), np)
    rho_ref = float(ref.density)

    def mass_properties(H, p, xp):
        """Density, mass, CG and inertia about CR at altitude H (eqs. 2.16-2.18)."""
        m_ref = rho_ref * vol / p["heaviness"]
        r_ref = xp.stack([p["x_cg"], 0.0 * p["x_cg"], p["z_cg"]])
        I_ref = xp.array([[p["Ixx"], 0.0, p["Ixz"]], [0.0, p["Iyy"], 0.0],
                           [p["Ixz"], 0.0, p["Izz"]]])
        if not ballonets:
            return rho_ref, m_ref, r_ref, I_ref
        atm = isa(H)
        dm = ballonet_mass(atm.temperature, atm.pressure, xp) - m_b_ref
        m = m_ref + dm
        return atm.density, m, (m_ref * r_ref + dm * r_b) / m, I_ref + dm * I_b

    def aerodynamics(Va, Om, defl, rho, p, xp):
        """Hull (potential + viscous) and fin forces and moments about CR (app. B.4)."""
        ua, va, wa = Va[0], Va[1], Va[2]
        qq, rr = Om[1], Om[2]
        ks = p["k2"] - p["k1"]
        # potential flow, slender-body segments from the fins' leading edge to the nose
        vl, wl = va + rr * xq, wa - qq * xq
        dZp = rho * ks * ua * (dA_q * wl - A_q * qq)
        dYp = rho * ks * ua * (dA_q * vl + A_q * rr)
        # cross-flow drag of the same segments
        cross = xp.sqrt(vl**2 + wl**2 + eps**2)
        dYc = -0.5 * rho * p["Cdc_hull"] * 2.0 * r_q * vl * cross
        dZc = -0.5 * rho * p["Cdc_hull"] * 2.0 * r_q * wl * cross
        Yh = xp.sum(wq * (p["eta_k"] * dYp + dYc))
        Zh = xp.sum(wq * (p["eta_k"] * dZp + dZc))
        Mh = -xp.sum(wq * xq * (p["eta_k"] * dZp + dZc))
        Nh = xp.sum(wq * xq * (p["eta_k"] * dYp + dYc))
        Xh = -0.5 * rho * ua * xp.abs(ua) * p["CD0_hull"] * vol ** (2.0 / 3.0)
        F = xp.stack([Xh, Yh, Zh])
        Q = xp.stack([0.0 * Xh, Mh, Nh])
        # fins
        v_f = Va[None, :] + xp.cross(xp.broadcast_to(Om, fin_r.shape), fin_r)
        u_f = v_f[:, 0]
        vn = xp.sum(v_f * fin_n, axis=1)
        speed = xp.sqrt(u_f**2 + vn**2 + eps**2)
        sa, ca = vn / speed, u_f / speed
        flap = fin_mix @ xp.stack([p["tau_de"] * defl[0], p["tau_da"] * defl[1],
                                    p["tau_dr"] * defl[2]])
        se = sa * xp.cos(flap) + ca * xp.sin(flap)
        ce = ca * xp.cos(flap) - sa * xp.sin(flap)
        qf = 0.5 * rho * speed**2 * S_f
        normal = -qf * p["eta_f"] * (p["CLa_fin"] * se * ce + p["Cdc_fin"] * se * xp.abs(se))
        axial = -qf * (p["CD0_fin"] + p["CLa_fin"] ** 2 * se**2 / (math.pi * p["aspect_fin"]))
        F_f = normal[:, None] * fin_n + axial[:, None] * xp.array([1.0, 0.0, 0.0])
        return F + xp.sum(F_f, axis=0), Q + xp.sum(xp.cross(fin_r, F_f), axis=0)

    def generalised_mass(H, p, xp=jnp):
        """Generalised mass matrix (eq. 2.29, B.16 + 2.28), mass, CG, inertia and density."""
        rho, m, r_cg, I = mass_properties(H, p, xp)
        vol_r = rho * vol
        Mrb = xp.block([[m * xp.eye(3), -m * _skew(r_cg, xp)], [m * _skew(r_cg, xp), I]])
        MA = xp.diag(xp.stack([p["k1"] * vol_r, p["k2"] * vol_r, p["k2"] * vol_r,
                                 0.0 * vol_r, p["k_prime"] * rho * I_vol,
                                 p["k_prime"] * rho * I_vol]))
        return Mrb + MA, m, r_cg, I, rho

    def accelerations(x, u, p, xp):
        """ν̇ (eq. 2.29), plus the pieces the observation equations need."""
        V, Om = x[0:3], x[3:6]
        phi, theta, psi = x[6], x[7], x[8]
        defl = x[12:15] if actuators else u[0:3]
        thrust, wind = u[3], u[4:7]
        M_gen, m, r_cg, I, rho = generalised_mass(-x[11], p, xp)
        vol_r = rho * vol
        Tfg = _t_fg(phi, theta, psi, xp)
        g_b = Tfg[:, 2]
        r_cb = xp.stack([p["x_cb"], 0.0 * p["x_cb"], p["z_cb"]])
        r_T = xp.stack([p["x_T"], 0.0 * p["x_T"], p["z_T"]])
        F_G, F_B = m * G0 * g_b, -vol_r * G0 * g_b
        F_T = xp.stack([thrust, 0.0 * thrust, 0.0 * thrust])
        F_A, Q_A = aerodynamics(V - wind, Om, defl, rho, p, xp)
        dyn_F = -m * (xp.cross(Om, V) + xp.cross(Om, xp.cross(Om, r_cg)))
        dyn_Q = -xp.cross(Om, I @ Om) - m * xp.cross(r_cg, xp.cross(Om, V))
        rhs = xp.concatenate([
            dyn_F + F_G + F_B + F_T + F_A,
            dyn_Q + xp.cross(r_cg, F_G) + xp.cross(r_cb, F_B) + xp.cross(r_T, F_T) + Q_A])
        nudot = xp.linalg.solve(M_gen, rhs)
        return nudot, Tfg, defl, wind

    def f(t, x, u, p, xp=jnp):
        nudot, Tfg, _, _ = accelerations(x, u, p, xp)
        phi, theta = x[6], x[7]
        pp, qq, rr = x[3], x[4], x[5]
        sf, cf, tt, ct = xp.sin(phi), xp.cos(phi), xp.tan(theta), xp.cos(theta)
        euler = xp.stack([pp + (qq * sf + rr * cf) * tt, qq * cf - rr * sf,
                           (qq * sf + rr * cf) / ct])                      # eq. 2.14
        pos = Tfg.T @ x[0:3]                                                # eq. 2.15
        parts = [nudot, euler, pos]
        if actuators:
            parts.append((u[0:3] - x[12:15]) / p["T_servo"])
        return xp.concatenate(parts)

    def h(t, x, u, p, xp=jnp):
        nudot, Tfg, defl, wind = accelerations(x, u, p, xp)
        V, Om = x[0:3], x[3:6]
        Vdot, Omdot = nudot[0:3], nudot[3:6]
        r_ci, r_cs, r_gps = vectors["r_CI"], vectors["r_CS"], vectors["r_GPS"]
        acc = (Vdot + xp.cross(Om, V) + xp.cross(Omdot, r_ci)
               + xp.cross(Om, xp.cross(Om, r_ci)) - G0 * Tfg[:, 2])      # eq. 2.30
        air = V + xp.cross(Om, r_cs) - wind                                # eq. 2.34
        gps = Tfg.T @ (V + xp.cross(Om, r_gps))                            # eq. 2.33
        parts = [air, Om, x[6:9], acc, gps, -x[11:12]]
        if actuators:
            parts.append(defl)
        return xp.concatenate(parts)

    states = list(BODY_STATES) + (list(CONTROLS) if actuators else [])
    controls = [f"{c}_cmd" for c in CONTROLS] if actuators else list(CONTROLS)
    outputs = ["u_A", "v_A", "w_A", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az",
               "vn", "ve", "vd", "H"] + (list(CONTROLS) if actuators else [])
    return Model(
        states=states, inputs=[*controls, "thrust", *WIND], outputs=outputs,
        parameters=params, f=f, h=h, name=name,
        units={**{n: SIGNAL_UNITS[n] for n in (*states, *controls, "thrust", *WIND, *outputs)},
               **PARAMETER_UNITS},
        description="nonlinear airship flight mechanics (airship study ch. 2, app. B)",
        metadata={"geometry": geo, "altitude": float(altitude),
                  "ballonet_fraction": float(ballonet_fraction),
                  "overpressure": float(overpressure), "apparent_volume_inertia": I_vol,
                  "r_CI": tuple(map(float, r_CI)), "r_CS": tuple(map(float, r_CS)),
                  "r_GPS": tuple(map(float, r_GPS)), "actuators": actuators,
                  "generalised_mass": generalised_mass})


@model_factory
def lotte(**options) -> Model:
    """The research airship *Lotte* (appendix A defaults); keywords as :func:`airship`."""
    options.setdefault("name", "lotte")
    return airship(**options)


# ----------------------------------------------------------------- the study's linear models
LONGITUDINAL_NAMES = (("Xu", "Xw", "Xq", "Xth"), ("Zu", "Zw", "Zq", "Zth"),
                      ("Mu", "Mw", "Mq", "Mth"))
"""Derivative names of the longitudinal model's A rows u', w', q' (Table C.2), states
u, w, q, θ; the elevator column is ``X_de, Z_de, M_de``."""
LATERAL_NAMES = (("Yv", "Yp", "Yr", "Yphi"), ("Lv", "Lp", "Lr", "Lphi"),
                 ("Nv", "Np", "Nr", "Nphi"))
"""Derivative names of the lateral model's A rows v', p', r', states v, p, r, φ; the rudder
and aileron columns are ``Y_dr, L_dr, N_dr, Y_da, L_da, N_da``; ``phi_r`` is φ' per r."""


def airship_longitudinal(parameters: Mapping[str, float] | None = None, *, u0: float,
                         r_CS=(8.13, 0.0, -0.2), r_CI=(0.11, 0.0, 1.88), reduced: bool = False,
                         sin_theta: bool = False, name: str | None = None) -> LinearModel:
    """The airship study's longitudinal model (eqs. 3.8-3.11, 3.17-3.23; reduced 3.31, 6.5-6.6).

    States ``u, w, q, theta`` (``reduced``: surge decoupled, ``w, q, theta``), input ``de``
    and, with ``sin_theta``, the measured ``sin_theta`` = sin θ as a pseudo-input carrying
    the gravity terms ``Zth``, ``Mth`` (eq. 6.5; the constant part of sin θ and the
    attitude sensor's offset go into the state biases ``bx_w``, ``bx_q``). Outputs the
    nose-boom ``u_A`` (full model) and ``w_A`` at ``r_CS``, ``q``, ``theta`` and the IMU's
    kinematic vertical acceleration ``az`` at ``r_CI``: :math:`a_z = \\dot w - u_0 q -
    x_{CI}\\dot q` (the measured specific force less the gravity of the measured attitude).

    Parameters
    ----------
    parameters : mapping, optional
        Start values of the derivatives (:data:`LONGITUDINAL_NAMES` and ``X_de, Z_de,
        M_de``); missing ones start at 0.
    u0 : float
        Trim speed [m/s].
    r_CS, r_CI : sequence of 3 float
        Nose-boom and IMU positions [m] (appendix A).
    reduced, sin_theta : bool
    name : str, optional

    Returns
    -------
    LinearModel
    """
    start = dict(parameters or {})
    x_cs, _, z_cs = map(float, r_CS)
    x_ci, u0 = float(r_CI[0]), float(u0)
    rows = LONGITUDINAL_NAMES[1:] if reduced else LONGITUDINAL_NAMES
    states = ["w", "q", "theta"] if reduced else ["u", "w", "q", "theta"]
    cols = [1, 2, 3] if reduced else [0, 1, 2, 3]
    gravity = {"Zth", "Mth"} if sin_theta else set()
    A = [[0.0 if row[j] in gravity else row[j] for j in cols] for row in rows]
    A.append([0.0, 1.0, 0.0] if reduced else [0.0, 0.0, 1.0, 0.0])
    C = {("w_A", "w"): 1.0, ("w_A", "q"): -x_cs, ("q", "q"): 1.0, ("theta", "theta"): 1.0}
    outputs = ["w_A", "q", "theta", "az"]
    if not reduced:
        C.update({("u_A", "u"): 1.0, ("u_A", "q"): z_cs})
        outputs.insert(0, "u_A")
    inputs = ["de", "sin_theta"] if sin_theta else ["de"]
    B = {(s, "de"): f"{row[0][0]}_de" for s, row in zip(states, rows, strict=False)}
    if sin_theta:
        B.update({("w", "sin_theta"): "Zth", ("q", "sin_theta"): "Mth"})
    # a_z = w' - u0 q - x_CI q' (eqs. 3.19, 6.6)
    for k, s in enumerate(states[:-1]):
        zn, mn = LONGITUDINAL_NAMES[1][cols[k]], LONGITUDINAL_NAMES[2][cols[k]]
        C[("az", s)] = f"{zn} - {x_ci!r}*{mn}" + (f" - {u0!r}" if s == "q" else "")
    D = {("az", "de"): f"Z_de - {x_ci!r}*M_de"}
    theta_row = f"Zth - {x_ci!r}*Mth"
    if sin_theta:
        D[("az", "sin_theta")] = theta_row
    else:
        C[("az", "theta")] = theta_row
    bias = {"w": "bx_w", "q": "bx_q"} if sin_theta else None
    names = {e for row in A for e in row if isinstance(e, str)} | set(B.values())
    names |= set(bias.values()) if bias else set()
    units = {n: SIGNAL_UNITS[n] for n in (*states, *inputs, *outputs)}  # derivatives: derived
    return LinearModel(states=states, inputs=inputs, outputs=outputs, A=A, B=B, C=C, D=D,
                       state_bias=bias, parameters={n: float(start.get(n, 0.0))
                                                    for n in sorted(names)},
                       units=units, name=name or "airship longitudinal" + (
                           " (reduced, sin theta)" if reduced and sin_theta else
                           " (reduced)" if reduced else ""))


def airship_lateral(parameters: Mapping[str, float] | None = None, *, r_CS=(8.13, 0.0, -0.2),
                    name: str = "airship lateral-directional") -> LinearModel:
    """The airship study's lateral-directional model (eqs. 3.13-3.16, 3.24-3.27).

    States ``v, p, r, phi``, inputs ``dr, da``, outputs the nose-boom ``v_A`` at ``r_CS``,
    ``p``, ``r``, ``phi``; derivatives :data:`LATERAL_NAMES`, the control columns and
    ``phi_r`` (φ' per r, tan θ0 at the trim). Start values from ``parameters`` (else 0).
    """
    start = dict(parameters or {})
    x_cs, _, z_cs = map(float, r_CS)
    states = ["v", "p", "r", "phi"]
    A = [list(row) for row in LATERAL_NAMES] + [[0.0, 1.0, "phi_r", 0.0]]
    B = {(s, c): f"{row[0][0]}_{c}" for c in ("dr", "da")
         for s, row in zip(states, LATERAL_NAMES, strict=False)}
    C = {("v_A", "v"): 1.0, ("v_A", "r"): x_cs, ("v_A", "p"): -z_cs, ("p", "p"): 1.0,
         ("r", "r"): 1.0, ("phi", "phi"): 1.0}
    names = {e for row in A for e in row if isinstance(e, str)} | set(B.values())
    units = {n: SIGNAL_UNITS[n] for n in (*states, "dr", "da", "v_A")}   # derivatives: derived
    return LinearModel(states=states, inputs=["dr", "da"], outputs=["v_A", "p", "r", "phi"],
                       A=A, B=B, C=C, parameters={n: float(start.get(n, 0.0))
                                                  for n in sorted(names)},
                       units=units, name=name)
