"""Safety guards of a rig run: what stops it, checked on every measurement and command.

A guard returns the reason for stopping (a sentence) or None. The runner then commands
zero torque and closes the log. Checked per measurement: encoders within the joint limits
(+ ``joint_margin``), spring deflection |θ - q| below ``max_deflection``, accelerometer and
torque-sensor samples within their range (+ 1 %; NaN is "no sample", an infinity is a
fault). Per command: finite; clipped to ±torque_limit per joint.

A non-finite encoder sample (NaN or ±inf: a frame the encoder skipped, a bus error) is "no
sample" (the runner logs an empty cell, the estimator predicts through it: the filters on the
other sensors, θ from the motor model, inputs/gating.py); the limit and deflection checks
skip it. What stops the run is an encoder without a finite sample for longer than
``encoder_gap`` [s] (default :data:`ENCODER_GAP_TICKS` ticks, counted from the device's time,
so that ticks lost on the wire count too): the joint is then controlled and guarded on a
prediction alone (docs/rig.md, "Safety", says why 5).

Speed: the guard runs every tick, and a dozen numpy calls on vectors of a few elements cost
more than the comparisons themselves (tens of µs on a busy machine). A first pass over plain
Python floats (:meth:`SafetyGuard.plainly_fine`) decides the common case, everything fine;
only when it finds anything at all does the numpy pass run, which decides and names the fault.
The first pass never passes a measurement the second would stop (tested on random faults), so
the decision is the second pass's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: Default longest stretch [ticks] an encoder may go without a finite sample (module docstring).
ENCODER_GAP_TICKS = 5


@dataclass(frozen=True)
class SafetyLimits:
    """Per-joint limits [SI] (arrays (n,), acc_range (n_sensors,), ref_range (n,))."""

    q_lower: FloatArray
    q_upper: FloatArray
    max_deflection: FloatArray
    torque_limit: FloatArray
    acc_range: FloatArray
    ref_range: FloatArray
    #: longest time [s] an encoder (q or θ of any joint) may have no finite sample
    encoder_gap: float = 0.0

    @classmethod
    def of(
        cls,
        robot: SeaRobot,
        *,
        joint_margin: float = 0.02,
        deflection_factor: float = 1.5,
        torque_limit: FloatArray | None = None,
        encoder_gap_ticks: int = ENCODER_GAP_TICKS,
    ) -> SafetyLimits:
        """Limits from the config: the URDF's joint limits widened by ``joint_margin``
        [rad]; max |θ - q| = ``deflection_factor`` · torque_limit / K (the spring holding
        more than the motor can give means a blocked or broken joint); torque limit from the
        config unless given (never above it); an encoder may miss ``encoder_gap_ticks``
        samples in a row (0: not one)."""
        if encoder_gap_ticks < 0:
            raise InputError(f"encoder_gap_ticks must be >= 0, got {encoder_gap_ticks}")
        cfg = robot.config
        limit = robot.torque_limit.copy()
        if torque_limit is not None:
            limit = np.minimum(limit, np.abs(np.asarray(torque_limit, float)))
        ref = np.array([
            s.range if (s := cfg.joint(j).torque_sensor) is not None else np.inf
            for j in robot.joint_names
        ])  # fmt: skip
        return cls(
            q_lower=robot.q_lower - joint_margin,
            q_upper=robot.q_upper + joint_margin,
            max_deflection=deflection_factor * robot.torque_limit / robot.K,
            torque_limit=limit,
            acc_range=np.array([a.range for a in cfg.accelerometers]) * 1.01,
            ref_range=ref * 1.01,
            # half a tick of slack: k samples missing in a row span k·Ts of device time
            encoder_gap=(encoder_gap_ticks + 0.5) * cfg.Ts,
        )


class SafetyGuard:
    """Checks measurements and commands against :class:`SafetyLimits`."""

    def __init__(self, robot: SeaRobot, limits: SafetyLimits):
        self.names = robot.joint_names
        self.sensors = robot.sensor_names
        self.limits = limits
        self.clipped = 0  # ticks with at least one command clipped
        # the limits as plain floats for plainly_fine; an infinite limit becomes the largest
        # float, so that an infinite reading still fails the comparison
        big = float(np.finfo(float).max)

        def floats(a: FloatArray) -> list[float]:
            return np.clip(a, -big, big).tolist()  # type: ignore[no-any-return]

        self._q_lo, self._q_hi = floats(limits.q_lower), floats(limits.q_upper)
        self._defl = floats(limits.max_deflection)
        self._acc = floats(np.repeat(limits.acc_range, 3))
        self._ref = floats(limits.ref_range)
        self._cmd_limit = limits.torque_limit.tolist()
        # the stretches without a finite sample: per encoder (rows q, θ; per joint) whether
        # one is open and the device time of the last finite sample before it; whether any is
        # open; the time of the last measurement checked
        self._open = np.zeros((2, len(self.names)), dtype=bool)
        self._last_finite = np.zeros((2, len(self.names)))
        self._missing = False
        self._prev_t = math.nan

    @property
    def missing(self) -> bool:
        """Whether an encoder had no finite sample in the last measurement checked."""
        return self._missing

    def plainly_fine(self, meas: Measurement) -> bool:
        """True when every check passes, on plain floats (a NaN fails ``lo <= x <= hi`` and
        passes ``not abs(x) > r``: a missing encoder sample is looked at closer, a missing
        sensor sample is fine). False means "look closer" (:meth:`check_measurement`)."""
        q, theta = meas.q.tolist(), meas.theta.tolist()
        for x, th, lo, hi, d in zip(q, theta, self._q_lo, self._q_hi, self._defl, strict=True):
            if not (lo <= x <= hi and abs(th - x) <= d):
                return False
        samples = meas.acc.ravel().tolist() + meas.tau_ext_ref.tolist()
        return not any(abs(a) > r for a, r in zip(samples, self._acc + self._ref, strict=True))

    def check_measurement(self, meas: Measurement) -> str | None:
        """The reason to stop (a sentence), or None when the measurement is fine. Stateful:
        it follows each encoder's stretch without a finite sample (module docstring), so call
        it once per measurement, in order."""
        if self.plainly_fine(meas):
            self._prev_t = meas.t
            if self._missing:
                self._open[:] = self._missing = False
            return None
        lim = self.limits
        q, theta = meas.q, meas.theta
        finite = np.isfinite(np.vstack((q, theta)))
        start = ~finite & ~self._open  # a stretch starts: the last sample came at the last check
        self._last_finite[start] = meas.t if math.isnan(self._prev_t) else self._prev_t
        self._open = ~finite
        self._missing = bool(self._open.any())
        self._prev_t = meas.t
        gap = np.where(self._open, meas.t - self._last_finite, 0.0)
        gaps = np.argwhere(gap > lim.encoder_gap)
        if gaps.size:
            row, j = (int(x) for x in gaps[0])
            name = ("q" if row == 0 else "theta") + f".{self.names[j]}"
            return (
                f"encoder {name}: no finite sample for {gap[row, j]:.4f} s "
                f"(limit {lim.encoder_gap:.4f} s); the last: "
                f"{(q if row == 0 else theta)[j]}"
            )
        q_ok, theta_ok = finite[0], finite[1]
        bad = np.nonzero(q_ok & ((q < lim.q_lower) | (q > lim.q_upper)))[0]
        if bad.size:
            j = int(bad[0])
            return (
                f"joint limit: q.{self.names[j]} = {q[j]:.4f} rad outside "
                f"[{lim.q_lower[j]:.4f}, {lim.q_upper[j]:.4f}]"
            )
        with np.errstate(invalid="ignore"):  # inf - inf: a missing sample, skipped
            defl = np.abs(theta - q)
        bad = np.nonzero(q_ok & theta_ok & (defl > lim.max_deflection))[0]
        if bad.size:
            j = int(bad[0])
            return (
                f"spring deflection: |theta - q| of {self.names[j]} = {defl[j]:.4f} rad above "
                f"{lim.max_deflection[j]:.4f}"
            )
        if meas.acc.size:
            a = np.abs(meas.acc)
            over = np.nonzero(
                np.isinf(a).any(axis=1) | (np.nan_to_num(a) > lim.acc_range[:, None]).any(axis=1)
            )[0]
            if over.size:
                s = int(over[0])
                return (
                    f"accelerometer {self.sensors[s]} over range: {meas.acc[s].tolist()} m/s² "
                    f"(range ±{lim.acc_range[s] / 1.01:g})"
                )
        r = np.abs(meas.tau_ext_ref)
        over = np.nonzero(np.isinf(r) | (np.nan_to_num(r) > lim.ref_range))[0]
        if over.size:
            j = int(over[0])
            return f"torque sensor {self.names[j]} over range: {meas.tau_ext_ref[j]} N·m"
        return None

    def check_command(self, tau_m: FloatArray, out: FloatArray) -> str | None:
        """Clip ``tau_m`` into ``out``; the reason to stop if it is not n finite numbers."""
        cmd = np.asarray(tau_m, dtype=float)
        values = cmd.tolist()
        if cmd.shape != out.shape or not all(math.isfinite(x) for x in values):
            return f"controller returned {cmd.tolist()}; expected {out.size} finite torques"
        clipped = [min(max(x, -lim), lim) for x, lim in zip(values, self._cmd_limit, strict=True)]
        out[:] = clipped
        if clipped != values:
            self.clipped += 1
        return None
