"""The elastic-joint simulator: dynamics, sensors and contacts (knows no controller)."""

from sea_multilink.measurement import Measurement
from sea_multilink.sim.simulator import (
    Controller,
    SimulationResult,
    Simulator,
    describe_excursions,
    limit_excursions,
    zero_torque,
)

__all__ = [
    "Controller",
    "Measurement",
    "SimulationResult",
    "Simulator",
    "describe_excursions",
    "limit_excursions",
    "zero_torque",
]
