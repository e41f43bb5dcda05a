"""Motor-side disturbance observer (section 4.1 of the paper, Figure 8).

Motor model at the link side of the gear (Eq. 2), with the spring torque measured by the
encoders, τ_sp = K (θ - q):

    J_m θ̈ = τ_m - τ_sp - d,     d = f_v θ̇ + f_c sign(θ̇) + (J_m - J_mn) θ̈ + ...

The observer estimates the lumped disturbance d (friction and model error) with the nominal
inertia J_mn and a first-order filter Q(s) = g / (s + g) of cutoff g [rad/s]:

    d̂ = Q(s) (τ_m - τ_sp - J_mn s θ̇) = Q(s) (τ_m - τ_sp + J_mn g θ̇) - J_mn g θ̇

(the second form is proper: only θ̇ is needed). Fed back as
τ_m = J_mn a + τ_sp + d̂, the motor follows the commanded acceleration a as an ideal
acceleration source below g: θ̈ = a + (1 - Q)(...), which is what the resonance-ratio loop
assumes. Discretised with the exact step response of Q over one tick Ts (zero-order hold).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError

FloatArray = NDArray[np.float64]


class MotorDisturbanceObserver:
    """Per-joint motor-side DOB.

    Args:
        J_m: nominal motor inertia at the link side J_mn [kg·m²], (n,).
        cutoff: Q filter cutoff g [rad/s], scalar or (n,); must stay below π / Ts.
        Ts: control period [s].
    """

    def __init__(self, J_m: FloatArray, cutoff: float | FloatArray, Ts: float):
        self.J_m = np.asarray(J_m, float).copy()
        g = np.broadcast_to(np.asarray(cutoff, float), self.J_m.shape).copy()
        if not np.all((g > 0) & (g < math.pi / Ts)):
            raise InputError(
                f"DOB cutoff must be in (0, π/Ts = {math.pi / Ts:.0f}) rad/s, got {g.tolist()}"
            )
        self.cutoff = g
        self._alpha = 1.0 - np.exp(-g * Ts)
        self._Jg = self.J_m * g
        self.z = np.zeros_like(self.J_m)  # filter state: Q applied to the proper input
        self.d_hat = np.zeros_like(self.J_m)  # last estimate [N·m]
        self._u = np.zeros_like(self.J_m)
        self._started = False

    def reset(self) -> None:
        """Forget the estimate; the next update starts from d̂ = 0."""
        self._started = False
        self.d_hat[:] = 0.0

    def set_state(self, z: FloatArray) -> None:
        """Continue from the filter state ``z`` [N·m] (a linearisation's operating point)
        instead of starting from d̂ = 0 at the next update."""
        self.z[:] = z
        self._started = True

    def update(self, tau_m: FloatArray, tau_sp: FloatArray, dtheta: FloatArray) -> FloatArray:
        """Advance one tick and return d̂ [N·m] (the array is reused).

        Args:
            tau_m: motor torque applied over the last tick [N·m] (after saturation).
            tau_sp: spring torque K (θ - q) [N·m] from the encoders.
            dtheta: motor velocity estimate [rad/s].
        """
        u = self._u
        np.subtract(tau_m, tau_sp, out=u)
        u += self._Jg * dtheta
        if not self._started:
            self.z[:] = self._Jg * dtheta  # d̂ = 0 at the start
            self._started = True
        self.z += self._alpha * (u - self.z)
        np.subtract(self.z, self._Jg * dtheta, out=self.d_hat)
        return self.d_hat

    def torque(self, accel: FloatArray, tau_sp: FloatArray, out: FloatArray) -> FloatArray:
        """τ_m = J_mn a + τ_sp + d̂ [N·m] for the commanded motor acceleration a [rad/s²]."""
        np.multiply(self.J_m, accel, out=out)
        out += tau_sp
        out += self.d_hat
        return out
