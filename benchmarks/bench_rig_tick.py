"""Where one rig tick spends its CPU time, part by part, in-process (docs/rig.md).

    python benchmarks/bench_rig_tick.py [--robot paper_rig] [--experiment excitation]
                                        [--ticks 3000]

One process plays both ends of the UDP rig path without the sockets: the simulated rig's
measurement (``SimDriver.read``), its encoding and decoding on the wire format, the runner's
measurement guard, the online estimator, the experiment's controller, the command guard, the
command's encoding and decoding, the simulated rig's step (``SimDriver.write``) and the log
row; the same objects and calls as ``rig run`` and ``rig-sim``. For force-step the controller
steps the estimator (the runner's shared one), so its line includes the estimator's step and
the estimator line is empty. Each part is timed with this thread's CPU clock
(``time.thread_time_ns``, a system call of 1-4 µs included in every figure), median and p90
over the ticks after 200 of warm-up; a Pinocchio RNEA timed the same way is the anchor.
Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import OnlineEstimator
from sea_multilink.experiments.plans import EXPERIMENTS, plan
from sea_multilink.log import columns_for
from sea_multilink.rig.driver import DeviceDescription
from sea_multilink.rig.protocol import WireFormat
from sea_multilink.rig.safety import SafetyGuard, SafetyLimits
from sea_multilink.rig.sim_driver import SimDriver
from sea_multilink.rig.stream_log import StreamingCsv

PARTS = ("rig: measure (SimDriver.read)", "rig: encode measurement",
         "host: decode measurement", "host: guard (measurement)", "host: estimator",
         "host: controller", "host: guard (command)", "wire: command encode + decode",
         "rig: step (SimDriver.write)", "host: log row", "anchor: Pinocchio RNEA")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="paper_rig")
    p.add_argument("--experiment", default="excitation", choices=EXPERIMENTS)
    p.add_argument("--ticks", type=int, default=3000)
    args = p.parse_args()
    robot = SeaRobot.from_yaml(args.robot)  # the runner's: as believed
    plant = SeaRobot.from_yaml(args.robot, calibrated=False)  # rig-sim's
    exp = plan(robot, args.experiment)
    drv = SimDriver(plant, exp.q0, contacts=exp.contacts)
    drv.open()
    shared = exp.make_estimator is not None
    est = exp.make_estimator() if exp.make_estimator is not None else OnlineEstimator(robot)
    controller = exp.make_controller(est) if shared else exp.make_controller()
    guard = SafetyGuard(robot, SafetyLimits.of(robot))
    wire = WireFormat(robot.n, len(robot.sensor_names))
    header = columns_for(robot, with_ref=True)
    row, cmd = np.zeros(len(header)), np.zeros(robot.n)
    host = DeviceDescription.of(robot).empty_measurement()
    data, z = robot.model.createData(), np.zeros(robot.n)
    times: dict[str, list[float]] = {k: [] for k in PARTS}
    clock = time.thread_time_ns
    with tempfile.TemporaryDirectory() as tmp:
        log = StreamingCsv(Path(tmp) / "log.csv", header)
        for k in range(args.ticks):
            t = [clock()]
            meas = drv.read()
            t.append(clock())
            packet = wire.measurement(k, round(drv.t * 1e9), meas)
            t.append(clock())
            decoded = wire.decode(packet)
            assert not isinstance(decoded, str)
            wire.read_measurement(decoded, host)
            t.append(clock())
            guard.check_measurement(host)
            t.append(clock())
            if not shared:
                est.step(host)
            t.append(clock())
            tau = controller(host)
            t.append(clock())
            guard.check_command(tau, cmd)
            t.append(clock())
            answer = wire.decode(wire.command(k, 0, cmd))
            assert not isinstance(answer, str)
            wire.read_command(answer)
            t.append(clock())
            drv.write(cmd)
            t.append(clock())
            log.write_row(row)
            t.append(clock())
            pin.rnea(robot.model, data, z, z, z)
            t.append(clock())
            if k >= 200:
                for name, a, b in zip(PARTS, t[:-1], t[1:], strict=True):
                    times[name].append((b - a) * 1e-3)
        log.finish()
    print(f"robot {args.robot}, experiment {args.experiment}, {args.ticks} ticks; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; CPU time per tick [µs]")  # fmt: skip
    print(f"{'part':<34} {'p50':>8} {'p90':>8}")
    host_sum = rig_sum = 0.0
    for name, v in times.items():
        med = statistics.median(v)
        if name.startswith("host") or name.startswith("wire"):
            host_sum += med
        elif name.startswith("rig"):
            rig_sum += med
        print(f"{name:<34} {med:8.1f} {np.percentile(v, 90):8.1f}")
    print(f"sum of medians: host (runner) {host_sum:.0f} µs, rig (rig-sim) {rig_sum:.0f} µs")


if __name__ == "__main__":
    main()
