"""The driver interface: what a rig's hardware layer implements (docs/rig.md).

A driver delivers one :class:`~sea_multilink.measurement.Measurement` per control tick and
takes one motor-torque command back. The runner calls, in this order::

    driver.open()
    loop: meas = driver.read(timeout); ...; driver.write(tau_m)
    driver.close()          # always, also after an error: commands zero torque

``read`` returns None when no valid measurement arrived within ``timeout`` [s] (the runner's
watchdog counts those); the returned object is reused by the next ``read`` (copy to keep).
``write`` answers the last measurement read. ``close`` must leave the actuators unpowered
(zero torque) and is safe to call twice.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DeviceDescription:
    """What a device serves: joint and sensor names (in the robot's order) and rates.

    Attributes:
        joints: SEA joint names, in the order of q, θ and τ_m.
        sensors: accelerometer names, in the order of the measurement's acc rows.
        torque_sensors: joints with a reference torque sensor.
        Ts: control period [s].
        sensor_rates: output rate of each accelerometer [Hz].
    """

    joints: tuple[str, ...]
    sensors: tuple[str, ...]
    torque_sensors: tuple[str, ...]
    Ts: float
    sensor_rates: tuple[float, ...]

    @classmethod
    def of(cls, robot: SeaRobot) -> DeviceDescription:
        """The device a robot config describes."""
        cfg = robot.config
        return cls(
            joints=tuple(robot.joint_names),
            sensors=tuple(robot.sensor_names),
            torque_sensors=tuple(
                j for j in robot.joint_names if cfg.joint(j).torque_sensor is not None
            ),
            Ts=float(cfg.Ts),
            sensor_rates=tuple(float(a.rate) for a in cfg.accelerometers),
        )

    def empty_measurement(self) -> Measurement:
        """A Measurement shaped for this device (NaN everywhere)."""
        n, ns = len(self.joints), len(self.sensors)
        return Measurement(
            float("nan"), np.full(n, np.nan), np.full(n, np.nan), np.full((ns, 3), np.nan),
            np.full(n, np.nan),
        )  # fmt: skip


@runtime_checkable
class Driver(Protocol):
    """A rig's hardware interface (one tick in, one command out)."""

    description: DeviceDescription

    def open(self) -> None:
        """Connect and start the device; the first measurement is tick 0."""

    def read(self, timeout: float) -> Measurement | None:
        """This tick's measurement, or None if none arrived within ``timeout`` [s]."""

    def write(self, tau_m: FloatArray) -> None:
        """The motor torque command [N·m] (n,) answering the last measurement."""

    def close(self) -> None:
        """Command zero torque and disconnect (idempotent)."""

    def counters(self) -> dict[str, int]:
        """Diagnostics: packets received, dropped (by reason), lost, ..."""
