"""Safety guards of a rig run: what stops it, checked on every measurement and command.

A guard returns the reason for stopping (a sentence) or None. The runner then commands
zero torque and closes the log. Checked per measurement: encoders finite and within the
joint limits (+ ``joint_margin``), spring deflection |θ - q| below ``max_deflection``,
accelerometer and torque-sensor samples within their range (+ 1 %; NaN is "no sample", an
infinity is a fault). Per command: finite; clipped to ±torque_limit per joint.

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

from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SafetyLimits:
    """Per-joint limits [SI] (arrays (n,), acc_range (n_sensors,), ref_range (n,))."""

    q_lower: FloatArray
    q_upper: FloatArray
    max_deflection: FloatArray
    torque_limit: FloatArray
    acc_range: FloatArray
    ref_range: FloatArray

    @classmethod
    def of(
        cls,
        robot: SeaRobot,
        *,
        joint_margin: float = 0.02,
        deflection_factor: float = 1.5,
        torque_limit: FloatArray | None = None,
    ) -> SafetyLimits:
        """Limits from the config: the URDF's joint limits widened by ``joint_margin``
        [rad]; max |θ - q| = ``deflection_factor`` · torque_limit / K (the spring holding
        more than the motor can give means a blocked or broken joint); torque limit from the
        config unless given (never above it)."""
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

    def plainly_fine(self, meas: Measurement) -> bool:
        """True when every check passes, on plain floats (a NaN fails ``lo <= x <= hi`` and
        passes ``not abs(x) > r``: a missing encoder stops, a missing sensor sample does not).
        False means "look closer" (:meth:`check_measurement`)."""
        q, theta = meas.q.tolist(), meas.theta.tolist()
        for x, th, lo, hi, d in zip(q, theta, self._q_lo, self._q_hi, self._defl, strict=True):
            if not (lo <= x <= hi and abs(th - x) <= d):
                return False
        samples = meas.acc.ravel().tolist() + meas.tau_ext_ref.tolist()
        return not any(abs(a) > r for a, r in zip(samples, self._acc + self._ref, strict=True))

    def check_measurement(self, meas: Measurement) -> str | None:
        """The reason to stop (a sentence), or None when the measurement is fine."""
        if self.plainly_fine(meas):
            return None
        lim = self.limits
        q, theta = meas.q, meas.theta
        if not (np.isfinite(q).all() and np.isfinite(theta).all()):
            return f"non-finite encoder reading: q = {q.tolist()}, theta = {theta.tolist()}"
        bad = np.nonzero((q < lim.q_lower) | (q > lim.q_upper))[0]
        if bad.size:
            j = int(bad[0])
            return (
                f"joint limit: q.{self.names[j]} = {q[j]:.4f} rad outside "
                f"[{lim.q_lower[j]:.4f}, {lim.q_upper[j]:.4f}]"
            )
        defl = np.abs(theta - q)
        bad = np.nonzero(defl > lim.max_deflection)[0]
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
