"""Gyro bias calibration with the accelerometer's mount rotation (#12.5), on a log cut mid-swing.

    python benchmarks/gyro_calibration.py [--seconds 6] [--noise 0.09]

arm3 with a gyro on every IMU (biases 0.5-2 cm/s per axis, ``--noise`` rad/s per sample),
its shoulder swinging (the calibration scenario), cut to 1.5-5 s so that the log starts and
ends in motion. Prints, per gyro, the bias error against the simulated truth with its
standard error, the residual against the spec, and the rotation the gyro alone prefers;
then the check with the mount rotation 3° off across the swing's axis (it must fail) and
about it (invisible to this motion). Not a test: tests/test_gyro_calibration.py asserts it.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation

from sea_multilink import SeaRobot
from sea_multilink.config import load_config, with_gyros
from sea_multilink.experiments.scenarios import calibration, run_scenario
from sea_multilink.identification.accel_calibration import calibrate_gyro
from sea_multilink.identification.pipeline import gyro_fit_error

BIAS = np.array([[0.01, -0.02, 0.005], [0.012, 0.015, -0.01], [-0.01, 0.0, 0.02]])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--noise", type=float, default=0.09)
    args = p.parse_args()
    spec = {"noise": args.noise, "range": 35.0}
    true = SeaRobot(with_gyros(load_config("arm3"), spec, bias=BIAS))
    sc = calibration(true, joint="shoulder", seconds_per_joint=args.seconds)
    log = run_scenario(true, sc, seed=3).log.window(1.5, args.seconds - 1.0)
    nominal = SeaRobot(with_gyros(load_config("arm3"), spec))  # biases believed 0
    print(
        f"arm3, shoulder swing cut to [1.5, {args.seconds - 1.0:g}) s (q̇ at the cuts "
        f"{np.abs(log.truth.dq[[0, -1], 1]).round(2).tolist()} rad/s), gyro noise "
        f"{args.noise:g} rad/s per sample"
    )
    print(f"{'gyro':10s} {'bias error [mrad/s]':>26s} {'std error':>18s} {'/ spec':>16s} "
          "rotation preferred [deg]")  # fmt: skip
    for k, s in enumerate(nominal.sensor_names):
        e = calibrate_gyro(nominal, log, s)
        rot = np.degrees(e.rotation_offset).round(2).tolist()
        print(
            f"{s:10s} {np.array2string(1e3 * (e.bias - BIAS[k]), precision=2):>26s} "
            f"{np.array2string(1e3 * e.std_error, precision=2):>18s} "
            f"{np.array2string(e.spec_ratio, precision=2):>16s} {rot} "
            f"(se {np.degrees(e.rotation_offset_se).round(2).tolist()})"
        )
    k = 1
    R0 = np.array(nominal.model.frames[nominal.sensor_frame_ids[k]].placement.rotation)
    seen = np.eye(3)[int(np.argmax(np.nanmean(np.abs(log.gyro[:, k]), axis=0)))]
    across = np.cross(seen, [1.0, 1.0, 1.0])
    across /= np.linalg.norm(across)
    for label, axis in (("across the swing's axis", across), ("about the swing's axis", seen)):
        R = R0 @ Rotation.from_rotvec(np.radians(3.0) * axis).as_matrix()
        e = calibrate_gyro(nominal, log, nominal.sensor_names[k], R0=R)
        verdict = "refused" if gyro_fit_error(e) else "accepted"
        print(
            f"acc_link2 with the mount 3° off {label}: residual "
            f"{np.array2string(e.spec_ratio, precision=2)} x the spec: {verdict}"
        )


if __name__ == "__main__":
    main()
