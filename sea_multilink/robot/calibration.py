"""The calibration files a config points to (``calibration: DIR``), and what they change.

    DIR/dynamics.yaml   K, link side, motor side per joint (written by ``identify``)
    DIR/<sensor>.yaml   one accelerometer's mount and bias (written by ``calibrate``)

:func:`apply_calibration` returns the config with the identified SEA parameters (K, J_m, f_v,
f_c, C_link) and accelerometer mounts (xyz + rpy in the link frame) and biases in place of the
configured ones, and the identified link inertias (π, 10 per body, Pinocchio's order) that
:meth:`sea_multilink.robot.SeaRobot.from_yaml` writes into its model. Values a file marks
unobservable are not applied (the config's value stays); a dynamics.yaml whose training fit or
validation failed is refused unless ``identify --force`` accepted it. This module sits below
``SeaRobot`` inside the robot package (it needs only the config); the identification layer
writes the files (identification/results.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sea_multilink.config import RobotConfig, XyzRpyMount, safe_load_unique
from sea_multilink.errors import IdentificationError

DYNAMICS_FILE = "dynamics.yaml"

#: dynamics.yaml's parameter names and the config fields they replace.
_JOINT_KEYS = {
    "K": "stiffness",
    "J_m": "motor_inertia",
    "f_v": "motor_viscous",
    "f_c": "motor_coulomb",
    "C_link": "link_viscous",
}


@dataclass(frozen=True)
class CalibrationInfo:
    """What a calibrated robot took from its calibration directory.

    Attributes:
        directory: the config's ``calibration:`` directory.
        files: the result files read.
        joints: per joint, the config fields replaced and their identified values.
        joint_names: every joint of the config, in its order.
        sensors: accelerometers whose mount and bias were replaced.
        link_parameters: whether the identified link inertias were applied.
    """

    directory: Path
    files: tuple[Path, ...] = ()
    joints: dict[str, dict[str, float]] = field(default_factory=dict)
    sensors: tuple[str, ...] = ()
    link_parameters: bool = False
    not_applied: dict[str, str] = field(default_factory=dict)
    joint_names: tuple[str, ...] = ()

    def describe(self) -> str:
        """One line for the console: what was applied, from where."""
        if not self.files:
            return f"calibration: {self.directory} holds no results yet (nominal values used)"
        parts = []
        # per parameter, the joints whose value came from the file, the others named as the
        # config's: it said "K, J_m, ... of 7 joint(s)" when K was identified on 4 of them
        groups: dict[tuple[str, ...], list[str]] = {}
        for key in _JOINT_KEYS:
            got = tuple(j for j in self.joint_names if key in self.joints.get(j, {}))
            if got:
                groups.setdefault(got, []).append(key)
        for got, keys in groups.items():
            rest = [j for j in self.joint_names if j not in got]
            parts.append(
                f"{', '.join(keys)} of "
                + (
                    f"every joint ({len(got)})"
                    if not rest
                    else f"{', '.join(got)} (the config's for {', '.join(rest)})"
                )
            )
        if self.link_parameters:
            parts.append("link inertias")
        if self.sensors:
            parts.append(f"mount and bias of {', '.join(self.sensors)}")
        files = ", ".join(f.name for f in self.files)
        line = f"calibrated from {self.directory} ({files}): {'; '.join(parts) or 'nothing'}"
        for name, why in self.not_applied.items():
            line += f"\nwarning: {name} not applied (config's mount and bias used): {why}"
        return line


def read_result(path: str | Path) -> dict[str, Any]:
    """Read a result file back as a mapping."""
    p = Path(path)
    try:
        data = safe_load_unique(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise IdentificationError(f"{p}: cannot read the result file: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise IdentificationError(f"{p}: not UTF-8 text ({e.reason}); save it as UTF-8") from None
    except yaml.YAMLError as e:
        raise IdentificationError(f"{p}: not valid YAML: {e}") from None
    if not isinstance(data, dict) or "kind" not in data:
        raise IdentificationError(f"{p}: not a calibration result (no 'kind' key)")
    return data


def calibration_dir(config: RobotConfig) -> Path | None:
    """The directory ``calibration:`` points to (resolved against the YAML), or None."""
    return None if config.calibration is None else config.resolve(config.calibration)


def calibration_files(
    config: RobotConfig,
) -> tuple[dict[str, Any] | None, dict[str, dict[str, Any]], list[Path]]:
    """dynamics.yaml's contents (or None), each accelerometer's result, and the files read."""
    d = calibration_dir(config)
    if d is None:
        return None, {}, []
    if not d.is_dir():
        raise IdentificationError(
            f"{config.path}: calibration: '{config.calibration}' is not a directory ({d}); "
            "write result files there with sea-multilink identify / calibrate"
        )
    read: list[Path] = []
    dyn = None
    if (d / DYNAMICS_FILE).is_file():
        dyn = read_result(d / DYNAMICS_FILE)
        read.append(d / DYNAMICS_FILE)
    sensors: dict[str, dict[str, Any]] = {}
    for a in config.accelerometers:
        f = d / f"{a.name}.yaml"
        if f.is_file():
            sensors[a.name] = read_result(f)
            read.append(f)
    return dyn, sensors, read


def check_dynamics_passed(path: Path, dyn: dict[str, Any]) -> None:
    """Refuse a dynamics.yaml whose training fit or validation failed (a side marked
    ``passed: false`` under ``training_fit`` or ``validation``: the identified model does not
    explain the data, ``identification.pipeline.validation_failures``), unless ``identify
    --force`` accepted it (``forced: true``), as a sensor file that failed the fit-quality
    guard is left out unless ``calibrate --force`` accepted it.

    Raises:
        IdentificationError: naming the file, each failed field, its ratio and what to do.
    """
    if dyn.get("forced", False) is True:
        return
    bad = []
    for run in ("training_fit", "validation"):
        entries = dyn.get(run) or {}
        if not isinstance(entries, dict):
            continue
        for name, v in entries.items():
            for side in ("link", "motor"):
                e = v.get(side) if isinstance(v, dict) else None
                if isinstance(e, dict) and e.get("passed", True) is False:
                    ratio = float(e.get("ratio", np.nan))
                    share = 100 * float(e.get("relative_rms", np.nan))
                    bad.append(
                        f"{run}.{name}.{side}.passed: false (RMS error {ratio:.3g} x what the "
                        f"noise explains, {share:.2f} % of the torque RMS)"
                    )
    if bad:
        raise IdentificationError(
            f"{path}: the identified model does not explain its data ({'; '.join(bad)}), so "
            "the config that reads it is refused (allowed: every 'passed' true, or 'forced: "
            "true'); identify again from a contact-free log, accept it with `sea-multilink "
            "identify ... --force`, or remove the file"
        )


def apply_calibration(
    config: RobotConfig,
) -> tuple[RobotConfig, np.ndarray | None, CalibrationInfo | None]:
    """The config with the identified values of ``config.calibration``'s files in place of
    the configured ones, the identified link parameters π (or None), and what was applied
    (None when the config has no ``calibration:``).

    Per joint: K, J_m, f_v, f_c, C_link (where observable and physically valid: > 0, or
    >= 0 for friction). Per accelerometer: mount as xyz + rpy in the link frame, and bias;
    the bias of its gyro, where the file has one (``gyro.bias``).

    Raises:
        IdentificationError: dynamics.yaml's training fit or validation failed and ``identify
            --force`` did not accept it (:func:`check_dynamics_passed`).
    """
    d = calibration_dir(config)
    if d is None:
        return config, None, None
    dyn, sensors, files = calibration_files(config)
    if dyn is not None:
        check_dynamics_passed(d / DYNAMICS_FILE, dyn)
    joints, applied = [], {}
    for j in config.joints:
        update: dict[str, float] = {}
        entry = (dyn or {}).get("joints", {}).get(j.name, {})
        for key, field_name in _JOINT_KEYS.items():
            p = entry.get(key)
            if not isinstance(p, dict) or not p.get("observable", True):
                continue
            v = float(p["value"])
            if np.isfinite(v) and (v > 0 or (v == 0 and key not in ("K", "J_m"))):
                update[field_name] = v
        joints.append(j.model_copy(update=update) if update else j)
        if update:
            applied[j.name] = {k: update[f] for k, f in _JOINT_KEYS.items() if f in update}
    accs, not_applied = [], {}
    for a in config.accelerometers:
        s = sensors.get(a.name)
        fq = (s or {}).get("fit_quality") or {}
        if s is not None and fq.get("passed") is False and not fq.get("forced", False):
            ratio = max(float(r) for r in fq.get("ratio", [float("nan")]))
            not_applied[a.name] = (
                f"{d / (a.name + '.yaml')} failed the fit-quality guard (residual up to "
                f"{ratio:.3g} x what the spec explains, limit {fq.get('limit')}); recalibrate, "
                "or accept it with `sea-multilink calibrate ... --force`"
            )
            s = None
        if s is None:
            accs.append(a)
            continue
        mount = XyzRpyMount(xyz=tuple(s["mount"]["xyz"]), rpy=tuple(s["mount"]["rpy"]))
        obs = s.get("bias_observable", [True] * 3)
        bias = tuple(float(s["bias"][i]) if obs[i] else float(a.bias[i]) for i in range(3))
        acc_update: dict[str, object] = {"mount": mount, "bias": bias}
        g = s.get("gyro")
        if a.gyro is not None and isinstance(g, dict) and "bias" in g:
            g_bias = tuple(float(v) for v in g["bias"])
            acc_update["gyro"] = a.gyro.model_copy(update={"bias": g_bias})
        accs.append(a.model_copy(update=acc_update))
    link = dyn.get("link_parameters") if dyn else None
    pi = np.asarray(link, float) if link else None
    info = CalibrationInfo(
        directory=d,
        files=tuple(files),
        joints=applied,
        sensors=tuple(n for n in sensors if n not in not_applied),
        link_parameters=pi is not None,
        not_applied=not_applied,
        joint_names=tuple(j.name for j in config.joints),
    )
    return config.model_copy(update={"joints": joints, "accelerometers": accs}), pi, info
