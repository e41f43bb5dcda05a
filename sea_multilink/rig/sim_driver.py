"""The simulator in-process behind the :class:`~sea_multilink.rig.driver.Driver` interface.

Each :meth:`SimDriver.read` measures the current state (the simulator's sensors: quantised
encoders, sampled noisy accelerometers, torque sensor); :meth:`SimDriver.write` applies the
command over one Ts (saturated at the torque limit, as :meth:`Simulator.advance` does) and
advances. A ``read`` without a ``write`` since the last one holds the previous command for
one tick, as a device whose command did not arrive does. Same seed, same numbers as
:meth:`Simulator.run` under the same controller (tested).
"""

from __future__ import annotations

import numpy as np

from sea_multilink.measurement import Measurement
from sea_multilink.rig.driver import DeviceDescription, FloatArray
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import Simulator


class SimDriver:
    """A simulated rig.

    Args:
        robot: the simulated robot (its config: Ts, sensors, contacts).
        q0: initial link angles [rad] (n,), at rest in static equilibrium (default 0).
        contacts: False to take the plates away (calibration, excitation).
        seed: sensor-noise seed (default the config's).
    """

    def __init__(
        self,
        robot: SeaRobot,
        q0: FloatArray | None = None,
        *,
        contacts: bool = True,
        seed: int | None = None,
    ):
        self.robot = robot
        self.description = DeviceDescription.of(robot)
        self._seed, self._contacts = seed, contacts
        self.sim = Simulator(robot, seed=seed, contacts=contacts)
        self.q0 = None if q0 is None else np.asarray(q0, float)
        self._trace = self.sim.trace(1)
        self._meas = self.sim.new_measurement()
        self._k = 0
        self._pending = False  # measured, command not yet applied
        self._last = np.zeros(robot.n)
        self._counts = {"ticks": 0, "held": 0}

    @property
    def t(self) -> float:
        """Time of the current tick [s]."""
        return self._k * self.sim.Ts

    def open(self) -> None:
        """Start a fresh simulation (sensor noise from the seed) at ``q0``, at rest."""
        self.sim = Simulator(self.robot, seed=self._seed, contacts=self._contacts)
        self.sim.reset(q0=self.q0)
        self._k, self._pending = 0, False
        self._last[:] = 0.0

    def read(self, timeout: float = 0.0) -> Measurement:
        """Measure the tick (holding the last command first if it was not answered)."""
        if self._pending:
            self._counts["held"] += 1
            self.write(self._last)
        self.sim.measure(0, self.t, self._trace, self._meas)
        self._pending = True
        return self._meas

    def write(self, tau_m: FloatArray) -> None:
        """Apply τ_m [N·m] over [t, t + Ts) and advance one tick."""
        if not self._pending:
            return
        np.copyto(self._last, tau_m)
        self.sim.advance(0, self.t, self._trace, self._last)
        self._pending = False
        self._k += 1
        self._counts["ticks"] += 1

    @property
    def applied(self) -> FloatArray:
        """The torque applied over the last tick (after saturation) [N·m] (n,)."""
        return self._trace.applied[0]

    def close(self) -> None:
        """Nothing to release: the simulation stops with the last command."""
        self._pending = False

    def counters(self) -> dict[str, int]:
        """Ticks simulated and ticks whose command was held."""
        return dict(self._counts)
