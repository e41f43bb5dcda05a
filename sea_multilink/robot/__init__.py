"""The robot: URDF loading and checks, the Pinocchio model, the SEA parameters, and the
calibration a config points to.

    urdf.py         finding, parsing and checking the URDF; continuous joints as unbounded
                    revolute ones; the locked joints reduced away
    frames.py       sensor mounts (Eq. 10-12), joint axes, frame Jacobians on a given Data
    calibration.py  the config's ``calibration:`` result files and what they change
    sea_robot.py    :class:`SeaRobot`, the one owner of the model (as believed, or nominal)

Everything a user needs is importable from here: ``from sea_multilink.robot import SeaRobot``.
"""

from sea_multilink.robot.calibration import (
    DYNAMICS_FILE,
    CalibrationInfo,
    apply_calibration,
    calibration_dir,
    calibration_files,
    read_result,
)
from sea_multilink.robot.frames import frame_jacobian, joint_axis, joint_axis_frame, mount_placement
from sea_multilink.robot.sea_robot import SeaRobot, workspace_poses
from sea_multilink.robot.urdf import (
    UrdfJoint,
    as_revolute_urdf,
    build_models,
    check_rotational_inertia,
    example_robot_data_urdf,
    parse_urdf,
    resolve_urdf,
)

__all__ = [
    "DYNAMICS_FILE",
    "CalibrationInfo",
    "SeaRobot",
    "UrdfJoint",
    "apply_calibration",
    "as_revolute_urdf",
    "build_models",
    "calibration_dir",
    "calibration_files",
    "check_rotational_inertia",
    "example_robot_data_urdf",
    "frame_jacobian",
    "joint_axis",
    "joint_axis_frame",
    "mount_placement",
    "parse_urdf",
    "read_result",
    "resolve_urdf",
    "workspace_poses",
]
