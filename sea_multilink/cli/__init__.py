"""The ``sea-multilink`` command line: one module per command group, each with ``register(sub)``.

The commands parse their arguments, call the library and print; the library has no argparse.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence

from sea_multilink.cli import (
    control,
    estimate,
    identification,
    rig,
    robot,
    ros_import,
    run,
    simulate,
    view,
)
from sea_multilink.compiled import CACHE_DIR, kernels_cached
from sea_multilink.config import bundled_names
from sea_multilink.errors import SeaError

DESCRIPTION = f"""\
Robots whose joints are series elastic actuators: simulate them, estimate their joint states
and external torques from encoders and link accelerometers (EKF + DE, MOB, RTOB), identify
their dynamics, calibrate their accelerometers, close force loops and look at the results.
Every command takes a robot config (a YAML file, or a bundled name: {", ".join(bundled_names())}).\
"""

#: Commands that run the simulator or the estimator (numba compiles their kernels on first use).
COMPILING = frozenset(
    {"run", "simulate", "estimate", "control", "identify", "calibrate", "excite", "rig", "rig-sim"}
)

#: The command groups, in the order ``--help`` lists them.
GROUPS = (run, simulate, estimate, view, control, identification, ros_import, rig, robot)


def compile_notice() -> str | None:
    """A one-line notice naming the kernels (the estimator's, the sensor model's, the
    simulator's) not compiled yet: each set compiles once per install, on the first command
    that uses it (a `simulate` then an `estimate` each compile their own)."""
    from sea_multilink.estimation import kernels as est
    from sea_multilink.sensors import kernels as sensors
    from sea_multilink.sim import kernels as sim

    missing = [
        what
        for what, m in (("estimator's", est), ("sensor model's", sensors), ("simulator's", sim))
        if not kernels_cached(m)
    ]
    if not missing:
        return None
    return (
        f"compiling the {', '.join(missing)} kernels, once per install (about 30 s in all; "
        f"cached in {CACHE_DIR})"
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sea-multilink",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in GROUPS:
        group.register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sea-multilink`` and ``python -m sea_multilink``."""
    args = build_parser().parse_args(argv)
    notice = compile_notice() if args.command in COMPILING else None
    if notice:
        print(f"sea-multilink: {notice}", file=sys.stderr, flush=True)
    try:
        return int(args.func(args))
    except SeaError as e:
        print(f"sea-multilink: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Files are written atomically: an interrupted command leaves no partial output.
        print("sea-multilink: interrupted (no partial output written)", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of the output left (``... | head``): stop quietly, as shell tools do
        # (128 + SIGPIPE); stdout goes to /dev/null so that the exit's flush does not fail too
        with contextlib.suppress(OSError, ValueError, AttributeError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    raise SystemExit(main())
