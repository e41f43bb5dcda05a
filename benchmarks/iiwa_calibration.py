"""The whole-arm calibration of a user's iiwa14 with init's old placeholders: why it failed.

    python benchmarks/iiwa_calibration.py [--log cal.csv] [--duration 64] [--seed 0]

The robot is tests/data/arms/iiwa_sea.yaml (the Drake-style iiwa14 a user configured with
``sea-multilink init`` before its placeholders were derived over the workspace: joint 1's
spring 910 N·m/rad, its torque limit 10 N·m). Without ``--log`` the ``calibration-arm``
scenario is simulated with the exact config (as ``sea-multilink simulate CONFIG --scenario
calibration-arm``), so calibration should fit at about 1 x the spec. Prints, per sensor:

- "true mount": the residual RMS per axis / the spec at the config's (true) mount, without a
  fit (the model's own error on this motion);
- "fit": ``calibrate_accelerometer`` from the config's mount (residual / spec, outliers);

and the impossible samples ``calibrate`` refuses the log for (``inputs/gating.py``). Run it
with another checkout first on PYTHONPATH to print that version's figures (the API it uses
is unchanged). Not a test: nothing is asserted (tests/test_calibration_filter.py asserts it).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from sea_multilink.experiments.scenarios import calibration_arm, run_scenario
from sea_multilink.identification import accel_calibration as ac
from sea_multilink.inputs.gating import screen_log
from sea_multilink.log import read_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry

CONFIG = Path(__file__).resolve().parents[1] / "tests" / "data" / "arms" / "iiwa_sea.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", type=Path, default=None, help="a calibration-arm log of the robot")
    ap.add_argument("--duration", type=float, default=64.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot = SeaRobot.from_yaml(CONFIG, calibrated=False)
    t0 = time.perf_counter()
    if args.log is None:
        scen = calibration_arm(robot, duration=args.duration)
        log = run_scenario(robot, scen, seed=args.seed).log
        print(f"simulated calibration-arm, {args.duration:g} s, seed {args.seed}")
    else:
        log = read_log(args.log, robot)
    rep = screen_log(robot, log)
    print(f"impossible samples (calibrate refuses the log): {rep.describe(log) or 'none'}")
    sat = np.abs(log.tau_m) >= 0.999 * robot.torque_limit
    print(
        "motor torque at its limit, share of ticks per joint: "
        + ", ".join(f"{s:.3f}" for s in sat.mean(axis=0))
    )
    if log.truth is not None:
        print(
            "largest link speed / URDF velocity limit per joint: "
            + ", ".join(
                f"{v:.2f}"
                for v in np.abs(log.truth.dq).max(axis=0) / np.asarray(robot.model.velocityLimit)
            )
        )
    geom = SensorGeometry.from_robot(robot)
    print("| sensor | true mount: residual / spec | fit: residual / spec | outliers |")
    print("|---|---|---|---|")
    for k, name in enumerate(robot.sensor_names):
        rec = ac.SensorRecord(robot, log, k, 0.05, geom, 10.0)
        r = rec.predict(geom.p0[k], geom.R0[k], geom.bias[k]) - rec.y
        at_truth = np.sqrt(np.mean(r**2, axis=0)) / rec.spec
        est = ac.calibrate_accelerometer(robot, log, name)
        print(
            f"| {name} | {' / '.join(f'{x:.2f}' for x in at_truth)} | "
            f"{' / '.join(f'{x:.2f}' for x in est.spec_ratio)} | {est.extra['n_outliers']} |"
        )
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
