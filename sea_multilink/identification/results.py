"""Result files of identification and calibration (written here; read and applied by
:mod:`sea_multilink.robot.calibration` when a config points to them).

Files (YAML, written atomically with :func:`sea_multilink.io_utils.atomic_write_text`)::

    calibration/<robot>/dynamics.yaml   K, link side, motor side per joint (+ validation)
    calibration/<robot>/<sensor>.yaml   one accelerometer's mount and bias

Each carries the values, their standard errors, the condition number, residuals, the data
it came from (log paths) and the date (UTC, ISO 8601). A robot config points to the
directory with ``calibration: <dir>`` (relative to the YAML file), and
``SeaRobot.from_yaml`` applies what it holds.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sea_multilink.config import RobotConfig, is_bundled
from sea_multilink.errors import InputError
from sea_multilink.io_utils import atomic_write_text
from sea_multilink.robot.calibration import calibration_dir


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()


def _plain(x: Any) -> Any:
    """numpy scalars and arrays to YAML-safe Python values (NaN/inf kept as floats)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating | float):
        return float(x)
    return x


def write_result(path: str | Path, data: dict[str, Any]) -> Path:
    """Write a result mapping as YAML, atomically."""
    text = yaml.safe_dump(_plain(data), sort_keys=False, allow_unicode=True, width=100)
    atomic_write_text(path, text)
    return Path(path)


@dataclass(frozen=True)
class ParameterValue:
    """A value with its standard error and whether the data determined it."""

    value: float
    std_error: float
    observable: bool = True

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "std_error": self.std_error, "observable": self.observable}

    def text(self) -> str:
        """``1.2345 ± 0.0012``, or the value marked as the prior's where the data did not
        determine it (the commands that read the result keep the config's value there)."""
        if not self.observable:
            return f"{self.value:.5g} (not determined by the data: the prior's, not applied)"
        return f"{self.value:.5g} ± {self.std_error:.2g}"


@dataclass(frozen=True)
class JointDynamics:
    """Identified SEA and link-side parameters of one joint (any may be None: not identified).

    Attributes hold :class:`ParameterValue` s: K [N·m/rad]; J_m [kg·m²], f_v [N·m·s/rad],
    f_c [N·m]; C_link [N·m·s/rad]; for a single joint also J_link [kg·m²], mgl_x, mgl_y
    [N·m]. ``diagnostics``: condition numbers, residuals, samples left out, validation.
    """

    name: str
    params: dict[str, ParameterValue]
    diagnostics: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DynamicsResult:
    """Contents of dynamics.yaml.

    Attributes:
        robot: config name. joints: per joint. link_parameters: x = [π; C_link] (10 per
        body in Pinocchio order, then C_link per joint), physically consistent, or None.
        base: base parameter names, values, standard errors, condition number.
        sources: the logs used. date: UTC. validation: per joint RMS / max errors.
        training_fit: the same errors of the fit on its own training log (a log the model
            cannot follow, e.g. with contact, fails there: ``pipeline.validation_failures``).
        left_out: every parameter (or combination) not identified, with its reason.
        samples: training samples left out near the log's ends and gaps, and missing.
        forced: True when ``identify --force`` accepted a result whose training fit or
            validation failed; only then do the commands that read the config apply it
            (``robot.calibration.apply_calibration``).
    """

    robot: str
    joints: list[JointDynamics]
    link_parameters: list[float] | None
    base: dict[str, Any]
    sources: dict[str, str]
    date: str
    validation: dict[str, Any] = field(default_factory=dict)
    #: Figure 14's series of the validation run (not written to the file): "t" (N,), and
    #: "link" / "motor" -> ("measured", "predicted") -> (N, n) [N·m].
    validation_series: dict[str, Any] = field(default_factory=dict, repr=False)
    left_out: list[str] = field(default_factory=list)
    samples: dict[str, Any] = field(default_factory=dict)
    training_fit: dict[str, Any] = field(default_factory=dict)
    forced: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "sea_multilink.dynamics",
            "robot": self.robot,
            "date": self.date,
            "sources": self.sources,
            "joints": {
                j.name: {
                    **{k: v.as_dict() for k, v in j.params.items()},
                    "diagnostics": j.diagnostics,
                }
                for j in self.joints
            },
            "link_parameters": self.link_parameters,
            "base_parameters": self.base,
            "validation": self.validation,
            "training_fit": self.training_fit,
            "forced": self.forced,
            "left_out": self.left_out,
            "samples": self.samples,
        }

    def write(self, path: str | Path) -> Path:
        return write_result(path, self.to_dict())


@dataclass(frozen=True)
class SensorCalibrationResult:
    """Contents of <sensor>.yaml: the estimate, the mount it implies and its diagnostics.

    Attributes:
        sensor, joint, link: names. mode: "dh" or "pose". params: per parameter value,
        std_error, observable. mount_xyz [m], mount_rpy [rad]: in the link frame (URDF
        form, what the config takes). bias [m/s²]. unobservable: directions. hint: text.
        samples: used and left-out counts by reason (:mod:`.edges`). rms_residual [m/s²] per
        axis. fit_quality: the spec's residual [m/s²], the ratio per axis, the guard's limit
        and whether the fit passed it, outliers. warnings: weakly determined parameters.
        needed_duration_s: per parameter whose standard error is above its target, the
        recording length [s] of the same motion that would bring it within (the standard
        error falls as 1/√T, the prior unchanged). source: the log. date: UTC. gyro: the
        IMU's gyro bias calibration
        (:func:`~sea_multilink.identification.pipeline.gyro_result`), None without a gyro.
    """

    sensor: str
    joint: str
    link: str
    mode: str
    params: dict[str, ParameterValue]
    mount_xyz: list[float]
    mount_rpy: list[float]
    bias: list[float]
    bias_observable: list[bool]
    unobservable: list[str]
    hint: str
    samples: dict[str, int]
    rms_residual: list[float]
    cond: float
    source: str
    date: str
    fit_quality: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    needed_duration_s: dict[str, float] = field(default_factory=dict)
    gyro: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        out = {
            "kind": "sea_multilink.accelerometer",
            "sensor": self.sensor,
            "joint": self.joint,
            "link": self.link,
            "date": self.date,
            "source": self.source,
            "mode": self.mode,
            "parameters": {k: v.as_dict() for k, v in self.params.items()},
            "mount": {"xyz": self.mount_xyz, "rpy": self.mount_rpy, "frame": "link"},
            "bias": self.bias,
            "bias_observable": self.bias_observable,
            "unobservable": self.unobservable,
            "hint": self.hint,
            "samples": self.samples,
            "rms_residual": self.rms_residual,
            "fit_quality": self.fit_quality,
            "warnings": self.warnings,
            "needed_duration_s": self.needed_duration_s,
            "cond": self.cond,
        }
        if self.gyro is not None:
            out["gyro"] = self.gyro
        return out

    def write(self, path: str | Path) -> Path:
        return write_result(path, self.to_dict())


# ----------------------------------------------------------------------------- applying
def default_result_path(config: RobotConfig, file_name: str) -> Path:
    """Where ``identify`` / ``calibrate`` write ``file_name`` when no ``--out`` is given: the
    config's calibration directory, which the config then reads.

    Raises:
        InputError: the config has no ``calibration:`` or is a bundled robot (its shipped
            results are not replaced; ``sea-multilink init NAME --from ROBOT`` makes a copy
            whose calibration directory is the user's).
    """
    d = calibration_dir(config)
    if is_bundled(config):
        raise InputError(
            f"'{config.name}' is a bundled robot: its calibration/ holds the shipped results, "
            f"which are not replaced. Give --out, or make your own copy with "
            f"`sea-multilink init my_{config.name} --from {config.name}` (its calibration "
            "directory is yours and its config reads it)"
        )
    if d is None:
        raise InputError(
            f"{config.path}: no 'calibration:' directory in the config; give --out, or add "
            "'calibration: <dir>' (relative to the YAML) so that every command reads the results"
        )
    d.mkdir(parents=True, exist_ok=True)
    return d / file_name
