"""The ``rig`` and ``rig-sim`` subcommands (docs/rig.md); ``register(sub)`` adds them to the
main parser (sea_multilink/cli/__init__.py).

    sea-multilink rig run ROBOT --driver udp://127.0.0.1:N|sim --experiment NAME --out LOG.csv
        [--fast] [--spin S] [--rt-priority P] [--cpus 0,1] [--watchdog S] [--torque-limit X]
        [--bind HOST:PORT] [--no-estimator] [--duration S] [--on-sensor-fault stop|warn]
        [--encoder-gap TICKS]
    sea-multilink rig-sim ROBOT --port N [--host H] [--allow H] [--experiment NAME]
        [--seed N] [--command-timeout S] [--idle-timeout S]

Exit status of ``rig run``: 0 when the experiment completed, 1 when a guard, the watchdog or
a sensor fault stopped it (or it completed with a sensor fault), 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys

from sea_multilink.cli.guards import check_outputs
from sea_multilink.errors import InputError
from sea_multilink.experiments.plans import EXPERIMENTS, plan
from sea_multilink.motion.collisions import check_plan
from sea_multilink.motion.scenario import home_pose
from sea_multilink.rig.driver import DeviceDescription, Driver
from sea_multilink.rig.runner import (
    COMPLETED,
    RunnerSettings,
    refuse_earlier_run,
    run_experiment,
    run_files,
)
from sea_multilink.rig.safety import ENCODER_GAP_TICKS
from sea_multilink.rig.sim_driver import SimDriver
from sea_multilink.rig.sim_server import SimServer
from sea_multilink.rig.timing import realtime_setup
from sea_multilink.rig.udp_driver import UdpDriver
from sea_multilink.robot import SeaRobot


def _cpus(text: str) -> frozenset[int]:
    try:
        return frozenset(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--cpus wants e.g. 0,1; got {text!r}") from None


def cmd_rig_run(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)  # the controller's and estimator's model: calibrated
    # before the device is touched: the files can be written and replace no input, no earlier run
    # (an earlier run's files: refused below by refuse_earlier_run, which lists them all)
    check_outputs([("--out", f) for f in run_files(args.out)], [], robots=[robot], force=True)
    if not args.force:
        refuse_earlier_run(args.out)
    # the simulated device runs the config's nominal values: the force loop is designed
    # against them, as `control` designs it (a real device: against the calibrated model)
    plant = SeaRobot.from_yaml(args.config, calibrated=False) if args.driver == "sim" else None
    experiment = plan(robot, args.experiment, plant=plant)
    if "pole_design" in experiment.info:
        print(f"pole design {experiment.info['pole_design']}")
    if experiment.reference is not None:
        hit, line = check_plan(
            robot, experiment.reference, experiment.duration, home_pose(robot), args.experiment
        )
        if hit is None:
            print(line)
        elif plant is None and not args.allow_collisions:  # a real device: refuse
            raise InputError(
                f"{line}; the runner does not start it (--allow-collisions if the URDF's "
                "collision geometry is wrong)"
            )
        else:
            print(f"sea-multilink rig: WARNING: {line}", file=sys.stderr)
    driver: Driver
    if plant is not None:
        driver = SimDriver(plant, experiment.q0, contacts=experiment.contacts, seed=args.seed)
    elif args.driver.startswith("udp://"):
        driver = UdpDriver(DeviceDescription.of(robot), args.driver, bind=args.bind)
    else:
        raise InputError(f"--driver {args.driver!r}: give udp://HOST:PORT or sim")
    settings = RunnerSettings(
        realtime=not args.fast,
        spin=args.spin,
        priority=args.rt_priority,
        cpus=args.cpus,
        watchdog=args.watchdog,
        torque_limit=tuple(args.torque_limit) if args.torque_limit else None,
        estimator=not args.no_estimator,
        max_duration=args.duration,
        replace=args.force,
        encoder_gap_ticks=args.encoder_gap,
        on_sensor_fault=args.on_sensor_fault,
        report=lambda msg: print(f"sea-multilink rig: WARNING: {msg}", file=sys.stderr, flush=True),
    )
    if not experiment.contacts:
        print(f"{args.experiment}: runs without the plates (remove them on a real rig)")
    run = run_experiment(robot, driver, experiment, args.out, settings)
    for note in run.notes:
        print(note)
    t = run.timing_summary
    print(f"{run.ticks} ticks; stop: {run.stop_reason}")
    print(f"log: {run.log} (timing: {run.timing}; estimates: {run.estimates})")
    if "jitter_percentiles_s" in t:
        jp, cp = t["jitter_percentiles_s"], t["compute_percentiles_s"]
        print(
            "period jitter |T - Ts| p50/p99/max: "
            f"{jp['50'] * 1e6:.0f} / {jp['99'] * 1e6:.0f} / {t['jitter_max_s'] * 1e6:.0f} µs; "
            f"compute p50/p99: {cp['50'] * 1e6:.0f} / {cp['99'] * 1e6:.0f} µs "
            f"(CPU time p50 {t['cpu_percentiles_s']['50'] * 1e6:.0f} µs)"
        )
    first = run.deadline_miss_ticks[:10]
    print(
        f"deadline misses: {t['deadline_misses']} ({t['misses_per_10000']:.1f} per 10 000 ticks)"
        + (f", first at ticks {first}" if first else "")
    )
    print("driver: " + ", ".join(f"{k} {v}" for k, v in run.counters.items() if v))
    if run.ticks and t["deadline_misses"] > 0.01 * run.ticks:
        print(
            f"sea-multilink rig: WARNING: {t['deadline_misses']} of {run.ticks} ticks missed "
            f"their deadline: this loop did not keep Ts = {robot.config.Ts * 1e3:g} ms on this "
            "machine (timing per tick in the timing file; docs/rig.md)",
            file=sys.stderr,
        )
    for u in run.unhealthy:
        print(
            f"sea-multilink rig: WARNING: sensor health: joint {u.name}: {u.t0:.3f}-{u.t1:.3f} s, "
            f"NIS median {u.median:.3g} (largest 1 s median {u.peak:.3g}; working sensors stay "
            "below 34 on the bundled robots): a sensor reads something other than the config "
            f"describes; `sea-multilink estimate {args.config} {run.log}` names it",
            file=sys.stderr,
        )
    if run.stop_reason == COMPLETED:
        return 1 if run.unhealthy or run.sensor_faults else 0
    print(f"sea-multilink rig: STOPPED: {run.stop_reason}", file=sys.stderr)
    return 130 if run.stop_reason.startswith("interrupted") else 1


def cmd_rig_sim(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config, calibrated=False)  # the plant: nominal values
    q0, contacts = None, not args.no_contacts
    if args.experiment is not None:  # the operator placed the rig where the runner will want it
        experiment = plan(SeaRobot.from_yaml(args.config), args.experiment)
        q0, contacts = experiment.q0, experiment.contacts and contacts
    server = SimServer(
        robot, q0=q0, contacts=contacts, seed=args.seed, host=args.host, port=args.port,
        allow=args.allow, command_timeout=args.command_timeout, idle_timeout=args.idle_timeout,
    )  # fmt: skip
    for note in realtime_setup(None, set(args.cpus) if args.cpus else None):
        print(f"rig-sim: {note}", file=sys.stderr)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        print(f"rig-sim: stopped ({server.counts})", file=sys.stderr)
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``rig`` (with ``run``) and ``rig-sim`` to the CLI's subparsers."""
    rig = sub.add_parser("rig", help="run an experiment on a rig through a driver")
    rsub = rig.add_subparsers(dest="rig_command", required=True)
    run = rsub.add_parser("run", help="run an experiment's controller and the estimator at Ts")
    run.add_argument("config", help="robot YAML or bundled name")
    run.add_argument("--driver", required=True, help="udp://HOST:PORT, or sim (in-process)")
    run.add_argument("--experiment", choices=EXPERIMENTS, required=True)
    run.add_argument("--out", required=True, help="log CSV to write")
    run.add_argument("--duration", type=float, default=None, help="stop earlier [s]")
    run.add_argument("--fast", action="store_true", help="no deadlines: as fast as the device")
    run.add_argument("--spin", type=float, default=0.0, help="busy-wait before a deadline [s]")
    run.add_argument("--rt-priority", type=int, default=None, help="ask for SCHED_FIFO P")
    run.add_argument("--cpus", type=_cpus, default=None, help="CPU affinity, e.g. 1")
    run.add_argument("--watchdog", type=float, default=0.1, help="[s] without a measurement")
    run.add_argument("--torque-limit", type=float, nargs="+", default=None, help="[N·m]/joint")
    run.add_argument("--bind", default=None, help="local HOST:PORT (default 127.0.0.1:any)")
    run.add_argument("--seed", type=int, default=None, help="noise seed (--driver sim)")
    run.add_argument("--no-estimator", action="store_true", help="controller only")
    run.add_argument(
        "--on-sensor-fault", choices=("stop", "warn"), default="stop",
        help="a sensor the estimator's NIS finds faulty during the run: stop it (default) or warn",
    )  # fmt: skip
    run.add_argument(
        "--encoder-gap", type=int, default=ENCODER_GAP_TICKS, metavar="TICKS",
        help=f"stop when an encoder misses more samples in a row (default {ENCODER_GAP_TICKS})",
    )  # fmt: skip
    run.add_argument(
        "--force", action="store_true", help="replace the files of an earlier run at --out"
    )
    run.add_argument(
        "--allow-collisions", action="store_true",
        help="run a plan that collides with the URDF's collision geometry (a device refuses it)",
    )  # fmt: skip
    run.set_defaults(func=cmd_rig_run)

    sim = sub.add_parser("rig-sim", help="serve the simulator over the rig's UDP protocol")
    sim.add_argument("config", help="robot YAML or bundled name")
    sim.add_argument("--port", type=int, required=True, help="UDP port (0: any free one)")
    sim.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    sim.add_argument("--allow", default="127.0.0.1", help="host a start is accepted from")
    sim.add_argument("--experiment", choices=EXPERIMENTS, default=None,
                     help="start at this experiment's pose, plates as it needs")  # fmt: skip
    sim.add_argument("--no-contacts", action="store_true", help="plates removed")
    sim.add_argument("--seed", type=int, default=None)
    sim.add_argument("--command-timeout", type=float, default=0.02, help="[s] before holding")
    sim.add_argument("--idle-timeout", type=float, default=2.0, help="[s] to end a session")
    sim.add_argument("--cpus", type=_cpus, default=None,
                     help="CPU affinity, e.g. 0 (away from the runner's CPU)")  # fmt: skip
    sim.set_defaults(func=cmd_rig_sim)
