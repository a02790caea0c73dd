r"""In-flight aerodynamic coefficients from measured accelerations and rates.

Equation-error regression needs the aerodynamic force and moment coefficients as
measured "outputs". They follow from the rigid-body 6-DoF equations solved for
the aerodynamic forces and moments (body axes FRD, origin at the centre of
gravity, thrust along the body x axis through the c.g., constant mass and
inertia over a sample, the x–z plane a plane of symmetry):

.. math::
    C_X &= \frac{m a_x - T}{\bar q S}, \qquad
    C_Y = \frac{m a_y}{\bar q S}, \qquad
    C_Z = \frac{m a_z}{\bar q S},\\
    C_l &= \frac{I_x\dot p - I_{xz}(\dot r + pq) + (I_z - I_y)qr}{\bar q S b},\\
    C_m &= \frac{I_y\dot q + (I_x - I_z)pr + I_{xz}(p^2 - r^2)}{\bar q S \bar c},\\
    C_n &= \frac{I_z\dot r - I_{xz}(\dot p - qr) + (I_y - I_x)pq}{\bar q S b},

with :math:`a_x, a_y, a_z` the specific forces (accelerometer outputs at the
c.g.) [m/s²], ``T`` the thrust [N], :math:`\bar q` the dynamic pressure [Pa],
``S``, ``b``, :math:`\bar c` the reference area, span and chord. The force
coefficients are also resolved in stability and wind axes (α, β [rad]):

.. math::
    C_D &= -C_X\cos\alpha - C_Z\sin\alpha, \qquad
    C_L = C_X\sin\alpha - C_Z\cos\alpha \quad\text{(stability axes)},\\
    C_{D,w} &= -C_X\cos\alpha\cos\beta - C_Y\sin\beta - C_Z\sin\alpha\cos\beta,\\
    C_{Y,w} &= -C_X\cos\alpha\sin\beta + C_Y\cos\beta - C_Z\sin\alpha\sin\beta .

The angular accelerations are taken from channels when measured, otherwise they
are computed by smoothed numerical differentiation of the rates
(:func:`aerosid.preprocess.differentiate`).

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification*, AIAA 2006,
§3.5 and §5.1 (SIDPAC's ``compfmc``/``compmc`` compute the same quantities).
Kutluay, Ü., Mahmutyazıcıoğlu, G. and Platin, B. E., AIAA 2009-5724, Eq. (6).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from aerosid.errors import ChannelError, OptionError

__all__ = ["COEFFICIENT_UNITS", "Inertia", "inflight_coefficients", "inflight_kernel"]

#: channels produced by :func:`inflight_coefficients` (all dimensionless)
COEFFICIENT_UNITS = {n: "" for n in ("CX", "CY", "CZ", "Cl", "Cm", "Cn", "CD", "CL", "CDw",
                                     "CYw", "CT")}


@dataclass(frozen=True)
class Inertia:
    """Mass moments of inertia about the c.g. in body axes [kg·m²].

    Each entry is a number, an array (one value per sample) or a channel name.
    ``Ixz`` is the product of inertia with the sign convention
    :math:`I_{xz} = \\int xz\\,dm` (SIDPAC, Etkin).
    """

    Ixx: float | str | np.ndarray
    Iyy: float | str | np.ndarray
    Izz: float | str | np.ndarray
    Ixz: float | str | np.ndarray = 0.0


def inflight_kernel(
    *, ax, ay, az, p, q, r, pdot, qdot, rdot, qbar, mass, Ixx, Iyy, Izz, Ixz, sarea, span, chord,
    thrust, alpha, beta,
) -> dict[str, np.ndarray]:
    """The equations of the module docstring on arrays (SI units, rad); no validation.

    Returns
    -------
    dict
        ``CX, CY, CZ, Cl, Cm, Cn, CD, CL, CDw, CYw, CT`` as arrays.
    """
    qs = qbar * sarea
    cx = (mass * ax - thrust) / qs
    cy = mass * ay / qs
    cz = mass * az / qs
    cl = (Ixx * pdot - Ixz * (rdot + p * q) + (Izz - Iyy) * q * r) / (qs * span)
    cm = (Iyy * qdot + (Ixx - Izz) * p * r + Ixz * (p * p - r * r)) / (qs * chord)
    cn = (Izz * rdot - Ixz * (pdot - q * r) + (Iyy - Ixx) * p * q) / (qs * span)
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    return {
        "CX": cx, "CY": cy, "CZ": cz, "Cl": cl, "Cm": cm, "Cn": cn,
        "CD": -cx * ca - cz * sa, "CL": cx * sa - cz * ca,
        "CDw": -cx * ca * cb - cy * sb - cz * sa * cb,
        "CYw": -cx * ca * sb + cy * cb - cz * sa * sb,
        "CT": thrust / qs,
    }


def _value(data, spec, name: str, n: int) -> np.ndarray:
    """A number, array or channel name (or tuple of channel names, summed) as an (n,) array."""
    if isinstance(spec, str):
        return np.asarray(data[spec], dtype=np.float64)
    if isinstance(spec, tuple | list) and spec and all(isinstance(s, str) for s in spec):
        return np.sum([np.asarray(data[s], dtype=np.float64) for s in spec], axis=0)
    a = np.asarray(spec, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise OptionError(f"inflight_coefficients: {name} must be a number, a channel name or "
                          f"an array of {n} samples, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise OptionError(f"inflight_coefficients: {name} has non-finite values")
    return a


def inflight_coefficients(
    data,
    *,
    mass,
    inertia: Inertia,
    sarea: float,
    span: float,
    chord: float,
    thrust=0.0,
    accelerations: Sequence[str] = ("ax", "ay", "az"),
    rates: Sequence[str] = ("p", "q", "r"),
    angular_accelerations: Sequence[str] | None = None,
    dynamic_pressure: str = "qbar",
    alpha: str = "alpha",
    beta: str = "beta",
    differentiation: Mapping | None = None,
):
    """Aerodynamic force and moment coefficients from a maneuver (6-DoF equations).

    Parameters
    ----------
    data : FlightData
        Needs the specific forces at the c.g. [m/s²], body rates [rad/s], dynamic
        pressure [Pa], α and β [rad], and optionally angular accelerations [rad/s²].
    mass : float, array or str
        Mass [kg] (number, per-sample array, or channel name).
    inertia : Inertia
        Ixx, Iyy, Izz, Ixz [kg·m²].
    sarea, span, chord : float
        Reference area [m²], span b [m] and mean aerodynamic chord c̄ [m].
    thrust : float, array, str or tuple of str
        Thrust along body x [N]; a tuple of channel names is summed (engines).
    accelerations, rates : sequence of 3 str
        Channels of (ax, ay, az) and (p, q, r).
    angular_accelerations : sequence of 3 str, optional
        Channels of (ṗ, q̇, ṙ). When None they are computed from the rates by
        :func:`aerosid.preprocess.differentiate` (uniform sampling required).
    dynamic_pressure, alpha, beta : str
        Channel names.
    differentiation : mapping, optional
        Keywords for :func:`aerosid.preprocess.differentiate` (``method``,
        ``window_s``...); default Savitzky–Golay.

    Returns
    -------
    FlightData
        ``data`` with the channels CX, CY, CZ (body axes), CD, CL (stability axes),
        CDw, CYw (wind axes), Cl, Cm, Cn (body axes) and CT = T/(q̄S) added; and
        ``pdot``, ``qdot``, ``rdot`` when they were differentiated.

    Examples
    --------
    >>> import numpy as np
    >>> from aerosid.data import FlightData
    >>> t = np.arange(50) * 0.02
    >>> ch = dict(ax=np.zeros(50), ay=np.zeros(50), az=np.full(50, -9.80665),
    ...           p=np.zeros(50), q=np.zeros(50), r=np.zeros(50), pdot=np.zeros(50),
    ...           qdot=np.zeros(50), rdot=np.zeros(50), qbar=np.full(50, 2000.0),
    ...           alpha=np.full(50, 0.05), beta=np.zeros(50))
    >>> out = inflight_coefficients(FlightData.from_arrays(t, ch), mass=1000.0,
    ...     inertia=Inertia(1e3, 2e3, 3e3), sarea=10.0, span=10.0, chord=1.0,
    ...     angular_accelerations=("pdot", "qdot", "rdot"))
    >>> round(float(out["CL"][0]), 4)
    0.4898
    """
    if not isinstance(inertia, Inertia):
        raise OptionError("inflight_coefficients: inertia must be an Inertia(Ixx, Iyy, Izz, Ixz)")
    for name, v in (("sarea", sarea), ("span", span), ("chord", chord)):
        if not (np.isfinite(v) and v > 0):
            raise OptionError(f"inflight_coefficients: {name} must be positive, got {v!r}")
    for name, seq in (("accelerations", accelerations), ("rates", rates),
                      ("angular_accelerations", angular_accelerations)):
        if seq is not None and (isinstance(seq, str) or len(seq) != 3):
            raise OptionError(f"inflight_coefficients: {name} must name 3 channels")
    n = data.n_samples
    ax, ay, az = (np.asarray(data[c]) for c in accelerations)
    p, q, r = (np.asarray(data[c]) for c in rates)
    added = {}
    if angular_accelerations is None:
        from aerosid.preprocess import differentiate

        opts = dict(differentiation or {})
        dots = differentiate(data.time, np.column_stack([p, q, r]), **opts)
        pdot, qdot, rdot = dots.T
        added = {"pdot": pdot, "qdot": qdot, "rdot": rdot}
    else:
        if differentiation:
            raise OptionError("inflight_coefficients: differentiation options need "
                              "angular_accelerations=None")
        pdot, qdot, rdot = (np.asarray(data[c]) for c in angular_accelerations)
    qbar = np.asarray(data[dynamic_pressure])
    if np.any(qbar <= 0):
        k = int(np.flatnonzero(qbar <= 0)[0])
        raise ChannelError(f"inflight_coefficients: dynamic pressure channel {dynamic_pressure!r} "
                           f"is not positive at sample {k} (t = {data.time[k]:g} s)")
    out = inflight_kernel(
        ax=ax, ay=ay, az=az, p=p, q=q, r=r, pdot=pdot, qdot=qdot, rdot=rdot, qbar=qbar,
        mass=_value(data, mass, "mass", n), Ixx=_value(data, inertia.Ixx, "Ixx", n),
        Iyy=_value(data, inertia.Iyy, "Iyy", n), Izz=_value(data, inertia.Izz, "Izz", n),
        Ixz=_value(data, inertia.Ixz, "Ixz", n), sarea=float(sarea), span=float(span),
        chord=float(chord), thrust=_value(data, thrust, "thrust", n),
        alpha=np.asarray(data[alpha]), beta=np.asarray(data[beta]),
    )
    units = dict(COEFFICIENT_UNITS)
    units.update({k: "rad/s/s" for k in added})
    return data.with_channels({**added, **out}, units=units)
