"""Identification and calibration (issue 4): spring stiffness, link-side and motor-side
dynamics, excitation trajectories, accelerometer calibration, result files."""
