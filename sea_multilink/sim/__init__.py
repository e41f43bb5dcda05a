"""The elastic-joint simulator: dynamics, sensors and contacts (knows no controller)."""

from sea_multilink.measurement import Measurement
from sea_multilink.sim.simulator import Controller, SimulationResult, Simulator, zero_torque

__all__ = ["Controller", "Measurement", "SimulationResult", "Simulator", "zero_torque"]
