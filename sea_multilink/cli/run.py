"""``run`` (the main job) and ``report`` (the HTML report of a run directory)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sea_multilink.cli.estimate import estimator_options, overrides
from sea_multilink.cli.guards import config_ref
from sea_multilink.cli.simulate import summary
from sea_multilink.errors import ConfigError, InputError
from sea_multilink.progress import progress_bar
from sea_multilink.viz import require_viz


def control_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The force-control settings given on the command line (the rest: the defaults)."""
    out: dict[str, Any] = {"dob": not args.no_dob}
    if args.poles is not None:
        out["poles"] = tuple(args.poles)
    return out


def cmd_run(args: argparse.Namespace) -> int:
    require_viz("sea-multilink run (its figures and report)")
    from sea_multilink.experiments.main_job import run_main_job
    from sea_multilink.viz.report import write_report

    update_sim, close_sim = progress_bar(not args.quiet, "seven-stage")
    update_est, close_est = progress_bar(not args.quiet, "estimate")
    try:
        job = run_main_job(
            config_ref(args.config),  # the log's metadata: resolvable from any directory
            Path(args.out),
            seed=args.seed,
            overrides=overrides(args),
            joint=args.joint,
            control_settings=control_settings(args),
            identification=not args.estimation_only,
            control=not args.estimation_only,
            progress_sim=update_sim,
            progress_est=update_est,
            force=args.force,
        )
    finally:
        close_sim()
        close_est()
    report = write_report(job.run_dir, args.config)  # everything is saved before printing
    study = job.estimation
    print(summary(study.result, study.sim_wall, job.run_dir / "log.csv"))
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
    if job.failures:
        print(f"FAILED: {len(job.failures)} result(s) of the main job missed their bounds:")
        for f in job.failures:
            print(f"  - {f}")
        return 1
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    require_viz("sea-multilink report")
    from sea_multilink.viz.report import write_report

    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        what = "is not a directory" if run_dir.exists() else "no such directory"
        raise InputError(f"{run_dir}: {what}; give a run directory (from sea-multilink run)")
    try:
        print(write_report(run_dir, args.config))
    except ConfigError as e:
        if args.config is not None:
            raise
        raise InputError(
            f"{e} (the config recorded in {run_dir / 'log.meta.json'}; give --config CONFIG "
            "to name it)"
        ) from None
    return 0


def register(sub: Any) -> None:
    """Add ``run`` and ``report``."""
    run = sub.add_parser("run", help="main job: the seven-stage experiment on a robot")
    run.add_argument("config", nargs="?", default="paper_rig", help="robot YAML or bundled name")
    run.add_argument("--out", default="runs", help="directory of run folders (default: runs)")
    run.add_argument("--seed", type=int, default=None)
    run.add_argument(
        "--poles", type=float, nargs=4, default=None, metavar="P",
        help="force control: the four closed-loop poles in units of -ω_link (as in control)",
    )  # fmt: skip
    run.add_argument("--no-dob", action="store_true", help="force control without the DOB")
    run.add_argument(
        "--joint", default=None,
        help="SEA joint that presses the plate (default: the one that moves the contact most)",
    )  # fmt: skip
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--estimation-only", action="store_true",
        help="skip the identification and force-control parts (faster)",
    )  # fmt: skip
    run.add_argument(
        "--force", action="store_true",
        help="replace an earlier run in <out>/<robot>-seven-stage (its own files only)",
    )  # fmt: skip
    estimator_options(run)
    run.set_defaults(func=cmd_run)

    rep = sub.add_parser("report", help="write the HTML report of a run directory")
    rep.add_argument("run_dir", help="a directory with log.csv and estimates.csv")
    rep.add_argument("--config", default=None, help="robot config (default: from the log)")
    rep.set_defaults(func=cmd_report)
