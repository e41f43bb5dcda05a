"""``identify``, ``calibrate`` and ``excite`` subcommands (registered by the main CLI).

    sea-multilink identify CONFIG LOG [--validate LOG2] [--stiffness LOG3] [--out FILE] [--force]
    sea-multilink calibrate CONFIG LOG --sensor NAME|all [--mode auto|dh|pose] [--out FILE|DIR]
                            [--force]
    sea-multilink excite CONFIG --out TRAJ.csv [--harmonics L] [--f0 HZ] [--seed S]
                         [--simulate LOG] [--simulate-stiffness LOG] [--force]

Errors of the project (SeaError subclasses) propagate to the main CLI, which prints them.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.cli.guards import (
    add_force,
    add_log_options,
    check_outputs,
    checked_log,
    config_ref,
)
from sea_multilink.errors import IdentificationError, InputError
from sea_multilink.identification.excitation import motor_side_outlook, optimize_excitation
from sea_multilink.identification.pipeline import (
    calibrate_sensor,
    fit_quality_error,
    gyro_fit_error,
    identify_dynamics,
    validation_failures,
)
from sea_multilink.identification.results import default_result_path
from sea_multilink.inputs.gating import require_possible
from sea_multilink.log import SeaLog, gap_report, read_log, read_meta, write_log
from sea_multilink.motion.collisions import check_plan
from sea_multilink.motion.scenario import home_pose
from sea_multilink.progress import progress_bar
from sea_multilink.robot import SeaRobot
from sea_multilink.robot.calibration import DYNAMICS_FILE
from sea_multilink.viz import missing_viz


def _read_checked(robot: SeaRobot, path: Path, args: argparse.Namespace, what: str) -> SeaLog:
    """A log that identification can trust: units checked, no impossible sample. Empty
    encoder and torque cells are gaps there (the fits leave the samples near them out and
    count them); each column with empty cells is named with its longest stretch."""
    log = read_log(path, robot, ts_tolerance=args.ts_tolerance)
    log = checked_log(robot, log, path, args.unwrap)
    require_possible(robot, log, f"{what} {path}")
    for line in gap_report(log).lines():
        print(f"{what} {path}: {line} (gaps: the samples near them are left out)")
    contact = _contact_in(robot, log, path)
    if contact:
        print(
            f"warning: {what} {path}: {contact}; the link model has no external torque (Eq. 8), "
            "so identification needs a contact-free log (`sea-multilink simulate CONFIG "
            "--scenario excitation`, or `excite`)",
            file=sys.stderr,
        )
    return log


#: Beyond this recording length [s] of the same motion, calibrate's guidance says to record a
#: different motion rather than a longer one (the Kinova's base sensor: 4.29e5 s, five days).
PRACTICAL_RECORDING_S = 600.0
#: A reference torque reading above this share of the joint's torque limit is a contact.
CONTACT_SHARE = 0.01


def _contact_in(robot: SeaRobot, log: SeaLog, path: Path) -> str:
    """What says the log has contact in it (its side file, its reference torque sensor), or ""."""
    meta = read_meta(path) or {}
    if meta.get("contacts") is True:
        return f"its side file says it has contacts (scenario '{meta.get('scenario', '?')}')"
    if log.tau_ext_ref is not None:
        peak = np.nanmax(np.abs(log.tau_ext_ref), axis=0, initial=0.0)
        j = int(np.argmax(peak / robot.torque_limit))
        if peak[j] > CONTACT_SHARE * robot.torque_limit[j]:
            return (
                f"its reference torque sensor reads up to {peak[j]:.3g} N·m on "
                f"'{robot.joint_names[j]}' ({peak[j] / robot.torque_limit[j]:.1%} of its limit)"
            )
    return ""


def _can_draw(what: str) -> bool:
    """True when the plotting packages are installed; else say that ``what`` is not drawn."""
    missing = missing_viz()
    if missing:
        print(f"{what} not drawn: pip install 'sea-multilink[viz]' ({', '.join(missing)} missing)")
    return not missing


def _warn(lines: list[str], summary: str) -> None:
    """Each line as a warning, then their count and ``summary``, on stderr (none: nothing)."""
    for line in lines:
        print(f"warning: {line}", file=sys.stderr)
    if lines:
        print(f"warning: {len(lines)} {summary}", file=sys.stderr)


def _identify(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config, calibrated=False)  # nominal values: the prior
    out_path = args.out or default_result_path(robot.config, DYNAMICS_FILE)
    check_outputs(
        [("--out", out_path)],
        [args.log, args.validate, args.stiffness],
        robots=[robot],
        force=args.force,
    )
    log = _read_checked(robot, args.log, args, "identify")
    val = _read_checked(robot, args.validate, args, "--validate") if args.validate else None
    stiff = _read_checked(robot, args.stiffness, args, "--stiffness") if args.stiffness else None
    sources = {"log": str(args.log)}
    if args.validate:
        sources["validate"] = str(args.validate)
    if args.stiffness:
        sources["stiffness"] = str(args.stiffness)
    res = identify_dynamics(
        robot, log, validate=val, stiffness_log=stiff, cutoff=args.cutoff, sources=sources
    )
    unfit = validation_failures(res.training_fit, run="training fit")
    failed = validation_failures(res.validation)
    # a result whose training fit or validation failed is applied by the commands that read
    # the config only when --force accepted it (robot/calibration.py), as calibrate's guard
    res = dataclasses.replace(res, forced=bool(args.force) and bool(unfit or failed))
    out = res.write(out_path)
    for j in res.joints:
        vals = ", ".join(f"{k} = {p.text()}" for k, p in j.params.items())
        print(f"{j.name}: {vals}")
    if "cond" in res.base:
        print(f"link side: condition number {res.base['cond']:.3g}")
    if res.samples:
        sm = res.samples
        print(
            f"samples left out within {sm['edge_s']:g} s of the log's ends and gaps: "
            f"{sm['training_edge']} (ticks missing in gaps: {sm['training_missing']}); "
            f"for empty q cells: {sm['training_empty']} empty, {sm['training_near_empty']} "
            "within that of one"
        )
        joints = {k: v for k, v in sm["training_left_out_joint"].items() if v}
        if joints:
            print(
                "left out of one joint's motor side and link row only, for its empty theta "
                "or tau_m cells (and within the settling time of one): "
                + ", ".join(f"{k} {v}" for k, v in joints.items())
            )
        if res.samples.get("training_spike"):
            print(
                f"encoder spikes (a glitching sample, interpolated through and left out): "
                f"{res.samples['training_spike']} ticks"
            )
    for t in res.left_out:
        print(f"left out: {t}")
    if res.left_out:
        print(
            f"warning: {len(res.left_out)} item(s) not identified (the 'left out' lines above): "
            f"{out_path} holds the others, and the config's values stand for these (exit 1)",
            file=sys.stderr,
        )
    for name, v in res.validation.items():
        lk, mt, sl = v["link"], v["motor"], v["motor_slow"]
        print(
            f"validation {name}: link RMS {lk['rms_error']:.4g} N·m "
            f"({100 * lk['relative_rms']:.2f} %; {lk['ratio']:.2g} x the "
            f"{lk['expected_rms']:.2g} N·m the noise explains, the encoders' floor "
            f"{lk['noise_floor']:.2g}), max {lk['max_error']:.4g}; "
            f"motor RMS {mt['rms_error']:.4g} N·m ({100 * mt['relative_rms']:.2f} %; "
            f"{mt['ratio']:.2g} x the {mt['expected_rms']:.2g} N·m the noise explains), max "
            f"{mt['max_error']:.4g}, where |θ̇| ≥ {mt['min_speed']:g} rad/s and "
            f"{mt['stick_margin_s']:.2g} s from a slower tick (the others, {sl['n_samples']} "
            "samples, where the stuck motor's friction is anything within ±f_c and the filter "
            f"spreads it: RMS {sl['rms_error']:.3g} N·m)"
        )
    applied = (
        f"accepted with --force ({out_path} says forced: true): the commands that read the "
        "config apply it"
        if res.forced
        else "the commands that read the config refuse it unless identify's --force accepts it"
    )
    _warn(
        unfit,
        f"side(s) of the fit far above the noise on its own training log (the lines above; "
        f"{out_path} records them under 'training_fit'): the model does not explain "
        f"{args.log}, so its parameters are not the robot's; identification needs a "
        f"contact-free log; {applied} (exit 1)",
    )
    _warn(
        failed,
        f"validation(s) far above the noise (the lines above; {out_path} records each side's "
        "ratio and 'passed'): the identified model does not explain the validation run; "
        f"{applied} (exit 1)",
    )
    print(f"wrote {out}")
    series = res.validation_series
    if series and _can_draw("the validation figures (Figure 14)"):  # next to the result file
        from sea_multilink.viz.plots import plot_torque_validation, save_figure

        for side in ("link", "motor"):
            fig = plot_torque_validation(
                series["t"], series[side]["measured"], series[side]["predicted"],
                robot.joint_names, side=side,
            )  # fmt: skip
            for path in save_figure(fig, out.with_name(f"{out.stem}_validation_{side}")):
                print(f"wrote {path}")
    # an identification that left a value out, or that its validation run refutes, says so
    return 1 if res.left_out or failed or unfit else 0


def _calibrate_one(robot: SeaRobot, log: SeaLog, sensor: str, args: argparse.Namespace,
                   out_path: Path) -> str | None:  # fmt: skip
    """Calibrate one sensor, print it, write its file and figure; the guard's error or None."""
    est, res, gyro = calibrate_sensor(robot, log, sensor, mode=args.mode, source=str(args.log))
    # a fit that failed the guard is applied by the commands that read the config only when
    # --force accepted it (robot/calibration.py)
    forced = bool(args.force) and not res.fit_quality.get("passed", True)
    res = dataclasses.replace(res, fit_quality={**res.fit_quality, "forced": forced})
    out = res.write(out_path)
    print(f"accelerometer {sensor} (joint {est.joint}):")
    for i, n in enumerate(est.names):
        txt = (
            f"{est.value[i]:.6g} ± {est.std_error[i]:.2g}"
            if est.observable[i]
            else "unobservable (prior kept)"
        )
        print(f"  {n}: {txt}")
    left = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in est.extra["left_out"].items() if v)  # type: ignore[attr-defined]
    print(f"  samples: {est.n_used} used; left out: {left or 'none'}")
    print(
        f"  residual RMS {np.array2string(est.rms_residual, precision=4)} m/s², "
        f"{np.array2string(est.spec_ratio, precision=2)} x the spec's {est.spec_rms:.3g} m/s²; "
        f"{est.extra['n_outliers']} outlier samples (> 5 x spec)"
    )
    for u in est.unobservable:
        print(f"  unobservable direction: {u}")
    for w in est.warnings:
        print(f"  warning: {w}")
    needed: dict[str, float] = est.extra.get("needed_duration_s", {})  # type: ignore[assignment]
    if needed:
        lengths = ", ".join(
            f"{n} {v:.3g} s" if math.isfinite(v) else f"{n}: no length" for n, v in needed.items()
        )
        longest = max(needed.values())
        if not math.isfinite(longest):
            what = "this motion cannot bring every weakly determined parameter within its target"
        elif longest > PRACTICAL_RECORDING_S:
            what = (
                f"the same motion would need about {longest:.3g} s ({longest / 3600:.3g} h) to "
                "bring every weakly determined parameter within its target: it barely "
                "separates them, so record a different motion rather than a longer one (the "
                "hint below; `--sensor all` on a `calibration-arm` run moves the joints "
                "upstream)"
            )
        else:
            what = (
                f"record the same motion for about {longest:.3g} s to bring every weakly "
                "determined parameter within its target"
            )
        print(f"  guidance: {what} ({lengths}; the standard error falls as 1/√T)")
    if est.hint:
        print(f"  hint: {est.hint}")
    if gyro is not None:
        rot = ", ".join(
            "unseen" if not np.isfinite(v) else f"{math.degrees(v):.2f} ± {math.degrees(e):.2f}"
            for v, e in zip(gyro.rotation_offset, gyro.rotation_offset_se, strict=True)
        )
        print(
            f"  gyro bias {np.array2string(gyro.bias, precision=5)} ± "
            f"{np.array2string(gyro.std_error, precision=2)} rad/s; residual RMS "
            f"{np.array2string(gyro.rms_residual, precision=4)} rad/s, "
            f"{np.array2string(gyro.spec_ratio, precision=2)} x the spec's "
            f"{gyro.spec_rms:.3g} rad/s with the accelerometer's mount rotation; the rotation "
            f"the gyro alone prefers [deg]: {rot}"
        )
    print(f"  wrote {out}")
    if (
        est.residuals is not None
        and est.residual_t is not None
        and _can_draw("  the residual figure")
    ):
        from sea_multilink.viz.plots import plot_calibration_residuals, save_figure

        fig = plot_calibration_residuals(est.residual_t, est.residuals, est.sensor)
        for path in save_figure(fig, out.with_name(f"{out.stem}_residuals")):
            print(f"  wrote {path}")
    checks = (fit_quality_error(est), None if gyro is None else gyro_fit_error(gyro))
    errors = [e for e in checks if e]
    return "; ".join(errors) if errors else None


def _calibrate(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config, calibrated=False)
    if args.sensor == "all":
        if args.out is not None and args.out.suffix in (".yaml", ".yml"):
            raise InputError(
                f"--out {args.out}: with --sensor all it is a directory (one <sensor>.yaml "
                "each), not a file"
            )
        jobs = [
            (
                s,
                args.out / f"{s}.yaml"
                if args.out
                else default_result_path(robot.config, f"{s}.yaml"),
            )
            for s in robot.sensor_names
        ]
    else:
        jobs = [(args.sensor, args.out or default_result_path(robot.config, f"{args.sensor}.yaml"))]
    check_outputs(
        [("--out", path) for _, path in jobs], [args.log], robots=[robot], force=args.force
    )
    log = _read_checked(robot, args.log, args, "calibrate")
    failed = [e for s, path in jobs if (e := _calibrate_one(robot, log, s, args, path))]
    for e in failed:
        print(f"{'warning (--force)' if args.force else 'error'}: {e}", file=sys.stderr)
    if failed and not args.force:
        raise IdentificationError(
            f"{len(failed)} of {len(jobs)} calibration(s) failed the fit-quality guard "
            "(above); their files are written with fit_quality.passed: false"
        )
    return 0


def _excite(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config, calibrated=False)
    check_outputs(
        [
            ("--out", args.out),
            ("--simulate", args.simulate),
            ("--simulate-stiffness", args.simulate_stiffness),
        ],
        [],
        robots=[robot],
        force=args.force,
    )
    exc = optimize_excitation(
        robot,
        harmonics=args.harmonics,
        f0=args.f0,
        v_max=args.v_max,
        a_max=args.a_max,
        maxiter=args.maxiter,
        seed=args.seed,
    )
    out = exc.write_csv(args.out, robot.config.Ts)
    print(
        f"condition number {exc.cond:.4g} (random start {exc.cond_start:.4g}); "
        f"{exc.duration:.1f} s; wrote {out}"
    )
    if exc.collisions:  # what the optimised excitation was changed by to keep clear
        print(exc.collisions)
    hit, line = check_plan(robot, exc.trajectory(), exc.duration, home_pose(robot), "excitation")
    if hit is None:
        print(line)
    else:
        print(f"WARNING: {line}", file=sys.stderr)
    for line in motor_side_outlook(robot, exc, a_max=args.a_max):
        print(f"warning: {line}", file=sys.stderr)
    if args.simulate_stiffness:
        from sea_multilink.experiments.identification_runs import run_stiffness

        update, close = progress_bar(not args.quiet, "stiffness run")
        try:
            stiff = run_stiffness(robot, seed=args.seed, progress=update)
        finally:
            close()
        write_log(
            args.simulate_stiffness,
            stiff.log,
            meta={**stiff.meta, "config": config_ref(args.config)},
        )
        print(f"simulated the static stiffness run: wrote {args.simulate_stiffness}")
    if args.simulate:
        from sea_multilink.experiments.identification_runs import run_excitation

        update, close = progress_bar(not args.quiet, "excitation run")
        try:
            result = run_excitation(robot, exc.scenario(), seed=args.seed, progress=update)
        finally:
            close()
        meta: dict[str, Any] = {**result.meta, "config": config_ref(args.config)}
        write_log(args.simulate, result.log, meta=meta)
        print(f"simulated: wrote {args.simulate}")
    if hit is not None and not args.allow_collisions:
        print(
            f"sea-multilink excite: the trajectory in {out} collides (above); try another "
            "--seed, lower --v-max/--a-max, or a home pose with more room, or pass "
            "--allow-collisions if the geometry is wrong",
            file=sys.stderr,
        )
        return 1
    return 0


def register(subparsers: Any) -> None:
    """Add the identify, calibrate and excite subcommands to an argparse subparsers object."""
    p = subparsers.add_parser(
        "identify", help="identify K, link side and motor side from a contact-free log"
    )
    p.add_argument("config", help="robot YAML or bundled robot name")
    p.add_argument("log", type=Path, help="excitation log (contact-free)")
    p.add_argument("--validate", type=Path, help="a second log to validate on (Figure 14)")
    p.add_argument("--stiffness", type=Path, help="static stiffness log (else the config's K)")
    p.add_argument("--cutoff", type=float, default=10.0, help="zero-phase filter cutoff [Hz]")
    p.add_argument(
        "--out", type=Path, default=None,
        help="result file (default: dynamics.yaml in the config's calibration directory)",
    )  # fmt: skip
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite an existing result file, and accept a result whose training fit or "
        "validation fails: the commands that read the config then apply it (the file says "
        "forced: true; identify still exits 1)",
    )
    add_log_options(p)
    p.set_defaults(func=_identify)

    p = subparsers.add_parser("calibrate", help="calibrate accelerometers' mounts and biases")
    p.add_argument("config", help="robot YAML or bundled robot name")
    p.add_argument("log", type=Path, help="log in which the sensor's joint moves alone")
    p.add_argument("--sensor", required=True, help="accelerometer name, or 'all' (a whole-arm run)")
    p.add_argument("--mode", choices=["auto", "dh", "pose"], default="auto")
    p.add_argument(
        "--out", type=Path, default=None,
        help="result file (default: <sensor>.yaml in the config's calibration directory); "
        "with --sensor all a directory (default: the calibration directory)",
    )  # fmt: skip
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite existing result files, and exit 0 even when the residual exceeds "
        "3 x what the sensor's spec explains (the file then says forced: true)",
    )
    add_log_options(p)
    p.set_defaults(func=_calibrate)

    p = subparsers.add_parser("excite", help="optimise an excitation trajectory, write CSV")
    p.add_argument("config", help="robot YAML or bundled robot name")
    p.add_argument("--out", type=Path, required=True, help="trajectory CSV")
    p.add_argument("--harmonics", type=int, default=None, help="(default: the config's)")
    p.add_argument("--f0", type=float, default=None, help="base frequency [Hz]")
    p.add_argument("--v-max", type=float, default=None, help="speed cap [rad/s]")
    p.add_argument("--a-max", type=float, default=None, help="acceleration cap [rad/s^2]")
    p.add_argument("--maxiter", type=int, default=40)
    p.add_argument(
        "--allow-collisions", action="store_true",
        help="exit 0 even when the trajectory collides with the URDF's collision geometry",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--simulate", type=Path, help="also simulate it and write the log here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--simulate-stiffness", type=Path, help="also simulate the static stiffness run (log)"
    )
    add_force(p, "the trajectory and the simulated logs")
    p.set_defaults(func=_excite)
