"""The log format: the CSV every run produces and every tool reads (docs/log-format.md).

One row per control tick of period Ts, SI units, one column per signal::

    t                                    time [s], strictly increasing, spacing Ts
    q.<joint>                            link encoder [rad]
    theta.<joint>                        motor angle reflected to the link side [rad]
    tau_m.<joint>                        motor torque at the link side [N·m]
    acc.<sensor>.x / .y / .z             specific force in the sensor frame [m/s²]
    tau_ext_ref.<joint>                  reference sensor's external torque [N·m] (optional)
    tau_d.<joint>                        commanded torque on the environment [N·m] (optional;
                                         empty where the joint is not under force control)
    f_d.<contact>                        commanded normal force at a contact [N] (optional,
                                         last; empty where the contact is not force controlled)
    true.{q,dq,ddq,theta,tau_ext}.<joint>  ground truth of simulated runs (all or none)

An empty cell (NaN in memory) means that the sensor had no new sample in that tick; ``t``,
``q.*``, ``theta.*``, ``tau_m.*`` and ``true.*`` are never empty. τ_ext is the torque the link
exerts on its environment (the paper's Eq. 1). Floats are written as Python's ``repr``, the
shortest text that reads back as the same float64.

:func:`write_log` is atomic (:mod:`sea_multilink.io_utils`) and can write a metadata sidecar
``<stem>.meta.json``; :func:`read_log` is vectorised (pandas' C parser, no Python loop over
rows) and checks the file against a :class:`~sea_multilink.robot.SeaRobot` when given one.
Problems in a file raise :class:`~sea_multilink.errors.LogFormatError` with the line number
(the header is line 1) and the column; a malformed in-memory :class:`SeaLog` raises
:class:`~sea_multilink.errors.InputError`.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sea_multilink.errors import InputError, LogFormatError
from sea_multilink.io_utils import atomic_write_csv, atomic_write_text
from sea_multilink.robot import FloatArray, SeaRobot

__all__ = [
    "AXES",
    "DEFAULT_TS_TOLERANCE",
    "TRUTH_GROUPS",
    "SeaLog",
    "TrueState",
    "columns_for",
    "meta_path",
    "read_log",
    "read_meta",
    "write_log",
    "write_meta",
]

#: Accelerometer axes, in column order.
AXES = ("x", "y", "z")
#: Ground-truth groups, in column order (``true.<group>.<joint>``).
TRUTH_GROUPS = ("q", "dq", "ddq", "theta", "tau_ext")
#: Allowed relative deviation of a tick spacing from Ts.
DEFAULT_TS_TOLERANCE = 0.01
#: Sidecar suffix: ``run.csv`` -> ``run.meta.json``.
META_SUFFIX = ".meta.json"

_JOINT_GROUPS = ("q", "theta", "tau_m")  # sampled every tick
_NA_VALUES = ["", "nan", "NaN", "NAN"]  # read as "no sample"; nothing else is
_BAD_NAME = re.compile(r'[,"\r\n]')


# ---------------------------------------------------------------------------- values
def _as_float_array(x: object, what: str) -> FloatArray:
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{what} must be an array of floats: {e}") from None


def _first_bad(mask: np.ndarray) -> tuple[int, ...]:
    """Index of the first True of a boolean array (C order)."""
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape))


def _valid_name(n: object) -> bool:
    return isinstance(n, str) and bool(n) and n == n.strip() and not _BAD_NAME.search(n)


def _check_names(names: object, what: str) -> tuple[str, ...]:
    """Names usable in a CSV header without quoting, unique; as a tuple."""
    if isinstance(names, str) or not isinstance(names, Iterable):
        raise InputError(f"{what} must be a sequence of names, got {names!r}")
    out: list[str] = []
    for n in names:
        if not isinstance(n, str) or not _valid_name(n):
            raise InputError(
                f"{what}: {n!r} cannot be used in a CSV header; names must be non-empty "
                "strings without commas, quotes, line breaks or surrounding spaces"
            )
        out.append(n)
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise InputError(f"{what} has duplicates {dup}: names must be unique")
    return tuple(out)


@dataclass(frozen=True, eq=False)
class TrueState:
    """Ground truth of a simulated run; each array is (N, n_joints) in the log's joint order.

    Attributes:
        q: link angle [rad]. dq: link velocity [rad/s]. ddq: link acceleration [rad/s²].
        theta: motor angle at the link side [rad].
        tau_ext: external torque, the link on its environment (Eq. 1) [N·m].
    """

    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    theta: FloatArray
    tau_ext: FloatArray

    def __post_init__(self) -> None:
        shapes = {}
        for g in TRUTH_GROUPS:
            a = _as_float_array(getattr(self, g), f"TrueState.{g}")
            object.__setattr__(self, g, a)
            shapes[g] = a.shape
        if len(set(shapes.values())) != 1 or len(shapes["q"]) != 2:
            raise InputError(
                f"TrueState arrays must all have the same shape (N, n_joints), got {shapes}"
            )
        for g in TRUTH_GROUPS:
            a = getattr(self, g)
            if not np.all(np.isfinite(a)):
                i, j = _first_bad(~np.isfinite(a))
                raise InputError(
                    f"TrueState.{g} has a non-finite value {a[i, j]} at tick {i}, joint {j}; "
                    "ground truth has a value at every tick"
                )

    def _take(self, sl: slice) -> TrueState:
        return TrueState(*(getattr(self, g)[sl] for g in TRUTH_GROUPS))


@dataclass(frozen=True, eq=False)
class SeaLog:
    """A log in memory: one row per tick, arrays in ``joint_names`` / ``sensor_names`` order.

    Arrays are converted to float64 (not copied when they already are). NaN marks "no new
    sample in this tick" (or, in ``tau_d``, "not under force control") and is allowed only in
    ``acc``, ``tau_ext_ref`` and ``tau_d``.

    Attributes:
        t: tick times [s], (N,), finite and strictly increasing, N >= 1.
        joint_names, sensor_names: SEA joints and accelerometers.
        q: link encoder [rad], (N, n_joints).
        theta: motor angle reflected to the link side [rad], (N, n_joints).
        tau_m: motor torque at the link side [N·m], (N, n_joints).
        acc: specific force in each sensor's frame [m/s²], (N, n_sensors, 3); at rest it reads
            +9.81 along the sensor's up axis.
        tau_ext_ref: reference sensor's external torque (Eq. 1 sign) [N·m], (N, n_joints), an
            all-NaN column for a joint without a reference sensor; None if there is none.
        truth: ground truth of a simulated run, or None.
        tau_d: the force controller's reference τ_d (Eq. 1 sign) [N·m], (N, n_joints), NaN
            where a joint is not under force control; None for a run without force control.
        f_d: commanded normal force per contact [N], (N, len(contact_names)), NaN where not
            force controlled; None for none. contact_names: the contacts of ``f_d``'s columns.
    """

    t: FloatArray
    joint_names: tuple[str, ...]
    sensor_names: tuple[str, ...]
    q: FloatArray
    theta: FloatArray
    tau_m: FloatArray
    acc: FloatArray
    tau_ext_ref: FloatArray | None = None
    truth: TrueState | None = None
    tau_d: FloatArray | None = None
    f_d: FloatArray | None = None
    contact_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        joints = _check_names(self.joint_names, "SeaLog.joint_names")
        sensors = _check_names(self.sensor_names, "SeaLog.sensor_names")
        object.__setattr__(self, "joint_names", joints)
        object.__setattr__(self, "sensor_names", sensors)
        t = _as_float_array(self.t, "SeaLog.t")
        object.__setattr__(self, "t", t)
        if t.ndim != 1 or t.shape[0] < 1:
            raise InputError(f"SeaLog.t must have shape (N,) with N >= 1, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            (i,) = _first_bad(~np.isfinite(t))
            raise InputError(f"SeaLog.t has a non-finite value {t[i]} at tick {i}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            (i,) = _first_bad(dt <= 0)
            raise InputError(
                f"SeaLog.t must be strictly increasing: t[{i + 1}] = {t[i + 1]!r} follows "
                f"t[{i}] = {t[i]!r}"
            )
        contacts = _check_names(self.contact_names, "SeaLog.contact_names")
        object.__setattr__(self, "contact_names", contacts)
        N, n, m = t.shape[0], len(joints), len(sensors)
        where = f"(N = {N} ticks, joints {list(joints)}, sensors {list(sensors)})"
        for name, shape, nan_ok in (
            ("q", (N, n), False),
            ("theta", (N, n), False),
            ("tau_m", (N, n), False),
            ("acc", (N, m, 3), True),
            ("tau_ext_ref", (N, n), True),
            ("tau_d", (N, n), True),
            ("f_d", (N, len(contacts)), True),
        ):
            value = getattr(self, name)
            if value is None:
                if name not in ("tau_ext_ref", "tau_d", "f_d"):
                    raise InputError(f"SeaLog.{name} is required, got None")
                continue
            a = _as_float_array(value, f"SeaLog.{name}")
            object.__setattr__(self, name, a)
            if a.shape != shape:
                raise InputError(f"SeaLog.{name} must have shape {shape} {where}, got {a.shape}")
            bad = np.isinf(a) if nan_ok else ~np.isfinite(a)
            if np.any(bad):
                idx = _first_bad(bad)
                allowed = "NaN (no sample) is allowed, ±inf is not" if nan_ok else "no NaN/inf"
                raise InputError(
                    f"SeaLog.{name}{list(idx)} = {a[idx]} at t = {t[idx[0]]} s: {allowed}"
                )
        if self.truth is not None:
            if not isinstance(self.truth, TrueState):
                raise InputError(f"SeaLog.truth must be a TrueState or None, got {self.truth!r}")
            if self.truth.q.shape != (N, n):
                raise InputError(
                    f"SeaLog.truth arrays must have shape {(N, n)} {where}, "
                    f"got {self.truth.q.shape}"
                )

    # ------------------------------------------------------------------ properties
    @property
    def n_ticks(self) -> int:
        """Number of ticks (rows) N."""
        return int(self.t.shape[0])

    def __len__(self) -> int:
        return self.n_ticks

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_sensors(self) -> int:
        return len(self.sensor_names)

    @property
    def Ts(self) -> float:
        """Median tick spacing [s]. Raises InputError for a log of one tick."""
        if self.n_ticks < 2:
            raise InputError("a log of one tick has no tick spacing Ts")
        return float(np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def ref_joints(self) -> tuple[str, ...]:
        """Joints whose ``tau_ext_ref`` column holds at least one sample (the ones written)."""
        if self.tau_ext_ref is None:
            return ()
        has = ~np.all(np.isnan(self.tau_ext_ref), axis=0)
        return tuple(j for j, h in zip(self.joint_names, has, strict=True) if h)

    @property
    def tau_d_joints(self) -> tuple[str, ...]:
        """Joints whose ``tau_d`` column holds at least one value (the ones written)."""
        if self.tau_d is None:
            return ()
        has = ~np.all(np.isnan(self.tau_d), axis=0)
        return tuple(j for j, h in zip(self.joint_names, has, strict=True) if h)

    @property
    def columns(self) -> list[str]:
        """The header :func:`write_log` writes for this log."""
        return columns_for(
            self.joint_names,
            self.sensor_names,
            with_ref=self.ref_joints,
            with_truth=self.truth is not None,
            with_tau_d=self.tau_d_joints,
        ) + [f"f_d.{c}" for c in self.f_d_contacts]

    @property
    def f_d_contacts(self) -> tuple[str, ...]:
        """Contacts whose ``f_d`` column holds at least one value (the ones written)."""
        if self.f_d is None:
            return ()
        has = ~np.all(np.isnan(self.f_d), axis=0)
        return tuple(c for c, h in zip(self.contact_names, has, strict=True) if h)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in the per-joint arrays."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise InputError(
                f"no joint '{name}' in this log; joints: {list(self.joint_names)}"
            ) from None

    def sensor_index(self, name: str) -> int:
        """Index of accelerometer ``name`` in ``acc``."""
        try:
            return self.sensor_names.index(name)
        except ValueError:
            raise InputError(
                f"no sensor '{name}' in this log; sensors: {list(self.sensor_names)}"
            ) from None

    # ------------------------------------------------------------------ slicing
    def _take(self, sl: slice) -> SeaLog:
        return SeaLog(
            t=self.t[sl],
            joint_names=self.joint_names,
            sensor_names=self.sensor_names,
            q=self.q[sl],
            theta=self.theta[sl],
            tau_m=self.tau_m[sl],
            acc=self.acc[sl],
            tau_ext_ref=None if self.tau_ext_ref is None else self.tau_ext_ref[sl],
            truth=None if self.truth is None else self.truth._take(sl),
            tau_d=None if self.tau_d is None else self.tau_d[sl],
            f_d=None if self.f_d is None else self.f_d[sl],
            contact_names=self.contact_names,
        )

    def window(self, t0: float, t1: float) -> SeaLog:
        """The ticks with t0 <= t < t1 [s] (half-open, so adjacent windows do not overlap).

        The arrays are views of this log's. Raises InputError if no tick falls in the window.
        """
        if not t1 > t0:
            raise InputError(f"window needs t0 < t1, got t0 = {t0}, t1 = {t1}")
        i0, i1 = np.searchsorted(self.t, [t0, t1], side="left")
        if i1 <= i0:
            raise InputError(
                f"no tick in [{t0}, {t1}) s; the log spans [{self.t[0]}, {self.t[-1]}] s"
            )
        return self._take(slice(int(i0), int(i1)))

    def ticks(self, start: int, stop: int | None = None) -> SeaLog:
        """The ticks ``start:stop`` (Python slice semantics, views)."""
        sl = slice(start, stop)
        if len(range(*sl.indices(self.n_ticks))) == 0:
            raise InputError(f"ticks[{start}:{stop}] is empty; the log has {self.n_ticks} ticks")
        return self._take(sl)

    # ------------------------------------------------------------------ tables
    def _column_arrays(self) -> list[tuple[str, FloatArray]]:
        cols: list[tuple[str, FloatArray]] = [("t", self.t)]
        for g in _JOINT_GROUPS:
            a = getattr(self, g)
            cols += [(f"{g}.{j}", a[:, k]) for k, j in enumerate(self.joint_names)]
        for s, name in enumerate(self.sensor_names):
            cols += [(f"acc.{name}.{ax}", self.acc[:, s, i]) for i, ax in enumerate(AXES)]
        if self.tau_ext_ref is not None:
            ref = set(self.ref_joints)
            cols += [
                (f"tau_ext_ref.{j}", self.tau_ext_ref[:, k])
                for k, j in enumerate(self.joint_names)
                if j in ref
            ]
        if self.tau_d is not None:
            has = set(self.tau_d_joints)
            cols += [
                (f"tau_d.{j}", self.tau_d[:, k]) for k, j in enumerate(self.joint_names) if j in has
            ]
        if self.truth is not None:
            for g in TRUTH_GROUPS:
                a = getattr(self.truth, g)
                cols += [(f"true.{g}.{j}", a[:, k]) for k, j in enumerate(self.joint_names)]
        if self.f_d is not None:
            has_c = set(self.f_d_contacts)
            cols += [
                (f"f_d.{c}", self.f_d[:, k]) for k, c in enumerate(self.contact_names) if c in has_c
            ]
        return cols

    def to_dataframe(self) -> pd.DataFrame:
        """The log as the table :func:`write_log` writes (NaN for empty cells)."""
        return pd.DataFrame(dict(self._column_arrays()))

    def __repr__(self) -> str:
        span = f"[{self.t[0]:.6g}, {self.t[-1]:.6g}] s"
        return (
            f"SeaLog(n_ticks={self.n_ticks}, t={span}, joints={list(self.joint_names)}, "
            f"sensors={list(self.sensor_names)}, ref_joints={list(self.ref_joints)}, "
            f"truth={self.truth is not None})"
        )


# ---------------------------------------------------------------------------- columns
def columns_for(
    robot_or_joints: SeaRobot | Sequence[str],
    sensors: Sequence[str] | None = None,
    *,
    with_ref: bool | Iterable[str] = False,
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
        with_truth: add the five ``true.*`` groups for every joint.
        with_tau_d: the joints with a ``tau_d.<joint>`` column (written in joint order).

    Order: t, q.*, theta.*, tau_m.*, acc.<sensor>.{x,y,z}, tau_ext_ref.*, tau_d.*, true.q.*,
    true.dq.*, true.ddq.*, true.theta.*, true.tau_ext.* (joints and sensors in their order).
    """
    if isinstance(robot_or_joints, SeaRobot):
        if sensors is not None:
            raise InputError("columns_for: give sensors only with joint names, not with a robot")
        robot = robot_or_joints
        joints, sens = tuple(robot.joint_names), tuple(robot.sensor_names)
        sensor_joints = {j.name for j in robot.config.joints if j.torque_sensor is not None}
    else:
        joints = _check_names(robot_or_joints, "joint names")
        sens = _check_names(sensors if sensors is not None else (), "sensor names")
        sensor_joints = set(joints)
    if with_ref is True:
        ref = [j for j in joints if j in sensor_joints]
    elif with_ref is False:
        ref = []
    else:
        wanted = _check_names(with_ref, "with_ref")
        unknown = [j for j in wanted if j not in joints]
        if unknown:
            raise InputError(f"with_ref names {unknown}, which are not joints {list(joints)}")
        ref = [j for j in joints if j in wanted]
    cols = ["t"]
    for g in _JOINT_GROUPS:
        cols += [f"{g}.{j}" for j in joints]
    for s in sens:
        cols += [f"acc.{s}.{ax}" for ax in AXES]
    cols += [f"tau_ext_ref.{j}" for j in ref]
    wanted_d = set(_check_names(tuple(with_tau_d), "with_tau_d")) if with_tau_d else set()
    unknown_d = sorted(wanted_d - set(joints))
    if unknown_d:
        raise InputError(f"with_tau_d names {unknown_d}, which are not joints {list(joints)}")
    cols += [f"tau_d.{j}" for j in joints if j in wanted_d]
    if with_truth:
        for g in TRUTH_GROUPS:
            cols += [f"true.{g}.{j}" for j in joints]
    return cols


def _parse_column(name: str) -> tuple[str, str, int] | None:
    """Header name -> (group, joint or sensor, axis index or -1), None if not in the format.

    Groups: "t", "q", "theta", "tau_m", "acc", "tau_ext_ref", "true.q", ..., "true.tau_ext".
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
    elif name.startswith("acc."):
        sensor, _, axis = name[4:].rpartition(".")
        if axis in AXES:
            out = ("acc", sensor, AXES.index(axis))
    else:
        for g in (*_JOINT_GROUPS, "tau_ext_ref", "tau_d"):
            if name.startswith(g + "."):
                out = (g, name[len(g) + 1 :], -1)
                break
    return out if out is not None and _valid_name(out[1]) else None


_PATTERNS = (
    "t, q.<joint>, theta.<joint>, tau_m.<joint>, acc.<sensor>.{x,y,z}, tau_ext_ref.<joint>, "
    "tau_d.<joint>, f_d.<contact>, "
    "true.{q,dq,ddq,theta,tau_ext}.<joint>"
)


def _short(names: Sequence[str], limit: int = 12) -> str:
    shown = list(names[:limit])
    return str(shown) if len(names) <= limit else f"{shown[:-1]} ... ({len(names)} in all)"


@dataclass(frozen=True)
class _Layout:
    """Where each array's columns are in the file (indices into the header)."""

    joints: tuple[str, ...]
    sensors: tuple[str, ...]
    t: int
    groups: dict[str, list[int]]  # q, theta, tau_m, true.* -> one index per joint
    acc: list[int]  # sensor-major, x y z
    ref: dict[int, int]  # joint index -> column index
    has_truth: bool
    tau_d: dict[int, int]  # joint index -> column index
    f_d: dict[str, int]  # contact name -> column index (file order)


def _layout(header: list[str], robot: SeaRobot | None, file: Path) -> _Layout:
    parsed = {name: _parse_column(name) for name in header}
    pos = {name: i for i, name in enumerate(header)}
    if robot is not None:
        joints, sensors = tuple(robot.joint_names), tuple(robot.sensor_names)
        jset, sset = set(joints), set(sensors)
        unknown = [
            n
            for n, p in parsed.items()
            if p is None
            or (p[0] == "acc" and p[1] not in sset)
            or (p[0] == "f_d" and p[1] not in robot.contact_names)
            or (p[0] not in ("t", "acc", "f_d") and p[1] not in jset)
        ]
        required = columns_for(joints, sensors)
        missing = [c for c in required if c not in pos]
        if missing or unknown:
            problems = []
            if missing:
                problems.append(f"missing columns {_short(missing)}")
            if unknown:
                problems.append(f"unknown columns {_short(unknown)}")
            raise LogFormatError(
                f"the columns do not match robot '{robot.config.name}' (joints {list(joints)}, "
                f"sensors {list(sensors)}): {'; '.join(problems)}. Expected the columns "
                f"{_short(required, 40)}, then optionally tau_ext_ref.<joint> and "
                f"tau_d.<joint> for any of "
                f"these joints and, for a simulated run, all of "
                f"true.{{{','.join(TRUTH_GROUPS)}}}.<joint>",
                file=file,
                row=1,
                column=(missing or unknown)[0],
            )
    else:
        unknown = [n for n, p in parsed.items() if p is None]
        if unknown:
            raise LogFormatError(
                f"unknown columns {_short(unknown)}; the format's columns are {_PATTERNS}",
                file=file,
                row=1,
                column=unknown[0],
            )
        seen_j: dict[str, None] = {}
        seen_s: dict[str, None] = {}
        for p in parsed.values():
            assert p is not None
            if p[0] == "acc":
                seen_s.setdefault(p[1])
            elif p[0] not in ("t", "f_d"):
                seen_j.setdefault(p[1])
        joints, sensors = tuple(seen_j), tuple(seen_s)
        if not joints:
            raise LogFormatError(
                "no joint columns: a log has q.<joint>, theta.<joint> and tau_m.<joint> for "
                "each SEA joint",
                file=file,
                row=1,
            )
        missing = [c for c in columns_for(joints, sensors) if c not in pos]
        if missing:
            raise LogFormatError(
                f"incomplete column groups, missing {_short(missing)}: the joints in this "
                f"header are {list(joints)} and the sensors {list(sensors)}; every joint needs "
                "t, q.<joint>, theta.<joint>, tau_m.<joint>, every sensor acc.<sensor>.x/.y/.z",
                file=file,
                row=1,
                column=missing[0],
            )
    truth_cols = [f"true.{g}.{j}" for g in TRUTH_GROUPS for j in joints]
    present = [c for c in truth_cols if c in pos]
    if present and len(present) != len(truth_cols):
        absent = [c for c in truth_cols if c not in pos]
        raise LogFormatError(
            f"partial ground truth: {len(present)} of the {len(truth_cols)} true.* columns are "
            f"present, missing {_short(absent)}. A simulated run has all of "
            f"true.{{{','.join(TRUTH_GROUPS)}}}.<joint> for every joint; a real run none",
            file=file,
            row=1,
            column=absent[0],
        )
    groups = {g: [pos[f"{g}.{j}"] for j in joints] for g in _JOINT_GROUPS}
    if present:
        groups.update({f"true.{g}": [pos[f"true.{g}.{j}"] for j in joints] for g in TRUTH_GROUPS})
    return _Layout(
        joints=joints,
        sensors=sensors,
        t=pos["t"],
        groups=groups,
        acc=[pos[f"acc.{s}.{ax}"] for s in sensors for ax in AXES],
        ref={k: pos[f"tau_ext_ref.{j}"] for k, j in enumerate(joints) if f"tau_ext_ref.{j}" in pos},
        has_truth=bool(present),
        tau_d={k: pos[f"tau_d.{j}"] for k, j in enumerate(joints) if f"tau_d.{j}" in pos},
        f_d={p[1]: i for i, p in ((pos[n], parsed[n]) for n in header) if p and p[0] == "f_d"},
    )


# ---------------------------------------------------------------------------- writing
def meta_path(path: str | Path) -> Path:
    """The metadata sidecar of a log: ``run.csv`` -> ``run.meta.json``."""
    p = Path(path)
    return p.with_name(p.stem + META_SUFFIX)


def _json_default(o: object) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def _meta_text(meta: Mapping[str, Any]) -> str:
    if not isinstance(meta, Mapping):
        raise InputError(f"meta must be a mapping (dict), got {type(meta).__name__}")
    try:
        return json.dumps(dict(meta), indent=2, allow_nan=False, default=_json_default) + "\n"
    except (TypeError, ValueError) as e:
        raise InputError(
            f"meta cannot be written as JSON ({e}); use str, numbers (finite), bools, None, "
            "lists and dicts (numpy arrays and scalars and Paths are converted)"
        ) from None


def write_meta(path: str | Path, meta: Mapping[str, Any]) -> Path:
    """Write the metadata sidecar of log ``path`` atomically; returns the sidecar's path."""
    return atomic_write_text(meta_path(path), _meta_text(meta))


def write_log(path: str | Path, log: SeaLog, meta: Mapping[str, Any] | None = None) -> Path:
    """Write ``log`` to ``path`` as CSV, atomically; returns ``Path(path)``.

    Columns in the order of :func:`columns_for`; ``tau_ext_ref.<joint>`` only for the joints
    whose column holds at least one sample (``log.ref_joints``), so an all-NaN column is not
    written (and an all-NaN ``tau_ext_ref`` reads back as None). Floats are written as their
    ``repr`` (round-trips float64 exactly), NaN as an empty cell, lines end with ``\\n``.

    With ``meta``, the sidecar ``<stem>.meta.json`` is written too (atomically, after the log).
    Without it, a sidecar left by an earlier log at this path is removed, since it would
    describe the wrong data. The directory must exist.

    Raises:
        InputError: ``log`` is not a SeaLog, or ``meta`` is not JSON-serialisable.
        OSError: the file cannot be written (the old file, if any, is left intact).
    """
    if not isinstance(log, SeaLog):
        raise InputError(f"write_log needs a SeaLog, got {type(log).__name__}")
    target = Path(path)
    meta_text = _meta_text(meta) if meta is not None else None  # fail before touching files
    names, arrays = zip(*log._column_arrays(), strict=True)
    table = np.column_stack(arrays)
    atomic_write_csv(target, names, table)
    sidecar = meta_path(target)
    if meta_text is not None:
        atomic_write_text(sidecar, meta_text)
    else:
        sidecar.unlink(missing_ok=True)
    return target


# ---------------------------------------------------------------------------- reading
def read_meta(path: str | Path) -> dict[str, Any] | None:
    """The metadata sidecar of log ``path`` (or the sidecar's own path), None if there is none.

    Raises:
        LogFormatError: the sidecar is not valid JSON or not a JSON object.
    """
    p = Path(path)
    side = p if p.name.endswith(META_SUFFIX) else meta_path(p)
    try:
        text = side.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as e:
        raise LogFormatError(f"cannot read the metadata: {e.strerror}", file=side) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise LogFormatError(f"not valid JSON: {e.msg}", file=side, row=e.lineno) from None
    if not isinstance(data, dict):
        raise LogFormatError(
            f"the metadata must be a JSON object, got {type(data).__name__}", file=side
        )
    return data


def _looks_numeric(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _read_header(path: Path) -> list[str]:
    try:
        f = open(path, encoding="utf-8-sig", newline="")  # noqa: SIM115
    except FileNotFoundError:
        raise LogFormatError("log file not found", file=path) from None
    except IsADirectoryError:
        raise LogFormatError("this is a directory, not a log file", file=path) from None
    except OSError as e:
        raise LogFormatError(f"cannot read the log: {e.strerror}", file=path) from None
    with f:
        try:
            first = f.readline()
            more = bool(first) and bool(f.read(1))
        except UnicodeDecodeError as e:
            raise LogFormatError(f"not UTF-8 text ({e.reason})", file=path) from None
    if not first.strip():
        if not more:
            raise LogFormatError(
                "the file is empty; a log starts with a header line (t,q.<joint>,...)",
                file=path,
            )
        raise LogFormatError(
            "no header: line 1 is blank; it must name the columns (t,q.<joint>,...)",
            file=path,
            row=1,
        )
    header = [c.strip() for c in next(csv.reader([first]))]
    if any(header) and all(_looks_numeric(c) for c in header if c):
        raise LogFormatError(
            f"no header: line 1 holds numbers ({first.strip()[:60]!r}); the first line must "
            "name the columns (t,q.<joint>,theta.<joint>,...)",
            file=path,
            row=1,
        )
    for i, c in enumerate(header):
        if not c:
            raise LogFormatError(f"column {i + 1} of the header has no name", file=path, row=1)
    first_pos: dict[str, int] = {}
    for i, c in enumerate(header):
        if c in first_pos:
            raise LogFormatError(
                f"duplicate column name (header positions {first_pos[c] + 1} and {i + 1}); "
                "each column appears once",
                file=path,
                row=1,
                column=c,
            )
        first_pos[c] = i
    return header


def _locate_non_numeric(path: Path, header: list[str]) -> LogFormatError | None:
    """Slow path, only after the fast parser failed: find the first non-numeric cell."""
    raw = pd.read_csv(
        path,
        header=None,
        skiprows=1,
        names=header,
        dtype=str,
        keep_default_na=False,
        na_values=_NA_VALUES,
        skip_blank_lines=False,
        encoding="utf-8",
    )
    best: tuple[int, str, str] | None = None
    for name in header:
        col = raw[name]
        bad = col.notna() & pd.to_numeric(col, errors="coerce").isna()
        if bad.any():
            k = int(np.argmax(bad.to_numpy()))
            if best is None or k < best[0]:
                best = (k, name, str(col.iloc[k]))
    if best is None:
        return None
    k, name, cell = best
    return LogFormatError(
        f"non-numeric value {cell!r}; cells hold numbers in SI units, or nothing (no sample)",
        file=path,
        row=k + 2,
        column=name,
    )


def _check_last_line(path: Path, n_cols: int, last_line: int) -> None:
    """A logger killed mid-line leaves a short last line; pandas would pad it with NaN."""
    with open(path, "rb") as f:
        f.seek(0, 2)
        size = f.tell()
        f.seek(max(0, size - 65536))
        tail = f.read().decode("utf-8", errors="replace")
    lines = [ln for ln in tail.splitlines() if ln.strip()]
    if not lines:
        return
    cells = len(next(csv.reader([lines[-1]])))
    if cells < n_cols:
        raise LogFormatError(
            f"the last line has {cells} cells but the header has {n_cols}: the file looks "
            "truncated (interrupted writer)",
            file=path,
            row=last_line,
        )


def read_log(
    path: str | Path,
    robot: SeaRobot | None = None,
    *,
    ts_tolerance: float | None = DEFAULT_TS_TOLERANCE,
) -> SeaLog:
    """Read a log and check it; returns a SeaLog in the robot's joint and sensor order.

    Args:
        path: the CSV file.
        robot: check the columns against ``robot.joint_names`` and ``robot.sensor_names``
            (each joint needs q, theta, tau_m; each sensor x, y, z; tau_ext_ref is allowed for
            any joint; nothing else), and the tick spacing against ``robot.config.Ts``. The
            file's column order is free. Without a robot, joints and sensors are taken from the
            header in order of first appearance, and the spacing is checked against the median
            spacing.
        ts_tolerance: allowed |Δt - Ts| / Ts for every tick (default 1 %); None skips the
            spacing check (strictly increasing t is always checked).

    Raises:
        LogFormatError: file missing, unreadable or empty; no header; duplicate, missing,
            unknown columns or incomplete groups; a row with more cells than the header, or a
            short last line; a non-numeric or infinite cell; an empty cell in t, q.*, theta.*,
            tau_m.* or true.*; t not strictly increasing; a tick spacing off Ts. The message
            names the line (header = line 1) and the column.
        InputError: ``ts_tolerance`` is not a positive number.
    """
    if ts_tolerance is not None and not (math.isfinite(ts_tolerance) and ts_tolerance > 0):
        raise InputError(f"ts_tolerance must be a positive fraction of Ts, got {ts_tolerance}")
    file = Path(path)
    header = _read_header(file)
    layout = _layout(header, robot, file)
    try:
        df = pd.read_csv(
            file,
            header=None,
            skiprows=1,
            names=header,
            dtype=np.float64,
            keep_default_na=False,
            na_values=_NA_VALUES,
            skip_blank_lines=False,
            encoding="utf-8",
            engine="c",
        )
    except pd.errors.ParserError as e:
        m = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", str(e))
        if m:
            raise LogFormatError(
                f"{m.group(3)} cells where the header has {m.group(1)} columns",
                file=file,
                row=int(m.group(2)),
            ) from None
        raise LogFormatError(f"not a valid CSV file: {e}", file=file) from None
    except UnicodeDecodeError as e:
        raise LogFormatError(f"not UTF-8 text ({e.reason})", file=file) from None
    except ValueError as e:
        located = _locate_non_numeric(file, header)
        if located is not None:
            raise located from None
        raise LogFormatError(f"cannot parse the numbers: {e}", file=file) from None
    columns = [df[name].to_numpy(dtype=np.float64, copy=False) for name in header]
    del df
    n = len(columns[0])
    while n > 0 and all(math.isnan(c[n - 1]) for c in columns):  # blank lines at the end
        n -= 1
    if n == 0:
        raise LogFormatError("the log has a header but no data rows", file=file, row=2)
    if n < len(columns[0]):
        columns = [c[:n] for c in columns]
    _check_last_line(file, len(header), n + 1)

    for name, c in zip(header, columns, strict=True):
        if np.isinf(c).any():
            k = int(np.argmax(np.isinf(c)))
            raise LogFormatError(
                f"infinite value {c[k]}; cells hold finite numbers, or nothing (no sample)",
                file=file,
                row=k + 2,
                column=name,
            )
    every_tick = [layout.t] + [i for idx in layout.groups.values() for i in idx]
    first_empty: tuple[int, int] | None = None
    for i in every_tick:
        nan = np.isnan(columns[i])
        if nan.any():
            k = int(np.argmax(nan))
            if first_empty is None or k < first_empty[0]:
                first_empty = (k, i)
    if first_empty is not None:
        k, i = first_empty
        raise LogFormatError(
            "empty cell: t, q.*, theta.*, tau_m.* (and true.*) are sampled every tick and "
            "must not be empty; only acc.*, tau_ext_ref.*, tau_d.* and f_d.* may be",
            file=file,
            row=k + 2,
            column=header[i],
        )

    t = columns[layout.t]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise LogFormatError(
            f"t is not strictly increasing: t = {t[k + 1]!r} s after t = {t[k]!r} s on line "
            f"{k + 2}",
            file=file,
            row=k + 3,
            column="t",
        )
    if ts_tolerance is not None and n >= 2:
        Ts = float(robot.config.Ts) if robot is not None else float(np.median(dt))
        off = np.abs(dt - Ts) > ts_tolerance * Ts
        if np.any(off):
            k = int(np.argmax(off))
            source = f"robot '{robot.config.name}'" if robot is not None else "the median spacing"
            raise LogFormatError(
                f"tick spacing {dt[k]!r} s (from t = {t[k]!r} on line {k + 2} to t = "
                f"{t[k + 1]!r}) differs from Ts = {Ts!r} s ({source}) by more than "
                f"{ts_tolerance:g}·Ts; {int(off.sum())} of {n - 1} spacings are off. A log has "
                "one row per tick: log every tick, with empty cells for sensors without a sample",
                file=file,
                row=k + 3,
                column="t",
            )

    def stack(idx: list[int]) -> FloatArray:
        if not idx:
            return np.empty((n, 0))
        return np.stack([columns[i] for i in idx], axis=1)

    nj, ns = len(layout.joints), len(layout.sensors)
    acc = stack(layout.acc).reshape(n, ns, 3)
    ref: FloatArray | None = None
    if layout.ref:
        ref = np.full((n, nj), np.nan)
        for k, i in layout.ref.items():
            ref[:, k] = columns[i]
    tau_d: FloatArray | None = None
    if layout.tau_d:
        tau_d = np.full((n, nj), np.nan)
        for k, i in layout.tau_d.items():
            tau_d[:, k] = columns[i]
    f_d = np.stack([columns[i] for i in layout.f_d.values()], axis=1) if layout.f_d else None
    truth = (
        TrueState(*(stack(layout.groups[f"true.{g}"]) for g in TRUTH_GROUPS))
        if layout.has_truth
        else None
    )
    return SeaLog(
        t=t.copy(),
        joint_names=layout.joints,
        sensor_names=layout.sensors,
        q=stack(layout.groups["q"]),
        theta=stack(layout.groups["theta"]),
        tau_m=stack(layout.groups["tau_m"]),
        acc=acc,
        tau_ext_ref=ref,
        truth=truth,
        tau_d=tau_d,
        f_d=f_d,
        contact_names=tuple(layout.f_d),
    )
