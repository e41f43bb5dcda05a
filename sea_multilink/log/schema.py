"""The column schema of a log: names only (docs/log-format.md).

Which columns a log has, in which order, and how a header name splits into group, joint or
sensor, and axis. Nothing here needs Pinocchio: a robot is only asked for its joint and sensor
names and its config (:class:`RobotLike`, which :class:`~sea_multilink.robot.SeaRobot` is).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Protocol, runtime_checkable

from sea_multilink.config import RobotConfig, valid_name
from sea_multilink.errors import InputError

__all__ = [
    "AXES",
    "JOINT_GROUPS",
    "PATTERNS",
    "TRUTH_GROUPS",
    "RobotLike",
    "check_names",
    "columns_for",
    "parse_column",
    "short_list",
    "valid_name",
]

#: Accelerometer axes, in column order.
AXES = ("x", "y", "z")
#: Ground-truth groups, in column order (``true.<group>.<joint>``).
TRUTH_GROUPS = ("q", "dq", "ddq", "theta", "tau_ext")
#: Per-joint groups sampled every tick, in column order (``<group>.<joint>``).
JOINT_GROUPS = ("q", "theta", "tau_m")


@runtime_checkable
class RobotLike(Protocol):
    """What the log layer asks of a robot: names and config (a SeaRobot is one)."""

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def sensor_names(self) -> tuple[str, ...]: ...

    @property
    def contact_names(self) -> tuple[str, ...]: ...

    @property
    def config(self) -> RobotConfig: ...


def check_names(names: object, what: str) -> tuple[str, ...]:
    """Names usable in a CSV header without quoting, unique; as a tuple."""
    if isinstance(names, str) or not isinstance(names, Iterable):
        raise InputError(f"{what} must be a sequence of names, got {names!r}")
    out: list[str] = []
    for n in names:
        if not isinstance(n, str) or not valid_name(n):
            raise InputError(
                f"{what}: {n!r} cannot be used in a CSV header; names must be non-empty "
                "strings without commas, quotes, line breaks or surrounding spaces"
            )
        out.append(n)
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise InputError(f"{what} has duplicates {dup}: names must be unique")
    return tuple(out)


def _selected(
    value: bool | Iterable[str], field: str, names: Sequence[str], default: set[str], kind: str
) -> list[str]:
    """The names (in ``names``' order) an optional column group covers: True the ``default``
    ones, False none, or the names given (each must be one of ``names``: InputError)."""
    if value is True:
        return [x for x in names if x in default]
    if value is False:
        return []
    wanted = check_names(value, field)
    unknown = [x for x in wanted if x not in names]
    if unknown:
        raise InputError(f"{field} names {unknown}, which are not {kind} {list(names)}")
    return [x for x in names if x in wanted]


def columns_for(
    robot_or_joints: RobotLike | Sequence[str],
    sensors: Sequence[str] | None = None,
    *,
    with_ref: bool | Iterable[str] = False,
    with_gyro: bool | Iterable[str] = False,
    with_truth: bool = False,
    with_tau_d: Iterable[str] = (),
) -> list[str]:
    """The header of a log, in the order :func:`write_log` writes it.

    Args:
        robot_or_joints: a SeaRobot (its joints and accelerometers), or joint names.
        sensors: accelerometer names (only with joint names; default none).
        with_ref: ``tau_ext_ref.<joint>`` columns: False for none; True for the joints with a
            ``torque_sensor`` in the robot's config (all joints when given names); or the
            names of the joints (written in joint order).
        with_gyro: ``gyro.<sensor>.{x,y,z}`` columns: False for none; True for the sensors
            with a ``gyro`` in the robot's config (all sensors when given names); or the
            names of the sensors (written in sensor order).
        with_truth: add the five ``true.*`` groups for every joint.
        with_tau_d: the joints with a ``tau_d.<joint>`` column (written in joint order).

    Order: t, q.*, theta.*, tau_m.*, acc.<sensor>.{x,y,z}, gyro.<sensor>.{x,y,z},
    tau_ext_ref.*, tau_d.*, true.q.*, true.dq.*, true.ddq.*, true.theta.*, true.tau_ext.*
    (joints and sensors in their order).
    """
    if isinstance(robot_or_joints, RobotLike):
        if sensors is not None:
            raise InputError("columns_for: give sensors only with joint names, not with a robot")
        robot = robot_or_joints
        joints, sens = tuple(robot.joint_names), tuple(robot.sensor_names)
        sensor_joints = {j.name for j in robot.config.joints if j.torque_sensor is not None}
        gyro_sensors = {a.name for a in robot.config.accelerometers if a.gyro is not None}
    else:
        joints = check_names(robot_or_joints, "joint names")
        sens = check_names(sensors if sensors is not None else (), "sensor names")
        sensor_joints = set(joints)
        gyro_sensors = set(sens)
    gyros = _selected(with_gyro, "with_gyro", sens, gyro_sensors, "sensors")
    ref = _selected(with_ref, "with_ref", joints, sensor_joints, "joints")
    cols = ["t"]
    for g in JOINT_GROUPS:
        cols += [f"{g}.{j}" for j in joints]
    for s in sens:
        cols += [f"acc.{s}.{ax}" for ax in AXES]
    for s in gyros:
        cols += [f"gyro.{s}.{ax}" for ax in AXES]
    cols += [f"tau_ext_ref.{j}" for j in ref]
    wanted_d = set(check_names(tuple(with_tau_d), "with_tau_d")) if with_tau_d else set()
    unknown_d = sorted(wanted_d - set(joints))
    if unknown_d:
        raise InputError(f"with_tau_d names {unknown_d}, which are not joints {list(joints)}")
    cols += [f"tau_d.{j}" for j in joints if j in wanted_d]
    if with_truth:
        for g in TRUTH_GROUPS:
            cols += [f"true.{g}.{j}" for j in joints]
    return cols


def parse_column(name: str) -> tuple[str, str, int] | None:
    """Header name -> (group, joint or sensor, axis index or -1), None if not in the format.

    Groups: "t", "q", "theta", "tau_m", "acc", "gyro", "tau_ext_ref", "tau_d", "f_d", "true.q", ...,
    "true.tau_ext".
    """
    if name == "t":
        return ("t", "", -1)
    out: tuple[str, str, int] | None = None
    if name.startswith("true."):
        rest = name[5:]
        for g in TRUTH_GROUPS:
            if rest.startswith(g + "."):
                out = ("true." + g, rest[len(g) + 1 :], -1)
                break
    elif name.startswith("f_d."):
        out = ("f_d", name[4:], -1)
    elif name.startswith(("acc.", "gyro.")):
        group, _, rest = name.partition(".")
        sensor, _, axis = rest.rpartition(".")
        if axis in AXES:
            out = (group, sensor, AXES.index(axis))
    else:
        for g in (*JOINT_GROUPS, "tau_ext_ref", "tau_d"):
            if name.startswith(g + "."):
                out = (g, name[len(g) + 1 :], -1)
                break
    return out if out is not None and valid_name(out[1]) else None


PATTERNS = (
    "t, q.<joint>, theta.<joint>, tau_m.<joint>, acc.<sensor>.{x,y,z}, gyro.<sensor>.{x,y,z}, "
    "tau_ext_ref.<joint>, "
    "tau_d.<joint>, f_d.<contact>, "
    "true.{q,dq,ddq,theta,tau_ext}.<joint>"
)


def short_list(names: Sequence[str], limit: int = 12) -> str:
    shown = list(names[:limit])
    return str(shown) if len(names) <= limit else f"{shown[:-1]} ... ({len(names)} in all)"
