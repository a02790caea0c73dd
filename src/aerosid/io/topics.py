"""Version-aware topic maps: where each standard channel comes from in a flight log.

A flight-controller log holds many asynchronous *topics* (PX4 uORB topics in a
ULog, ArduPilot DataFlash messages), each with its own time stamps. aerosid's
standard channels (``p``, ``q``, ``r``, ``ax``, ``phi``, ``q0``…``q3``, ``V``,
``vn``, ``V_bat``, ``da``, ``mode``, …) are defined here as a list of candidate
:class:`Source` entries per channel, tried in order; the first whose topic and
fields are in the log (and whose firmware-version range contains the log's) is
used. Channels marked ``derived`` are computed from other standard channels
after alignment (:func:`aerosid.preprocess.align`): Euler angles from the
quaternion, kinematic air data from velocity minus wind.

The maps are data, documented as a table in the README. Frames: body FRD,
earth NED; PX4 quaternions are (w, x, y, z) and rotate body to NED vectors.

PX4 topic changes handled here:

* v1.14 replaced ``actuator_controls_0/1`` (normalised roll, pitch, yaw torque
  and throttle of the multicopter / fixed-wing control groups) by
  ``vehicle_torque_setpoint`` and ``vehicle_thrust_setpoint`` (instance 0:
  multicopter or the only controller, instance 1: fixed-wing controller of a
  VTOL) and the allocated ``actuator_motors`` / ``actuator_servos``;
* ``airspeed_validated`` (the selected, validated airspeed) is preferred over
  the raw ``airspeed`` topic;
* ``vehicle_acceleration`` (filtered specific force) does not exist in old
  logs: ``sensor_combined`` is the fallback;
* the VTOL state is ``vtol_vehicle_status.vehicle_vtol_state`` from v1.14 on,
  and is rebuilt from the ``vtol_in_rw_mode``/``vtol_in_trans_mode`` flags before;
* wind: ``wind`` (v1.13 on) or ``wind_estimate``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "ARDUPILOT_CHANNELS",
    "PX4_CHANNELS",
    "Source",
    "StandardChannel",
    "by_name",
    "channel_map",
]

Version = tuple[int, int, int]


@dataclass(frozen=True)
class Source:
    """One way of building a standard channel from a topic.

    Attributes
    ----------
    topic : str
        Topic (PX4) or message (ArduPilot) name.
    fields : tuple of str
        Field(s) read; one for ``rule='copy'``.
    unit : str
        Unit of the raw field (converted to SI with :mod:`aerosid.units`).
    scale : float
        Factor applied before the unit conversion (ArduPilot's centi-degree
        servo units: 1/4500).
    rule : {'copy', 'norm', 'vtol_legacy'}
        ``copy``: the field itself; ``norm``: Euclidean norm of the fields
        (throttle from a thrust-setpoint vector); ``vtol_legacy``: PX4 VTOL state
        (1 transition to FW, 2 transition to MC, 3 MC, 4 FW) from the pre-v1.14
        flags ``vtol_in_rw_mode, vtol_in_trans_mode, in_transition_to_fw``.
    instance : int
        Topic instance (multi-instance topics).
    since, before : (major, minor, patch) or None
        This source applies to firmware versions ``since <= version < before``;
        a log with an unknown version tries every source.
    """

    topic: str
    fields: tuple[str, ...]
    unit: str = ""
    scale: float = 1.0
    rule: str = "copy"
    instance: int = 0
    since: Version | None = None
    before: Version | None = None

    def applies_to(self, version: Version | None) -> bool:
        """True when ``since <= version < before`` (or the version is unknown)."""
        if version is None:
            return True
        if self.since is not None and version < self.since:
            return False
        return not (self.before is not None and version >= self.before)

    @property
    def key(self) -> str:
        """``topic.field`` (or ``topic[i].field``) of the first field, for messages."""
        inst = f"[{self.instance}]" if self.instance else ""
        return f"{self.topic}{inst}.{self.fields[0]}" if len(self.fields) == 1 else (
            f"{self.topic}{inst}.({', '.join(self.fields)})")


@dataclass(frozen=True)
class StandardChannel:
    """A standard channel: its aerosid name, SI unit, kind and candidate sources.

    ``kind`` is ``'continuous'`` (linear interpolation on alignment),
    ``'discrete'`` (zero-order hold: modes, states, flags) or ``'quaternion'``
    (one component of the attitude quaternion, interpolated together). A
    ``derived`` channel is computed after alignment from the standard channels
    it names.
    """

    name: str
    unit: str
    kind: str
    description: str
    sources: tuple[Source, ...] = ()
    derived: tuple[str, ...] = ()


V14: Version = (1, 14, 0)


def _vec(names, unit, kind, description, topic_fields, **src):
    """Channels ``names`` from the same topics, field i for channel i."""
    out = []
    for i, name in enumerate(names):
        sources = tuple(Source(topic, (fields[i],), unit_i, **src_i)
                        for topic, fields, unit_i, src_i in topic_fields)
        out.append(StandardChannel(name, unit, kind, description.format(axis="xyz"[i % 3], i=i),
                                   sources))
    return out


def _px4() -> tuple[StandardChannel, ...]:
    xyz = [f"xyz[{i}]" for i in range(3)]
    ch = []
    ch += _vec(["p", "q", "r"], "rad/s", "continuous", "body angular rate about {axis} (FRD)", [
        ("vehicle_angular_velocity", xyz, "rad/s", {}),
        ("sensor_combined", [f"gyro_rad[{i}]" for i in range(3)], "rad/s", {}),
    ])
    ch += _vec(["pdot", "qdot", "rdot"], "rad/s^2", "continuous",
               "body angular acceleration about {axis}", [
                   ("vehicle_angular_velocity", [f"xyz_derivative[{i}]" for i in range(3)],
                    "rad/s^2", {}),
                   ("vehicle_angular_acceleration", xyz, "rad/s^2", {}),
               ])
    ch += _vec(["ax", "ay", "az"], "m/s^2", "continuous",
               "specific force along body {axis} (accelerometer, FRD)", [
                   ("vehicle_acceleration", xyz, "m/s^2", {}),
                   ("sensor_combined", [f"accelerometer_m_s2[{i}]" for i in range(3)],
                    "m/s^2", {}),
               ])
    ch += _vec(["q0", "q1", "q2", "q3"], "", "quaternion",
               "attitude quaternion component {i} (w, x, y, z; body to NED)", [
                   ("vehicle_attitude", [f"q[{i}]" for i in range(4)], "", {}),
               ])
    ch += _vec(["pn", "pe", "pd"], "m", "continuous", "local position, NED {axis}", [
        ("vehicle_local_position", ["x", "y", "z"], "m", {}),
    ])
    ch += _vec(["vn", "ve", "vd"], "m/s", "continuous", "ground velocity, NED {axis}", [
        ("vehicle_local_position", ["vx", "vy", "vz"], "m/s", {}),
    ])
    ch += _vec(["wn", "we"], "m/s", "continuous", "wind velocity, NED {axis}", [
        ("wind", ["windspeed_north", "windspeed_east"], "m/s", {"since": (1, 13, 0)}),
        ("wind_estimate", ["windspeed_north", "windspeed_east"], "m/s", {}),
    ])
    ch.append(StandardChannel("V", "m/s", "continuous", "true airspeed (Pitot)", (
        Source("airspeed_validated", ("true_airspeed_m_s",), "m/s"),
        Source("airspeed", ("true_airspeed_m_s",), "m/s"),
    )))
    ch.append(StandardChannel("V_bat", "V", "continuous", "battery voltage", (
        Source("battery_status", ("voltage_v",), "V"),
    )))
    ch.append(StandardChannel("rho", "kg/m^3", "continuous", "air density (baro)", (
        Source("vehicle_air_data", ("rho",), "kg/m^3"),
    )))
    ch.append(StandardChannel("h_baro", "m", "continuous", "barometric altitude", (
        Source("vehicle_air_data", ("baro_alt_meter",), "m"),
    )))
    # normalised controls: roll, pitch, yaw torque and throttle
    torque = [f"control[{i}]" for i in range(3)]
    for suffix, inst, group in (("", 0, "actuator_controls_0"), ("_fw", 1, "actuator_controls_1")):
        what = " (fixed-wing controller of a VTOL)" if suffix else ""
        ch += _vec([f"da{suffix}", f"de{suffix}", f"dr{suffix}"], "", "continuous",
                   "normalised torque command about {axis} [-1, 1]" + what, [
                       ("vehicle_torque_setpoint", xyz, "", {"instance": inst, "since": V14}),
                       (group, torque, "", {"before": V14}),
                   ])
        ch.append(StandardChannel(f"dt{suffix}", "", "continuous",
                                  "normalised thrust command [0, 1]" + what, (
            Source("vehicle_thrust_setpoint", tuple(xyz), rule="norm", instance=inst, since=V14),
            Source(group, ("control[3]",), before=V14),
        )))
    ch += [StandardChannel(f"motor{i}", "", "continuous", f"motor {i} command [0, 1]", (
        Source("actuator_motors", (f"control[{i}]",), since=V14),)) for i in range(8)]
    ch += [StandardChannel(f"servo{i}", "", "continuous", f"servo {i} command [-1, 1]", (
        Source("actuator_servos", (f"control[{i}]",), since=V14),)) for i in range(8)]
    ch += [StandardChannel(f"pwm{i}", "", "continuous", f"output {i} (PWM µs or raw value)", (
        Source("actuator_outputs", (f"output[{i}]",)),)) for i in range(8)]
    ch.append(StandardChannel("mode", "", "discrete", "navigation state (PX4 nav_state)", (
        Source("vehicle_status", ("nav_state",)),)))
    ch.append(StandardChannel("armed", "", "discrete", "armed flag", (
        Source("actuator_armed", ("armed",)),)))
    ch.append(StandardChannel(
        "vtol_state", "", "discrete",
        "VTOL state: 1 transition to FW, 2 transition to MC, 3 MC, 4 FW", (
            Source("vtol_vehicle_status", ("vehicle_vtol_state",), since=V14),
            Source("vtol_vehicle_status",
                   ("vtol_in_rw_mode", "vtol_in_trans_mode", "in_transition_to_fw"),
                   rule="vtol_legacy", before=V14),
        )))
    return tuple(ch) + _DERIVED


def _ardupilot() -> tuple[StandardChannel, ...]:
    ch = []
    ch += _vec(["p", "q", "r"], "rad/s", "continuous", "body angular rate about {axis} (FRD)", [
        ("IMU", ["GyrX", "GyrY", "GyrZ"], "rad/s", {}),
    ])
    ch += _vec(["ax", "ay", "az"], "m/s^2", "continuous",
               "specific force along body {axis} (accelerometer, FRD)", [
                   ("IMU", ["AccX", "AccY", "AccZ"], "m/s^2", {}),
               ])
    ch += _vec(["phi", "theta", "psi"], "rad", "continuous", "Euler angle (ZYX) {i}", [
        ("ATT", ["Roll", "Pitch", "Yaw"], "deg", {}),
    ])
    ch += _vec(["q0", "q1", "q2", "q3"], "", "quaternion",
               "attitude quaternion component {i} (w, x, y, z; body to NED)", [
                   ("XKQ", ["Q1", "Q2", "Q3", "Q4"], "", {}),
                   ("NKQ1", ["Q1", "Q2", "Q3", "Q4"], "", {}),
                   ("AHR2", ["Q1", "Q2", "Q3", "Q4"], "", {}),
               ])
    ch += _vec(["pn", "pe", "pd"], "m", "continuous", "EKF position, NED {axis}", [
        ("XKF1", ["PN", "PE", "PD"], "m", {}),
        ("NKF1", ["PN", "PE", "PD"], "m", {}),
    ])
    ch += _vec(["vn", "ve", "vd"], "m/s", "continuous", "EKF ground velocity, NED {axis}", [
        ("XKF1", ["VN", "VE", "VD"], "m/s", {}),
        ("NKF1", ["VN", "VE", "VD"], "m/s", {}),
    ])
    ch += _vec(["wn", "we"], "m/s", "continuous", "EKF wind velocity, NED {axis}", [
        ("XKF2", ["VWN", "VWE"], "m/s", {}),
        ("NKF2", ["VWN", "VWE"], "m/s", {}),
    ])
    ch.append(StandardChannel("V", "m/s", "continuous", "airspeed (ARSP)", (
        Source("ARSP", ("Airspeed",), "m/s"),)))
    ch.append(StandardChannel("V_bat", "V", "continuous", "battery voltage", (
        Source("BAT", ("Volt",), "V"), Source("CURR", ("Volt",), "V"))))
    for name, fld, what in (("da", "Ail", "aileron"), ("de", "Elev", "elevator"),
                            ("dr", "Rudd", "rudder")):
        ch.append(StandardChannel(name, "", "continuous",
                                  f"normalised {what} command [-1, 1] (AETR / 4500)", (
            Source("AETR", (fld,), scale=1.0 / 4500.0),)))
    ch.append(StandardChannel("dt", "", "continuous", "throttle command [0, 1]", (
        Source("AETR", ("Thr",), "%"), Source("CTUN", ("ThrOut",), "%"))))
    ch += [StandardChannel(f"pwm{i}", "", "continuous", f"servo output {i + 1} (PWM µs)", (
        Source("RCOU", (f"C{i + 1}",)),)) for i in range(14)]
    ch.append(StandardChannel("mode", "", "discrete", "flight mode number (MODE.ModeNum)", (
        Source("MODE", ("ModeNum",)),)))
    return tuple(ch) + _DERIVED


_QUATERNION = ("q0", "q1", "q2", "q3")
_AIR = ("vn", "ve", "vd", *_QUATERNION)          # air data: ground velocity and attitude
_ACCEL = ("ax", "ay", "az", *_QUATERNION)        # inertial acceleration: specific force, attitude

#: channels computed after alignment (aerosid.preprocess.align) from other standard channels
_DERIVED = (
    StandardChannel("phi", "rad", "continuous", "roll angle (ZYX) from the quaternion",
                    derived=_QUATERNION),
    StandardChannel("theta", "rad", "continuous", "pitch angle (ZYX) from the quaternion",
                    derived=_QUATERNION),
    StandardChannel("psi", "rad", "continuous", "yaw angle (ZYX) from the quaternion",
                    derived=_QUATERNION),
    StandardChannel("V_a", "m/s", "continuous",
                    "airspeed from ground velocity minus wind (eq. 2)",
                    derived=_AIR),
    StandardChannel("alpha", "rad", "continuous",
                    "angle of attack from ground velocity minus wind (eq. 3)",
                    derived=_AIR),
    StandardChannel("beta", "rad", "continuous",
                    "sideslip from ground velocity minus wind (eq. 4)",
                    derived=_AIR),
    StandardChannel("u", "m/s", "continuous", "body velocity relative to the air along x",
                    derived=_AIR),
    StandardChannel("v", "m/s", "continuous", "body velocity relative to the air along y",
                    derived=_AIR),
    StandardChannel("w", "m/s", "continuous", "body velocity relative to the air along z",
                    derived=_AIR),
    StandardChannel("ax_i", "m/s^2", "continuous",
                    "body inertial acceleration along x (specific force + gravity)",
                    derived=_ACCEL),
    StandardChannel("ay_i", "m/s^2", "continuous",
                    "body inertial acceleration along y (specific force + gravity)",
                    derived=_ACCEL),
    StandardChannel("az_i", "m/s^2", "continuous",
                    "body inertial acceleration along z (specific force + gravity)",
                    derived=_ACCEL),
)

PX4_CHANNELS: tuple[StandardChannel, ...] = _px4()
ARDUPILOT_CHANNELS: tuple[StandardChannel, ...] = _ardupilot()


def channel_map(firmware: str) -> tuple[StandardChannel, ...]:
    """Standard channels of ``firmware`` (``'PX4'`` or ``'ArduPilot'``).

    For ArduPilot the Euler angles come from ATT; the derived ``phi``,
    ``theta``, ``psi`` entries apply only where no direct source exists.
    """
    return PX4_CHANNELS if firmware == "PX4" else ARDUPILOT_CHANNELS


def by_name(channels: Sequence[StandardChannel]) -> dict[str, StandardChannel]:
    """``name -> StandardChannel``; a direct source wins over a derived entry."""
    out: dict[str, StandardChannel] = {}
    for c in channels:
        if c.name not in out:
            out[c.name] = c
    return out
