"""``sea-multilink view``: replay a log in meshcat (docs/viewer.md).

``register(subparsers)`` adds the subcommand to the main parser (sea_multilink/cli/__init__.py).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

from sea_multilink.cli.guards import add_force, add_ts_tolerance, check_outputs
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimates_file import read_estimates
from sea_multilink.estimation.torque_estimators import torque_keys
from sea_multilink.log import read_log, read_meta
from sea_multilink.robot import SeaRobot
from sea_multilink.viz import DEFAULT_FPS, DEFAULT_TIMEOUT, DEFAULT_TORQUE_SCALE, require_viz


def _methods(text: str) -> list[str]:
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in torque_keys()]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {unknown or [text]}; give a comma-separated list of "
            f"{', '.join(torque_keys())}"
        )
    return names


def cmd_view(args: argparse.Namespace) -> int:
    """Replay a log; serve until Ctrl-C (status 0), or save a static page with --save."""
    try:
        return _view(args)
    except KeyboardInterrupt:  # while loading, before serving
        print("interrupted")
        return 130


def _view(args: argparse.Namespace) -> int:
    require_viz("sea-multilink view")
    from sea_multilink.viz.meshcat_viewer import MissingMeshWarning, SeaViewer, open_browser

    robot = SeaRobot.from_yaml(args.config)
    check_outputs(
        [("--save", args.save)], [args.log, args.estimates], robots=[robot], force=args.force
    )
    log = read_log(args.log, robot, ts_tolerance=args.ts_tolerance)
    est = read_estimates(args.estimates, robot.joint_names) if args.estimates else None
    if args.methods is not None and est is None:
        raise InputError("--methods needs --estimates EST.csv (from sea-multilink estimate)")
    methods = args.methods if args.methods is not None else ["de"]
    compare = None if args.compare == "none" else args.compare
    if args.joint is not None and args.joint not in robot.joint_names:
        raise InputError(
            f"--joint {args.joint}: not a joint of the robot {list(robot.joint_names)}"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MissingMeshWarning)  # printed below, one line each
        viewer = SeaViewer(
            robot, port=args.port, torque_scale=args.torque_scale, timeout=args.timeout
        )
    with viewer:
        for missing in viewer.missing_meshes:
            print(f"warning: {missing}", file=sys.stderr)
        if viewer.fallback_links:
            print(
                f"links without visuals, drawn as capsules + inertia ellipsoids: "
                f"{', '.join(viewer.fallback_links)}"
            )
        frames = viewer.animate(log, est, methods, compare=compare, fps=args.fps)
        print(
            f"{frames} frames at {args.fps:g} fps for {log.t[-1] - log.t[0]:.2f} s of log; "
            f"torque arrows {list(viewer.series) or 'none'} at {args.torque_scale:g} N·m per m"
        )
        if args.save:
            meta_joint = (read_meta(args.log) or {}).get("joint")
            joint = args.joint or (
                meta_joint if meta_joint in robot.joint_names else viewer.busiest_joint()
            )
            path = viewer.save(args.save, panel_joint=joint)
            print(
                f"saved {path} (a static page: open it in a browser, no server needed; the "
                f"panel shows joint '{joint}')"
            )
            return 0
        print(f"meshcat: {viewer.url} (web port {viewer.port}, zmq port {viewer.zmq_port})")
        if args.open and not open_browser(viewer.url):
            print("(no browser found: open the URL yourself)")
        try:  # the line inside: a Ctrl-C right after it (as soon as a user sees it) stops
            print("serving; press Ctrl-C to stop", flush=True)
            viewer.serve_forever()
        except KeyboardInterrupt:
            print("stopped")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``view`` subcommand to ``subparsers`` (from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "view",
        help="replay a log in meshcat (robot, accelerometers, plates, torque arrows)",
        description="Replay a log as a meshcat animation: the robot from its URDF, a triad "
        "per accelerometer, the spring plates, and per joint an arrow for the external torque "
        "(truth or reference, and the chosen estimators). Serves until Ctrl-C, or writes a "
        "static page with --save.",
    )
    p.add_argument("config", help="robot YAML or bundled name")
    p.add_argument("log", help="log CSV")
    add_ts_tolerance(p)
    p.add_argument("--estimates", default=None, help="estimates CSV (from estimate)")
    p.add_argument(
        "--methods",
        type=_methods,
        default=None,
        help=f"estimators to draw, comma-separated: {', '.join(torque_keys())} (default: de; "
        "needs --estimates)",
    )
    p.add_argument(
        "--compare",
        choices=["auto", "truth", "ref", "none"],
        default="auto",
        help="reference arrow: the log's ground truth, its torque sensor, or none "
        "(default auto: truth if the log has it, else ref)",
    )
    p.add_argument(
        "--joint",
        default=None,
        help="joint whose τ_ext curves the saved page's panel shows first (default: the "
        "log's pressing joint, else the joint with the largest torque)",
    )
    p.add_argument("--open", action="store_true", help="open a browser where there is one")
    p.add_argument("--save", default=None, metavar="FILE.html", help="write a static page, exit")
    p.add_argument(
        "--port", type=int, default=None, help="web port (default: a free one on 127.0.0.1)"
    )
    p.add_argument("--fps", type=float, default=DEFAULT_FPS, help="animation frames per second")
    p.add_argument(
        "--torque-scale",
        type=float,
        default=DEFAULT_TORQUE_SCALE,
        help=f"N·m of torque per m of arrow (default {DEFAULT_TORQUE_SCALE:g})",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT,
        help=f"[s] for the meshcat server to start (default {DEFAULT_TIMEOUT:g})",
    )
    add_force(p, "the --save page")
    p.set_defaults(func=cmd_view)
