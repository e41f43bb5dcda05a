"""What modelling the accelerometers' delay buys (``estimation.sensor_delay``, arm filter).

    python benchmarks/sensor_delay.py [--robot arm3] [--bandwidth 20] [--order 2]
                                      [--latency 0.002] [--seconds 4] [--filter arm]

Gives every accelerometer of the robot the same low-pass (``--bandwidth`` Hz, ``--order``) and
latency, simulates a free excitation (no contact: DE's output is false torque), and estimates
it with the filter (``--filter``: arm, or the per-joint bank) taking the readings as of now
and with the delay modelled. Prints, per
joint, the RMS error of q̈ and of DE against the simulator's truth and the mean NIS (its
degrees of freedom: 4), after the first 0.4 s. Not a test: nothing is asserted
(tests/test_sensor_delay.py asserts the gain on a shorter run).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import yaml

from sea_multilink import SeaRobot
from sea_multilink.config import bundled_config_path
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.sensors.lowpass import reading_delay


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="arm3")
    p.add_argument("--bandwidth", type=float, default=20.0)
    p.add_argument("--order", type=int, default=2, choices=[1, 2])
    p.add_argument("--latency", type=float, default=0.002)
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--filter", default="arm", choices=["arm", "joint"])
    args = p.parse_args()
    src = bundled_config_path(args.robot)
    raw = yaml.safe_load(src.read_text())
    if not str(raw["urdf"]).startswith("example-robot-data:"):
        raw["urdf"] = str((src.parent / raw["urdf"]).resolve())
    for a in raw["accelerometers"]:
        a.update(bandwidth=args.bandwidth, filter_order=args.order, latency=args.latency)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{args.robot}.yaml"
        path.write_text(yaml.safe_dump(raw))
        robot = SeaRobot.from_yaml(str(path), calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=args.seconds), seed=1).log
    truth = log.truth
    assert truth is not None
    delay = reading_delay(args.bandwidth, args.order, args.latency, robot.config.Ts)
    print(
        f"robot {args.robot}, accelerometers {args.bandwidth:g} Hz order {args.order}, latency "
        f"{args.latency * 1e3:g} ms: readings {delay * 1e3:.2f} ms late; {args.seconds:g} s free "
        f"excitation, filter {args.filter}"
    )
    print(f"{'joint':14s} {'sensor_delay':>12s} {'ddq rms':>9s} {'DE rms':>9s} {'mean NIS':>9s}")
    skip = round(0.4 / robot.config.Ts)
    for on in (False, True):
        settings = EstimatorSettings.from_config(robot, filter=args.filter, sensor_delay=on)
        s = estimate_log(robot, log, settings)
        e_ddq = np.sqrt(np.mean((s["ddq"][skip:] - truth.ddq[skip:]) ** 2, axis=0))
        e_de = np.sqrt(np.mean((s["tau_de"][skip:] - truth.tau_ext[skip:]) ** 2, axis=0))
        nis = s["nis"][skip:].mean(axis=0)
        for j, name in enumerate(robot.joint_names):
            print(f"{name:14s} {on!s:>12s} {e_ddq[j]:9.3f} {e_de[j]:9.4f} {nis[j]:9.2f}")


if __name__ == "__main__":
    main()
