"""The ``sea-multilink`` command line: parse, call the library, print. No logic of its own.

Subcommands:
  run       the main job: seven-stage experiment on a robot (default: the paper's rig)
  simulate  run a scenario and write its log
  check     load a robot config and its URDF, print what was understood
  log-info  read a log (optionally against a robot config) and summarise it
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from sea_multilink.errors import SeaError
from sea_multilink.experiments.scenarios import SCENARIOS, STAGE_NAMES, run_scenario
from sea_multilink.log import read_log, read_meta, write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult


def _progress(
    enabled: bool, desc: str
) -> tuple[Callable[[int, int], None] | None, Callable[[], None]]:
    """A tqdm progress callback (None when disabled or not on a terminal) and its closer."""
    if not enabled or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=0, desc=desc, unit="tick", leave=False)

    def update(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    return update, bar.close


def _simulate(
    robot: SeaRobot, scenario: str, seed: int | None, quiet: bool, **kw: float
) -> tuple[SimulationResult, float]:
    sc = SCENARIOS[scenario](robot, **kw)
    update, close = _progress(not quiet, f"{robot.config.name} {scenario}")
    start = time.perf_counter()
    try:
        result = run_scenario(robot, sc, seed=seed, progress=update)
    finally:
        close()
    return result, time.perf_counter() - start


def _save(result: SimulationResult, out: Path, config: str) -> Path:
    meta = {**result.meta, "config": str(config)}
    return write_log(out, result.log, meta=meta)


def _summary(result: SimulationResult, wall: float, path: Path) -> str:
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


def cmd_run(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    result, wall = _simulate(robot, "seven-stage", args.seed, args.quiet)
    out = Path(args.out) / f"{robot.config.name}-seven-stage" / "log.csv"
    path = _save(result, out, args.config)
    print(_summary(result, wall, path))
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    kw = {"duration": args.duration} if args.duration is not None else {}
    result, wall = _simulate(robot, args.scenario, args.seed, args.quiet, **kw)
    path = _save(result, Path(args.out), args.config)
    print(_summary(result, wall, path))
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    print(robot)
    print(f"URDF: {robot.urdf_path}")
    Ts = robot.config.Ts
    print(f"Ts = {Ts} s, internal step {Ts / robot.config.sim.substeps:.3g} s")
    for i, name in enumerate(robot.joint_names):
        print(
            f"  {name}: K={robot.K[i]:g} N·m/rad J_m={robot.J_m[i]:g} kg·m² f_v={robot.f_v[i]:g} "
            f"f_c={robot.f_c[i]:g} C_link={robot.C_link[i]:g} gear={robot.gear_ratio[i]:g}"
        )
    return 0


def cmd_log_info(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config) if args.config else None
    log = read_log(args.log, robot)
    print(
        f"{args.log}: {len(log.t)} ticks, t = {log.t[0]:.4f}..{log.t[-1]:.4f} s, "
        f"joints {list(log.joint_names)}, accelerometers {list(log.sensor_names)}, "
        f"reference torque {'yes' if log.tau_ext_ref is not None else 'no'}, "
        f"ground truth {'yes' if log.truth is not None else 'no'}"
    )
    meta = read_meta(args.log)
    if meta:
        print(f"metadata: scenario {meta.get('scenario')}, seed {meta.get('seed')}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sea-multilink", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="main job: the seven-stage experiment on a robot")
    run.add_argument("config", nargs="?", default="paper_rig", help="robot YAML or bundled name")
    run.add_argument("--out", default="runs", help="directory of run folders (default: runs)")
    run.add_argument("--seed", type=int, default=None)
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    sim = sub.add_parser("simulate", help="simulate a scenario and write its log")
    sim.add_argument("config", help="robot YAML or bundled name (paper_rig, arm3, panda)")
    sim.add_argument("--scenario", choices=sorted(SCENARIOS), default="seven-stage")
    sim.add_argument("--duration", type=float, default=None, help="[s] (excitation only)")
    sim.add_argument("--seed", type=int, default=None)
    sim.add_argument("--out", required=True, help="log CSV to write")
    sim.add_argument("--quiet", action="store_true")
    sim.set_defaults(func=cmd_simulate)

    check = sub.add_parser("check", help="validate a robot config and print it")
    check.add_argument("config")
    check.set_defaults(func=cmd_check)

    info = sub.add_parser("log-info", help="read and validate a log")
    info.add_argument("log")
    info.add_argument("--config", default=None, help="check the columns against this robot")
    info.set_defaults(func=cmd_log_info)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sea-multilink`` and ``python -m sea_multilink``."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except SeaError as e:
        print(f"sea-multilink: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
