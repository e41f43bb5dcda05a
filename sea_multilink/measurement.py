"""The measurement of one control tick, as a controller or an online estimator receives it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass
class Measurement:
    """What a controller sees at one tick. The arrays are overwritten every tick: copy them
    to keep them.

    Attributes:
        t: tick time [s].
        q: link encoder [rad], (n,).
        theta: motor encoder reflected to the link side [rad], (n,).
        acc: accelerometer outputs in their sensor frames [m/s²], (n_sensors, 3); NaN rows
            where the sensor delivered no new sample this tick.
        tau_ext_ref: reference torque sensors [N·m], (n,); NaN where none or no new sample.
        gyro: gyroscope outputs in their sensor frames [rad/s], (n_sensors, 3) in the
            accelerometers' order; NaN rows where a sensor has no gyro or no new sample;
            None: no gyros at all.
    """

    t: float
    q: FloatArray
    theta: FloatArray
    acc: FloatArray
    tau_ext_ref: FloatArray
    gyro: FloatArray | None = None
