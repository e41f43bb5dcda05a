"""sea_multilink: robots whose joints are series elastic actuators, on Pinocchio.

Start from :class:`SeaRobot` (a URDF plus a YAML of SEA parameters and sensors); simulate it
with :class:`sea_multilink.sim.Simulator`; read and write logs with :mod:`sea_multilink.log`.
"""

from sea_multilink.config import RobotConfig, bundled_names, load_config
from sea_multilink.errors import (
    ConfigError,
    InputError,
    LogFormatError,
    ModelError,
    SeaError,
    SimulationError,
)
from sea_multilink.robot import SeaRobot

__all__ = [
    "ConfigError",
    "InputError",
    "LogFormatError",
    "ModelError",
    "RobotConfig",
    "SeaError",
    "SeaRobot",
    "SimulationError",
    "bundled_names",
    "load_config",
]
__version__ = "0.1.0"
