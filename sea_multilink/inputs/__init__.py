"""Checks of the inputs (logs, measurements) against the robot: impossible samples (gating) and
unit or convention mistakes. Above the log and the robot, below estimation and identification."""
