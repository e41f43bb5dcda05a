"""Real-time factor of the simulator for the bundled robots (``bundled_names()``) at their
default internal rate.

    python benchmarks/bench_sim.py [--seconds 5]

Each robot runs its excitation scenario (Fourier reference on every joint, motor-side PD,
all sensors) for the given simulated time; prints simulated seconds per wall second and the
cost per control tick and per integration step. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import time

from sea_multilink import SeaRobot, bundled_names
from sea_multilink.control import MotorPositionPD
from sea_multilink.experiments.scenarios import excitation
from sea_multilink.sim import Simulator


def bench(name: str, seconds: float) -> tuple[float, float, float, int]:
    robot = SeaRobot.from_yaml(name)
    sc = excitation(robot, duration=seconds)
    sim = Simulator(robot, contacts=True)
    sim.reset(q0=sc.q0)
    ctrl = MotorPositionPD(robot, sc.reference)
    sim.run(ctrl, 0.2)  # warm-up
    sim.reset(q0=sc.q0)
    start = time.perf_counter()
    sim.run(MotorPositionPD(robot, sc.reference), seconds)
    wall = time.perf_counter() - start
    ticks = round(seconds / robot.config.Ts)
    return seconds / wall, wall / ticks * 1e6, wall / (ticks * sim.substeps) * 1e6, sim.substeps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=5.0, help="simulated time per robot [s]")
    args = p.parse_args()
    print(
        f"{'robot':<10} {'Ts [ms]':>8} {'substeps':>8} {'real-time factor':>17} "
        f"{'us/tick':>9} {'us/step':>8}"
    )
    for name in bundled_names():
        rtf, per_tick, per_step, sub = bench(name, args.seconds)
        Ts = SeaRobot.from_yaml(name).config.Ts
        print(f"{name:<10} {Ts * 1e3:8.1f} {sub:8d} {rtf:16.1f}x {per_tick:9.1f} {per_step:8.1f}")


if __name__ == "__main__":
    main()
