"""The ``sea-multilink`` command line: parse, call the library, print. No logic of its own.

Subcommands:
  run       the main job: seven-stage experiment on a robot (default: the paper's rig),
            estimation by EKF + DE / MOB / RTOB, the metric table and the report
  simulate  run a scenario and write its log
  estimate  run the estimators over a log and write the estimates
  evaluate  compare estimates with a log's truth and reference sensor
  report    write the HTML report (figures and tables) of a run directory
  view      replay a log (and its estimates) in meshcat, or save it as an HTML page
  control   closed-loop force control on the simulator (pd, rr, rr+comp) and its metrics
  identify  spring stiffness, link- and motor-side dynamics from logs (calibration files)
  calibrate an accelerometer's mount and bias from a one-joint-at-a-time log
  excite    optimised excitation trajectory (CSV, and optionally its simulated run)
  check     load a robot config and its URDF, print what was understood
  log-info  read a log (optionally against a robot config) and summarise it
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sea_multilink.control.cli import register as register_control
from sea_multilink.errors import SeaError
from sea_multilink.estimation.estimates_file import read_estimates, write_estimates
from sea_multilink.estimation.estimator import EstimateSeries, EstimatorSettings, estimate_log
from sea_multilink.estimation.metrics import evaluate, format_table
from sea_multilink.experiments.main_job import run_main_job
from sea_multilink.experiments.scenarios import SCENARIOS, STAGE_NAMES, run_scenario
from sea_multilink.identification.cli import register as register_identification
from sea_multilink.identification.results import load_calibrated_robot
from sea_multilink.log import SeaLog, read_log, read_meta, write_log
from sea_multilink.progress import progress_bar
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult
from sea_multilink.viz.cli import register as register_view
from sea_multilink.viz.report import write_report


def _simulate(
    robot: SeaRobot, scenario: str, seed: int | None, quiet: bool, **kw: float
) -> tuple[SimulationResult, float]:
    sc = SCENARIOS[scenario](robot, **kw)
    update, close = progress_bar(not quiet, f"{robot.config.name} {scenario}")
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


def _overrides(args: argparse.Namespace) -> dict[str, object]:
    """The estimator settings given on the command line (None: the config's)."""
    return {
        "offset": args.offset,
        "jerk_psd": args.jerk_psd,
        "mob_gain": args.mob_gain,
        "rtob_cutoff": args.rtob_cutoff,
        "velocity_cutoff": args.velocity_cutoff,
        "sweeps": args.sweeps,
    }


def _settings(robot: SeaRobot, args: argparse.Namespace) -> EstimatorSettings:
    return EstimatorSettings.from_config(robot, **_overrides(args))


def _estimate(
    robot: SeaRobot, log: SeaLog, args: argparse.Namespace
) -> tuple[EstimateSeries, float]:
    update, close = progress_bar(not args.quiet, "estimate")
    start = time.perf_counter()
    try:
        est = estimate_log(robot, log, _settings(robot, args), progress=update)
    finally:
        close()
    return est, time.perf_counter() - start


def cmd_run(args: argparse.Namespace) -> int:
    update_sim, close_sim = progress_bar(not args.quiet, "seven-stage")
    update_est, close_est = progress_bar(not args.quiet, "estimate")
    try:
        job = run_main_job(
            args.config,
            Path(args.out),
            seed=args.seed,
            overrides=_overrides(args),
            identification=not args.estimation_only,
            control=not args.estimation_only,
            progress_sim=update_sim,
            progress_est=update_est,
        )
    finally:
        close_sim()
        close_est()
    report = write_report(job.run_dir, args.config)  # everything is saved before printing
    study = job.estimation
    print(_summary(study.result, study.sim_wall, job.run_dir / "log.csv"))
    per_tick = study.est_wall / len(study.estimates.t) * 1e6
    print(f"estimates: {job.run_dir / 'estimates.csv'} ({per_tick:.0f} µs per tick)")
    print(study.header)
    print(study.table)
    if job.identification:
        print("identification (calibration/):")
        print(job.identification)
    if job.control:
        print("force control (figures/force_steps.png):")
        print(job.control)
    print(f"report: {report}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    kw = {"duration": args.duration} if args.duration is not None else {}
    result, wall = _simulate(robot, args.scenario, args.seed, args.quiet, **kw)
    path = _save(result, Path(args.out), args.config)
    print(_summary(result, wall, path))
    return 0


def cmd_estimate(args: argparse.Namespace) -> int:
    robot = load_calibrated_robot(args.config)  # identified values where calibration: says
    log = read_log(args.log, robot)
    est, wall = _estimate(robot, log, args)
    path = write_estimates(args.out, est)
    print(
        f"{path}: {len(est.t)} ticks, {wall / len(est.t) * 1e6:.0f} µs per tick; "
        f"inputs left out: {int(est.rejected.sum())} non-finite, {int(est.saturated.sum())} "
        "saturated accelerometer axes"
    )
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config) if args.config else None
    log = read_log(args.log, robot)
    est = read_estimates(args.estimates, log.joint_names)
    meta = read_meta(args.log) or {}
    stages = meta.get("stages")
    print(format_table(evaluate(est, log, stages if isinstance(stages, list) else None)))
    if not isinstance(stages, list):
        print("(no stage times in the log's metadata: lag and false torque not computed)")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    print(write_report(args.run_dir, args.config))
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


def _estimator_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("estimator settings (default: the config's estimation section)")
    g.add_argument("--offset", choices=["measured", "model"], default=None)
    g.add_argument("--jerk-psd", type=float, default=None, help="EKF jerk-rate density [rad²/s⁷]")
    g.add_argument("--mob-gain", type=float, default=None, help="momentum observer gain [1/s]")
    g.add_argument("--rtob-cutoff", type=float, default=None, help="RTOB cutoff [rad/s]")
    g.add_argument(
        "--velocity-cutoff", type=float, default=None, help="differentiation filter [Hz]"
    )
    g.add_argument("--sweeps", type=int, default=None, help="filter passes per tick")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sea-multilink", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="main job: the seven-stage experiment on a robot")
    run.add_argument("config", nargs="?", default="paper_rig", help="robot YAML or bundled name")
    run.add_argument("--out", default="runs", help="directory of run folders (default: runs)")
    run.add_argument("--seed", type=int, default=None)
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--estimation-only", action="store_true",
        help="skip the identification and force-control parts (faster)",
    )  # fmt: skip
    _estimator_options(run)
    run.set_defaults(func=cmd_run)

    sim = sub.add_parser("simulate", help="simulate a scenario and write its log")
    sim.add_argument("config", help="robot YAML or bundled name (paper_rig, arm3, panda)")
    sim.add_argument("--scenario", choices=sorted(SCENARIOS), default="seven-stage")
    sim.add_argument("--duration", type=float, default=None, help="[s] (excitation only)")
    sim.add_argument("--seed", type=int, default=None)
    sim.add_argument("--out", required=True, help="log CSV to write")
    sim.add_argument("--quiet", action="store_true")
    sim.set_defaults(func=cmd_simulate)

    est = sub.add_parser("estimate", help="run the estimators over a log")
    est.add_argument("config", help="robot YAML or bundled name")
    est.add_argument("log", help="log CSV")
    est.add_argument("--out", required=True, help="estimates CSV to write")
    est.add_argument("--quiet", action="store_true")
    _estimator_options(est)
    est.set_defaults(func=cmd_estimate)

    ev = sub.add_parser("evaluate", help="metrics of estimates against a log")
    ev.add_argument("estimates", help="estimates CSV (from estimate)")
    ev.add_argument("log", help="the log they came from")
    ev.add_argument("--config", default=None, help="check the log against this robot")
    ev.set_defaults(func=cmd_evaluate)

    rep = sub.add_parser("report", help="write the HTML report of a run directory")
    rep.add_argument("run_dir", help="a directory with log.csv and estimates.csv")
    rep.add_argument("--config", default=None, help="robot config (default: from the log)")
    rep.set_defaults(func=cmd_report)

    register_view(sub)
    register_control(sub)
    register_identification(sub)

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
