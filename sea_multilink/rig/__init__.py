"""Running experiments on a rig: the driver interface, the UDP wire protocol, the simulator
behind it (``rig-sim``), and the real-time runner with its safety and timing (docs/rig.md).

Layers: :mod:`driver`, :mod:`protocol`, :mod:`udp_driver`, :mod:`sim_driver` and
:mod:`sim_server` sit beside ``sim`` (they know measurements, not controllers); the runner
(:mod:`runner`) composes an experiment's controller (``experiments``) with a driver.
"""

from sea_multilink.rig.driver import DeviceDescription, Driver
from sea_multilink.rig.runner import RigRun, RunnerSettings, run_experiment
from sea_multilink.rig.sim_driver import SimDriver
from sea_multilink.rig.udp_driver import UdpDriver

__all__ = [
    "DeviceDescription",
    "Driver",
    "RigRun",
    "RunnerSettings",
    "SimDriver",
    "UdpDriver",
    "run_experiment",
]
