"""Dimensional stability/control derivatives ↔ nondimensional aerodynamic coefficients.

**Aircraft** (body axes FRD, small angles). A force or moment derivative is the
dynamic pressure times reference area (and length, for moments) times the
coefficient derivative times the normalisation of the motion variable:

.. math::
    \\frac{\\partial F}{\\partial x} = \\bar q S\\, \\ell_F\\, n_x\\, C_{F_x},
    \\qquad \\bar q = \\tfrac12 \\rho V^2,

with :math:`\\ell_F = 1` for X, Y, Z, :math:`\\bar c` for M and :math:`b` for L, N,
and :math:`n_x = 1/V` for the velocities u, v, w (so that :math:`C_{Z_w}` is
:math:`C_{Z_\\alpha}` and :math:`C_{Y_v}` is :math:`C_{Y_\\beta}`),
:math:`n_x = \\ell_r/V` for the rates (:math:`\\ell_r = \\bar c/2` for q and
:math:`b/2` for p, r, i.e. :math:`\\hat q = q\\bar c/2V`, :math:`\\hat p = pb/2V`),
:math:`n_x = \\ell_r/V` for :math:`\\dot\\alpha` and 1 for α, β and the controls.
The stability derivatives of the state-space model are those divided by the mass
(X, Y, Z) or the moment of inertia (L: :math:`I_x`, M: :math:`I_y`, N:
:math:`I_z`), e.g. :math:`Z_w = \\bar q S C_{Z_\\alpha}/(mV)`,
:math:`M_q = \\bar q S \\bar c^2 C_{m_q}/(2 I_y V)`. The u-derivative
coefficient here is the derivative of the *force* coefficient at constant
:math:`\\bar q S`, i.e. it contains the :math:`2C_{X_0}` term of the classical
:math:`X_u = \\bar q S (C_{X_u} + 2C_{X_0})/(mV)`.

**Airships** (airship study sect. 3.2 and appendix B). The flight-determined
stability derivatives :math:`A, B` relate to the force/moment derivatives
:math:`A', B'` through the mass matrix with the apparent masses and inertias
(Munk factors :math:`X_{\\dot u}, Z_{\\dot w}, M_{\\dot q}, ...`) and the CG offset
:math:`z_{CG}` below the reference centre (eqs. B.64-B.65, Tables B.3-B.4):

.. math:: A' - K = M' A, \\qquad B' = M' B,

where :math:`K` holds the motion terms (:math:`m u_0`, :math:`-m w_0`,
:math:`-m z_{CG} w_0`, ...). The aerodynamic coefficients then follow with the
reference area :math:`\\mathcal V^{2/3}` (hull volume :math:`\\mathcal V`),
reference length :math:`l_R` and rates made nondimensional by :math:`l_R/u_0`
(eqs. B.60-B.63), e.g. :math:`C_{Z_\\alpha} = 2Z_{,w}/(\\rho u_0 \\mathcal V^{2/3})`,
:math:`C_{m_q} = 2M_{,q}/(\\rho u_0 \\mathcal V^{2/3} l_R^2)`.

References
----------
Airship study, appendix B.5-B.6, Tables B.3 and B.4.
Klein, V., Morelli, E. A., *Aircraft System Identification*, AIAA 2006, ch. 3.
Etkin, B., Reid, L. D., *Dynamics of Flight*, 3rd ed., Wiley 1996, Tables 4.4-4.5.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from aerosid.errors import ModelError

__all__ = [
    "AirshipMass",
    "FlightCondition",
    "MassProperties",
    "Reference",
    "airship_force_derivatives",
    "airship_stability_derivatives",
    "coefficient_scale",
    "to_dimensional",
    "to_nondimensional",
]


def _pos(x, name) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a number, got {x!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ModelError(f"{name} must be positive and finite, got {x!r}")
    return v


def _fin(x, name) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a number, got {x!r}") from None
    if not math.isfinite(v):
        raise ModelError(f"{name} must be finite, got {x!r}")
    return v


@dataclass(frozen=True, kw_only=True)
class FlightCondition:
    """Reference flight condition: true airspeed ``airspeed`` [m/s], density ``density`` [kg/m³]."""

    airspeed: float
    density: float

    def __post_init__(self):
        _pos(self.airspeed, "airspeed")
        _pos(self.density, "density")

    @property
    def dynamic_pressure(self) -> float:
        """:math:`\\bar q = \\rho V^2/2` [Pa]."""
        return 0.5 * self.density * self.airspeed**2


@dataclass(frozen=True, kw_only=True)
class Reference:
    """Reference geometry of the nondimensionalisation.

    Parameters
    ----------
    area : float
        Reference area :math:`S` [m²] (wing area; airship: :math:`\\mathcal V^{2/3}`).
    length_lon, length_lat : float
        Moment reference lengths [m]: pitch (:math:`\\bar c`), roll/yaw (:math:`b`).
    rate_length_lon, rate_length_lat : float
        Rate normalisation lengths [m]: :math:`\\hat q = q\\,\\ell/V` (aircraft
        :math:`\\bar c/2`, :math:`b/2`; airship :math:`l_R`).
    """

    area: float
    length_lon: float
    length_lat: float
    rate_length_lon: float
    rate_length_lat: float

    def __post_init__(self):
        for n in ("area", "length_lon", "length_lat", "rate_length_lon", "rate_length_lat"):
            _pos(getattr(self, n), n)

    @classmethod
    def aircraft(cls, *, area: float, chord: float, span: float) -> Reference:
        """Wing area S [m²], mean aerodynamic chord c̄ [m], span b [m]."""
        return cls(area=area, length_lon=chord, length_lat=span,
                   rate_length_lon=_pos(chord, "chord") / 2, rate_length_lat=_pos(span, "span") / 2)

    @classmethod
    def airship(cls, *, volume: float, length: float) -> Reference:
        """Hull volume 𝒱 [m³] (area 𝒱^{2/3}) and reference length l_R [m] (airship study B.60)."""
        v = _pos(volume, "volume")
        return cls(area=v ** (2.0 / 3.0), length_lon=length, length_lat=length,
                   rate_length_lon=length, rate_length_lat=length)


@dataclass(frozen=True, kw_only=True)
class MassProperties:
    """Mass [kg] and principal moments of inertia [kg·m²] for mass-normalised derivatives."""

    mass: float
    Ixx: float
    Iyy: float
    Izz: float

    def __post_init__(self):
        for n in ("mass", "Ixx", "Iyy", "Izz"):
            _pos(getattr(self, n), n)

    def of_axis(self, axis: str) -> float:
        return {"X": self.mass, "Y": self.mass, "Z": self.mass,
                "L": self.Ixx, "M": self.Iyy, "N": self.Izz}[axis]


# ---------------------------------------------------------------------------- naming tables
_AXES = {"X": "CX", "Y": "CY", "Z": "CZ", "L": "Cl", "M": "Cm", "N": "Cn"}
_COEF_AXES = {v: k for k, v in _AXES.items()}
# motion variable -> (kind of normalisation, coefficient variable name)
_VARIABLES = {
    "u": ("velocity", "u"), "v": ("velocity", "beta"), "w": ("velocity", "alpha"),
    "alpha": ("angle", "alpha"), "beta": ("angle", "beta"),
    "p": ("rate_lat", "p"), "q": ("rate_lon", "q"), "r": ("rate_lat", "r"),
    "alphadot": ("rate_lon", "alphadot"), "wdot": ("rate_lon_velocity", "alphadot"),
    "betadot": ("rate_lat", "betadot"), "vdot": ("rate_lat_velocity", "betadot"),
}
_VELOCITY_FORM = {"alpha": "w", "beta": "v", "alphadot": "wdot", "betadot": "vdot"}


def _split_derivative(name: str) -> tuple[str, str]:
    if not isinstance(name, str) or len(name) < 2 or name[0] not in _AXES:
        raise ModelError(
            f"derivative name {name!r} must start with X, Y, Z, L, M or N followed by the "
            "variable (Zw, Mq, Lp, Nbeta, Mde)")
    var = name[1:].lstrip("_,")
    if not var:
        raise ModelError(f"derivative name {name!r} has no variable")
    return name[0], var


def _split_coefficient(name: str) -> tuple[str, str]:
    head, sep, var = name.partition("_")
    if not sep or head not in _COEF_AXES or not var:
        raise ModelError(
            f"coefficient name {name!r} must look like CX_u, CZ_alpha, Cm_q, Cl_p, Cn_dr")
    return _COEF_AXES[head], var


def _variable_kind(var: str) -> tuple[str, str]:
    if var in _VARIABLES:
        return _VARIABLES[var]
    if var.startswith("d") or var.startswith("delta"):
        return "control", var
    raise ModelError(
        f"unknown motion variable {var!r}; use u, v, w, alpha, beta, p, q, r, alphadot, "
        "wdot or a control name starting with 'd' (de, da, dr, dT)")


def coefficient_scale(derivative: str, *, condition: FlightCondition, reference: Reference,
                      mass: MassProperties | None = None) -> tuple[str, float]:
    """Coefficient name and factor :math:`k` with ``derivative = k * coefficient``.

    Parameters
    ----------
    derivative : str
        ``'Zw'``, ``'Mq'``, ``'Lp'``, ``'Nbeta'``, ``'Mde'`` ...
    condition : FlightCondition
    reference : Reference
    mass : MassProperties, optional
        Divide by mass/inertia (mass-normalised stability derivatives, aircraft);
        without it the derivative is a force/moment derivative (N per unit, airships).

    Returns
    -------
    (str, float)
        E.g. ``('CZ_alpha', qbar*S/(m*V))`` for ``'Zw'`` with ``mass``.
    """
    axis, var = _split_derivative(derivative)
    kind, cvar = _variable_kind(var)
    V = condition.airspeed
    k = condition.dynamic_pressure * reference.area
    k *= {"X": 1.0, "Y": 1.0, "Z": 1.0, "M": reference.length_lon,
          "L": reference.length_lat, "N": reference.length_lat}[axis]
    k *= {
        "velocity": 1.0 / V, "angle": 1.0, "control": 1.0,
        "rate_lon": reference.rate_length_lon / V, "rate_lat": reference.rate_length_lat / V,
        "rate_lon_velocity": reference.rate_length_lon / V**2,
        "rate_lat_velocity": reference.rate_length_lat / V**2,
    }[kind]
    if mass is not None:
        k /= mass.of_axis(axis)
    return f"{_AXES[axis]}_{cvar}", k


def to_nondimensional(derivatives: Mapping[str, float], *, condition: FlightCondition,
                      reference: Reference, mass: MassProperties | None = None) -> dict[str, float]:
    """Nondimensional coefficients from dimensional derivatives.

    Examples
    --------
    >>> fc = FlightCondition(airspeed=100.0, density=1.0)
    >>> ref = Reference.aircraft(area=30.0, chord=2.0, span=15.0)
    >>> mp = MassProperties(mass=7000.0, Ixx=3e4, Iyy=6e4, Izz=8e4)
    >>> c = to_nondimensional({"Mq": -1.5}, condition=fc, reference=ref, mass=mp)
    >>> round(c["Cm_q"], 3)
    -15.0
    """
    out = {}
    for name, value in derivatives.items():
        coef, k = coefficient_scale(name, condition=condition, reference=reference, mass=mass)
        if coef in out:
            raise ModelError(f"derivatives give coefficient {coef!r} twice (e.g. Zw and Zalpha)")
        out[coef] = _fin(value, f"derivatives[{name!r}]") / k
    return out


def to_dimensional(coefficients: Mapping[str, float], *, condition: FlightCondition,
                   reference: Reference, mass: MassProperties | None = None,
                   velocity_form: bool = True) -> dict[str, float]:
    """Dimensional derivatives from coefficients (inverse of :func:`to_nondimensional`).

    Parameters
    ----------
    coefficients : mapping
        ``'CZ_alpha'``, ``'Cm_q'``, ``'Cl_p'``, ``'Cn_dr'`` ... -> value.
    velocity_form : bool, default True
        Name α, β derivatives by the velocities (``Zw``, ``Yv``; per m/s);
        False gives ``Zalpha``, ``Ybeta`` (per rad).
    """
    out = {}
    for name, value in coefficients.items():
        axis, cvar = _split_coefficient(name)
        var = _VELOCITY_FORM.get(cvar, cvar) if velocity_form else cvar
        deriv = f"{axis}{var}"
        coef, k = coefficient_scale(deriv, condition=condition, reference=reference, mass=mass)
        out[deriv] = _fin(value, f"coefficients[{name!r}]") * k
    return out


# ---------------------------------------------------------------------------- airships
@dataclass(frozen=True, kw_only=True)
class AirshipMass:
    """Airship mass properties with apparent masses and inertias (airship study Table B.3).

    Parameters
    ----------
    mass : float
        Mass :math:`m` [kg] (structure, gas and ballast).
    Ixx, Iyy, Izz : float
        Moments of inertia about the reference centre [kg·m²].
    Ixz : float
        Product of inertia [kg·m²], entering :math:`M'_{lat}` as in Table B.3.
    z_cg : float
        CG below the reference (buoyancy) centre, FRD z [m] (positive down).
    X_udot, Y_vdot, Z_wdot : float
        Apparent-mass derivatives [kg] (negative: they add to the mass).
    L_pdot, M_qdot, N_rdot : float
        Apparent-inertia derivatives [kg·m²] (negative).
    """

    mass: float
    Ixx: float
    Iyy: float
    Izz: float
    Ixz: float = 0.0
    z_cg: float = 0.0
    X_udot: float = 0.0
    Y_vdot: float = 0.0
    Z_wdot: float = 0.0
    L_pdot: float = 0.0
    M_qdot: float = 0.0
    N_rdot: float = 0.0

    def __post_init__(self):
        for n in ("mass", "Ixx", "Iyy", "Izz"):
            _pos(getattr(self, n), n)
        for n in ("Ixz", "z_cg", "X_udot", "Y_vdot", "Z_wdot", "L_pdot", "M_qdot", "N_rdot"):
            _fin(getattr(self, n), n)

    def matrix(self, subsystem: str) -> np.ndarray:
        """:math:`M'_{lon}` (states u, w, q, θ) or :math:`M'_{lat}` (v, p, r, φ), shape (4, 4)."""
        m, mz = self.mass, self.mass * self.z_cg
        if subsystem == "longitudinal":
            return np.array([[m - self.X_udot, 0.0, mz, 0.0],
                             [0.0, m - self.Z_wdot, 0.0, 0.0],
                             [mz, 0.0, self.Iyy - self.M_qdot, 0.0],
                             [0.0, 0.0, 0.0, 1.0]])
        if subsystem == "lateral":
            return np.array([[m - self.Y_vdot, -mz, 0.0, 0.0],
                             [-mz, self.Ixx - self.L_pdot, self.Ixz, 0.0],
                             [0.0, self.Ixz, self.Izz - self.N_rdot, 0.0],
                             [0.0, 0.0, 0.0, 1.0]])
        raise ModelError(f"subsystem must be 'longitudinal' or 'lateral', got {subsystem!r}")

    def motion_terms(self, subsystem: str, *, u0: float, w0: float = 0.0) -> np.ndarray:
        """Kinematic terms :math:`K` of :math:`A' = M'A + K` (Table B.3), shape (4, 4)."""
        m, mz = self.mass, self.mass * self.z_cg
        K = np.zeros((4, 4))
        if subsystem == "longitudinal":
            K[0, 2], K[1, 2], K[2, 2] = -m * w0, m * u0, -mz * w0
        elif subsystem == "lateral":
            K[0, 1], K[0, 2], K[1, 1], K[1, 2] = m * w0, -m * u0, -mz * w0, mz * u0
        else:
            raise ModelError(f"subsystem must be 'longitudinal' or 'lateral', got {subsystem!r}")
        return K


def _four(A, B, name_a="A", name_b="B"):
    a = np.asarray(A, dtype=np.float64)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise ModelError(f"{name_a} must be a finite 4x4 matrix (u, w, q, θ or v, p, r, φ), "
                         f"got shape {a.shape}")
    if B is None:
        return a, None
    b = np.asarray(B, dtype=np.float64)
    if b.ndim == 1:
        b = b[:, None]
    if b.ndim != 2 or b.shape[0] != 4 or not np.all(np.isfinite(b)):
        raise ModelError(f"{name_b} must be finite with 4 rows, got shape {b.shape}")
    return a, b


def airship_force_derivatives(A, B=None, *, mass: AirshipMass, u0: float, w0: float = 0.0,
                              subsystem: str = "longitudinal"):
    """Force/moment derivatives :math:`A'` (without motion terms), :math:`B'` from A, B.

    .. math:: F = M' A - K, \\qquad G = M' B

    so that e.g. :math:`Z_{,w} = (m - Z_{\\dot w}) Z_w`,
    :math:`Z_{,q} = (m - Z_{\\dot w}) Z_q - m u_0`,
    :math:`M_{,q} = (I_{yy} - M_{\\dot q}) M_q + m z_{CG} X_q + m z_{CG} w_0`
    (airship study Table B.4, here without dropping the small terms).

    Parameters
    ----------
    A : array_like, shape (4, 4)
        Stability derivatives, states (u, w, q, θ) or (v, p, r, φ), SI units.
    B : array_like, shape (4, m), optional
        Control derivatives.
    mass : AirshipMass
    u0, w0 : float
        Trim body velocities [m/s].
    subsystem : {'longitudinal', 'lateral'}

    Returns
    -------
    (ndarray, ndarray or None)
        :math:`F` (4, 4) [N/(m/s), N/(rad/s), N·m/rad, ...] and :math:`G` (4, m).
    """
    a, b = _four(A, B)
    Mp = mass.matrix(subsystem)
    K = mass.motion_terms(subsystem, u0=_fin(u0, "u0"), w0=_fin(w0, "w0"))
    F = Mp @ a - K
    return F, (None if b is None else Mp @ b)


def airship_stability_derivatives(F, G=None, *, mass: AirshipMass, u0: float, w0: float = 0.0,
                                  subsystem: str = "longitudinal"):
    """Inverse of :func:`airship_force_derivatives`.

    .. math:: A = M'^{-1}(F + K), \\qquad B = M'^{-1} G
    """
    f, g = _four(F, G, "F", "G")
    Mp = mass.matrix(subsystem)
    K = mass.motion_terms(subsystem, u0=_fin(u0, "u0"), w0=_fin(w0, "w0"))
    A = np.linalg.solve(Mp, f + K)
    return A, (None if g is None else np.linalg.solve(Mp, g))
