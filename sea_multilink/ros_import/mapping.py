"""The import mapping: which topic and field of a recording feeds which log column (docs/import.md).

A YAML file, validated into frozen pydantic models, then resolved against a robot into one
:class:`Channel` per log column group (``q.<joint>``, ``theta.<joint>``, ``tau_m.<joint>``,
``tau_ext_ref.<joint>``, ``acc.<sensor>.{x,y,z}``) with the factor that turns the recorded
number into the log's SI value at the link side::

    value = raw · unit · scale · (1 / gear ratio for a motor-side angle | gear ratio for a
            motor-side torque) + offset

Problems raise :class:`~sea_multilink.errors.MappingError` naming the file, the key, the value
and what is allowed. Which message fields exist is checked later, against the recording
(:mod:`sea_multilink.ros_import.recording`).
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    NonNegativeInt,
    Tag,
    ValidationError,
    field_validator,
)

from sea_multilink.config import safe_load_unique
from sea_multilink.errors import MappingError
from sea_multilink.robot import SeaRobot

__all__ = ["G0", "Channel", "ImportMapping", "load_mapping", "parse_mapping", "resolve_channels"]

#: Standard gravity [m/s²], the factor of an accelerometer recorded in g.
G0 = 9.80665
_ANGLE_UNITS = {"rad": 1.0, "deg": 3.141592653589793 / 180.0}
_ACC_UNITS = {"m/s^2": 1.0, "g": G0}
_GYRO_UNITS = {"rad/s": 1.0, "deg/s": 3.141592653589793 / 180.0}
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class _Source(_Frozen):
    """Where one signal comes from; every key but ``topic`` has a default."""

    topic: str = Field(min_length=1, description="topic name in the recording")
    field: str | None = Field(
        None, description="dotted path in the message (default: by message type)"
    )
    frame_id: str | None = Field(None, description="only messages with this header.frame_id")
    stamp: Literal["header", "log"] | None = Field(
        None, description="header.stamp or the recording's log time (default: the file's)"
    )
    scale: FiniteFloat = Field(1.0, description="factor on the raw value [-]")
    offset: FiniteFloat = Field(0.0, description="added after conversion [SI]")

    @field_validator("scale")
    @classmethod
    def _nonzero(cls, v: float) -> float:
        if v == 0.0:
            raise ValueError("scale 0 would erase the signal; give a non-zero factor")
        return v


class _PerJoint(_Frozen):
    name: str | None = Field(None, description="JointState: the name in the message")
    index: NonNegativeInt | None = Field(None, description="arrays: the element")


class _Group(_Frozen):
    prefix: str = Field("", description="JointState: name in the message = prefix + joint")
    names: dict[str, str] = Field(default_factory=dict, description="joint -> message name")
    indices: dict[str, NonNegativeInt] = Field(
        default_factory=dict, description="joint -> array element (default: joint order)"
    )


class _Angle(_Frozen):
    unit: Literal["rad", "deg"] = "rad"
    side: Literal["link", "motor"] = Field(
        "link", description="motor: the motor's own angle, divided by the gear ratio"
    )


class _Torque(_Frozen):
    side: Literal["link", "motor"] = Field(
        "link", description="motor: motor-side torque, multiplied by the gear ratio"
    )


class AngleSource(_Source, _Angle, _PerJoint):
    """An encoder of one joint (q or theta) [rad or deg]."""


class AngleGroup(_Source, _Angle, _Group):
    """The encoders of every joint from one topic."""


class TorqueSource(_Source, _Torque, _PerJoint):
    """The motor torque of one joint [N·m, times scale]."""


class TorqueGroup(_Source, _Torque, _Group):
    """The motor torques of every joint from one topic."""


class RefSource(_Source, _PerJoint):
    """A reference torque sensor [N·m, times scale: a force times its lever arm]."""


class AccSource(_Source):
    """An accelerometer: a 3-vector field (default ``linear_acceleration`` of an Imu)."""

    unit: Literal["m/s^2", "g"] = "m/s^2"


class GyroSource(_Source):
    """A gyroscope: a 3-vector field (default ``angular_velocity`` of an Imu)."""

    unit: Literal["rad/s", "deg/s"] = "rad/s"


def _form(value: Any) -> str | None:
    """A joint group is one source for every joint (it has a ``topic``) or one per joint."""
    if isinstance(value, dict):
        return "all_joints" if "topic" in value else "per_joint"
    if isinstance(value, BaseModel):
        return "all_joints"
    return None


_JOINT_FORM = Discriminator(
    _form,
    custom_error_type="joint_form",
    custom_error_message="a mapping: either one source for every joint "
    "({topic: ..., field: ...}) or one per joint ({<joint>: {topic: ...}, ...})",
)
AngleSpec = Annotated[
    Annotated[AngleGroup, Tag("all_joints")] | Annotated[dict[str, AngleSource], Tag("per_joint")],
    _JOINT_FORM,
]
TorqueSpec = Annotated[
    Annotated[TorqueGroup, Tag("all_joints")]
    | Annotated[dict[str, TorqueSource], Tag("per_joint")],
    _JOINT_FORM,
]


class ImportMapping(_Frozen):
    """The whole mapping file (docs/import.md)."""

    stamp: Literal["header", "log"] = Field(
        "header", description="default time of a sample: header.stamp or the log time"
    )
    q: AngleSpec = Field(description="link encoders")
    theta: AngleSpec = Field(description="motor encoders")
    tau_m: TorqueSpec = Field(description="motor torques")
    accelerometers: dict[str, AccSource] = Field(default_factory=dict)
    gyros: dict[str, GyroSource] = Field(
        default_factory=dict, description="optional: the gyro of an IMU, by its sensor name"
    )
    tau_ext_ref: dict[str, RefSource] = Field(default_factory=dict)
    path: Path | None = Field(None, exclude=True)


# ---------------------------------------------------------------------------- errors
_TAGS = ("all_joints", "per_joint")


def _key(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + str(part)
    return out


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The model validating the mapping at pydantic location ``loc`` (tags and dict keys
    followed), for listing the keys allowed there."""
    ann: Any = ImportMapping
    for part in loc:
        origin = typing.get_origin(ann)
        if origin is Annotated:
            ann = typing.get_args(ann)[0]
            origin = typing.get_origin(ann)
        if isinstance(part, str) and part in _TAGS and origin is not None:
            members = [typing.get_args(m) for m in typing.get_args(ann)]
            ann = next(m[0] for m in members if part in [getattr(x, "tag", None) for x in m])
            continue
        if origin is dict:
            ann = typing.get_args(ann)[1]
            continue
        if isinstance(ann, type) and issubclass(ann, BaseModel) and part in ann.model_fields:
            ann = ann.model_fields[part].annotation
            continue
        return None
    if typing.get_origin(ann) is Annotated:
        ann = typing.get_args(ann)[0]
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def _message(err: ValidationError) -> tuple[str, str]:
    first = err.errors()[0]
    raw = tuple(first["loc"])
    loc = tuple(p for p in raw if p not in _TAGS)
    key = _key(loc)
    kind = first["type"]
    if kind == "extra_forbidden":
        model = _model_at(raw[:-1])
        allowed = sorted(n for n in model.model_fields if n != "path") if model else []
        msg = f"unknown key '{loc[-1]}'" + (f"; allowed keys here: {allowed}" if allowed else "")
    elif kind == "missing":
        model = _model_at(raw[:-1])
        need = [n for n, f in model.model_fields.items() if f.is_required()] if model else []
        msg = "required key is missing" + (f"; required keys here: {need}" if need else "")
    elif kind == "value_error":
        msg = f"value {first.get('input')!r}: " + first["msg"].removeprefix("Value error, ")
    else:
        msg = f"value {first.get('input')!r} is not allowed: {first['msg']}"
    more = len(err.errors()) - 1
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''} in this file)"
    return key, msg


def parse_mapping(data: Any, path: str | Path | None = None) -> ImportMapping:
    """Validate an already-parsed YAML mapping; ``path`` is used in messages."""
    if not isinstance(data, dict):
        raise MappingError(
            "the mapping file must hold a mapping of keys (q, theta, tau_m, accelerometers, "
            f"tau_ext_ref, stamp), got {type(data).__name__}",
            file=path,
        )
    try:
        m = ImportMapping.model_validate(data)
    except ValidationError as e:
        key, msg = _message(e)
        raise MappingError(msg, file=path, key=key) from None
    return m.model_copy(update={"path": Path(path) if path is not None else None})


def load_mapping(path: str | Path) -> ImportMapping:
    """Read and validate a mapping file.

    Raises:
        MappingError: unreadable file, YAML syntax error, schema violation (file, key, value,
            what is allowed).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise MappingError(f"not UTF-8 text ({e.reason})", file=p) from None
    except OSError as e:
        raise MappingError(f"cannot read the mapping file: {e.strerror}", file=p) from None
    try:
        data = safe_load_unique(text)  # a duplicate key is an error, not the last one wins
    except yaml.YAMLError as e:
        raise MappingError(f"not valid YAML: {e}", file=p) from None
    return parse_mapping(data, p)


# ---------------------------------------------------------------------------- channels
@dataclass(frozen=True)
class Channel:
    """One log signal and where it comes from, resolved against a robot.

    Attributes:
        column: the log column (``q.joint``) or, for an accelerometer, its prefix
            (``acc.acc``: the columns are ``.x``, ``.y``, ``.z``).
        kind: ``q``, ``theta``, ``tau_m``, ``tau_ext_ref``, ``acc`` or ``gyro``.
        index: the joint's (or sensor's) index in the robot's order.
        key: the mapping key that defines it (for messages), e.g. ``theta.joint``.
        topic, field, frame_id, stamp: as in the mapping (field None: the type's default).
        name: JointState element name (None: not selected by name).
        element: array element (None: not selected by index).
        factor, offset: value = raw · factor + offset (SI, link side).
    """

    column: str
    kind: str
    index: int
    key: str
    topic: str
    field: str | None
    frame_id: str | None
    stamp: str
    name: str | None
    element: int | None
    factor: float
    offset: float

    @property
    def every_tick(self) -> bool:
        """q, theta and tau_m need a sample in every tick (docs/log-format.md)."""
        return self.kind in ("q", "theta", "tau_m")

    @property
    def stream(self) -> tuple[str, str | None, str]:
        """Messages that share stamps: (topic, frame_id filter, stamp source)."""
        return (self.topic, self.frame_id, self.stamp)


def _unknown(m: ImportMapping, key: str, names: Any, allowed: list[str], what: str) -> None:
    bad = [n for n in names if n not in allowed]
    if bad:
        raise MappingError(
            f"{what} {bad} not in the robot; the robot's {what}s: {allowed}",
            file=m.path,
            key=f"{key}.{bad[0]}",
        )


def resolve_channels(m: ImportMapping, robot: SeaRobot) -> list[Channel]:
    """The channels of every log column the robot needs, in the log's column order.

    Raises:
        MappingError: a joint or sensor the robot does not have, a joint or accelerometer
            without a source, ``side: motor`` for q.
    """
    joints = list(robot.joint_names)
    channels: list[Channel] = []
    for kind in ("q", "theta", "tau_m"):
        spec = getattr(m, kind)
        if isinstance(spec, dict):
            _unknown(m, kind, spec, joints, "joint")
            missing = [j for j in joints if j not in spec]
            if missing:
                raise MappingError(
                    f"no source for joints {missing}: every joint needs {kind} (a log has "
                    f"q, theta and tau_m for every joint); robot joints: {joints}",
                    file=m.path,
                    key=kind,
                )
        else:
            _unknown(m, f"{kind}.names", spec.names, joints, "joint")
            _unknown(m, f"{kind}.indices", spec.indices, joints, "joint")
        for i, j in enumerate(joints):
            src = spec[j] if isinstance(spec, dict) else spec
            key = f"{kind}.{j}" if isinstance(spec, dict) else kind
            side = src.side
            if kind == "q" and side == "motor":
                raise MappingError(
                    "value 'motor' is not allowed: q is the link encoder; side: motor applies "
                    "to theta and tau_m",
                    file=m.path,
                    key=f"{key}.side",
                )
            if isinstance(spec, dict):
                name = src.name if src.name is not None else j
                element = src.index if src.index is not None else i
            else:
                name = spec.names.get(j, spec.prefix + j)
                element = spec.indices.get(j, i)
            factor = src.scale
            if kind in ("q", "theta"):
                factor *= _ANGLE_UNITS[src.unit]
            gear = float(robot.gear_ratio[i])
            if side == "motor":
                factor = factor / gear if kind == "theta" else factor * gear
            channels.append(_channel(m, f"{kind}.{j}", kind, i, key, src, name, element, factor))
    sensors = list(robot.sensor_names)
    _unknown(m, "accelerometers", m.accelerometers, sensors, "accelerometer")
    missing = [s for s in sensors if s not in m.accelerometers]
    if missing:
        raise MappingError(
            f"no source for accelerometers {missing}: every accelerometer of the robot needs "
            f"one (a log has acc.<sensor>.x/y/z for each); robot accelerometers: {sensors}",
            file=m.path,
            key="accelerometers",
        )
    for i, s in enumerate(sensors):
        a = m.accelerometers[s]
        factor = a.scale * _ACC_UNITS[a.unit]
        channels.append(
            _channel(m, f"acc.{s}", "acc", i, f"accelerometers.{s}", a, None, None, factor)
        )
    _unknown(m, "gyros", m.gyros, sensors, "accelerometer")
    for i, s in enumerate(sensors):
        if s in m.gyros:
            g = m.gyros[s]
            factor = g.scale * _GYRO_UNITS[g.unit]
            channels.append(
                _channel(m, f"gyro.{s}", "gyro", i, f"gyros.{s}", g, None, None, factor)
            )
    _unknown(m, "tau_ext_ref", m.tau_ext_ref, joints, "joint")
    for i, j in enumerate(joints):
        if j in m.tau_ext_ref:
            r = m.tau_ext_ref[j]
            name = r.name if r.name is not None else j
            element = r.index if r.index is not None else i
            channels.append(
                _channel(
                    m, f"tau_ext_ref.{j}", "tau_ext_ref", i, f"tau_ext_ref.{j}", r, name, element,
                    r.scale,
                )
            )  # fmt: skip
    return channels


def _channel(
    m: ImportMapping,
    column: str,
    kind: str,
    index: int,
    key: str,
    src: _Source,
    name: str | None,
    element: int | None,
    factor: float,
) -> Channel:
    return Channel(
        column=column,
        kind=kind,
        index=index,
        key=key,
        topic=src.topic,
        field=src.field,
        frame_id=src.frame_id,
        stamp=src.stamp or m.stamp,
        name=name,
        element=element,
        factor=float(factor),
        offset=float(src.offset),
    )
