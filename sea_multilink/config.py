"""The robot configuration: one YAML file per robot, validated into frozen pydantic models.

The schema is documented field by field in docs/config.md. This module checks what can be
checked without the URDF (types, signs, ranges, duplicate names); :mod:`sea_multilink.robot`
checks the names against the URDF. Paths inside the YAML are relative to the YAML file.

Units are SI throughout: rad, rad/s, m, m/s², N·m, kg·m², s, Hz.
"""

from __future__ import annotations

import difflib
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, get_args, get_origin

import numpy as np
import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from sea_multilink.errors import ConfigError

Vec3 = Annotated[tuple[float, float, float], Field(description="3-vector")]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]

#: A URDF given as ``example-robot-data:<path below robots/>`` is looked up in the installed
#: example-robot-data package (never on the network).
EXAMPLE_ROBOT_DATA_PREFIX = "example-robot-data:"


def _allows_bool(annotation: Any) -> bool:
    """Whether a field's type admits a boolean (``bool`` itself or a union/container of it)."""
    return annotation is bool or any(_allows_bool(a) for a in get_args(annotation))


#: Characters a name cannot hold: joint, sensor and contact names head log columns
#: (docs/log-format.md), which are written without quoting.
_BAD_NAME = re.compile(r'[,"\r\n]')


def valid_name(n: object) -> bool:
    """A name usable in a CSV header without quoting: non-empty, no surrounding spaces, no
    comma, quote or line break."""
    return isinstance(n, str) and bool(n) and n == n.strip() and not _BAD_NAME.search(n)


def _column_name(v: str) -> str:
    if not valid_name(v):
        raise ValueError(
            f"{v!r} cannot be a name here: it heads log columns, so it must be non-empty, "
            "without surrounding spaces, commas, quotes or line breaks"
        )
    return v


#: A name that heads log columns (joints, sensors, contacts, the robot).
ColumnName = Annotated[str, AfterValidator(_column_name)]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_boolean_number(cls, value: Any, info: ValidationInfo) -> Any:
        """Refuse a boolean where a number is expected: YAML reads true/false/yes/no/on/off
        as booleans, which pydantic would otherwise take as 1 and 0 (``stiffness: yes``
        would load as K = 1 N·m/rad)."""
        field = cls.model_fields.get(info.field_name or "")
        if field is None or _allows_bool(field.annotation):
            return value
        if isinstance(value, dict) and get_origin(field.annotation) is dict:
            items = list(value.values())
        elif isinstance(value, (list, tuple)):
            items = list(value)
        else:
            items = [value]
        if any(isinstance(v, bool) for v in items):
            raise ValueError(
                f"value {value!r} is not allowed: a boolean (YAML reads true/false/yes/no/on/off "
                "as one) where this key takes a number (docs/config.md)"
            )
        return value


class TorqueSensorConfig(_Frozen):
    """Reference joint-torque sensor (the paper's force sensor times its lever arm, Table 3)."""

    rate: PositiveFloat = Field(description="output rate [Hz]")
    resolution: NonNegativeFloat = Field(description="quantisation step [N·m]")
    range: PositiveFloat = Field(description="saturation at ±range [N·m]")
    latency: NonNegativeFloat = Field(0.0, description="delay of the output [s]")
    noise: NonNegativeFloat = Field(0.0, description="white-noise standard deviation [N·m]")


class SeaJointConfig(_Frozen):
    """One series elastic actuator: motor, gear, spring, link (Eq. 1-5)."""

    name: ColumnName
    stiffness: PositiveFloat = Field(description="spring stiffness K [N·m/rad]")
    motor_inertia: PositiveFloat = Field(description="J_m reflected to the link side [kg·m²]")
    motor_viscous: NonNegativeFloat = Field(description="f_v [N·m·s/rad]")
    motor_coulomb: NonNegativeFloat = Field(description="f_c [N·m]")
    link_viscous: NonNegativeFloat = Field(description="C_link [N·m·s/rad]")
    gear_ratio: PositiveFloat = Field(description="motor revolutions per link revolution [-]")
    motor_encoder_bits: Annotated[int, Field(ge=1, le=32)] = Field(
        description="counts per motor revolution = 2**bits, before the gear"
    )
    link_encoder_bits: Annotated[int, Field(ge=1, le=32)] = Field(
        description="counts per link revolution = 2**bits"
    )
    torque_limit: PositiveFloat = Field(description="|tau_m| saturation at the link side [N·m]")
    motor_torque_noise: NonNegativeFloat = Field(
        0.0, description="std of the logged motor torque (current sensing) [N·m]"
    )
    torque_sensor: TorqueSensorConfig | None = None


def _angle_in_radians(v: float) -> float:
    """A mount angle [rad] is within ±2π: beyond, it was written in degrees."""
    if abs(v) > 2 * math.pi:
        raise ValueError(
            f"{v:g} is not an angle in radians within ±2π (written in degrees? {v:g}° is "
            f"{math.radians(v):.6g} rad)"
        )
    return v


class DhMount(_Frozen):
    """Mount pose in the paper's four-parameter form (Eq. 10-12).

    T = Rotz(theta_S) Transz(d_S) Transx(r_S) Rotx(alpha_S), relative to the joint-axis frame
    of the link (z along the joint axis, see docs/config.md). Eq. 10 in the paper writes
    Rotz(alpha_S); the matrix of Eq. 11 is Rotx(alpha_S), which is what is meant and used.
    """

    theta_S: FiniteFloat = Field(description="[rad]")
    d_S: FiniteFloat = Field(description="[m]")
    r_S: FiniteFloat = Field(description="[m]")
    alpha_S: FiniteFloat = Field(description="[rad]")

    @field_validator("theta_S", "alpha_S")
    @classmethod
    def _radians(cls, v: float) -> float:
        return _angle_in_radians(v)


class XyzRpyMount(_Frozen):
    """Mount pose as in URDF: translation xyz [m] and roll-pitch-yaw rpy [rad] in the link frame."""

    xyz: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("rpy")
    @classmethod
    def _radians(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        for x in v:
            _angle_in_radians(x)
        return v


def _mount_form(value: Any) -> str | None:
    """Which mount form a YAML mapping is written in: xyz/rpy keys select the URDF form."""
    if isinstance(value, dict):
        urdf = "xyz" in value or "rpy" in value
        if urdf and any(k in value for k in DhMount.model_fields):
            return None  # keys of both forms: the union's error says so
        return "xyz_rpy" if urdf else "dh"
    if isinstance(value, XyzRpyMount):
        return "xyz_rpy"
    if isinstance(value, DhMount):
        return "dh"
    return None


#: Tags of the mount union; pydantic puts them in error locations (dropped from the key).
_MOUNT_FORMS: dict[str, type[BaseModel]] = {"dh": DhMount, "xyz_rpy": XyzRpyMount}

Mount = Annotated[
    Annotated[DhMount, Tag("dh")] | Annotated[XyzRpyMount, Tag("xyz_rpy")],
    Discriminator(
        _mount_form,
        custom_error_type="mount_form",
        custom_error_message="a mount is a mapping, either {theta_S, d_S, r_S, alpha_S} "
        "(four-parameter DH form) or {xyz, rpy} (URDF form), not keys of both",
    ),
]


class MountUncertainty(_Frozen):
    """Prior standard deviations of an accelerometer's mount and bias (calibration's MAP fit):
    per position coordinate [m], per rotation angle [rad], per bias axis [m/s²]."""

    position: PositiveFloat = 0.02
    angle: PositiveFloat = 0.0872664626  # 5°
    bias: PositiveFloat = 0.5


class GyroConfig(_Frozen):
    """A 3-axis gyroscope beside an accelerometer (a 6-axis IMU): it shares the
    accelerometer's mount (same sensor frame) and reads the link's angular velocity in that
    frame plus its bias (docs/config.md, "Gyroscopes"). ``rate``, ``bandwidth``,
    ``filter_order`` and ``latency`` left out are the accelerometer's."""

    noise: NonNegativeFloat = Field(description="white-noise std per axis per sample [rad/s]")
    bias: Vec3 = (0.0, 0.0, 0.0)
    range: PositiveFloat = Field(description="saturation at ±range per axis [rad/s]")
    resolution: NonNegativeFloat = Field(0.0, description="quantisation step [rad/s]")
    rate: PositiveFloat | None = Field(None, description="output rate [Hz]")
    bandwidth: PositiveFloat | None = Field(None, description="low-pass cutoff [Hz]")
    filter_order: Literal[1, 2] | None = Field(None, description="Butterworth order (1 or 2)")
    latency: NonNegativeFloat | None = Field(None, description="delay of the output [s]")


class AccelerometerConfig(_Frozen):
    """A 3-axis accelerometer fixed to a link (Table 2 of the paper), optionally with a
    gyroscope on the same mount (``gyro``)."""

    name: ColumnName
    link: str = Field(description="URDF link the sensor is fixed to")
    joint: str = Field(description="SEA joint whose filter uses this sensor")
    mount: Mount
    bias: Vec3 = (0.0, 0.0, 0.0)
    noise: NonNegativeFloat = Field(description="white-noise std per axis [m/s²]")
    range: PositiveFloat = Field(description="saturation at ±range per axis [m/s²]")
    resolution: NonNegativeFloat = Field(description="quantisation step [m/s²]")
    rate: PositiveFloat = Field(description="output rate [Hz]")
    bandwidth: PositiveFloat = Field(description="the sensor's low-pass cutoff [Hz]")
    filter_order: Literal[1, 2] = Field(
        1, description="Butterworth order of that low-pass (1: first-order, 2: second-order)"
    )
    latency: NonNegativeFloat = Field(0.0, description="delay of the output [s]")
    mount_uncertainty: MountUncertainty = Field(
        default_factory=MountUncertainty,
        description="prior std of the mount and bias for calibration",
    )
    gyro: GyroConfig | None = Field(
        None, description="a gyroscope sharing this mount (a 6-axis IMU); None: none"
    )

    @model_validator(mode="after")
    def _gyro_defaults(self) -> AccelerometerConfig:
        """A gyro's rate, bandwidth, filter order and latency default to the accelerometer's
        (one IMU, one sampling clock and one filter setting, unless given)."""
        g = self.gyro
        if g is not None:
            fill = {
                k: getattr(self, k)
                for k in ("rate", "bandwidth", "filter_order", "latency")
                if getattr(g, k) is None
            }
            if fill:
                object.__setattr__(self, "gyro", g.model_copy(update=fill))
        return self


class PlateConfig(_Frozen):
    """Unilateral spring plate: a plane through ``position`` with outward ``normal`` (world)."""

    position: Vec3
    normal: Vec3

    @field_validator("normal")
    @classmethod
    def _nonzero_normal(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if np.linalg.norm(v) < 1e-9:
            raise ValueError(f"normal {list(v)} is not allowed: it must be a non-zero vector")
        return v


class ContactConfig(_Frozen):
    """A point of a link that can touch a spring plate."""

    name: ColumnName
    link: str
    point: Vec3 = Field(description="contact point in the link frame [m]")
    plate: PlateConfig
    stiffness: PositiveFloat = Field(description="normal stiffness [N/m]")
    damping: NonNegativeFloat = Field(0.0, description="normal damping [N·s/m]")


class SimConfig(_Frozen):
    """Simulator settings."""

    substeps: Annotated[int, Field(ge=2)] = Field(
        default=10,
        description="integration steps per control period Ts (internal rate = substeps/Ts)",
    )
    seed: int = 0


class EstimationConfig(_Frozen):
    """Estimator settings (docs/estimation.md). Per-joint values are a number for every joint
    or a list in the order of ``joints``."""

    filter: Literal["joint", "arm", "arm-dynamics"] = Field(
        default="arm",
        description="'arm' = one EKF over every joint and every link sensor (the default: it "
        "measures best on arm3 and the Panda, docs/estimation.md); 'joint' = one EKF per joint "
        "(the paper's bank, which the paper_rig config keeps); 'arm-dynamics' = the arm "
        "filter with the link-side dynamics as its process model and τ_ext as random-walk "
        "states (a Kalman-filter disturbance observer)",
    )
    tau_ext_psd: PositiveFloat | list[PositiveFloat] | None = Field(
        default=None,
        description="arm-dynamics: spectral density σ_τ² of τ_ext's random walk [N²m²/s]; "
        "None: per joint 3 N²/s × ℓ_j², ℓ_j the joint's lever (the largest distance from its "
        "axis to a centre of mass it moves, at least 5 cm, at the home pose): a force random "
        "walk at the links",
    )
    model_torque_psd: PositiveFloat | list[PositiveFloat] = Field(
        default=1.0e-6,
        description="arm-dynamics: spectral density σ_u² of the white generalised force the "
        "link model leaves out [N²m²·s]",
    )
    offset: Literal["measured", "model"] = Field(
        default="measured",
        description="a_offset of Eq. 20: 'measured' = the upstream accelerometer carried to the "
        "joint (Eq. 21); 'model' = Pinocchio kinematics of the upstream estimates",
    )
    jerk_psd: PositiveFloat | list[PositiveFloat] = Field(
        default=2.0e5,
        description="spectral density of the EKF's jerk-rate noise w (Eq. 18, 27) [rad²/s⁷]",
    )
    mob_gain: PositiveFloat | list[PositiveFloat] = Field(
        default=40.0, description="momentum observer gain K_O [1/s]"
    )
    rtob_cutoff: PositiveFloat | list[PositiveFloat] = Field(
        default=40.0, description="reaction torque observer cutoff g_r [rad/s]"
    )
    velocity_cutoff: PositiveFloat = Field(
        default=25.0,
        description="differentiation + filtering baseline cutoff [Hz] (feeds MOB, RTOB)",
    )
    sweeps: Annotated[int, Field(ge=1)] = Field(
        default=2,
        description="passes of the joint filters per tick (offsets from the previous pass)",
    )
    jerk_psd_window: Annotated[FiniteFloat, Field(ge=0.0)] = Field(
        default=0.01,
        description="arm filter: window [s] over which each joint's jerk density is scaled by "
        "its innovations (covariance matching: λ_j = mean NIS / mean entries used, within "
        "1e-2..1e2, docs/estimation.md); 0: jerk_psd stays fixed",
    )
    sensor_delay: bool = Field(
        default=False,
        description="predict each accelerometer reading at the state its latency and low-pass "
        "filter delay it to (docs/estimation.md, 'Sensor delay'); false: every reading is "
        "taken as of now",
    )


class ExcitationConfig(_Frozen):
    """Default excitation for identification (``sea-multilink excite`` and the main job):
    a finite Fourier series optimised for the regressor's condition number."""

    harmonics: Annotated[int, Field(ge=1, le=20)] = Field(default=5, description="L")
    f0: PositiveFloat = Field(default=0.1, description="base frequency [Hz]")
    v_max: PositiveFloat = Field(default=2.0, description="joint speed cap [rad/s]")
    a_max: PositiveFloat = Field(default=10.0, description="joint acceleration cap [rad/s²]")


class IdentificationConfig(_Frozen):
    """Identification settings."""

    excitation: ExcitationConfig = ExcitationConfig()


#: The longest control period [s] a config may give (10 Hz).
MAX_TS = 0.1


class RobotConfig(_Frozen):
    """The whole robot file. ``path`` is set by :func:`load_config` (not a YAML key)."""

    name: ColumnName
    urdf: str
    Ts: PositiveFloat = Field(description="control period [s]")
    gravity: Vec3 = (0.0, 0.0, -9.81)
    joints: list[SeaJointConfig] = Field(min_length=1)
    locked_joints: dict[str, FiniteFloat] = Field(default_factory=dict)
    accelerometers: list[AccelerometerConfig] = Field(default_factory=list)
    contacts: list[ContactConfig] = Field(default_factory=list)
    sim: SimConfig = SimConfig()
    estimation: EstimationConfig = EstimationConfig()
    identification: IdentificationConfig = IdentificationConfig()
    home: list[FiniteFloat] | None = Field(
        default=None, description="pose the scenarios start from [rad], in the order of joints"
    )
    calibration: str | None = Field(None, description="directory of identified values")
    path: Path | None = Field(None, exclude=True)

    @field_validator("joints", "accelerometers", "contacts")
    @classmethod
    def _unique_names(cls, items: list[Any], info: ValidationInfo) -> list[Any]:
        seen: dict[str, int] = {}
        for i, item in enumerate(items):
            if item.name in seen:
                raise ValueError(
                    f"duplicate name '{item.name}' in {info.field_name}[{seen[item.name]}] and "
                    f"{info.field_name}[{i}]: names must be unique"
                )
            seen[item.name] = i
        return items

    @field_validator("Ts")
    @classmethod
    def _control_period(cls, v: float) -> float:
        if v > MAX_TS:
            raise ValueError(
                f"{v:g} s is not a control period an SEA loop runs at (at most {MAX_TS:g} s: "
                f"the springs' dynamics are tens of Hz); Ts is in seconds (2 ms is 0.002)"
            )
        return v

    @field_validator("home")
    @classmethod
    def _home_per_joint(cls, v: list[float] | None, info: ValidationInfo) -> list[float] | None:
        n = len(info.data.get("joints", []))
        if v is not None and len(v) != n:
            raise ValueError(
                f"home has {len(v)} values; give one angle [rad] per joint ({n}), in the order "
                "of joints"
            )
        return v

    @field_validator("locked_joints")
    @classmethod
    def _locked_not_sea(cls, v: dict[str, float], info: ValidationInfo) -> dict[str, float]:
        sea = {j.name for j in info.data.get("joints", [])}
        both = sorted(sea & set(v))
        if both:
            raise ValueError(
                f"joints {both} are listed both as SEA joints and as locked_joints; "
                "a joint is either one or the other"
            )
        return v

    @property
    def base_dir(self) -> Path:
        """Directory that relative paths in the file are resolved against."""
        return self.path.parent if self.path is not None else Path.cwd()

    def resolve(self, relative: str) -> Path:
        """Resolve a path written in the YAML file (relative to the YAML file)."""
        p = Path(relative).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)

    def joint(self, name: str) -> SeaJointConfig:
        """The SEA joint called ``name``."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)


def faster_than_the_loop(cfg: RobotConfig) -> list[tuple[str, float]]:
    """The sensors whose ``rate`` is above the control rate 1/Ts, as (config key, rate [Hz]):
    a log holds at most one sample per tick (docs/log-format.md), so such a sensor is logged
    and simulated at 1/Ts, not at its rate."""
    limit = 1.0 / cfg.Ts * (1 + 1e-9)
    out = [
        (f"joints[{i}].torque_sensor.rate", j.torque_sensor.rate)
        for i, j in enumerate(cfg.joints)
        if j.torque_sensor is not None and j.torque_sensor.rate > limit
    ]
    for k, a in enumerate(cfg.accelerometers):
        if a.rate > limit:
            out.append((f"accelerometers[{k}].rate", a.rate))
        if a.gyro is not None and a.gyro.rate is not None and a.gyro.rate > limit:
            out.append((f"accelerometers[{k}].gyro.rate", a.gyro.rate))
    return out


def with_gyros(cfg: RobotConfig, gyro: dict[str, Any], bias: Any = None) -> RobotConfig:
    """``cfg`` with a gyroscope of spec ``gyro`` (the keys of :class:`GyroConfig`) on every
    accelerometer, validated as if written in the YAML; ``bias`` (n_sensors, 3) [rad/s], if
    given, sets each one's bias. For benchmarks and tests that add gyros to a bundled robot.

    Raises:
        ConfigError: the spec is not a valid ``gyro:`` block.
    """
    accs = []
    for k, a in enumerate(cfg.accelerometers):
        spec = dict(gyro)
        if bias is not None:
            spec["bias"] = tuple(float(v) for v in np.asarray(bias, float).reshape(-1, 3)[k])
        data = a.model_dump(mode="python")
        data["gyro"] = spec
        try:
            accs.append(AccelerometerConfig.model_validate(data))
        except ValidationError as e:
            key, msg = format_validation_error(e, data)
            raise ConfigError(msg, file=cfg.path, key=f"accelerometers[{k}].{key}") from None
    return cfg.model_copy(update={"accelerometers": accs})


def _key(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _user_loc(raw: tuple[Any, ...]) -> tuple[Any, ...]:
    """A pydantic error location as the user's keys.

    The mount union's tags ("dh", "xyz_rpy") follow "mount" in loc (kept for _model_at, not
    in the key); pydantic also puts the union members it tried in loc ("constrained-float",
    "list[constrained-float]"): no YAML key looks like that."""
    return tuple(
        p
        for i, p in enumerate(raw)
        if not (i > 0 and raw[i - 1] == "mount" and p in _MOUNT_FORMS)
        and not (isinstance(p, str) and ("-" in p or "[" in p))
    )


def format_validation_error(
    err: ValidationError, data: Any, where: str = "in this file"
) -> tuple[str, str]:
    """Turn the first pydantic error into (key, message with the value and what is allowed);
    the other keys with a problem are counted (``where``: where they are), not the union
    members pydantic tried for the same key."""
    first = err.errors()[0]
    raw = tuple(first["loc"])
    loc = _user_loc(raw)
    key = _key(loc)
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        model = _model_at(raw[:-1], data)
        allowed = sorted(model.model_fields) if model is not None else []
        allowed = [a for a in allowed if a != "path"]
        msg = f"unknown key '{loc[-1]}'" + (f"; allowed keys here: {allowed}" if allowed else "")
    elif first["type"] == "missing" and raw and isinstance(raw[-1], int):
        msg = f"entry {raw[-1]} is missing: a 3-vector needs 3 numbers [x, y, z]"
    elif first["type"] == "missing":
        model = _model_at(raw[:-1], data)
        required = [n for n, f in model.model_fields.items() if f.is_required()] if model else []
        msg = "required key is missing" + (f"; required keys here: {required}" if required else "")
        # a misspelt required key is both missing and unknown: name the unknown one here
        unknown = [
            str(e["loc"][-1])
            for e in err.errors()
            if e["type"] == "extra_forbidden" and tuple(e["loc"][:-1]) == raw[:-1]
        ]
        close = difflib.get_close_matches(str(raw[-1]), unknown, n=1)
        if close:
            msg += f"; this entry has the unknown key '{close[0]}': '{raw[-1]}' misspelt?"
    elif first["type"] == "value_error":
        # Our own validators: the message already names the value and what is allowed.
        msg = msg.removeprefix("Value error, ")
    else:
        msg = f"value {first.get('input')!r} is not allowed: {msg}"
    more = len({_key(_user_loc(tuple(e["loc"]))) for e in err.errors()} - {key})
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''} {where})"
    return key, msg


def _model_at(loc: tuple[Any, ...], data: Any) -> type[BaseModel] | None:
    """The pydantic model class that validates the mapping at ``loc`` (for listing allowed keys)."""
    model: Any = RobotConfig
    for i, part in enumerate(loc):
        if isinstance(part, int):
            continue
        if part == "mount" and i + 1 < len(loc) and loc[i + 1] in _MOUNT_FORMS:
            continue  # the tag that follows selects the model
        if i > 0 and loc[i - 1] == "mount" and part in _MOUNT_FORMS:
            model = _MOUNT_FORMS[part]
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = field.annotation
        args = getattr(ann, "__args__", ())
        candidates = [a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)]
        if not candidates:
            return None
        model = candidates[0]
    return model if isinstance(model, type) else None


def parse_config(data: Any, path: str | Path | None = None) -> RobotConfig:
    """Validate an already-parsed YAML mapping; ``path`` is used for messages and relative paths."""
    if not isinstance(data, dict):
        raise ConfigError(
            f"the file must hold a mapping of keys (name, urdf, Ts, joints, ...), "
            f"got {type(data).__name__}",
            file=path,
        )
    try:
        cfg = RobotConfig.model_validate(data)
    except ValidationError as e:
        key, msg = format_validation_error(e, data)
        raise ConfigError(msg, file=path, key=key) from None
    return cfg.model_copy(update={"path": Path(path).resolve() if path is not None else None})


def bundled_dir(kind: str) -> Path:
    """A directory of the bundled robots' files: ``configs``, ``urdf`` or ``calibration``.

    They live once, at the repository's top level; a wheel carries them under
    ``sea_multilink/_bundled/`` (pyproject.toml's force-include), a source checkout or an
    editable install reads the top level directly.
    """
    package = Path(__file__).resolve().parent
    for d in (package / "_bundled" / kind, package.parent / kind):
        if d.is_dir():
            return d
    raise ConfigError(f"the bundled robots' {kind}/ directory is missing from the installation")


def bundled_names() -> list[str]:
    """Names of the bundled robots (``paper_rig``, ``arm3``, ``panda``, ...)."""
    return sorted(p.stem for p in bundled_dir("configs").glob("*.yaml"))


def bundled_config_path(name: str) -> Path:
    """Path of a bundled robot's YAML."""
    names = bundled_names()
    if name not in names:
        raise ConfigError(f"no bundled robot called '{name}'; bundled robots: {names}")
    return bundled_dir("configs") / f"{name}.yaml"


def is_bundled(cfg: RobotConfig) -> bool:
    """True when ``cfg`` was loaded from a bundled robot's YAML."""
    return cfg.path is not None and cfg.path.parent == bundled_dir("configs")


def load_config(path_or_name: str | Path) -> RobotConfig:
    """Load a robot config from a YAML file, or a bundled robot by name.

    Raises:
        ConfigError: unreadable file, YAML syntax error, or a schema violation; the message
            names the file and the key.
    """
    p = Path(path_or_name)
    if not p.suffix and not p.exists():
        p = bundled_config_path(str(path_or_name))
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"cannot read the robot config: {e.strerror}", file=p) from None
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"not UTF-8 text: byte 0x{e.object[e.start]:02x} at offset {e.start} ({e.reason}); "
            "save the file as UTF-8 (it looks like Latin-1 or another legacy encoding)",
            file=p,
        ) from None
    try:
        data = safe_load_unique(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"not valid YAML: {e}", file=p) from None
    return parse_config(data, p)


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader, except that a key given twice in one mapping is an error (PyYAML
    silently keeps the last one: ``stiffness: 280`` then ``stiffness: 28`` would give 28)."""


def _construct_unique_mapping(
    loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False
) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    first_line: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)  # type: ignore[no-untyped-call]
        if key in first_line:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"duplicate key {key!r} (first given on line {first_line[key]}); each key "
                "appears once in a mapping",
                key_node.start_mark,
            )
        first_line[key] = key_node.start_mark.line + 1
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
    _construct_unique_mapping,  # type: ignore[arg-type]
)


def safe_load_unique(text: str) -> Any:
    """``yaml.safe_load`` that refuses duplicate keys (raises ``yaml.YAMLError``)."""
    return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
