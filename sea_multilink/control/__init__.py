"""Controllers: callables mapping a :class:`~sea_multilink.measurement.Measurement` to motor
torques. ``dob`` (motor-side disturbance observer), ``resonance_ratio`` (pole placement,
Eq. 28-30), ``compensation`` (Eq. 31-32), ``position`` (Tomei PD, bump-free switching),
``force`` (the per-joint composition), ``analysis`` (the linearised closed loop)."""

from sea_multilink.control.position import BumplessTransfer, MotorPositionPD

__all__ = ["BumplessTransfer", "MotorPositionPD"]
