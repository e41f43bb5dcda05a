"""Cost of the force-step pole design and of its parts (docs/control.md, "Held motors that stick").

    PYTHONPATH=. python benchmarks/bench_design.py [ROBOT ...]   (default: panda, init's Z1)

Per robot: the poles ``design_poles`` takes, its whole cost (its rungs tried), one
linearisation of the torque step at the paper's poles with every motor sliding
(``linearise_force_step``) and with the held motors that can stick stuck (``held_stuck=True``:
what the stuck check adds per rung that meets the nominal requirements), and, as the anchor
timed in the same run, 1000 calls of Pinocchio's CRBA on the same model. ``init-z1``:
example-robot-data's Z1 configured by `init` into a temporary directory. Wall times in s, best
of two. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import tempfile
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.loop_analysis import design_poles, linearise_force_step
from sea_multilink.robot import SeaRobot
from sea_multilink.scaffold import init_robot


def best_s(fn: Callable[[], object], repeat: int = 2) -> float:
    """The fastest of ``repeat`` single calls [s] (the least disturbed by the shared machine)."""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def load(name: str, tmp: Path) -> SeaRobot:
    if name == "init-z1":
        urdf = "example-robot-data:z1_description/urdf/z1.urdf"
        return SeaRobot.from_yaml(init_robot("z1", urdf, tmp).config)
    return SeaRobot.from_yaml(name)


def row(name: str, robot: SeaRobot) -> str:
    """One table row for ``robot``."""
    settings = ForceControlSettings()
    design = design_poles(robot)  # warm: the kernels compiled, caches filled
    whole = best_s(lambda: design_poles(robot))
    sliding = best_s(lambda: linearise_force_step(robot, settings=settings))
    stuck = best_s(lambda: linearise_force_step(robot, settings=settings, held_stuck=True))
    data, q = robot.new_data(), np.zeros(robot.n)
    anchor = best_s(lambda: [pin.crba(robot.model, data, q) for _ in range(1000)])
    poles = f"{design.poles[0]:g}" if design.poles else "none"
    return (
        f"| {name} | {poles} | {whole:.2f} | {len(design.tried)} | {sliding:.2f} | {stuck:.2f} | "
        f"{anchor:.4f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=["panda", "init-z1"])
    args = parser.parse_args()
    print(
        "| robot | poles [× ω_link] | design_poles [s] | rungs tried | one linearisation, "
        "sliding [s] | stuck [s] | anchor: 1000 x CRBA [s] |"
    )
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.robots:
            print(row(name, load(name, Path(tmp))), flush=True)


if __name__ == "__main__":
    main()
