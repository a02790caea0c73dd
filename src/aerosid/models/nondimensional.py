r"""Linear lateral-directional model in nondimensional derivatives (Klein & Morelli ex. 7.1).

States :math:`\beta, p, r, \phi` [rad, rad/s], inputs :math:`\delta_a, \delta_r` [rad],
outputs :math:`\beta, p, r, \phi` and the lateral acceleration :math:`a_y` [m/s²]:

.. math::
    \dot\beta &= \frac{\bar qS}{mV_0}\Big(C_{Y_\beta}\beta + C_{Y_r}\frac{b}{2V_0}r
                 + C_{Y_{\delta_r}}\delta_r\Big) + p\sin\alpha_0 - r\cos\alpha_0
                 + \frac{g\cos\theta_0}{V_0}\phi \\
    \begin{bmatrix}\dot p\\ \dot r\end{bmatrix} &= \bar qSb\,
        \begin{bmatrix}I_{xx} & -I_{xz}\\ -I_{xz} & I_{zz}\end{bmatrix}^{-1}
        \begin{bmatrix}C_l\\ C_n\end{bmatrix},\qquad
    C_{l,n} = C_{\cdot\beta}\beta + C_{\cdot p}\frac{b}{2V_0}p + C_{\cdot r}\frac{b}{2V_0}r
              + C_{\cdot\delta_a}\delta_a + C_{\cdot\delta_r}\delta_r \\
    \dot\phi &= p + r\tan\theta_0 ,\qquad
    a_y = \frac{\bar qS}{m}\Big(C_{Y_\beta}\beta + C_{Y_r}\frac{b}{2V_0}r
          + C_{Y_{\delta_r}}\delta_r\Big),

the perturbation model of SIDPAC's ``fnlatss`` with 13 parameters named
``CY_beta, CY_r, CY_dr, Cl_beta, Cl_p, Cl_r, Cl_da, Cl_dr, Cn_beta, Cn_p, Cn_r,
Cn_da, Cn_dr``. SIDPAC's ``fnlatss`` gives a_y in g (one constant factor on that
output, which changes no maximum-likelihood estimate). :func:`mean_condition`
reads the flight condition from a record (the means, as SIDPAC's ``compcss``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from aerosid.errors import ModelError
from aerosid.models.factory import model_factory
from aerosid.models.linear import LinearModel

__all__ = ["LATERAL_PARAMETERS", "lateral_nondimensional", "mean_condition"]


def mean_condition(data) -> dict[str, float]:
    """Keyword arguments of :func:`lateral_nondimensional` from a record's means.

    ``data`` needs channels ``V, qbar, mass, Ixx, Izz, Ixz, alpha, theta, S, b``
    in SI units (as the ``sidpac-standard`` reader preset delivers them).
    """
    names = {"V0": "V", "qbar": "qbar", "mass": "mass", "Ixx": "Ixx", "Izz": "Izz",
             "Ixz": "Ixz", "alpha0": "alpha", "theta0": "theta", "S": "S", "b": "b"}
    missing = [c for c in names.values() if c not in data]
    if missing:
        raise ModelError(f"mean_condition: the data lack channel(s) {missing}")
    return {k: float(np.mean(data[c])) for k, c in names.items()}

LATERAL_PARAMETERS = ("CY_beta", "CY_r", "CY_dr", "Cl_beta", "Cl_p", "Cl_r", "Cl_da", "Cl_dr",
                      "Cn_beta", "Cn_p", "Cn_r", "Cn_da", "Cn_dr")


@model_factory
def lateral_nondimensional(*, V0: float, qbar: float, S: float, b: float, mass: float,
                           Ixx: float, Izz: float, Ixz: float, alpha0: float = 0.0,
                           theta0: float = 0.0, g: float = 9.80665,
                           parameters: Mapping[str, float] | None = None) -> LinearModel:
    """The lateral model above at one flight condition.

    Parameters
    ----------
    V0 : float
        Airspeed [m/s].
    qbar : float
        Dynamic pressure [Pa].
    S, b : float
        Wing area [m²] and span [m].
    mass : float
        Mass [kg].
    Ixx, Izz, Ixz : float
        Body-axis inertia [kg m²].
    alpha0, theta0 : float
        Trim angle of attack and pitch angle [rad].
    g : float
        Gravity [m/s²] (the bank-angle term of the sideslip equation).
    parameters : mapping, optional
        Start values (default zero for every derivative).

    Returns
    -------
    LinearModel
    """
    consts = np.array([V0, qbar, S, b, mass, Ixx, Izz, g], dtype=float)
    if not np.all(np.isfinite(consts)) or np.any(consts <= 0):
        raise ModelError("lateral_nondimensional: V0, qbar, S, b, mass, Ixx, Izz and g must be "
                         "positive and finite")
    gam = Ixx * Izz - Ixz ** 2
    if gam <= 0:
        raise ModelError("lateral_nondimensional: Ixx Izz - Ixz² must be positive")
    qs = qbar * S
    k1, k2, qsb, b2v = qs / (mass * V0), qs / mass, qs * b, b / (2 * V0)
    ci = qsb * np.array([[Izz, Ixz], [Ixz, Ixx]]) / gam

    def moment(row, name, scale=1.0):
        return lambda p: scale * (ci[row, 0] * p["Cl_" + name] + ci[row, 1] * p["Cn_" + name])

    A = [[lambda p: k1 * p["CY_beta"], np.sin(alpha0),
          lambda p: -np.cos(alpha0) + k1 * b2v * p["CY_r"], g * np.cos(theta0) / V0],
         [moment(0, "beta"), moment(0, "p", b2v), moment(0, "r", b2v), 0.0],
         [moment(1, "beta"), moment(1, "p", b2v), moment(1, "r", b2v), 0.0],
         [0.0, 1.0, np.tan(theta0), 0.0]]
    B = [[0.0, lambda p: k1 * p["CY_dr"]],
         [moment(0, "da"), moment(0, "dr")],
         [moment(1, "da"), moment(1, "dr")],
         [0.0, 0.0]]
    C = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1],
         [lambda p: k2 * p["CY_beta"], 0, lambda p: k2 * b2v * p["CY_r"], 0]]
    D = [[0, 0]] * 4 + [[0, lambda p: k2 * p["CY_dr"]]]
    start = dict.fromkeys(LATERAL_PARAMETERS, 0.0)
    unknown = sorted(set(parameters or {}) - set(start))
    if unknown:
        raise ModelError(f"lateral_nondimensional: unknown parameters {unknown}")
    start.update(parameters or {})
    return LinearModel(states=["beta", "p", "r", "phi"], inputs=["da", "dr"],
                       outputs=["beta", "p", "r", "phi", "ay"], A=A, B=B, C=C, D=D,
                       parameters=start, name="lateral nondimensional",
                       description="lateral perturbation model in nondimensional derivatives")
