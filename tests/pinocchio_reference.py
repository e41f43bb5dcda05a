"""Independent reference for the accelerometer model: Pinocchio's frame kinematics.

Not the library's model (sea_multilink.sensors.accel_model, compiled recursion): what an
ideal accelerometer reads computed another way, so that tests compare the two.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


def specific_force(robot: SeaRobot, q: object, dq: object, ddq: object) -> FloatArray:
    """Ideal readings [m/s²] (n_sensors, 3), each in its sensor frame, no bias:
    f_S = R_world_sensorᵀ (a_sensor,world - g_world), with Pinocchio's
    ``getFrameClassicalAcceleration`` (LOCAL_WORLD_ALIGNED) after
    ``forwardKinematics(q, q̇, q̈)``, and gravity rotated into the sensor frame."""
    model = robot.model
    data = model.createData()
    q, dq, ddq = (np.asarray(v, float).reshape(robot.n) for v in (q, dq, ddq))
    pin.forwardKinematics(model, data, q, dq, ddq)
    out = np.empty((len(robot.sensor_frame_ids), 3))
    for k, fid in enumerate(robot.sensor_frame_ids):
        a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
        R = pin.updateFramePlacement(model, data, fid).rotation
        out[k] = R.T @ (a - model.gravity.linear)
    return out
