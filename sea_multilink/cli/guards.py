"""Checks every command makes before it computes: outputs that would replace an input or
cannot be written, numbers that are not finite, logs with unit mistakes or impossible samples.

A failing check raises the project's error (exit 2) before minutes of computation are spent.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Iterable
from pathlib import Path

from sea_multilink.errors import InputError
from sea_multilink.inputs.gating import DEFAULT_MAX_GATED
from sea_multilink.inputs.units import check_units
from sea_multilink.log import SeaLog, meta_path
from sea_multilink.robot import SeaRobot

#: Exit code of a run whose result does not count (too many gated samples): 1.
EXIT_NOT_A_RESULT = 1


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_outputs(
    outputs: Iterable[tuple[str, str | Path | None]],
    inputs: Iterable[str | Path | None],
) -> None:
    """Refuse an output that is one of the inputs (or its side file), and one that cannot be
    written: a directory, a missing or read-only parent directory, a read-only file.

    Args:
        outputs: (option name, path) of each file the command will write (None: not asked).
        inputs: the files it reads (None and bundled robot names are skipped).

    Missing directories are created by the writers (io_utils), so the nearest existing one
    must be a writable directory.
    """
    ins = [Path(p) for p in inputs if p is not None]
    ins += [meta_path(p) for p in ins]
    for option, out in outputs:
        if out is None:
            continue
        p = Path(out)
        for i in ins:
            if _same(p, i) or p.resolve() == i.resolve():
                raise InputError(
                    f"{option} {p} is an input of this command ({i}); writing it would replace "
                    "the input: choose another output path"
                )
        if p.is_dir():
            raise InputError(f"{option} {p} is a directory; give a file path")
        parent = p.parent if str(p.parent) else Path(".")
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise InputError(f"{option} {p}: {parent} is not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise InputError(f"{option} {p}: the directory {parent} is not writable")
        if p.exists() and not os.access(p, os.W_OK):
            raise InputError(f"{option} {p}: the file exists and is not writable")


def finite_positive(text: str) -> float:
    """argparse type: a finite number > 0 (``nan``, ``inf`` and 0 are refused)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return x


def fraction(text: str) -> float:
    """argparse type: a fraction in [0, 1]."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= x <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a fraction in [0, 1], got {text}")
    return x


def add_log_options(p: argparse.ArgumentParser, gated: bool = False) -> None:
    """``--unwrap`` (and ``--max-gated`` for the estimator)."""
    p.add_argument(
        "--unwrap",
        action="store_true",
        help="remove one-tick encoder jumps of ±2π (wraps; each is reported)",
    )
    if gated:
        p.add_argument(
            "--max-gated",
            type=fraction,
            default=DEFAULT_MAX_GATED,
            help="largest fraction of impossible (gated) samples in any column for the run to "
            f"count as a result, exit 0 (default {DEFAULT_MAX_GATED:g})",
        )


def checked_log(robot: SeaRobot, log: SeaLog, file: str | Path, unwrap: bool) -> SeaLog:
    """The log after the unit checks (refused, or unwrapped with each wrap printed)."""
    out, wraps = check_units(robot, log, str(file), unwrap_jumps=unwrap)
    for w in wraps:
        print(f"unwrapped: {w}")
    return out
