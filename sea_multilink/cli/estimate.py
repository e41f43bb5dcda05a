"""``estimate`` and ``evaluate``: the estimators over a log, and their errors against its truth."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

from sea_multilink.cli.guards import (
    EXIT_NOT_A_RESULT,
    add_force,
    add_log_options,
    add_ts_tolerance,
    check_outputs,
    checked_log,
    finite_positive,
    non_negative_int,
    require_suffix,
)
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimates_file import read_estimates, write_estimates
from sea_multilink.estimation.estimator import (
    ONLINE_FIELDS,
    RECOVERY_S,
    EstimateSeries,
    EstimatorSettings,
    estimate_log,
    lost_stretches,
    present_samples,
    warm_up,
)
from sea_multilink.estimation.health import (
    HEALTH_WINDOW_S,
    ISOLATION_S,
    NIS_FAULT_LIMIT,
    inconsistent_stretches,
    isolate_fault,
    quiet_joints,
    without_sensors,
)
from sea_multilink.estimation.metrics import (
    MIN_COVERAGE,
    evaluate,
    false_torque_warnings,
    format_table,
    refused,
)
from sea_multilink.estimation.parallel import DEFAULT_WINDOW_S, estimate_log_parallel
from sea_multilink.estimation.torque_estimators import TORQUE_ESTIMATORS
from sea_multilink.estimation.tuning import with_matched_observers
from sea_multilink.inputs.gating import RESET_AFTER_S
from sea_multilink.log import DEFAULT_MAX_GAP_S, SeaLog, gap_report, read_log, read_meta
from sea_multilink.progress import progress_bar
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.lowpass import reading_delays


def overrides(args: argparse.Namespace) -> dict[str, object]:
    """The estimator settings given on the command line (None: the config's)."""
    return {
        "filter": args.filter,
        "offset": args.offset,
        "jerk_psd": args.jerk_psd,
        "jerk_psd_window": getattr(args, "jerk_psd_window", None),
        "mob_gain": args.mob_gain,
        "rtob_cutoff": args.rtob_cutoff,
        "velocity_cutoff": args.velocity_cutoff,
        "sweeps": args.sweeps,
        "sensor_delay": getattr(args, "sensor_delay", None),
        "tau_ext_psd": getattr(args, "tau_ext_psd", None),
        "model_torque_psd": getattr(args, "model_torque_psd", None),
    }


def _settings(robot: SeaRobot, args: argparse.Namespace) -> EstimatorSettings:
    return EstimatorSettings.from_config(robot, **overrides(args))


def _estimate(
    robot: SeaRobot, log: SeaLog, args: argparse.Namespace
) -> tuple[EstimateSeries, float]:
    smooth, jobs = getattr(args, "smooth", False), getattr(args, "jobs", None)
    # the observers' gain search reads their terms from the pass instead of its own pass
    signals = args.mob_gain is None and args.rtob_cutoff is None
    if jobs is None:
        warm_up(robot, log, _settings(robot, args), smooth=smooth, signals=signals)
    update, close = progress_bar(not args.quiet, "estimate")
    start = time.perf_counter()
    try:
        if jobs is None:
            est = estimate_log(
                robot, log, _settings(robot, args), smooth=smooth, progress=update,
                signals=signals,
            )  # fmt: skip
        else:
            est = estimate_log_parallel(
                robot, log, _settings(robot, args), smooth=smooth, jobs=jobs or None,
                window=args.window, progress=update, signals=signals,
            )  # fmt: skip
    finally:
        close()
    return est, time.perf_counter() - start


def delay_lines(robot: SeaRobot, settings: EstimatorSettings) -> list[str]:
    """One line per accelerometer whose readings are more than half a tick late (latency and
    filter, ``sensors.lowpass.reading_delay``) while the estimator takes them as of now."""
    if settings.sensor_delay:
        return []
    Ts, lines = robot.config.Ts, []
    accs = robot.config.accelerometers
    for a, d in zip(accs, reading_delays(accs, Ts), strict=True):
        if d > 0.5 * Ts:
            lines.append(
                f"note: {a.name}'s readings are {d * 1e3:.2g} ms late (latency "
                f"{a.latency * 1e3:g} ms, {a.bandwidth:g} Hz filter of order {a.filter_order}) "
                "and are taken as of now; --sensor-delay (estimation.sensor_delay: true) "
                "predicts them at that time (docs/estimation.md, 'Sensor delay')"
            )
    return lines


LONG_LOG_S = 600.0  # [s] a log this long gets the notes of long_log_lines


def long_log_lines(log: SeaLog, args: argparse.Namespace) -> list[str]:
    """Notes for a log of more than 10 minutes: the options that make it faster."""
    seconds = log.n_ticks * log.Ts
    if seconds <= LONG_LOG_S:
        return []
    lines = []
    if getattr(args, "jobs", None) is None:
        lines.append(
            f"note: a long log ({seconds / 60:.0f} min) in one pass; --jobs 0 runs it in windows "
            "on every core (docs/estimation.md, 'Long logs')"
        )
    if not str(args.out).lower().endswith(".npz"):
        lines.append("note: --out EST.npz writes the same columns about 30 times faster than CSV")
    return lines


def gated_lines(est: EstimateSeries) -> list[str]:
    """One line per log column with gated samples (count, fraction, the rule or rules that
    gated them with their counts, the first ticks and times), and the restarts."""
    lines = []
    for col, frac in est.gated_fraction().items():
        rules = est.gated_rules.get(col, {})
        most = sorted(rules.items(), key=lambda rn: -rn[1])  # the rule that gated most first
        by = "; ".join(f"{n} by {rule}" for rule, n in most) or "rule not recorded"
        ticks = est.gated_ticks.get(col, ())
        first = (
            f", the first at tick{'s' if len(ticks) > 1 else ''} "
            + ", ".join(str(k) for k in ticks)
            + " (t = "
            + ", ".join(f"{float(est.t[k]):.4f}" for k in ticks)
            + " s)"
            if ticks
            else ""
        )
        lines.append(
            f"gated {col}: {est.gated[col]} of {est.samples.get(col, 0)} samples "
            f"({100 * frac:.3g} %), {by}{first}; treated as missing"
            + (
                " (θ: the motor model's prediction where it has one)"
                if col.startswith("theta.")
                else ""
            )
        )
    if est.restarts:
        lines.append(f"filters restarted {est.restarts} time(s) after a long gated or lost stretch")
    return lines


def health_lines(
    robot: SeaRobot, log: SeaLog, settings: EstimatorSettings, est: EstimateSeries, limit: float
) -> list[str]:
    """The error lines of :func:`~sea_multilink.estimation.health.inconsistent_stretches`
    (empty when every joint's NIS is consistent): each stretch, then the sensor whose removal
    clears the worst one (:func:`~sea_multilink.estimation.health.isolate_fault`), the likely
    causes and what to do."""
    found = inconsistent_stretches(est.t, est["nis"], robot.joint_names, limit=limit)
    if not found:
        return []
    lines = [
        f"sea-multilink: not a result: the filter's innovations say a sensor is faulty (a "
        f"joint's NIS median over {HEALTH_WINDOW_S:g} s blocks above --nis-limit {limit:g}; "
        "working sensors stay below 34 on the bundled robots):"
    ]
    for s in found:
        lines.append(
            f"  joint {s.name}: {s.t0:.3f}-{s.t1:.3f} s, NIS median {s.median:.3g} "
            f"(largest 1 s median {s.peak:.3g})"
        )
    worst = max(found, key=lambda s: s.median)
    left = isolate_fault(robot, log, settings, worst)
    shown = ", ".join(f"{n} {v:.3g}" for n, v in sorted(left.items(), key=lambda kv: kv[1]))
    clears = [n for n, v in left.items() if v <= limit]
    how = (
        f"  isolated ({ISOLATION_S:g} s from {worst.t0:.3f} s estimated again without each "
        f"accelerometer in turn; the largest 1 s median NIS left: {shown}): "
    )
    if clears:
        lines.append(
            how + f"without {' or '.join(clears)} every joint is consistent again. That sensor "
            "reads something other than the config describes: dead or disconnected (noise "
            "around 0), on another link, in g instead of m/s², axes swapped, a mount far off, "
            "or readings late that the filter takes as of now (see the notes above, "
            f"--sensor-delay). Check it with `sea-multilink calibrate`, or estimate without "
            f"it: --drop-sensor {clears[0]}"
        )
    else:
        lines.append(
            how + "no single accelerometer left out clears it: several sensors, an encoder, "
            "or the model (the config's stiffness, inertias, URDF) disagree with the recording"
        )
    return lines


def cmd_estimate(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)  # as believed: the config's calibration applied
    check_outputs([("--out", args.out)], [args.log], robots=[robot], force=args.force)
    require_suffix("--out", args.out, (".csv", ".npz"))
    if robot.calibration is not None:
        print(robot.calibration.describe())
    log = read_log(args.log, robot, ts_tolerance=args.ts_tolerance)
    log = checked_log(robot, log, args.log, args.unwrap)
    if args.drop_sensor:
        try:
            log = without_sensors(log, args.drop_sensor)
        except InputError as e:
            raise InputError(f"--drop-sensor ({robot.config.path}): {e}") from None
        print(f"readings of {', '.join(args.drop_sensor)} left out (--drop-sensor)")
    settings = _settings(robot, args)
    for line in delay_lines(robot, settings):
        print(line)
    for line in long_log_lines(log, args):
        print(line)
    gaps = gap_report(log)
    too_long = gaps.too_long(args.max_gap)
    if too_long:  # refused before the filters run through the stretch
        for line in gaps.lines():
            print(line)
        for s in too_long:
            print(
                f"sea-multilink: not a result: {s.describe()}, longer than --max-gap "
                f"{args.max_gap:g} s (the filters would predict that stretch without its "
                "encoder); cut the log there or raise --max-gap; nothing estimated",
                file=sys.stderr,
            )
        return EXIT_NOT_A_RESULT
    est, wall = _estimate(robot, log, args)
    rule = (
        f"MOB gain {settings.mob_gain.tolist()} 1/s, RTOB cutoff "
        f"{settings.rtob_cutoff.tolist()} rad/s (as given)"
    )
    if args.mob_gain is None and args.rtob_cutoff is None:
        # the main job's rule: the observer gains whose noise equals DE's on this log
        est, rule = with_matched_observers(robot, log, est)
    path = write_estimates(args.out, est)
    kind = settings.filter + (" + RTS smoother" if args.smooth else "")
    n_gated = sum(est.gated.values())
    empty_q = int(np.isnan(log.q).sum())  # counted by the filters among the non-finite
    empty_theta = int(np.isnan(log.theta).sum())
    print(
        f"{path}: {len(est.t)} ticks, filter {kind}, {wall / len(est.t) * 1e6:.0f} µs per tick; "
        f"inputs left out: {empty_q} empty q cells (predicted through), {empty_theta} empty "
        f"theta cells (no τ_ext estimate there), {int(est.rejected.sum()) - empty_q} "
        f"non-finite, {int(est.saturated.sum())} saturated accelerometer axes, {n_gated} "
        "gated (impossible, or an encoder glitch)"
    )
    print(rule)
    for line in gaps.lines():
        print(line)
    for line in gated_lines(est):
        print(line)
    lost = lost_stretches(log)
    if lost.any():
        print(
            f"no estimates at {int(lost.sum())} ticks: each stretch without any measurement "
            f"longer than {RESET_AFTER_S:g} s and the {RECOVERY_S:g} s after it (the filters "
            "restart there), left out of the observers' gain matching"
        )
    status = 0
    worst = max(est.gated_fraction().items(), key=lambda kv: kv[1], default=None)
    if worst is not None and worst[1] > args.max_gated:
        print(
            f"sea-multilink: not a result: {100 * worst[1]:.3g} % of {worst[0]} is gated, more "
            f"than --max-gated {args.max_gated:g}; repair the log or raise --max-gated",
            file=sys.stderr,
        )
        status = EXIT_NOT_A_RESULT
    no_theta = np.isnan(log.theta)  # the τ_ext estimates are NaN there on purpose
    torque = {info.field for info in TORQUE_ESTIMATORS}
    bad = [
        c
        for c, attr in ONLINE_FIELDS
        if not (
            np.isfinite(est[attr]) | (no_theta if attr in torque else False) | lost[:, None]
        ).all()
    ]
    if bad:
        print(f"sea-multilink: not a result: non-finite estimates in {bad}", file=sys.stderr)
        status = EXIT_NOT_A_RESULT
    stages = (read_meta(args.log) or {}).get("stages")
    if log.truth is not None and isinstance(stages, list):  # a simulated log: judge it too
        for line in false_torque_warnings(evaluate(est, log, stages)):
            print(line, file=sys.stderr)
    for name, med in quiet_joints(est["nis"], robot.joint_names):
        print(
            f"warning: joint {name}: the filter's NIS median is {med:.2g}, where a consistent "
            "filter's is at least 0.45 (its measurements per tick, 1-7, on average): it is far "
            "less certain than its errors, its process noise far too large for this joint, and "
            "its estimates noisier than they need be; lower the joint's jerk_psd (or "
            "tau_ext_psd for --filter arm-dynamics) or try another --filter "
            '(docs/estimation.md, "Sensor health")',
            file=sys.stderr,
        )
    unhealthy = health_lines(robot, log, settings, est, args.nis_limit)
    for line in unhealthy:
        print(line, file=sys.stderr)
    if unhealthy:
        status = EXIT_NOT_A_RESULT
    return status


def _csv_columns(path: str) -> list[str]:
    """The header of a CSV file ([] for anything else or an unreadable file)."""
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().strip().split(",") if path.endswith(".csv") else []
    except (OSError, UnicodeDecodeError):
        return []


def _refuse_swapped(estimates: str, log: str) -> None:
    """InputError when ``evaluate``'s two files were given the other way round."""
    est_cols, log_cols = _csv_columns(estimates), _csv_columns(log)
    if any(c.startswith("q_hat.") for c in log_cols) and any(c.startswith("q.") for c in est_cols):
        raise InputError(
            f"evaluate ESTIMATES LOG: the arguments look swapped: {estimates} is a log "
            f"(columns q.*, theta.*) and {log} an estimates file (columns q_hat.*); run "
            f"`sea-multilink evaluate {log} {estimates}`"
        )


def _check_samples_match(est: EstimateSeries, log: SeaLog, estimates: str, log_file: str) -> None:
    """InputError when the samples per column that ``estimate`` recorded are not the given
    log's: the estimates come from another log of the same length (another dropout pattern),
    and the coverage and the table would describe that one."""
    present = present_samples(log)
    if len(present) != len(est.samples):
        return  # another sensor layout: the column checks of read_estimates speak for it
    differ = [
        f"{c}: {n} recorded, {int(p)} in the log"
        for (c, n), p in zip(est.samples.items(), present, strict=True)
        if n != p
    ]
    if differ:
        raise InputError(
            f"{estimates} was not estimated from {log_file}: the samples per column that "
            f"estimate recorded differ from the log's ({'; '.join(differ[:4])}"
            f"{'; ...' if len(differ) > 4 else ''}); evaluate the estimates with their own log"
        )


def cmd_evaluate(args: argparse.Namespace) -> int:
    _refuse_swapped(args.estimates, args.log)
    robot = SeaRobot.from_yaml(args.config, calibrated=False) if args.config else None
    log = read_log(args.log, robot, ts_tolerance=args.ts_tolerance)
    est = read_estimates(args.estimates, log.joint_names)
    meta = read_meta(args.log) or {}
    stages = meta.get("stages")
    rows = evaluate(est, log, stages if isinstance(stages, list) else None)
    print(format_table(rows))
    if not isinstance(stages, list):
        print("(no stage times in the log's metadata: lag and false torque not computed)")
    for line in false_torque_warnings(rows):
        print(line, file=sys.stderr)
    if est.samples:
        _check_samples_match(est, log, args.estimates, args.log)
        ticks = max(len(est.t), 1)  # of the log's ticks: an empty cell is not covered
        cover = ", ".join(
            f"{c} {100 * (n - est.gated.get(c, 0)) / ticks:.4g} %" for c, n in est.samples.items()
        )
        print(f"input coverage (samples present and not gated): {cover}")
    for line in gap_report(log).lines():
        print(line)
    for line in gated_lines(est):
        print(line)
    low = refused(rows)
    if low:
        shown = ", ".join(
            f"{r.quantity} {r.method} {r.joint} ({100 * r.coverage:.3g} %)" for r in low
        )
        print(
            f"sea-multilink: not a result: RMS and max over less than {100 * MIN_COVERAGE:g} % "
            f"of the ticks are not computed: {shown}",
            file=sys.stderr,
        )
        return EXIT_NOT_A_RESULT
    return 0


def estimator_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("estimator settings (default: the config's estimation section)")
    g.add_argument(
        "--filter", choices=["joint", "arm", "arm-dynamics"], default=None,
        help="arm: one EKF over the whole arm; joint: one EKF per joint (the paper's); "
        "arm-dynamics: the arm filter on the link-side dynamics with τ_ext as states",
    )  # fmt: skip
    g.add_argument("--offset", choices=["measured", "model"], default=None)
    g.add_argument("--jerk-psd", type=float, default=None, help="EKF jerk-rate density [rad²/s⁷]")
    g.add_argument(
        "--jerk-psd-window", type=float, default=None,
        help="arm filter: window of the innovation-matched jerk density [s]; 0: fixed",
    )  # fmt: skip
    g.add_argument("--mob-gain", type=float, default=None, help="momentum observer gain [1/s]")
    g.add_argument("--rtob-cutoff", type=float, default=None, help="RTOB cutoff [rad/s]")
    g.add_argument(
        "--velocity-cutoff", type=float, default=None, help="differentiation filter [Hz]"
    )
    g.add_argument("--sweeps", type=int, default=None, help="filter passes per tick")
    g.add_argument(
        "--tau-ext-psd", type=float, default=None,
        help="arm-dynamics: τ_ext random-walk density [N²m²/s]",
    )  # fmt: skip
    g.add_argument(
        "--model-torque-psd", type=float, default=None,
        help="arm-dynamics: model-error generalised-force density [N²m²·s]",
    )  # fmt: skip
    g.add_argument(
        "--sensor-delay", dest="sensor_delay", action=argparse.BooleanOptionalAction,
        default=None,
        help="predict each accelerometer reading at the state its latency and low-pass "
        "filter delay it to (default: the config's estimation.sensor_delay)",
    )  # fmt: skip


def register(sub: Any) -> None:
    """Add ``estimate`` and ``evaluate``."""
    est = sub.add_parser("estimate", help="run the estimators over a log")
    est.add_argument("config", help="robot YAML or bundled name")
    est.add_argument("log", help="log CSV")
    est.add_argument(
        "--out", required=True,
        help="estimates file to write: .csv, or .npz (the same columns, binary: for long logs)",
    )  # fmt: skip
    add_force(est, "the estimates file and its side file")
    est.add_argument("--quiet", action="store_true")
    est.add_argument(
        "--smooth", action="store_true",
        help="offline: Rauch-Tung-Striebel smoothing of the arm filter (zero-lag q, dq, ddq, DE)",
    )  # fmt: skip
    est.add_argument(
        "--jobs", type=non_negative_int, default=None,
        help="run the log in windows on this many worker processes (0: every core); the "
        "windows' results differ from one pass at rounding level (docs/estimation.md, "
        "'Long logs'). Default: one pass, the online loop's numbers",
    )  # fmt: skip
    est.add_argument(
        "--window", type=finite_positive, default=DEFAULT_WINDOW_S,
        help="[s] log per window with --jobs (each also runs a warm-up on either side)",
    )  # fmt: skip
    est.add_argument(
        "--drop-sensor", action="append", default=[], metavar="NAME",
        help="leave this accelerometer's (and its gyro's) readings out (repeatable): a "
        "sensor the NIS check found faulty",
    )  # fmt: skip
    est.add_argument(
        "--nis-limit", type=finite_positive, default=NIS_FAULT_LIMIT,
        help=f"a joint's NIS median over {HEALTH_WINDOW_S:g} s above this is a faulty sensor: "
        f"not a result, exit 1 (default {NIS_FAULT_LIMIT:g}; docs/estimation.md, "
        "'Sensor health')",
    )  # fmt: skip
    est.add_argument(
        "--max-gap", type=finite_positive, default=DEFAULT_MAX_GAP_S, metavar="S",
        help="a q.* or theta.* column without a sample for longer than this [s] makes the run "
        f"not a result, exit 1 (default {DEFAULT_MAX_GAP_S:g}; docs/log-format.md, "
        "'Empty cells')",
    )  # fmt: skip
    add_log_options(est, gated=True)
    estimator_options(est)
    est.set_defaults(func=cmd_estimate)

    ev = sub.add_parser("evaluate", help="metrics of estimates against a log")
    ev.add_argument("estimates", help="estimates CSV (from estimate)")
    ev.add_argument("log", help="the log they came from")
    ev.add_argument("--config", default=None, help="check the log against this robot")
    add_ts_tolerance(ev)
    ev.set_defaults(func=cmd_evaluate)
