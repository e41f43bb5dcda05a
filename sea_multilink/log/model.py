"""The in-memory log: :class:`SeaLog` (one row per tick) and :class:`TrueState` (ground truth)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from sea_multilink.errors import InputError
from sea_multilink.log.schema import AXES, JOINT_GROUPS, TRUTH_GROUPS, check_names, columns_for

__all__ = ["FloatArray", "SeaLog", "TrueState", "as_float_array", "first_bad"]

FloatArray = NDArray[np.float64]


def as_float_array(x: ArrayLike, what: str) -> FloatArray:
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{what} must be an array of floats: {e}") from None


def first_bad(mask: np.ndarray) -> tuple[int, ...]:
    """Index of the first True of a boolean array (C order)."""
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape))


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
            a = as_float_array(getattr(self, g), f"TrueState.{g}")
            object.__setattr__(self, g, a)
            shapes[g] = a.shape
        if len(set(shapes.values())) != 1 or len(shapes["q"]) != 2:
            raise InputError(
                f"TrueState arrays must all have the same shape (N, n_joints), got {shapes}"
            )
        for g in TRUTH_GROUPS:
            a = getattr(self, g)
            if not np.all(np.isfinite(a)):
                i, j = first_bad(~np.isfinite(a))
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
    sample in this tick" (or, in ``tau_d`` and ``f_d``, "not under force control") and is
    allowed in every array but ``t`` and ``truth``: an encoder that skipped a frame, a tick
    whose measurement never arrived (docs/log-format.md, "Empty cells").

    Attributes:
        t: tick times [s], (N,), finite and strictly increasing, N >= 1.
        joint_names, sensor_names: SEA joints and accelerometers.
        q: link encoder [rad], (N, n_joints), NaN where it had no sample.
        theta: motor angle reflected to the link side [rad], (N, n_joints), NaN where it had
            no sample.
        tau_m: motor torque at the link side [N·m], (N, n_joints), NaN where unknown (a
            tick missing from a third-party log).
        acc: specific force in each sensor's frame [m/s²], (N, n_sensors, 3); at rest it reads
            +9.81 along the sensor's up axis.
        tau_ext_ref: reference sensor's external torque (Eq. 1 sign) [N·m], (N, n_joints), an
            all-NaN column for a joint without a reference sensor; None if there is none.
        truth: ground truth of a simulated run, or None.
        tau_d: the force controller's reference τ_d (Eq. 1 sign) [N·m], (N, n_joints), NaN
            where a joint is not under force control; None for a run without force control.
        f_d: commanded normal force per contact [N], (N, len(contact_names)), NaN where not
            force controlled; None for none.
        contact_names: the contacts of ``f_d``'s columns.
        gyro: gyroscope outputs, angular velocity in each sensor's frame [rad/s],
            (N, n_sensors, 3) in ``sensor_names`` order (a gyro shares its accelerometer's
            name and frame), all-NaN rows for a sensor without a gyro; None if there is none.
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
    gyro: FloatArray | None = None

    def __post_init__(self) -> None:
        joints = check_names(self.joint_names, "SeaLog.joint_names")
        sensors = check_names(self.sensor_names, "SeaLog.sensor_names")
        object.__setattr__(self, "joint_names", joints)
        object.__setattr__(self, "sensor_names", sensors)
        t = as_float_array(self.t, "SeaLog.t")
        object.__setattr__(self, "t", t)
        if t.ndim != 1 or t.shape[0] < 1:
            raise InputError(f"SeaLog.t must have shape (N,) with N >= 1, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            (i,) = first_bad(~np.isfinite(t))
            raise InputError(f"SeaLog.t has a non-finite value {t[i]} at tick {i}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            (i,) = first_bad(dt <= 0)
            raise InputError(
                f"SeaLog.t must be strictly increasing: t[{i + 1}] = {float(t[i + 1])!r} follows "
                f"t[{i}] = {float(t[i])!r}"
            )
        contacts = check_names(self.contact_names, "SeaLog.contact_names")
        object.__setattr__(self, "contact_names", contacts)
        N, n, m = t.shape[0], len(joints), len(sensors)
        where = f"(N = {N} ticks, joints {list(joints)}, sensors {list(sensors)})"
        for name, shape in (
            ("q", (N, n)),
            ("theta", (N, n)),
            ("tau_m", (N, n)),
            ("acc", (N, m, 3)),
            ("gyro", (N, m, 3)),
            ("tau_ext_ref", (N, n)),
            ("tau_d", (N, n)),
            ("f_d", (N, len(contacts))),
        ):
            value = getattr(self, name)
            if value is None:
                if name not in ("gyro", "tau_ext_ref", "tau_d", "f_d"):
                    raise InputError(f"SeaLog.{name} is required, got None")
                continue
            a = as_float_array(value, f"SeaLog.{name}")
            object.__setattr__(self, name, a)
            if a.shape != shape:
                raise InputError(f"SeaLog.{name} must have shape {shape} {where}, got {a.shape}")
            if np.any(np.isinf(a)):
                idx = first_bad(np.isinf(a))
                raise InputError(
                    f"SeaLog.{name}{list(idx)} = {a[idx]} at t = {t[idx[0]]} s: NaN (no sample) "
                    "is allowed, ±inf is not"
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
    def gyro_sensors(self) -> tuple[str, ...]:
        """Sensors whose ``gyro`` columns hold at least one sample (the ones written)."""
        if self.gyro is None:
            return ()
        has = ~np.all(np.isnan(self.gyro), axis=(0, 2))
        return tuple(s for s, h in zip(self.sensor_names, has, strict=True) if h)

    @property
    def tau_d_joints(self) -> tuple[str, ...]:
        """Joints whose ``tau_d`` column holds at least one value (the ones written)."""
        if self.tau_d is None:
            return ()
        has = ~np.all(np.isnan(self.tau_d), axis=0)
        return tuple(j for j, h in zip(self.joint_names, has, strict=True) if h)

    @property
    def f_d_contacts(self) -> tuple[str, ...]:
        """Contacts whose ``f_d`` column holds at least one value (the ones written)."""
        if self.f_d is None:
            return ()
        has = ~np.all(np.isnan(self.f_d), axis=0)
        return tuple(c for c, h in zip(self.contact_names, has, strict=True) if h)

    @property
    def columns(self) -> list[str]:
        """The header :func:`write_log` writes for this log."""
        return columns_for(
            self.joint_names,
            self.sensor_names,
            with_ref=self.ref_joints,
            with_gyro=self.gyro_sensors,
            with_truth=self.truth is not None,
            with_tau_d=self.tau_d_joints,
        ) + [f"f_d.{c}" for c in self.f_d_contacts]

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
            gyro=None if self.gyro is None else self.gyro[sl],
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
        for g in JOINT_GROUPS:
            a = getattr(self, g)
            cols += [(f"{g}.{j}", a[:, k]) for k, j in enumerate(self.joint_names)]
        for s, name in enumerate(self.sensor_names):
            cols += [(f"acc.{name}.{ax}", self.acc[:, s, i]) for i, ax in enumerate(AXES)]
        if self.gyro is not None:
            has_g = set(self.gyro_sensors)
            for s, name in enumerate(self.sensor_names):
                if name in has_g:
                    cols += [(f"gyro.{name}.{ax}", self.gyro[:, s, i]) for i, ax in enumerate(AXES)]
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
            f"sensors={list(self.sensor_names)}, gyros={list(self.gyro_sensors)}, "
            f"ref_joints={list(self.ref_joints)}, "
            f"truth={self.truth is not None})"
        )
