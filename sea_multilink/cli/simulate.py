"""``simulate``: run a scenario on the simulator and write its log."""

from __future__ import annotations

import argparse
import inspect
import sys
import time
from pathlib import Path
from typing import Any, cast

import numpy as np

from sea_multilink.cli.guards import add_force, check_outputs, config_ref, finite_positive
from sea_multilink.errors import InputError
from sea_multilink.experiments.scenarios import (
    SCENARIOS,
    STAGE_NAMES,
    run_scenario,
    seven_stage_failure,
)
from sea_multilink.log import write_log
from sea_multilink.motion.collisions import check_plan
from sea_multilink.motion.scenario import home_pose
from sea_multilink.progress import progress_bar
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult, describe_excursions


def _simulate(
    robot: SeaRobot, scenario: str, seed: int | None, quiet: bool, **kw: Any
) -> tuple[SimulationResult, float, str | None]:
    """The run, its wall time [s] and, when its path collides, the sentence that says so."""
    sc = SCENARIOS[scenario](robot, **kw)
    hit, line = check_plan(robot, sc.reference, sc.duration, home_pose(robot), scenario)
    update, close = progress_bar(not quiet, f"{robot.config.name} {scenario}")
    start = time.perf_counter()
    try:
        result = run_scenario(robot, sc, seed=seed, progress=update)
    finally:
        close()
    return result, time.perf_counter() - start, line if hit is not None else None


def _save(result: SimulationResult, out: Path, config: str) -> Path:
    meta = {**result.meta, "config": config_ref(config)}
    return write_log(out, result.log, meta=meta)


def summary(result: SimulationResult, wall: float, path: Path) -> str:
    log = result.log
    truth = log.truth
    assert truth is not None
    duration = log.t[-1] + log.t[1] - log.t[0]
    lines = [
        f"robot {result.meta.get('robot')}: scenario {result.meta.get('scenario')}, "
        f"{len(log.t)} ticks of {log.t[1] - log.t[0]:.4g} s = {duration:.2f} s simulated in "
        f"{wall:.2f} s ({duration / wall:.1f}x real time)",
        f"log: {path}",
    ]
    acc_rate = (
        np.isfinite(log.acc[..., 0]).mean(axis=0) / (log.t[1] - log.t[0]) if log.acc.size else []
    )
    for name, rate in zip(log.sensor_names, acc_rate, strict=False):
        lines.append(f"accelerometer {name}: {rate:.0f} samples/s")
    stages = result.meta.get("stages")
    if isinstance(stages, list):
        j = log.joint_names.index(str(result.meta["joint"]))
        lines.append(
            f"{'stage':<32} {'t [s]':>13} {'max |tau_ext| [N·m]':>20} {'max |ddq| [rad/s²]':>19}"
        )
        for i, (t0, t1) in enumerate(stages):
            m = (log.t >= t0) & (log.t < t1)
            tau = np.abs(truth.tau_ext[m, j]).max() if m.any() else float("nan")
            ddq = np.abs(truth.ddq[m, j]).max() if m.any() else float("nan")
            lines.append(
                f"{i + 1} {STAGE_NAMES[i]:<30} {t0:6.2f}-{t1:6.2f} {tau:20.3f} {ddq:19.2f}"
            )
    return "\n".join(lines)


def cmd_simulate(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config, calibrated=False)  # the plant: nominal values
    check_outputs([("--out", args.out)], [], robots=[robot], force=args.force)
    kw: dict[str, Any] = {"duration": args.duration} if args.duration is not None else {}
    timed = [n for n, f in SCENARIOS.items() if "duration" in inspect.signature(f).parameters]
    if kw and args.scenario not in timed:
        raise InputError(
            f"--duration {args.duration:g}: the {args.scenario} scenario sets its own length "
            f"(docs/simulator.md); --duration applies to {', '.join(timed)}"
        )
    if args.joint is not None:
        if args.scenario != "seven-stage":
            raise InputError("--joint chooses the pressing joint of the seven-stage scenario only")
        kw["joint"] = args.joint
    result, wall, collision = _simulate(robot, args.scenario, args.seed, args.quiet, **kw)
    path = _save(result, Path(args.out), args.config)
    print(summary(result, wall, path))
    if collision is not None:  # the simulator has no self-collision: the log is still valid
        print(f"WARNING: {collision}; the simulation does not model it", file=sys.stderr)
    failure = seven_stage_failure(result, result.meta) if args.scenario == "seven-stage" else None
    left = cast(list[dict[str, object]], result.meta.get("joint_limits_left"))
    if left:  # the simulator has no end stops: a real robot could not have run this
        print(describe_excursions(left), file=sys.stderr)
        failure = (failure + "; " if failure else "") + (
            ", ".join(str(e["joint"]) for e in left) + " left the URDF limits"
        )
    if failure is not None:
        print(f"FAILED: {failure} (the log is written for inspection)", file=sys.stderr)
        return 1
    return 0


def register(sub: Any) -> None:
    """Add ``simulate``."""
    sim = sub.add_parser("simulate", help="simulate a scenario and write its log")
    sim.add_argument("config", help="robot YAML or bundled name")
    sim.add_argument("--scenario", choices=sorted(SCENARIOS), default="seven-stage")
    sim.add_argument(
        "--duration", type=finite_positive, default=None, help="[s] (excitation, calibration-arm)"
    )
    sim.add_argument("--seed", type=int, default=None)
    sim.add_argument(
        "--joint", default=None,
        help="seven-stage: the SEA joint that presses (default: the one moving the contact most)",
    )  # fmt: skip
    sim.add_argument("--out", required=True, help="log CSV to write")
    add_force(sim, "the log and its side file")
    sim.add_argument("--quiet", action="store_true")
    sim.set_defaults(func=cmd_simulate)
