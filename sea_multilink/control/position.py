"""Motor-side PD position control with gravity compensation (Tomei 1991).

    θ_d = q_d + K⁻¹ g(q_d)            motor angle that holds the link at q_d against gravity
    τ_m = g(q_d) + K_p (θ_d - θ) - K_d θ̇̂

θ̇̂ is the motor encoder differentiated by a backward difference and low-passed (first order,
``velocity_cutoff``): the loop uses only the sensors a real rig has. Tomei showed the loop
is globally stable for K_p, K_d > 0 when K_p + K (the smallest) exceeds the gravity
gradient's bound; the default gains put the motor-side pole pair at damping ``zeta``.

:class:`BumplessTransfer` makes the switch between this loop and a force loop bump-free:
at the switch the difference between the two loops' outputs is carried over and decays
exponentially, so the motor torque is continuous.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: Default K_p / K. Stiffer motor loops (K_p >= K) hold the motor so firmly that the link's
#: own mode (ω ≈ sqrt(K / J_link)) is barely damped and Coulomb friction with the encoder
#: quantisation sustains a stick-slip limit cycle on the rig; 0.5 K lets the free vibration
#: die out within a second (docs/simulator.md).
DEFAULT_KP_OVER_K = 0.5


class MotorPositionPD:
    """Motor-side PD with gravity feed-forward tracking a link reference q_d(t).

    Args:
        robot: the model used for g(q_d) (nominal; may differ from the simulated one).
        reference: q_d(t) [rad], returns an array (n,).
        kp: proportional gain [N·m/rad] per joint (default ``DEFAULT_KP_OVER_K`` · K).
        kd: derivative gain [N·m·s/rad] per joint (default: damping ``zeta`` of the motor
            inertia against K_p + K, minus the motor's own viscous friction, at least 0).
        velocity_cutoff: low-pass cutoff of the motor velocity estimate [Hz] (default
            60 Hz, at most a quarter of the control rate 1/Ts: a log at 100 Hz gets 25 Hz).
    """

    def __init__(
        self,
        robot: SeaRobot,
        reference: Callable[[float], FloatArray],
        *,
        kp: FloatArray | None = None,
        kd: FloatArray | None = None,
        zeta: float = 0.8,
        velocity_cutoff: float | None = None,
    ):
        self.robot = robot
        self._data = robot.new_data()
        self.reference = reference
        self.kp = DEFAULT_KP_OVER_K * robot.K if kp is None else np.asarray(kp, float)
        if kd is None:
            kd = 2 * zeta * np.sqrt((self.kp + robot.K) * robot.J_m) - robot.f_v
        self.kd = np.maximum(np.asarray(kd, float), 0.0)
        Ts = robot.config.Ts
        cutoff = min(60.0, 0.25 / Ts) if velocity_cutoff is None else velocity_cutoff
        self.velocity = MotorVelocity(Ts, cutoff, robot.n)

    @property
    def dtheta(self) -> FloatArray:
        """The last filtered motor velocity estimate [rad/s] (updated by each call)."""
        return self.velocity.dtheta

    def motor_velocity(self, theta: FloatArray) -> FloatArray:
        """Update and return the filtered motor velocity estimate [rad/s]."""
        return self.velocity.update(theta)

    def __call__(self, meas: Measurement) -> FloatArray:
        robot = self.robot
        q_d = self.reference(meas.t)
        g = pin.computeGeneralizedGravity(robot.model, self._data, q_d)
        theta_d = q_d + g / robot.K
        dtheta = self.motor_velocity(meas.theta)
        return g + self.kp * (theta_d - meas.theta) - self.kd * dtheta


class MotorVelocity:
    """Motor velocity from the motor encoder: backward difference, then a first-order
    low-pass at ``cutoff`` [Hz] (exact ZOH: y += (1 - e^{-2π f_c Ts}) (raw - y)).

    Args: Ts: period [s]. cutoff: [Hz], in (0, 1 / (2 Ts)). n: joints.
    """

    def __init__(self, Ts: float, cutoff: float, n: int):
        if not 0 < cutoff < 0.5 / Ts:
            raise InputError(
                f"motor velocity cutoff must be in (0, 1/(2 Ts) = {0.5 / Ts:g}) Hz, got {cutoff}"
            )
        self.Ts = Ts
        self._alpha = math.exp(-2 * math.pi * cutoff * Ts)
        self.theta_prev: FloatArray | None = None  # θ of the last update [rad]
        self.dtheta = np.zeros(n)  # the last estimate [rad/s] (updated in place)

    def update(self, theta: FloatArray) -> FloatArray:
        """Advance one tick with the motor angle θ [rad]; returns θ̇̂ [rad/s] (reused array)."""
        if self.theta_prev is None:
            self.theta_prev = theta.copy()
        raw = (theta - self.theta_prev) / self.Ts
        self.dtheta *= self._alpha
        self.dtheta += (1 - self._alpha) * raw
        self.theta_prev[:] = theta
        return self.dtheta


class BumplessTransfer:
    """Bump-free switching of each joint between two controllers' outputs.

    Both controllers run every tick (so their filters are warm); ``select`` picks, per joint,
    the active one. When a joint's choice changes at tick k, the offset
    δ = τ_old(k) - τ_new(k) is added to the new output and decays as exp(-(t - t_k) / T):
    the commanded torque is continuous at the switch and the new loop takes over within a
    few T.

    Args:
        n: number of joints. time_constant: T [s] (> 0).
    """

    def __init__(self, n: int, time_constant: float = 0.05):
        if not time_constant > 0:
            raise InputError(f"bump-free time constant must be > 0 s, got {time_constant}")
        self.T = float(time_constant)
        self.offset = np.zeros(n)  # δ at the last switch [N·m]
        self.t_switch = np.full(n, -np.inf)
        self.active: NDArray[np.bool_] | None = None  # True: second controller
        self._out = np.zeros(n)

    def select(
        self, t: float, second: NDArray[np.bool_], tau_first: FloatArray, tau_second: FloatArray
    ) -> FloatArray:
        """Torque [N·m] (n,): ``tau_second`` where ``second`` else ``tau_first``, bump-free."""
        if self.active is None:
            self.active = second.copy()
        changed = second != self.active
        if changed.any():
            old = np.where(self.active, tau_second, tau_first)
            new = np.where(second, tau_second, tau_first)
            decay = np.exp(-(t - self.t_switch) / self.T)
            carried = self.offset * decay  # a switch during a decay keeps continuity too
            self.offset = np.where(changed, old + carried - new, self.offset)
            self.t_switch = np.where(changed, t, self.t_switch)
            self.active[:] = second
        np.copyto(self._out, tau_first)
        np.copyto(self._out, tau_second, where=second)
        self._out += self.offset * np.exp(-(t - self.t_switch) / self.T)
        return self._out
