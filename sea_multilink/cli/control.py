"""The ``control`` subcommand: closed-loop force control on the simulator.

    sea-multilink control CONFIG --scenario force-step --controller {pd,rr,rr+comp}
        [--env-scale X] [--friction-scale X] [--J-link-scale X] [--poles P P P P] [--no-dob]
        [--force-velocity-cutoff HZ] [--coupling-in-disturbance] [--step N·m] [--preload N·m]
        [--seed N] [--out LOG.csv]
    sea-multilink control CONFIG --scenario force-step-contact
        [--contact-joints single|auto|all|NAME,NAME] [--contact-joint-ratio R]
        [--contact-jacobian estimated|planned]   (and the options above)
    sea-multilink control CONFIG --table     (the robustness table of docs/control.md)
    sea-multilink control CONFIG --figure STEM   (Figure 18: pd, rr, rr+comp on one step)

``register(sub)`` adds it to the main parser (sea_multilink/cli/__init__.py).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any, cast

import numpy as np

from sea_multilink.cli.guards import add_force, check_outputs
from sea_multilink.control import resonance_ratio as rr
from sea_multilink.control.contact_force import AUTO_RATIO, FORCE_JOINT_RULES, JACOBIAN_POSES
from sea_multilink.control.force import CONTROLLER_KINDS, ForceControlSettings
from sea_multilink.errors import InputError
from sea_multilink.experiments.contact_force_step import (
    ContactForceStepRun,
    plan_contact_force,
    run_contact_force_step,
)
from sea_multilink.experiments.force_step import (
    RR_COMP_MAX_OVERSHOOT,
    RR_COMP_MAX_STEADY_STATE_ERROR,
    UNSTABLE_OSCILLATION,
    ForceStepRun,
    compare_controllers,
    force_step_scenario,
    force_step_series,
    held_deflections,
    run_force_step,
    simulated_stable,
)
from sea_multilink.experiments.loop_analysis import (
    NOISE_BOUND,
    NOISE_PEAK,
    POLE_LADDER,
    design_poles,
    linearise_contact_force_step,
    linearise_force_step,
    model_differences,
    residual_is_noise,
)
from sea_multilink.log import write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import describe_excursions
from sea_multilink.viz import require_viz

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
#: Columns added by the linearised loop and the comparison with the simulation.
PREDICTION_COLUMNS = ("lin. max Re s [rad/s]", "predicted", "simulated", "agree")

#: The robustness grid: (label, controller settings, run keywords).
TABLE_CASES: tuple[tuple[str, dict[str, Any], dict[str, float]], ...] = (
    ("rr+comp, nominal", {}, {}),
    ("rr+comp, K_env x0.5", {}, {"env_scale": 0.5}),
    ("rr+comp, K_env x2", {}, {"env_scale": 2.0}),
    ("rr+comp, friction x0.5", {}, {"friction_scale": 0.5}),
    ("rr+comp, friction x1.5", {}, {"friction_scale": 1.5}),
    ("rr+comp, J_link x0.9", {"J_link_scale": 0.9}, {}),
    ("rr+comp, J_link x1.1", {"J_link_scale": 1.1}, {}),
    ("rr+comp, sensor noise x2", {}, {"noise_scale": 2.0}),
    ("rr (no compensation)", {"kind": "rr"}, {}),
    ("pd", {"kind": "pd"}, {}),
)


#: Extra columns of the contact-force step.
CONTACT_COLUMNS = (
    "f̂ - f at the end [% of step]",
    "‖J_n‖ [m]",
    "LS residual [N·m]",
    "force joints",
    "null-space posture err [rad]",
)
#: ``--contact-joints`` value of the one-force-joint mode (the default).
SINGLE = "single"


def _contact_joints(args: argparse.Namespace) -> str | None:
    """The ``joints`` argument of the contact-force step: None for the one-joint mode."""
    value = args.contact_joints
    if args.scenario != "force-step-contact":
        if value != SINGLE:
            raise InputError(f"--contact-joints {value!r} needs --scenario force-step-contact")
        return None
    return None if value == SINGLE else value


def _header(contact: bool = False) -> str:
    names = ["case"] + [h for h, _, _ in COLUMNS] + list(PREDICTION_COLUMNS)
    if contact:
        names = [n.replace("[N·m]", "[N]") if n.startswith("residual") else n for n in names]
        names += list(CONTACT_COLUMNS)
    return "| " + " | ".join(names) + " |\n|" + "---|" * len(names)


def _case(
    robot: SeaRobot,
    plant: SeaRobot,
    label: str,
    settings: ForceControlSettings,
    kw: dict[str, float],
    args: argparse.Namespace,
) -> tuple[str, ForceStepRun | ContactForceStepRun, bool, str]:
    """Simulate one case and linearise it; (table row, run, failed, the torque step's line
    comparing the linearised and the simulated sensor-driven σ of τ_ext ("" otherwise))."""
    env, fric = kw.get("env_scale", 1.0), kw.get("friction_scale", 1.0)
    noise = kw.get("noise_scale", 1.0)
    run: ForceStepRun | ContactForceStepRun
    if args.scenario == "force-step-contact":
        joints = _contact_joints(args)
        contact_kw: dict[str, Any] = {
            "joints": joints, "joint_ratio": args.contact_joint_ratio,
            "jacobian": args.contact_jacobian,
        }  # fmt: skip
        run = run_contact_force_step(
            robot, settings=settings, step=args.step, preload=args.preload, seed=args.seed,
            env_scale=env, friction_scale=fric, noise_scale=noise, plant=plant, **contact_kw,
        )  # fmt: skip
        sim_ok, noisy = run.stable, False
        # one force joint: the torque step of its force joint through J_n (the same loop)
        lin = linearise_contact_force_step(
            robot, settings=settings, step=args.step, preload=args.preload, env_scale=env,
            friction_scale=fric, plant=plant, **contact_kw,
        )  # fmt: skip
    else:
        step = 5.0 if args.step is None else args.step
        preload = 0.5 if args.preload is None else args.preload
        run = run_force_step(
            robot, settings=settings, step=step, preload=preload, seed=args.seed,
            env_scale=env, friction_scale=fric, noise_scale=noise, plant=plant,
        )  # fmt: skip
        # sensor noise has no effect on the linearised loop
        lin = linearise_force_step(
            robot, settings=settings, step=step, preload=preload, env_scale=env,
            friction_scale=fric, plant=plant,
        )  # fmt: skip
        noisy = residual_is_noise(run, lin, noise)
        sim_ok = simulated_stable(run) or noisy
    m = run.metrics.as_dict()
    cells = [label] + [fmt.format(m[key]) for _, key, fmt in COLUMNS]
    # a saturated operating point (no equilibrium) linearises the clipped loop: no prediction
    predicted = ("stable" if lin.stable else "UNSTABLE") if lin.valid else "saturated"
    cells += [
        f"{lin.dominant_pole.real:+.1f}",
        predicted,
        ("noise" if noisy else "stable") if sim_ok else "UNSTABLE",
        ("yes" if lin.stable == sim_ok else "NO") if lin.valid else "n/a",
    ]
    if isinstance(run, ContactForceStepRun):
        t, sc = run.result.log.t, run.scenario
        last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
        cells += [
            f"{run.estimate_error():.2f}",
            f"{np.linalg.norm(run.plan.J_n):.4f}",
            f"{float(run.residual[last].mean()):.3f}",
            "+".join(robot.joint_names[i] for i in run.joints),
            f"{run.posture_error:.4f}",
        ]
    failed = not (sim_ok and lin.stable and lin.valid and np.isfinite(run.metrics.settling_time))
    # the simulator does not stop a joint at its URDF limits: a run that left them fails
    left = cast(list[dict[str, object]], run.result.meta.get("joint_limits_left") or [])
    failed = failed or bool(left)
    note = describe_excursions(left)
    if isinstance(run, ForceStepRun):
        j, sc = run.scenario.joint, run.scenario
        t = run.result.log.t
        truth = run.result.log.truth
        assert truth is not None
        last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
        sim_sigma = float(np.std(truth.tau_ext[last, j]))
        lin_sigma = lin.noise_rms(j)
        note += ("\n" if note else "") + (
            f"sensor noise and encoder quantisation through the linearised loop: σ(τ_ext) = "
            f"{lin_sigma:.4f} N·m ({100 * lin_sigma / abs(sc.step):.2f} % of the step, the "
            f"design's bound {NOISE_BOUND * 100:g} %); simulated σ over the last 0.5 s of the hold "
            f"{sim_sigma:.4f} N·m (the linearisation takes the quantisers as white noise and "
            "leaves Coulomb friction out)"
        )
        delivered = float(lin.step_response(j, 2.0)[-1]) if lin.valid and lin.stable else 1.0
        if abs(delivered - 1.0) > 0.01:
            note += (
                f"\nthe linearised loop delivers {100 * delivered:.1f} % of the step at steady "
                "state: the loop settles where its own τ̂_ext meets τ_d, and the controllers' "
                "model differs from the simulated plant (above)"
            )
        held = [h for h in held_deflections(run, plant) if abs(h.moved) >= 1e-4][:3]
        if held:
            note += (
                "\nthe held joints under the step's load (static: the motor PD K_p in series "
                "with the spring, Δq = -Δτ_sp (1/K_p + 1/K), ± 2 f_c/K_p that the motor's "
                "friction can hold before and after): "
                + "; ".join(
                    f"{robot.joint_names[h.joint]} moved {h.moved:+.4f} rad (Δτ_sp "
                    f"{h.spring_torque_change:+.3g} N·m, K_p {h.kp:.3g}, K "
                    f"{plant.K[h.joint]:.3g} N·m/rad: {h.predicted:+.4f} ± {h.friction_band:.4f} "
                    "predicted)"
                    for h in held
                )
            )
        if noisy:
            note += (
                f"\nsimulated 'noise': the residual oscillation {run.metrics.oscillation:.4f} N·m "
                f"is over the instability criterion ({UNSTABLE_OSCILLATION * 100:g} % of the "
                f"step) but within {NOISE_PEAK:g} σ of the sensor-driven σ the linearised loop "
                "predicts: the sensors' noise, not a growing mode"
            )
    return "| " + " | ".join(cells) + " |", run, failed, note


def _poles(
    robot: SeaRobot, plant: SeaRobot, args: argparse.Namespace, base: dict[str, Any]
) -> tuple[float, ...]:
    if args.poles is not None:
        rr.design(robot.K, np.ones(robot.n), np.ones(robot.n), tuple(args.poles))  # bound check
        return tuple(args.poles)
    contact_kw: dict[str, Any] = {}
    joints = _contact_joints(args)
    if joints is not None:  # the multi-joint contact loop is designed on its own linearisation
        contact_kw = {
            "contact_joints": joints, "joint_ratio": args.contact_joint_ratio,
            "jacobian": args.contact_jacobian,
        }  # fmt: skip
    design = design_poles(robot, settings=ForceControlSettings(**base), plant=plant, **contact_kw)
    print("design:", design.describe(robot.joint_names), flush=True)
    if design.poles is None:
        raise InputError(
            f"{robot.config.name}: no pole location on {POLE_LADDER} gives a stable linearised "
            "loop; give --poles to force one"
        )
    return design.poles


def _finite(x: Any) -> Any:
    """Metrics for the JSON side file: non-finite floats become None."""
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def cmd_control(args: argparse.Namespace) -> int:
    _contact_joints(args)  # --contact-joints only with the contact scenario
    robot = SeaRobot.from_yaml(args.config)  # the controllers' model: calibrated
    plant = SeaRobot.from_yaml(args.plant or args.config, calibrated=False)  # the simulated one
    check_outputs([("--out", args.out)], [], robots=[robot, plant], force=args.force)
    if robot.calibration is not None:
        print(robot.calibration.describe())
    differences = model_differences(robot, plant)
    if differences:
        print(
            "the controllers' model differs from the simulated plant (the design and the "
            'linearisation use both; docs/control.md, "A model that differs from the plant"): '
            + "; ".join(differences)
        )
    base: dict[str, Any] = {
        "dob": not args.no_dob,
        "force_velocity_cutoff": args.force_velocity_cutoff,
        "coupling_in_disturbance": args.coupling_in_disturbance,
    }
    contact = args.scenario == "force-step-contact"
    if not contact:  # the step's torque against the joint's limit, before any design
        force_step_scenario(
            plant, step=5.0 if args.step is None else args.step,
            preload=0.5 if args.preload is None else args.preload,
        )  # fmt: skip
    base["poles"] = _poles(robot, plant, args, base)
    if contact:
        plan = plan_contact_force(robot, step=args.step, preload=args.preload)
        what = (
            f"contact-force step {plan.step:.4g} N from {plan.preload:.4g} N at "
            f"'{robot.contact_names[plan.contact]}' (joint {robot.joint_names[plan.joint]}: "
            f"{plan.torque_step:.4g} N·m from {plan.torque_preload:.4g} N·m), metrics on the "
            "true normal force"
        )
        if _contact_joints(args) is not None:
            what += (
                f"; force joints '{args.contact_joints}' (ratio {args.contact_joint_ratio:g}), "
                f"J_n at the {args.contact_jacobian} pose, posture held on the null space"
            )
    else:
        what = (
            f"force step {5.0 if args.step is None else args.step} N·m from "
            f"{0.5 if args.preload is None else args.preload} N·m, metrics on the true τ_ext"
        )
    print(f"{robot.config.name}: {what}, poles {list(base['poles'])} × ω_link", flush=True)
    if args.table:
        print(_header(contact))
        failed = []
        for label, overrides, kw in TABLE_CASES:
            s = ForceControlSettings(**{**base, **overrides})
            row, case_run, bad, _ = _case(robot, plant, label, s, kw, args)
            print(row, flush=True)
            left = cast(list[dict[str, object]], case_run.result.meta.get("joint_limits_left"))
            if left:
                print(describe_excursions(left), flush=True)
            if bad and s.kind == "rr+comp":
                failed.append(label)
        if failed:
            print(f"FAILED: unstable or not settled: {', '.join(failed)}")
            return 1
        return 0
    if args.figure:
        if contact:
            raise InputError("--figure draws the torque step: use it with --scenario force-step")
        require_viz("--figure")
        return _figure(robot, plant, args, base)
    settings = ForceControlSettings(kind=args.controller, J_link_scale=args.J_link_scale, **base)
    kw = {
        "env_scale": args.env_scale,
        "friction_scale": args.friction_scale,
        "noise_scale": args.noise_scale,
    }
    label = f"{args.controller}" + ("" if settings.dob else " no DOB")
    print(_header(contact))
    row, run, bad, note = _case(robot, plant, label, settings, kw, args)
    print(row)
    if note:
        print(note)
    if args.out:
        metrics = {k: _finite(v) for k, v in run.metrics.as_dict().items()}
        meta = {**run.result.meta, "metrics": metrics, "failed": bad}
        if isinstance(run, ForceStepRun):
            meta["held_deflection_rad"] = {
                robot.joint_names[h.joint]: dataclasses.asdict(h)
                for h in held_deflections(run, plant)
            }
        path = write_log(args.out, run.result.log, meta=meta)
        print(f"wrote {path}")
    left = cast(list[dict[str, object]], run.result.meta.get("joint_limits_left"))
    if left:
        print(
            "FAILED: "
            + ", ".join(str(e["joint"]) for e in left)
            + " left the URDF limits (above); the simulator does not stop a joint there, a "
            "real robot would hit its end stop"
        )
    if bad:
        m = run.metrics
        print(
            f"FAILED: the step is unstable or did not settle within 2 % (settling "
            f"{m.settling_time} s, steady-state error {m.steady_state_error:.2f} %, residual "
            f"oscillation {m.oscillation:.3g} {'N' if contact else 'N·m'}); "
            + ("the log is written for inspection" if args.out else "--out LOG.csv writes its log")
        )
        return 1
    m = run.metrics
    if settings.kind == "rr+comp" and not (
        m.overshoot <= RR_COMP_MAX_OVERSHOOT
        and m.steady_state_error <= RR_COMP_MAX_STEADY_STATE_ERROR
    ):
        bars = [
            ("overshoot", m.overshoot, RR_COMP_MAX_OVERSHOOT),
            ("steady-state error", m.steady_state_error, RR_COMP_MAX_STEADY_STATE_ERROR),
        ]
        missed = [f"{name} {v:.2f} % (max {b:g})" for name, v, b in bars if not v <= b]
        met = [f"{name} {v:.2f} % (max {b:g})" for name, v, b in bars if v <= b]
        print(
            f"FAILED: rr+comp missed the step's bars: {', '.join(missed)}"
            + (f"; within its bar: {', '.join(met)}" if met else "")
        )
        return 1
    return 0


def _figure(
    robot: SeaRobot, plant: SeaRobot, args: argparse.Namespace, base: dict[str, Any]
) -> int:
    """Figure 18: the same force step under pd, rr and rr+comp, against the reference."""
    runs = compare_controllers(
        robot, CONTROLLER_KINDS, plant=plant, J_link_scale=args.J_link_scale,
        env_scale=args.env_scale,
        friction_scale=args.friction_scale, step=5.0 if args.step is None else args.step,
        preload=0.5 if args.preload is None else args.preload, seed=args.seed, **base,
    )  # fmt: skip
    names = ["case"] + [h for h, _, _ in COLUMNS]
    print("| " + " | ".join(names) + " |\n|" + "---|" * len(names))
    for kind, run in runs.items():
        m = run.metrics.as_dict()
        print("| " + " | ".join([kind] + [fmt.format(m[key]) for _, key, fmt in COLUMNS]) + " |")
    from sea_multilink.viz.plots import plot_force_steps, save_figure

    for path in save_figure(plot_force_steps(*force_step_series(runs)), args.figure):
        print(f"wrote {path}")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``control`` subcommand to ``sea-multilink``'s subparsers."""
    p = subparsers.add_parser("control", help="closed-loop force control on the simulator")
    p.add_argument("config", help="robot YAML or bundled name")
    p.add_argument(
        "--scenario", choices=["force-step", "force-step-contact"], default="force-step",
        help="force-step: a torque step on the force joint; force-step-contact: a step of the "
        "normal force at the contact point (through the contact Jacobian)",
    )  # fmt: skip
    p.add_argument("--controller", choices=CONTROLLER_KINDS, default="rr+comp")
    p.add_argument("--env-scale", type=float, default=1.0, help="true / design K_env")
    p.add_argument("--friction-scale", type=float, default=1.0, help="true / nominal f_v, f_c")
    p.add_argument(
        "--J-link-scale", type=float, default=1.0, help="design / model J_link (inertia error)"
    )
    p.add_argument(
        "--poles", type=float, nargs=4, default=None, metavar="P",
        help="the four closed-loop poles in units of -ω_link (default: the fastest of "
        f"{list(POLE_LADDER)} whose linearised loop is stable, docs/control.md; the paper's "
        "1 1 1 1 is Eq. 29; equal poles must exceed 1/√6 ≈ 0.408)",
    )  # fmt: skip
    p.add_argument("--noise-scale", type=float, default=1.0, help="true / nominal sensor noise")
    p.add_argument("--no-dob", action="store_true", help="nominal friction model, no DOB")
    p.add_argument(
        "--force-velocity-cutoff", type=float, default=200.0, metavar="HZ",
        help="low-pass cutoff of the force loop's motor velocity estimate (default 200 Hz; "
        "60 Hz reproduces arm3's instability, docs/control.md)",
    )  # fmt: skip
    p.add_argument(
        "--coupling-in-disturbance", action="store_true",
        help="the former compensation: the inertial coupling Σ_(i≠j) M_ji q̈_i left in τ_dis "
        "(the Z1 unstable at the paper's poles, docs/control.md)",
    )  # fmt: skip
    p.add_argument(
        "--figure", type=Path, default=None, metavar="STEM",
        help="run pd, rr and rr+comp on the same step and write Figure 18 as STEM.png/.pdf",
    )  # fmt: skip
    p.add_argument(
        "--step", type=float, default=None,
        help="step: torque [N·m] (default 5), or normal force [N] for force-step-contact "
        "(default: the force giving 5 N·m on the force joint)",
    )  # fmt: skip
    p.add_argument(
        "--preload", type=float, default=None,
        help="before the step: torque [N·m] (default 0.5), or normal force [N] (default: the "
        "force giving 0.5 N·m)",
    )  # fmt: skip
    p.add_argument(
        "--contact-joints", default=SINGLE, metavar="WHICH",
        help="force-step-contact: which joints regulate the force (docs/control.md): "
        f"'{SINGLE}' (default) the one that best moves the point, the others held; "
        f"'{FORCE_JOINT_RULES[0]}' those with |J_n,j| >= --contact-joint-ratio x max |J_n|; "
        f"'{FORCE_JOINT_RULES[1]}' every joint that moves the point; or joint names, "
        "comma-separated; several force joints hold their posture on the null space of J_n",
    )  # fmt: skip
    p.add_argument(
        "--contact-joint-ratio", type=float, default=AUTO_RATIO, metavar="R",
        help=f"the 'auto' rule's R (default {AUTO_RATIO})",
    )  # fmt: skip
    p.add_argument(
        "--contact-jacobian", choices=JACOBIAN_POSES, default="estimated",
        help="several force joints: J_n of τ_d = -J_n f_d at the estimated pose q̂, every tick "
        "(default), or at the planned one (docs/control.md)",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=None)
    p.add_argument(
        "--plant", default=None, metavar="CONFIG",
        help="the simulated robot (default: CONFIG's nominal values; the controllers use "
        "CONFIG with its calibration applied)",
    )  # fmt: skip
    p.add_argument("--out", default=None, help="log CSV to write (with its .meta.json)")
    p.add_argument("--table", action="store_true", help="print the robustness table")
    add_force(p, "the log and its side file")
    p.set_defaults(func=cmd_control)
