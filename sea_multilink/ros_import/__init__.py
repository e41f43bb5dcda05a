"""Import ROS 2 recordings (rosbag2 with sqlite3 or mcap storage, plain MCAP) as logs.

Needs the optional dependency rosbags (``pip install 'sea-multilink[ros]'``); no ROS install.
A mapping file (docs/import.md) says which topic and field feeds which log column and in which
unit; the samples are put on the robot's Ts grid by their stamps (the log format's multi-rate
rule) and what was found (rates, gaps, duplicate and out-of-order stamps) is reported.

Modules: :mod:`~sea_multilink.ros_import.mapping` (the mapping file),
:mod:`~sea_multilink.ros_import.recording` (reading messages with rosbags),
:mod:`~sea_multilink.ros_import.grid` (stamps onto ticks),
:mod:`~sea_multilink.ros_import.importer` (the whole import and its report).
"""

from sea_multilink.ros_import.importer import ImportReport, ImportResult, import_recording
from sea_multilink.ros_import.mapping import ImportMapping, load_mapping, parse_mapping
from sea_multilink.ros_import.recording import ROS_EXTRA, describe_recording

__all__ = [
    "ROS_EXTRA",
    "ImportMapping",
    "ImportReport",
    "ImportResult",
    "describe_recording",
    "import_recording",
    "load_mapping",
    "parse_mapping",
]
