"""Controllers: callables mapping a :class:`~sea_multilink.sim.Measurement` to motor torques."""

from sea_multilink.control.position import MotorPositionPD

__all__ = ["MotorPositionPD"]
