"""The ``control`` subcommand: closed-loop force control on the simulator.

    sea-multilink control CONFIG --scenario force-step --controller {pd,rr,rr+comp}
        [--env-scale X] [--friction-scale X] [--J-link-scale X] [--poles P P P P] [--no-dob]
        [--step N·m] [--preload N·m] [--seed N] [--out LOG.csv]
    sea-multilink control CONFIG --table     (the robustness table of docs/control.md)
    sea-multilink control CONFIG --figure STEM   (Figure 18: pd, rr, rr+comp on one step)

``register(sub)`` adds it to the main parser (sea_multilink/cli/__init__.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sea_multilink.cli.guards import check_outputs
from sea_multilink.control.force import CONTROLLER_KINDS, ForceControlSettings
from sea_multilink.control.resonance_ratio import PAPER_POLES
from sea_multilink.experiments.force_step import (
    ForceStepRun,
    compare_controllers,
    force_step_series,
    run_force_step,
)
from sea_multilink.log import write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.viz.plots import plot_force_steps, save_figure

#: Columns of the metrics table: (header, StepMetrics field, format).
COLUMNS = (
    ("overshoot [%]", "overshoot", "{:.2f}"),
    ("settling 2% [s]", "settling_time", "{:.3f}"),
    ("steady-state err [%]", "steady_state_error", "{:.2f}"),
    ("residual osc. [N·m]", "oscillation", "{:.4f}"),
    ("RMS τ_m HF [N·m]", "torque_noise", "{:.3f}"),
    ("switch bump [N·m]", "switch_jump", "{:.3f}"),
    ("others' max Δq [rad]", "max_other_position_error", "{:.4f}"),
)

#: The robustness cases of the table: (label, controller settings, run keywords).
TABLE_CASES: tuple[tuple[str, dict[str, Any], dict[str, float]], ...] = (
    ("rr+comp, nominal", {}, {}),
    ("rr+comp, K_env x0.5", {}, {"env_scale": 0.5}),
    ("rr+comp, K_env x2", {}, {"env_scale": 2.0}),
    ("rr+comp, J_link +20%", {"J_link_scale": 1.2}, {}),
    ("rr+comp, J_link -20%", {"J_link_scale": 0.8}, {}),
    ("rr+comp, friction x1.5", {}, {"friction_scale": 1.5}),
    ("rr+comp no DOB, friction x1.5", {"dob": False}, {"friction_scale": 1.5}),
    ("rr (no compensation)", {"kind": "rr"}, {}),
    ("pd", {"kind": "pd"}, {}),
)


def _row(label: str, run: ForceStepRun) -> str:
    m = run.metrics.as_dict()
    return "| " + " | ".join([label] + [fmt.format(m[key]) for _, key, fmt in COLUMNS]) + " |"


def _header() -> str:
    names = ["case"] + [h for h, _, _ in COLUMNS]
    return "| " + " | ".join(names) + " |\n|" + "---|" * len(names)


def cmd_control(args: argparse.Namespace) -> int:
    check_outputs([("--out", args.out)], [args.config, args.plant])
    robot = SeaRobot.from_yaml(args.config)  # the controllers' model: calibrated
    plant = SeaRobot.from_yaml(args.plant or args.config, calibrated=False)  # the simulated one
    if robot.calibration is not None:
        print(robot.calibration.describe())
    base: dict[str, Any] = {"poles": tuple(args.poles), "dob": not args.no_dob}
    if args.table:
        print(f"{robot.config.name}: force step {args.step} N·m from {args.preload} N·m, poles "
              f"{list(args.poles)} × ω_link, metrics on the true τ_ext")  # fmt: skip
        print(_header())
        for label, overrides, kw in TABLE_CASES:
            s = ForceControlSettings(**{**base, **overrides})
            run = run_force_step(
                robot,
                plant=plant,
                settings=s,
                env_scale=kw.get("env_scale", 1.0),
                friction_scale=kw.get("friction_scale", 1.0),
                step=args.step,
                preload=args.preload,
                seed=args.seed,
            )
            print(_row(label, run), flush=True)
        return 0
    if args.figure:
        return _figure(robot, plant, args, base)
    settings = ForceControlSettings(kind=args.controller, J_link_scale=args.J_link_scale, **base)
    run = run_force_step(
        robot,
        plant=plant,
        settings=settings,
        env_scale=args.env_scale,
        friction_scale=args.friction_scale,
        step=args.step,
        preload=args.preload,
        seed=args.seed,
    )
    label = f"{args.controller}" + ("" if settings.dob else " no DOB")
    print(_header())
    print(_row(label, run))
    if args.out:
        meta = {**run.result.meta, "metrics": run.metrics.as_dict()}
        path = write_log(args.out, run.result.log, meta=meta)
        print(f"wrote {path}")
    return 0


def _figure(
    robot: SeaRobot, plant: SeaRobot, args: argparse.Namespace, base: dict[str, Any]
) -> int:
    """Figure 18: the same force step under pd, rr and rr+comp, against the reference."""
    runs = compare_controllers(
        robot, CONTROLLER_KINDS, plant=plant, J_link_scale=args.J_link_scale,
        env_scale=args.env_scale, friction_scale=args.friction_scale, step=args.step,
        preload=args.preload, seed=args.seed, **base,
    )  # fmt: skip
    print(_header())
    for kind, run in runs.items():
        print(_row(kind, run))
    for path in save_figure(plot_force_steps(*force_step_series(runs)), args.figure):
        print(f"wrote {path}")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``control`` subcommand to ``sea-multilink``'s subparsers."""
    p = subparsers.add_parser("control", help="closed-loop force control on the simulator")
    p.add_argument("config", help="robot YAML or bundled name (paper_rig, arm3)")
    p.add_argument("--scenario", choices=["force-step"], default="force-step")
    p.add_argument("--controller", choices=CONTROLLER_KINDS, default="rr+comp")
    p.add_argument("--env-scale", type=float, default=1.0, help="true / design K_env")
    p.add_argument("--friction-scale", type=float, default=1.0, help="true / nominal f_v, f_c")
    p.add_argument(
        "--J-link-scale", type=float, default=1.0, help="design / model J_link (inertia error)"
    )
    p.add_argument(
        "--poles", type=float, nargs=4, default=list(PAPER_POLES), metavar="P",
        help="the four closed-loop poles in units of -ω_link (default 1 1 1 1, Eq. 29)",
    )  # fmt: skip
    p.add_argument("--no-dob", action="store_true", help="nominal friction model, no DOB")
    p.add_argument(
        "--figure", type=Path, default=None, metavar="STEM",
        help="run pd, rr and rr+comp on the same step and write Figure 18 as STEM.png/.pdf",
    )  # fmt: skip
    p.add_argument("--step", type=float, default=5.0, help="force step [N·m]")
    p.add_argument("--preload", type=float, default=0.5, help="torque before the step [N·m]")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument(
        "--plant", default=None, metavar="CONFIG",
        help="the simulated robot (default: CONFIG's nominal values; the controllers use "
        "CONFIG with its calibration applied)",
    )  # fmt: skip
    p.add_argument("--out", default=None, help="log CSV to write (with its .meta.json)")
    p.add_argument("--table", action="store_true", help="print the robustness table")
    p.set_defaults(func=cmd_control)
