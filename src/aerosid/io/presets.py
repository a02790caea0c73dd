"""Named channel layouts of the known flight-data files (tables as data).

A :class:`Preset` says, for one file layout, which column holds which channel in
which source unit, so that a user reads e.g. the FVSysID HFB-320 file with
``read(path, preset="fvsysid-hfb320")`` instead of typing a channel map. Column
numbers are **1-based**, as in the data sets' own documentation and in MATLAB.

Channel names follow the field (and the rest of aerosid): ``V`` true airspeed,
``alpha``, ``beta``, ``p``, ``q``, ``r``, ``phi``, ``theta``, ``psi``, ``ax``,
``ay``, ``az`` (body axes FRD at the CG unless said), ``pdot``, ``qdot``,
``rdot``, ``de``, ``da``, ``dr`` (elevator, aileron, rudder), ``qbar``,
``thrust``.

Presets
-------
``fvsysid-hfb320``
    Jategaonkar (2015), HFB-320 ``hfb320_1_10.asc``: 20 columns, SI and radians.
``fvsysid-attas``
    Jategaonkar (2015), ATTAS ``fAttasElv1.mat`` etc.: 45 columns, angles and
    rates in degrees; derived ``da = (da_r - da_l)/2`` and ``thrust = thrust_l +
    thrust_r``.
``sidpac-standard``
    Klein & Morelli (2006), NASA SIDPAC standard 90-channel ``fdata`` layout with
    time from the ``t`` variable, US units; constants ``sarea``, ``bspan``,
    ``cbar``, ``dt``, ``g`` kept (in SI) in the metadata.

References
----------
Jategaonkar, R. V., *Flight Vehicle System Identification – A Time-Domain
Methodology*, 2nd ed., AIAA, 2015 (supplementary flight data).
Klein, V. and Morelli, E. A., *Aircraft System Identification – Theory and
Practice*, AIAA, 2006 (SIDPAC, Appendix on the standard data channels).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from aerosid.errors import PresetError

__all__ = ["Column", "Derived", "PRESETS", "Preset", "get_preset"]


@dataclass(frozen=True)
class Column:
    """One column of a layout.

    Attributes
    ----------
    column : int
        Column number, 1-based.
    name : str
        aerosid channel name.
    unit : str
        Unit of the values in the file (converted to SI at load time).
    description : str
        What the channel is, as the data set documents it.
    """

    column: int
    name: str
    unit: str
    description: str = ""


def _half_difference(right: np.ndarray, left: np.ndarray) -> np.ndarray:
    return 0.5 * (right - left)


def _sum(*cols: np.ndarray) -> np.ndarray:
    return np.sum(np.stack(cols), axis=0)


# combination rules of derived channels, by name (arguments in SI units)
COMBINE: Mapping[str, Callable[..., np.ndarray]] = MappingProxyType(
    {"half_difference": _half_difference, "sum": _sum}
)


@dataclass(frozen=True)
class Derived:
    """A channel computed from other channels of the layout after conversion to SI.

    Attributes
    ----------
    name : str
        Name of the new channel.
    inputs : tuple of str
        Channel names passed, in this order, to the rule.
    rule : str
        Key of :data:`COMBINE` (``'half_difference'``: (a − b)/2, ``'sum'``).
    unit : str
        SI unit of the result.
    description : str
        Formula and convention.
    """

    name: str
    inputs: tuple[str, ...]
    rule: str
    unit: str
    description: str = ""


@dataclass(frozen=True)
class Preset:
    """A named file layout.

    Attributes
    ----------
    name : str
        Preset name (``'fvsysid-hfb320'``).
    description : str
        The data set it describes.
    kind : {'table', 'sidpac'}
        ``'table'``: one matrix (ASCII, CSV or one MATLAB variable) whose column
        ``time.column`` is time. ``'sidpac'``: MATLAB ``fdata`` with time in ``t``.
    time : Column
        The time column (for ``'sidpac'``: the ``t`` variable; ``column`` unused).
    columns : tuple of Column
        The channels.
    n_columns : int or None
        Exact number of columns the matrix must have (None: any up to ``max_columns``
        and at least ``min_columns``; columns past the matrix width are skipped).
    min_columns, max_columns : int
        Allowed matrix widths when ``n_columns`` is None.
    derived : tuple of Derived
        Channels computed after loading.
    mat_variable : str or None
        MATLAB variable holding the matrix (None: the variable named like the file).
    constants : mapping
        MATLAB scalar variables kept in the metadata, name -> source unit.
    """

    name: str
    description: str
    kind: str
    time: Column
    columns: tuple[Column, ...]
    n_columns: int | None = None
    min_columns: int = 1
    max_columns: int = 10**6
    derived: tuple[Derived, ...] = ()
    mat_variable: str | None = None
    constants: Mapping[str, str] = field(default_factory=dict)

    def check_width(self, width: int) -> str | None:
        """Return why a matrix of ``width`` columns does not fit, or None when it does."""
        if self.n_columns is not None and width != self.n_columns:
            return f"preset {self.name!r} expects {self.n_columns} columns"
        if width < self.min_columns or width > self.max_columns:
            return (
                f"preset {self.name!r} expects {self.min_columns} to {self.max_columns} columns"
            )
        return None


def _cols(rows) -> tuple[Column, ...]:
    return tuple(Column(*row) for row in rows)


# ---------------------------------------------------------------- FVSysID HFB-320
_HFB320 = _cols([
    (2, "de", "rad", "elevator deflection DELV"),
    (3, "qbar", "Pa", "dynamic pressure PDYN"),
    (4, "thrust", "N", "total thrust THRUST"),
    (5, "V", "m/s", "true airspeed at the CG TASCG"),
    (6, "alpha", "rad", "angle of attack at the CG ALFCG"),
    (7, "theta", "rad", "pitch attitude THE"),
    (8, "q", "rad/s", "pitch rate Q"),
    (9, "qdot", "rad/s^2", "pitch acceleration QDOT"),
    (10, "ax", "m/s^2", "longitudinal acceleration at the CG AXCG"),
    (11, "az", "m/s^2", "vertical acceleration at the CG AZCG"),
    (12, "ay", "m/s^2", "lateral acceleration at the CG AYCG"),
    (13, "p", "rad/s", "roll rate P"),
    (14, "r", "rad/s", "yaw rate R"),
    (15, "pdot", "rad/s^2", "roll acceleration PDOT"),
    (16, "rdot", "rad/s^2", "yaw acceleration RDOT"),
    (17, "beta", "rad", "sideslip at the CG BETCG"),
    (18, "phi", "rad", "bank angle PHI"),
    (19, "da", "rad", "aileron deflection DAIL"),
    (20, "dr", "rad", "rudder deflection DRUD"),
])

# ---------------------------------------------------------------- FVSysID ATTAS
_ATTAS = _cols([
    (2, "ax", "m/s^2", "longitudinal acceleration at the CG AXCG"),
    (3, "ay", "m/s^2", "lateral acceleration at the CG AYCG"),
    (4, "az", "m/s^2", "vertical acceleration at the CG AZCG"),
    (5, "ay_cockpit", "m/s^2", "lateral acceleration in the cockpit AYCKP"),
    (6, "az_cockpit", "m/s^2", "vertical acceleration in the cockpit AZCKP"),
    (7, "p", "deg/s", "roll rate"),
    (8, "q", "deg/s", "pitch rate"),
    (9, "r", "deg/s", "yaw rate"),
    (10, "phi", "deg", "bank angle"),
    (11, "theta", "deg", "pitch attitude"),
    (12, "psi", "deg", "heading"),
    (13, "alpha", "deg", "angle of attack"),
    (14, "beta", "deg", "sideslip"),
    (15, "V", "m/s", "true airspeed VTAS"),
    (16, "h", "ft", "pressure altitude"),
    (17, "pdot", "deg/s^2", "roll acceleration"),
    (18, "qdot", "deg/s^2", "pitch acceleration"),
    (19, "rdot", "deg/s^2", "yaw acceleration"),
    (20, "h_radio", "m", "radio altitude (constant in these files, unusable)"),
    (21, "V_cas", "m/s", "calibrated airspeed VCAS"),
    (22, "de", "deg", "elevator deflection"),
    (23, "stab_trim", "deg", "stabiliser trim"),
    (24, "n1_l", "%", "N1 left engine"),
    (25, "n1_r", "%", "N1 right engine"),
    (26, "dlf_l", "deg", "direct-lift flap left"),
    (27, "dlf_r", "deg", "direct-lift flap right"),
    (28, "da_l", "deg", "aileron left"),
    (29, "da_r", "deg", "aileron right"),
    (30, "dr", "deg", "rudder deflection"),
    (31, "mach", "", "Mach number"),
    (32, "T_static", "K", "static temperature"),
    (33, "p_static", "hPa", "static pressure"),
    (34, "rho", "kg/m^3", "air density"),
    (35, "lat", "deg", "latitude"),
    (36, "lon", "deg", "longitude"),
    (37, "thrust_l", "N", "thrust left engine"),
    (38, "thrust_r", "N", "thrust right engine"),
    (39, "fuel_used", "kg", "fuel used"),
    (40, "betadot", "deg/s", "sideslip rate"),
    (41, "gear", "", "landing gear"),
    (42, "alphadot", "deg/s", "angle-of-attack rate (constant in these files, unusable)"),
    (43, "flap", "deg", "landing flap"),
    (44, "spoiler_l", "deg", "spoiler left"),
    (45, "spoiler_r", "deg", "spoiler right"),
])
_ATTAS_DERIVED = (
    Derived("da", ("da_r", "da_l"), "half_difference", "rad",
            "aileron da = (da_r - da_l)/2 (FVSysID convention)"),
    Derived("thrust", ("thrust_l", "thrust_r"), "sum", "N", "total thrust_l + thrust_r"),
)

# ---------------------------------------------------------------- SIDPAC standard
# Klein & Morelli (2006), SIDPAC standard fdata channels; unused columns are left out.
_SIDPAC = _cols([
    (1, "time_of_day", "s", "time of day (use the t variable for time)"),
    (2, "V", "ft/s", "true airspeed"),
    (3, "beta", "deg", "sideslip"),
    (4, "alpha", "deg", "angle of attack"),
    (5, "p", "deg/s", "roll rate"),
    (6, "q", "deg/s", "pitch rate"),
    (7, "r", "deg/s", "yaw rate"),
    (8, "phi", "deg", "bank angle"),
    (9, "theta", "deg", "pitch attitude"),
    (10, "psi", "deg", "heading"),
    (11, "ax", "g", "longitudinal acceleration at the CG"),
    (12, "ay", "g", "lateral acceleration at the CG"),
    (13, "az", "g", "vertical acceleration at the CG"),
    (14, "de", "deg", "elevator deflection"),
    (15, "da", "deg", "aileron deflection"),
    (16, "dr", "deg", "rudder deflection"),
    (17, "tef", "deg", "trailing-edge flap"),
    (18, "lef", "deg", "leading-edge flap"),
    (27, "qbar", "lbf/ft^2", "dynamic pressure"),
    (28, "mach", "", "Mach number"),
    (29, "rho", "slug/ft^3", "air density"),
    (30, "h", "ft", "altitude"),
    (31, "lonstk", "in", "longitudinal stick"),
    (32, "latstk", "in", "lateral stick"),
    (33, "rudped", "in", "rudder pedal"),
    (34, "throttle", "deg", "throttle"),
    (38, "thrust_l", "lbf", "thrust, left engine"),
    (39, "thrust_r", "lbf", "thrust, right engine"),
    (42, "pdot", "deg/s^2", "roll acceleration"),
    (43, "qdot", "deg/s^2", "pitch acceleration"),
    (44, "rdot", "deg/s^2", "yaw acceleration"),
    (45, "xcg", "in", "CG x position"),
    (46, "ycg", "in", "CG y position"),
    (47, "zcg", "in", "CG z position"),
    (48, "mass", "slug", "mass"),
    (49, "Ixx", "slug*ft^2", "roll moment of inertia"),
    (50, "Iyy", "slug*ft^2", "pitch moment of inertia"),
    (51, "Izz", "slug*ft^2", "yaw moment of inertia"),
    (52, "Ixz", "slug*ft^2", "product of inertia"),
    (53, "ax_sensor", "g", "measured longitudinal acceleration at the sensor"),
    (54, "ay_sensor", "g", "measured lateral acceleration at the sensor"),
    (55, "az_sensor", "g", "measured vertical acceleration at the sensor"),
    (56, "alphadot", "deg/s", "angle-of-attack rate"),
    (57, "betadot", "deg/s", "sideslip rate"),
    (58, "ptv", "deg", "pitch thrust vectoring"),
    (59, "qtv", "deg", "yaw thrust vectoring"),
    (60, "rtv", "deg", "roll thrust vectoring"),
    (61, "CX", "", "body-axis X force coefficient"),
    (62, "CY", "", "body-axis Y force coefficient"),
    (63, "CZ", "", "body-axis Z force coefficient"),
    (64, "Cl", "", "rolling moment coefficient"),
    (65, "Cm", "", "pitching moment coefficient"),
    (66, "Cn", "", "yawing moment coefficient"),
    (67, "CD", "", "drag coefficient"),
    (68, "CYw", "", "wind-axis side force coefficient"),
    (69, "CL", "", "lift coefficient"),
    (70, "CT", "", "thrust coefficient"),
    (71, "phat", "", "nondimensional roll rate p b / 2V"),
    (72, "qhat", "", "nondimensional pitch rate q cbar / 2V"),
    (73, "rhat", "", "nondimensional yaw rate r b / 2V"),
    (74, "u", "ft/s", "body-axis velocity u"),
    (75, "v", "ft/s", "body-axis velocity v"),
    (76, "w", "ft/s", "body-axis velocity w"),
    (77, "S", "ft^2", "wing reference area"),
    (78, "b", "ft", "wing span"),
    (79, "cbar", "ft", "mean aerodynamic chord"),
])
_SIDPAC_DERIVED = (
    Derived("thrust", ("thrust_l", "thrust_r"), "sum", "N", "total thrust_l + thrust_r"),
)
_SIDPAC_CONSTANTS = {
    "dt": "s", "sarea": "ft^2", "bspan": "ft", "cbar": "ft", "g": "ft/s^2", "npts": "",
}

PRESETS: Mapping[str, Preset] = MappingProxyType({
    "fvsysid-hfb320": Preset(
        "fvsysid-hfb320",
        "FVSysID HFB-320 longitudinal/lateral data (hfb320_1_10.asc), SI units, radians",
        "table", Column(1, "time", "s", "time T"), _HFB320, n_columns=20,
    ),
    "fvsysid-attas": Preset(
        "fvsysid-attas",
        "FVSysID ATTAS flight data (fAttas*.mat), angles and rates in degrees",
        "table", Column(1, "time", "s", "time T"), _ATTAS, n_columns=45,
        derived=_ATTAS_DERIVED,
    ),
    "sidpac-standard": Preset(
        "sidpac-standard",
        "NASA SIDPAC standard 90-channel fdata layout, time from t, US units",
        "sidpac", Column(0, "time", "s", "time t"), _SIDPAC, min_columns=16, max_columns=90,
        derived=_SIDPAC_DERIVED, mat_variable="fdata", constants=_SIDPAC_CONSTANTS,
    ),
})
"""The known layouts, by name."""


def get_preset(name: str | Preset) -> Preset:
    """Return the preset ``name`` (a :class:`Preset` passes through).

    Raises
    ------
    PresetError
        If ``name`` is not a known preset; the message lists the known ones.
    """
    if isinstance(name, Preset):
        return name
    try:
        return PRESETS[name]
    except (KeyError, TypeError):
        raise PresetError(
            f"unknown preset {name!r}; known presets: {', '.join(sorted(PRESETS))}"
        ) from None
