r"""A gliding vehicle under an attitude-hold autopilot (the gliding-vehicle study's case).

The study (Kutluay et al. 2009) identifies the aerodynamics of an unpowered
vehicle from flight tests flown for design validation: the onboard automatic
flight control system (AFCS) holds the attitude, so the record is almost stripped
of the vehicle's own dynamics and the regressors (α and δe above all) move
together. This module gives a vehicle of that kind for seeded tests and the
``examples/glider`` case:

* :func:`glider` — the closed-loop 6-DoF model (:func:`~aerosid.models.library.rigid_body_6dof`
  rigid body, body axes FRD, Euler angles ZYX, NED; ISA density and speed of sound
  at the altitude state ``h``) whose surfaces are set by the AFCS,

  .. math::
     \delta_e &= \delta_{e,0} + k_\theta(\theta - \theta_c) + k_q q + \delta_{e,d},\\
     \delta_a &= -k_\phi(\phi - \phi_c) - k_p p + \delta_{a,d},\qquad
     \delta_r = k_r r + \delta_{r,d},

  with the attitude commands :math:`\theta_c, \phi_c` and surface disturbances
  :math:`\delta_{\cdot,d}` (AFCS activity outside the attitude loops, gust
  response) as inputs;
* the true aerodynamic model (:data:`GLIDER_TRUTH`), polynomial in the study's
  regressors (nondimensional rates :math:`\hat p = pb/2V` ..., δ² = δa² + δe² + δr²),
  so that every coefficient's truth is a set of Table 1 pool terms
  (:func:`true_terms`);
* :func:`simulate_glider` — a seeded flight: a long glide under the AFCS with a few
  attitude-command doublets and low-level coloured surface disturbances, the sensors
  sampled at 50 Hz with white noise, as the study's fig. 2.

The aerodynamic model (coefficients of stability-axis CD, CL and body-axis CY, Cl,
Cm, Cn)::

    CD = CD0 + CD_alpha2 alpha^2 + CD_delta2 delta2 + CD_mach mach
    CL = CL0 + CL_alpha alpha + CL_de de
    CY = CY_beta beta + CY_dr dr
    Cl = Cl_beta beta + Cl_p phat + Cl_r rhat + Cl_da da + Cl_dr dr
    Cm = Cm0 + Cm_alpha alpha + Cm_q qhat + Cm_de de
    Cn = Cn_beta beta + Cn_p phat + Cn_r rhat + Cn_da da + Cn_dr dr

The density enters through the coefficients: the rigid body evaluates its forces
with a reference density and the coefficients are scaled by :math:`\rho(h)/\rho_{ref}`
(the altitude reaches the coefficient function as a pseudo-control), so the
equations of motion are written once, in the library's rigid body.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy import optimize, signal

from aerosid.atmosphere import G0, isa
from aerosid.data import FlightData
from aerosid.errors import ModelError
from aerosid.models._jax import jax, jnp
from aerosid.models.factory import model_factory
from aerosid.models.library import rigid_body_6dof
from aerosid.models.model import Model

__all__ = [
    "GLIDER_TRUTH",
    "flight_record",
    "AttitudeHold",
    "GliderGeometry",
    "glider",
    "simulate_glider",
    "true_terms",
]

#: true aerodynamic coefficients of the glider (nondimensional, angles in rad)
GLIDER_TRUTH: Mapping[str, float] = MappingProxyType({
    "CD0": 0.025, "CD_alpha2": 1.2, "CD_delta2": 0.8, "CD_mach": 0.05,
    "CL0": 0.15, "CL_alpha": 5.2, "CL_de": 0.45,
    "CY_beta": -0.55, "CY_dr": 0.18,
    "Cl_beta": -0.07, "Cl_p": -0.42, "Cl_r": 0.09, "Cl_da": 0.13, "Cl_dr": 0.012,
    "Cm0": 0.03, "Cm_alpha": -0.85, "Cm_q": -14.0, "Cm_de": -1.3,
    "Cn_beta": 0.075, "Cn_p": -0.025, "Cn_r": -0.14, "Cn_da": -0.012, "Cn_dr": -0.075,
})

# coefficient -> ((parameter, regressor term), ...); 'const' is the static term
_TERMS = {
    "CD": (("CD0", "const"), ("CD_alpha2", "alpha^2"), ("CD_delta2", "delta2"),
           ("CD_mach", "mach")),
    "CL": (("CL0", "const"), ("CL_alpha", "alpha"), ("CL_de", "de")),
    "CY": (("CY_beta", "beta"), ("CY_dr", "dr")),
    "Cl": (("Cl_beta", "beta"), ("Cl_p", "phat"), ("Cl_r", "rhat"), ("Cl_da", "da"),
           ("Cl_dr", "dr")),
    "Cm": (("Cm0", "const"), ("Cm_alpha", "alpha"), ("Cm_q", "qhat"), ("Cm_de", "de")),
    "Cn": (("Cn_beta", "beta"), ("Cn_p", "phat"), ("Cn_r", "rhat"), ("Cn_da", "da"),
           ("Cn_dr", "dr")),
}

#: unit of a coefficient multiplying each regressor term (angles in rad; rates and Mach
#: nondimensional)
_TERM_UNITS = {"const": "", "alpha": "1/rad", "beta": "1/rad", "de": "1/rad", "da": "1/rad",
               "dr": "1/rad", "alpha^2": "1/rad^2", "delta2": "1/rad^2", "mach": "",
               "phat": "", "qhat": "", "rhat": ""}


def true_terms(parameters: Mapping[str, float] | None = None) -> dict[str, dict[str, float]]:
    """The true model of every coefficient as ``{coefficient: {term: value}}``.

    Terms are regressor names (``'alpha^2'``, ``'phat'``, ``'const'``); a coefficient
    without a static term gets ``'const': 0``.
    """
    p = dict(GLIDER_TRUTH)
    p.update(parameters or {})
    out = {}
    for coef, pairs in _TERMS.items():
        d = {term: float(p[name]) for name, term in pairs}
        d.setdefault("const", 0.0)
        out[coef] = d
    return out


@dataclass(frozen=True)
class GliderGeometry:
    """Mass, inertia [kg, kg·m²] and reference geometry [m², m] of the glider."""

    mass: float = 120.0
    Ixx: float = 12.0
    Iyy: float = 40.0
    Izz: float = 48.0
    Ixz: float = 0.0
    S: float = 0.8
    b: float = 2.6
    cbar: float = 0.32


@dataclass(frozen=True)
class AttitudeHold:
    """Gains of the attitude-hold AFCS [rad/rad, rad/(rad/s)]."""

    k_theta: float = 1.2
    k_q: float = 0.25
    k_phi: float = 1.0
    k_p: float = 0.12
    k_r: float = 0.3


_RHO_REF = 1.0


def _aero(air, c, p):
    """Body-axis coefficients (CX, CY, CZ, Cl, Cm, Cn) scaled by rho(h)/rho_ref."""
    a, b = air["alpha"], air["beta"]
    ph, qh, rh = air["p_hat"], air["q_hat"], air["r_hat"]
    de, da, dr = c["de"], c["da"], c["dr"]
    atm = isa(c["h"])
    mach = air["V"] / atm.speed_of_sound
    d2 = da * da + de * de + dr * dr
    CD = p["CD0"] + p["CD_alpha2"] * a * a + p["CD_delta2"] * d2 + p["CD_mach"] * mach
    CL = p["CL0"] + p["CL_alpha"] * a + p["CL_de"] * de
    CY = p["CY_beta"] * b + p["CY_dr"] * dr
    Cl = (p["Cl_beta"] * b + p["Cl_p"] * ph + p["Cl_r"] * rh + p["Cl_da"] * da
          + p["Cl_dr"] * dr)
    Cm = p["Cm0"] + p["Cm_alpha"] * a + p["Cm_q"] * qh + p["Cm_de"] * de
    Cn = (p["Cn_beta"] * b + p["Cn_p"] * ph + p["Cn_r"] * rh + p["Cn_da"] * da
          + p["Cn_dr"] * dr)
    ca, sa = jnp.cos(a), jnp.sin(a)
    scale = atm.density / _RHO_REF
    return tuple(scale * v for v in (-CD * ca + CL * sa, CY, -CD * sa - CL * ca, Cl, Cm, Cn))


def _rigid_body(geometry: GliderGeometry, parameters) -> Model:
    g = geometry
    return rigid_body_6dof(coefficients=_aero, parameters=parameters,
                           controls=("de", "da", "dr", "h"), mass=g.mass,
                           inertia=(g.Ixx, g.Iyy, g.Izz, g.Ixz), S=g.S, b=g.b, cbar=g.cbar,
                           rho=_RHO_REF)


def _trim(body: Model, V: float, h: float) -> tuple[float, float, float]:
    """Steady wings-level glide at airspeed V: (alpha, theta, de)."""
    p = dict(body.parameters)

    @jax.jit
    def steady(z):
        alpha, theta, de = z[0], z[1], z[2]
        x = jnp.stack([V * jnp.cos(alpha), 0.0, V * jnp.sin(alpha), 0.0, 0.0, 0.0, 0.0, theta,
                       0.0])
        xdot = body.f(0.0, x, jnp.stack([de, 0.0, 0.0, h, 0.0]), p)
        return jnp.stack([xdot[0], xdot[2], xdot[4]])

    def residual(z):
        return np.asarray(steady(jnp.asarray(z, dtype=jnp.float64)))

    sol, _, ok, msg = optimize.fsolve(residual, [0.05, -0.05, 0.0], full_output=True,
                                      xtol=1e-12)
    if ok != 1:
        raise ModelError(f"glider: no steady glide at V = {V} m/s, h = {h} m ({msg})")
    return float(sol[0]), float(sol[1]), float(sol[2])


@model_factory
def glider(
    *,
    V0: float = 80.0,
    h0: float = 3000.0,
    geometry: GliderGeometry | None = None,
    afcs: AttitudeHold | None = None,
    parameters: Mapping[str, float] | None = None,
) -> Model:
    """The gliding vehicle with its attitude-hold autopilot, trimmed at (V0, h0).

    Parameters
    ----------
    V0 : float
        Trim airspeed [m/s].
    h0 : float
        Trim altitude [m] (ISA).
    geometry : GliderGeometry, optional
    afcs : AttitudeHold, optional
        Autopilot gains.
    parameters : mapping, optional
        Aerodynamic coefficients overriding :data:`GLIDER_TRUTH`.

    Returns
    -------
    Model
        States u, v, w [m/s], p, q, r [rad/s], phi, theta, psi [rad], h [m]; inputs
        ``theta_cmd``, ``phi_cmd`` [rad] and the surface disturbances ``de_d``,
        ``da_d``, ``dr_d`` [rad]; outputs V, alpha, beta, p, q, r, phi, theta, psi,
        ax, ay, az [m/s²] (specific force at the c.g.), de, da, dr [rad], mach, qbar
        [Pa], h [m]. ``metadata`` holds the trim state ``x0``, ``theta_trim``,
        ``de_trim`` and the geometry.
    """
    geometry = geometry or GliderGeometry()
    afcs = afcs or AttitudeHold()
    p = dict(GLIDER_TRUTH)
    unknown = set(parameters or {}) - set(p)
    if unknown:
        raise ModelError(f"glider: unknown aerodynamic parameter(s) {sorted(unknown)}")
    p.update(parameters or {})
    body = _rigid_body(geometry, p)
    alpha0, theta0, de0 = _trim(body, V0, h0)
    k = afcs

    def surfaces(x, u):
        de = de0 + k.k_theta * (x[7] - u[0]) + k.k_q * x[4] + u[2]
        da = -k.k_phi * (x[6] - u[1]) - k.k_p * x[3] + u[3]
        dr = k.k_r * x[5] + u[4]
        return de, da, dr

    def body_inputs(x, u):
        de, da, dr = surfaces(x, u)
        return jnp.stack([de, da, dr, x[9], 0.0])

    def f(t, x, u, pp):
        xdot = body.f(t, x[:9], body_inputs(x, u), pp)
        sphi, cphi = jnp.sin(x[6]), jnp.cos(x[6])
        sth, cth = jnp.sin(x[7]), jnp.cos(x[7])
        hdot = x[0] * sth - x[1] * sphi * cth - x[2] * cphi * cth
        return jnp.concatenate([xdot, hdot[None]])

    def h(t, x, u, pp):
        ui = body_inputs(x, u)
        y = body.h(t, x[:9], ui, pp)
        atm = isa(x[9])
        V = y[0]
        return jnp.concatenate([y, ui[:3], jnp.stack([V / atm.speed_of_sound,
                                                      0.5 * atm.density * V * V, x[9]])])

    x0 = np.array([V0 * np.cos(alpha0), 0.0, V0 * np.sin(alpha0), 0.0, 0.0, 0.0, 0.0, theta0,
                   0.0, h0])
    return Model(
        states=["u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "h"],
        inputs=["theta_cmd", "phi_cmd", "de_d", "da_d", "dr_d"],
        outputs=["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az",
                 "de", "da", "dr", "mach", "qbar", "h"],
        parameters=p, f=f, h=h, name="glider",
        units={**dict.fromkeys(("u", "v", "w"), "m/s"), "h": "m",
               **dict.fromkeys(("theta_cmd", "phi_cmd", "de_d", "da_d", "dr_d"), "rad"),
               **_UNITS,
               **{name: _TERM_UNITS[term] for terms in _TERMS.values() for name, term in terms}},
        description="gliding vehicle, 6-DoF rigid body with attitude-hold AFCS (AIAA 2009-5724)",
        metadata={"x0": x0, "theta_trim": theta0, "de_trim": de0, "alpha_trim": alpha0,
                  "geometry": geometry, "afcs": afcs},
    )


#: sensor noise standard deviations of :func:`simulate_glider` (SI units, rad)
SENSOR_NOISE: Mapping[str, float] = MappingProxyType({
    "V": 0.1, "alpha": 2e-4, "beta": 2e-4, "p": 2e-4, "q": 2e-4, "r": 2e-4, "phi": 2e-4,
    "theta": 2e-4, "psi": 2e-4, "ax": 0.02, "ay": 0.02, "az": 0.02, "de": 1e-4, "da": 1e-4,
    "dr": 1e-4, "mach": 3e-4, "qbar": 5.0, "h": 0.5,
})

_UNITS = {"V": "m/s", "alpha": "rad", "beta": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
          "phi": "rad", "theta": "rad", "psi": "rad", "ax": "m/s^2", "ay": "m/s^2",
          "az": "m/s^2", "de": "rad", "da": "rad", "dr": "rad", "mach": "", "qbar": "Pa",
          "h": "m"}


def _doublets(t, times, amplitude, width):
    out = np.zeros_like(t)
    for t0 in times:
        out += amplitude * ((t >= t0) & (t < t0 + width))
        out -= amplitude * ((t >= t0 + width) & (t < t0 + 2 * width))
    return out


def simulate_glider(
    *,
    seed: int = 0,
    duration: float = 150.0,
    rate_hz: float = 50.0,
    disturbance: float = 0.004,
    model: Model | None = None,
    noise: bool = True,
    oversample: int = 4,
) -> FlightData:
    """A seeded glide under the AFCS with attitude-command doublets (study's fig. 2).

    Parameters
    ----------
    seed : int
        Seed of the disturbances and sensor noise.
    duration : float
        Record length [s].
    rate_hz : float
        Sample rate [Hz].
    disturbance : float
        RMS of the coloured (0.1–1.5 Hz band-limited) surface disturbances [rad].
    model : Model, optional
        A :func:`glider` model (default: ``glider()``).
    noise : bool
        Add white sensor noise (:data:`SENSOR_NOISE`).
    oversample : int
        The flight is integrated at ``oversample * rate_hz`` and sampled at ``rate_hz``,
        as sensors sample continuous physics. Integrating on the sample grid itself
        (``oversample=1``) holds the inputs linear between samples, which low-passes the
        surface deflections that drive the moments by sinc²(f Δt) (0.3 % at 1.5 Hz and
        50 Hz): the moment coefficients of Fourier-differentiated rates are then biased
        by up to about one standard error against the sampled surfaces (forces,
        algebraic at the samples, are not); 4 makes that 16 times smaller.

    Returns
    -------
    FlightData
        Channels V, alpha, beta, p, q, r, phi, theta, psi, ax, ay, az, de, da, dr,
        mach, qbar, h (SI units, rad); ``metadata['truth']`` holds
        :func:`true_terms`, ``metadata['geometry']`` the geometry.
    """
    from scipy.interpolate import CubicSpline

    from aerosid.models.simulate import simulate

    model = model or glider()
    if int(oversample) != oversample or oversample < 1:
        raise ModelError(f"simulate_glider: oversample must be a positive integer, got "
                         f"{oversample!r}")
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration * rate_hz) + 1) / rate_hz
    fine = np.arange((t.size - 1) * int(oversample) + 1) / (rate_hz * oversample)
    th0 = float(model.metadata["theta_trim"])
    # attitude-command doublets: pitch in the first part, roll later, as separate test runs
    # (the AFCS shapes its commands: 0.8 Hz low-pass, so the surfaces move smoothly)
    bc, ac = signal.butter(2, 0.8, fs=rate_hz * oversample)
    theta_cmd = th0 + signal.filtfilt(bc, ac, _doublets(
        fine, np.arange(10.0, duration - 10, 30.0), np.radians(1.5), 1.5))
    phi_cmd = signal.filtfilt(bc, ac, _doublets(fine, np.arange(25.0, duration - 10, 30.0),
                                                np.radians(4.0), 2.0))
    b, a = signal.butter(4, [0.1, 1.5], btype="band", fs=rate_hz)
    dist = signal.filtfilt(b, a, rng.standard_normal((t.size, 3)), axis=0)
    dist *= disturbance / dist.std(axis=0)
    u = np.column_stack([theta_cmd, phi_cmd, CubicSpline(t, dist, axis=0)(fine)])
    _, y = simulate(model, fine, u, x0=model.metadata["x0"])
    y = np.asarray(y)[:: int(oversample)]
    if not np.isfinite(y).all():
        raise ModelError("simulate_glider: the simulation diverged")
    if noise:
        sd = np.array([SENSOR_NOISE[n] for n in model.outputs])
        y = y + sd * rng.standard_normal(y.shape)
    channels = {n: y[:, i] for i, n in enumerate(model.outputs)}
    return FlightData.from_arrays(
        t, channels, units={n: _UNITS[n] for n in model.outputs},
        metadata={"source": f"simulate_glider(seed={seed})",
                  "truth": true_terms(model.parameters), "geometry": model.metadata["geometry"],
                  "gravity": G0})


#: channels of :func:`flight_record` besides the body velocities u, v, w
_RECORD = ("p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de", "da", "dr", "h")


def flight_record(data: FlightData) -> FlightData:
    """A :func:`simulate_glider` record as an INS/GPS would give it: no air data.

    V, α, β become the body velocities u = V cos α cos β, v = V sin β,
    w = V sin α cos β [m/s]; Mach and q̄ are dropped (the study's chain computes
    them: pipeline steps ``air_data`` and ``flow_conditions``).

    Parameters
    ----------
    data : FlightData
        From :func:`simulate_glider`.

    Returns
    -------
    FlightData
        Channels u, v, w, p, q, r, phi, theta, psi, ax, ay, az, de, da, dr, h.
    """
    V, a, b = (np.asarray(data[c]) for c in ("V", "alpha", "beta"))
    body = {"u": V * np.cos(a) * np.cos(b), "v": V * np.sin(b), "w": V * np.sin(a) * np.cos(b)}
    return FlightData.from_arrays(
        data.time, {**body, **{c: np.asarray(data[c]) for c in _RECORD}},
        units={**dict.fromkeys(body, "m/s"), **{c: _UNITS[c] for c in _RECORD}},
        metadata={"source": data.metadata.get("source", "simulate_glider")})
