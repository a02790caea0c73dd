"""Kinematics on measured channels: attitude representations, frames, air data.

Conventions (those of PX4 and of the UAV study):

* Earth frame NED (x north, y east, z down); body frame FRD (x forward,
  y right wing, z down).
* Quaternions are ``(w, x, y, z)`` (scalar first, Hamilton product, PX4's
  ``vehicle_attitude.q`` order) and rotate body vectors into NED:
  :math:`v^n = C_{nb}(q)\\, v^b`. ``q`` and ``−q`` are the same attitude.
* Euler angles are the aerospace ZYX sequence (yaw ψ, then pitch θ, then roll
  φ): :math:`C_{nb} = R_z(\\psi) R_y(\\theta) R_x(\\phi)`; φ, ψ in (−π, π],
  θ in [−π/2, π/2].
* Accelerometers measure specific force :math:`f^b = a^b - g^b`; the body
  inertial acceleration is :math:`a^b = f^b + C_{bn} (0, 0, g)^T`.
* Air data from ground velocity minus wind (study eqs. 2–4):
  :math:`(u, v, w)^T = C_{bn} (v^n - w^n)`, :math:`V_a = \\sqrt{u^2+v^2+w^2}`,
  :math:`\\alpha = \\operatorname{atan2}(w, u)`, :math:`\\beta = \\arcsin(v / V_a)`.

All functions are vectorised over leading axes: a quaternion array has shape
``(..., 4)``, a DCM ``(..., 3, 3)``, a vector ``(..., 3)``. :func:`add_kinematics`
is the pipeline step on a :class:`~aerosid.data.FlightData`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerosid.atmosphere import G0
from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError

__all__ = [
    "QUATERNION",
    "add_kinematics",
    "air_data",
    "align_hemisphere",
    "body_to_ned",
    "dcm_to_euler",
    "dcm_to_quaternion",
    "euler_to_dcm",
    "euler_to_quaternion",
    "gravity_body",
    "inertial_acceleration",
    "interpolate_quaternion",
    "ned_to_body",
    "normalize_quaternion",
    "quaternion_to_dcm",
    "quaternion_to_euler",
    "wind_angles",
]

#: channel names of the quaternion components (w, x, y, z)
QUATERNION = ("q0", "q1", "q2", "q3")


def normalize_quaternion(q) -> np.ndarray:
    """``q / |q|`` along the last axis; shape (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quaternion_to_dcm(q) -> np.ndarray:
    """Direction-cosine matrix :math:`C_{nb}` (body → NED) of unit quaternions (w, x, y, z).

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``C @ v_body = v_ned``.
    """
    w, x, y, z = np.moveaxis(normalize_quaternion(q), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def dcm_to_quaternion(C) -> np.ndarray:
    """Unit quaternion (w, x, y, z), ``w >= 0``, of a rotation matrix :math:`C_{nb}`.

    Uses scipy's ``Rotation.from_matrix`` (Markley's method, robust near 180°).
    """
    from scipy.spatial.transform import Rotation

    C = np.asarray(C, dtype=np.float64)
    xyzw = Rotation.from_matrix(C.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(C.shape[:-2] + (4,))


def euler_to_dcm(phi, theta, psi) -> np.ndarray:
    """:math:`C_{nb} = R_z(\\psi) R_y(\\theta) R_x(\\phi)` (ZYX), shape (..., 3, 3)."""
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                            for a in (phi, theta, psi)))
    sf, cf, st, ct, ss, cs = (np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta),
                              np.sin(psi), np.cos(psi))
    return np.stack([
        np.stack([ct * cs, sf * st * cs - cf * ss, cf * st * cs + sf * ss], -1),
        np.stack([ct * ss, sf * st * ss + cf * cs, cf * st * ss - sf * cs], -1),
        np.stack([-st, sf * ct, cf * ct], -1),
    ], -2)


def dcm_to_euler(C) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles (φ, θ, ψ) [rad] of :math:`C_{nb}`; θ clipped to [−π/2, π/2]."""
    C = np.asarray(C, dtype=np.float64)
    phi = np.arctan2(C[..., 2, 1], C[..., 2, 2])
    theta = -np.arcsin(np.clip(C[..., 2, 0], -1.0, 1.0))
    psi = np.arctan2(C[..., 1, 0], C[..., 0, 0])
    return phi, theta, psi


def quaternion_to_euler(q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles (φ, θ, ψ) [rad] of quaternions (w, x, y, z), shape (..., 4)."""
    w, x, y, z = np.moveaxis(normalize_quaternion(q), -1, 0)
    phi = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = np.arcsin(np.clip(2 * (w * y - x * z), -1.0, 1.0))
    psi = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi


def euler_to_quaternion(phi, theta, psi) -> np.ndarray:
    """Quaternion (w, x, y, z) of ZYX Euler angles [rad]; shape (..., 4), ``w >= 0``
    for |φ|, |θ|, |ψ| <= π/2 (in general the sign follows the half-angle formula)."""
    phi, theta, psi = (np.asarray(a, dtype=np.float64) * 0.5 for a in (phi, theta, psi))
    cf, sf, ct, st, cs, ss = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                              np.cos(psi), np.sin(psi))
    return np.stack([cf * ct * cs + sf * st * ss, sf * ct * cs - cf * st * ss,
                     cf * st * cs + sf * ct * ss, cf * ct * ss - sf * st * cs], -1)


def body_to_ned(vec, q) -> np.ndarray:
    """Rotate body (FRD) vectors into NED: ``C_nb(q) @ vec``; shapes (..., 3), (..., 4)."""
    return np.einsum("...ij,...j->...i", quaternion_to_dcm(q), np.asarray(vec, float))


def ned_to_body(vec, q) -> np.ndarray:
    """Rotate NED vectors into the body frame (FRD): ``C_nb(q)ᵀ @ vec``."""
    return np.einsum("...ji,...j->...i", quaternion_to_dcm(q), np.asarray(vec, float))


def gravity_body(q, g: float = G0) -> np.ndarray:
    """Gravity (0, 0, g) of NED expressed in the body frame [m/s²], shape (..., 3)."""
    q = np.asarray(q, dtype=np.float64)
    down = np.zeros(q.shape[:-1] + (3,))
    down[..., 2] = g
    return ned_to_body(down, q)


def inertial_acceleration(specific_force, q, g: float = G0) -> np.ndarray:
    """Body inertial acceleration :math:`a^b = f^b + C_{bn}(0, 0, g)^T` [m/s²].

    Parameters
    ----------
    specific_force : array_like, shape (..., 3)
        Accelerometer output (FRD) [m/s²]; at rest and level it reads (0, 0, −g).
    q : array_like, shape (..., 4)
        Attitude quaternion (w, x, y, z), body → NED.
    """
    return np.asarray(specific_force, float) + gravity_body(q, g)


def air_data(v_ned, q, wind_ned=None):
    """Airspeed, angle of attack and sideslip from ground velocity minus wind (eqs. 2–4).

    Parameters
    ----------
    v_ned : array_like, shape (..., 3)
        Ground velocity (north, east, down) [m/s].
    q : array_like, shape (..., 4)
        Attitude quaternion (w, x, y, z), body → NED.
    wind_ned : array_like, shape (..., 3), optional
        Wind velocity (the air's velocity over ground, NED) [m/s]; zero if None.

    Returns
    -------
    V_a, alpha, beta : ndarray, shape (...)
        [m/s], [rad], [rad].
    uvw : ndarray, shape (..., 3)
        Body-axis velocity relative to the air [m/s].
    """
    rel = np.asarray(v_ned, dtype=np.float64)
    if wind_ned is not None:
        rel = rel - np.asarray(wind_ned, dtype=np.float64)
    uvw = ned_to_body(rel, q)
    return (*wind_angles(uvw), uvw)


def wind_angles(uvw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Airspeed [m/s], angle of attack and sideslip [rad] of body-axis air velocities.

    :math:`V = |(u, v, w)|`, :math:`\\alpha = \\operatorname{atan2}(w, u)`,
    :math:`\\beta = \\arcsin(v / V)` (0 where V = 0); ``uvw`` has shape (..., 3).
    """
    uvw = np.asarray(uvw, dtype=np.float64)
    V = np.linalg.norm(uvw, axis=-1)
    alpha = np.arctan2(uvw[..., 2], uvw[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        beta = np.where(V > 0, np.arcsin(np.clip(uvw[..., 1] / np.where(V > 0, V, 1.0),
                                                 -1.0, 1.0)), 0.0)
    return V, alpha, beta


def align_hemisphere(q) -> np.ndarray:
    """Flip the sign of samples so consecutive quaternions have a non-negative dot product.

    ``q`` and ``−q`` are the same attitude; estimators publish either. After
    alignment the components are continuous in time (so they can be
    interpolated and filtered); the first sample keeps its sign.
    """
    q = np.array(q, dtype=np.float64)
    if q.shape[0] < 2:
        return q
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    return q * flips[:, None]


def interpolate_quaternion(t_new, t, q) -> np.ndarray:
    """Quaternions at ``t_new`` by normalised linear interpolation after hemisphere alignment.

    Normalised lerp on hemisphere-aligned samples follows the same great arc as
    slerp between neighbouring samples (the angle between them is small at log
    rates); it never takes the long way round through a sign flip. Outside
    ``[t[0], t[-1]]`` the end values are held.

    Parameters
    ----------
    t_new : array_like, shape (m,)
    t : array_like, shape (n,)
        Increasing time stamps [s].
    q : array_like, shape (n, 4)

    Returns
    -------
    ndarray, shape (m, 4)
        Unit quaternions, continuous in sign.
    """
    qa = align_hemisphere(q)
    out = np.column_stack([np.interp(t_new, t, qa[:, i]) for i in range(4)])
    return normalize_quaternion(out)


def _quaternion(data: FlightData) -> np.ndarray:
    return data.matrix(QUATERNION)


def add_kinematics(data: FlightData, *, names: Sequence[str] | None = None,
                   wind: str = "auto", g: float = G0) -> FlightData:
    """Pipeline step: add channels computed from the quaternion, velocity and accelerations.

    Parameters
    ----------
    data : FlightData
        With ``q0..q3`` (w, x, y, z) and, for the air data, ``vn, ve, vd``
        [m/s]; for the inertial accelerations ``ax, ay, az`` (specific force).
    names : sequence of str, optional
        Which to add (default: all that the channels allow): ``phi, theta, psi``
        (ZYX), ``V_a, alpha, beta, u, v, w`` (eqs. 2–4), ``ax_i, ay_i, az_i``
        (specific force + gravity, body axes).
    wind : {'auto', 'log', 'zero'}
        Wind for the air data: ``'log'`` needs ``wn, we`` (and uses ``wd`` when
        present), ``'zero'`` assumes still air (the study's assumption),
        ``'auto'`` uses the wind channels when present. The choice is recorded
        in ``metadata['kinematics']``.
    g : float
        Gravity [m/s²].

    Returns
    -------
    FlightData
    """
    if wind not in ("auto", "log", "zero"):
        raise OptionError(f"add_kinematics: wind must be 'auto', 'log' or 'zero', got {wind!r}")
    have = set(data.names)
    if not set(QUATERNION) <= have:
        raise ChannelError(
            f"{data.metadata.get('source', 'FlightData')}: kinematics need the quaternion "
            f"channels {', '.join(QUATERNION)}"
        )
    groups = {"euler": ("phi", "theta", "psi"), "air": ("V_a", "alpha", "beta", "u", "v", "w"),
              "accel": ("ax_i", "ay_i", "az_i")}
    needs = {"euler": (), "air": ("vn", "ve", "vd"), "accel": ("ax", "ay", "az")}
    wanted = set(names) if names is not None else {
        n for k, ns in groups.items() if set(needs[k]) <= have for n in ns}
    unknown = wanted - {n for ns in groups.values() for n in ns}
    if unknown:
        raise ChannelError(f"add_kinematics: unknown channel(s) {sorted(unknown)}")
    q = _quaternion(data)
    new, units, notes = {}, {}, {}
    if wanted & set(groups["euler"]):
        phi, theta, psi = quaternion_to_euler(q)
        new.update(phi=phi, theta=theta, psi=psi)
        units.update(phi="rad", theta="rad", psi="rad")
    if wanted & set(groups["air"]):
        for n in needs["air"]:
            data._col(n)
        use_wind = wind == "log" or (wind == "auto" and {"wn", "we"} <= have)
        w_ned = None
        if use_wind:
            wd = data["wd"] if "wd" in have else np.zeros(data.n_samples)
            w_ned = np.column_stack([data["wn"], data["we"], wd])
        V, alpha, beta, uvw = air_data(data.matrix(needs["air"]), q, w_ned)
        new.update(V_a=V, alpha=alpha, beta=beta, u=uvw[:, 0], v=uvw[:, 1], w=uvw[:, 2])
        units.update(V_a="m/s", alpha="rad", beta="rad", u="m/s", v="m/s", w="m/s")
        notes["wind"] = "log (wn, we)" if use_wind else "zero (still air assumed)"
    if wanted & set(groups["accel"]):
        a = inertial_acceleration(data.matrix(needs["accel"]), q, g)
        new.update(ax_i=a[:, 0], ay_i=a[:, 1], az_i=a[:, 2])
        units.update(ax_i="m/s^2", ay_i="m/s^2", az_i="m/s^2")
    new = {k: v for k, v in new.items() if k in wanted}
    out = data.with_channels(new, units=units)
    return out._replace(out.time, out.values, out.channels,
                        kinematics={"added": sorted(new), **notes})
