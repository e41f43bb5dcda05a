"""Checks every command makes before it computes: outputs that would replace an input, an
existing file (without ``--force``) or cannot be written, numbers that are not finite, logs with
unit mistakes or impossible samples.

A failing check raises the project's error (exit 2) before minutes of computation are spent.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Iterable
from pathlib import Path

from sea_multilink.errors import OutputError
from sea_multilink.inputs.gating import DEFAULT_MAX_GATED
from sea_multilink.inputs.units import check_units
from sea_multilink.log import DEFAULT_TS_TOLERANCE, SeaLog, meta_path, read_meta
from sea_multilink.robot import SeaRobot

#: Exit code of a run whose result does not count (too many gated samples): 1.
EXIT_NOT_A_RESULT = 1


def _same(a: Path, b: Path) -> bool:
    """The same file: one path, or two names of one inode (a hard link, a symlink)."""
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _probe(directory: Path) -> None:
    """Create (O_EXCL) and remove a hidden file in ``directory``: proof that it can be
    written (``os.access`` says yes to root on a read-only mount)."""
    probe = directory / f".sea-multilink.{os.getpid()}.probe"
    os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    probe.unlink()


#: Suffixes of the outputs written with a metadata side file (logs, estimates).
WITH_SIDE_FILE = (".csv", ".npz")


def robot_inputs(*robots: SeaRobot | None) -> list[Path]:
    """The files each loaded robot was read from: its config (a bundled one too), its URDF and
    the calibration result files applied to it (none when loaded with ``calibrated=False``).
    The URDF's meshes are not listed (an output named like a mesh is not refused)."""
    files: list[Path] = []
    for robot in robots:
        if robot is None:
            continue
        if robot.config.path is not None:
            files.append(Path(robot.config.path))
        files.append(Path(robot.urdf_path))
        if robot.calibration is not None:
            files += [Path(f) for f in robot.calibration.files]
    return files


def add_force(p: argparse.ArgumentParser, what: str = "the output files") -> None:
    """``--force``: replace existing outputs (refused without it, before any work)."""
    p.add_argument("--force", action="store_true", help=f"overwrite {what} if they exist")


def check_outputs(
    outputs: Iterable[tuple[str, str | Path | None]],
    inputs: Iterable[str | Path | None],
    *,
    robots: Iterable[SeaRobot | None] = (),
    force: bool,
) -> None:
    """Refuse, before any work, an output that would replace an input or an existing file
    (unless ``force``), and one that cannot be written.

    The one place that knows what a command reads: ``inputs`` plus, for each loaded robot,
    :func:`robot_inputs` (its config, URDF and calibration files), each log with its side file.

    Args:
        outputs: (option name, path) of each file the command will write (None: not asked).
            A CSV or NPZ output (a log, an estimates file) is checked with its side file.
        inputs: the files or directories (a rosbag2 bag) it reads besides the robots' files
            (logs, mappings, plants); None and bundled robot names are skipped.
        robots: the robots the command loaded (as loaded: calibrated or not).
        force: True when ``--force`` was given: an existing output may be replaced (never an
            input).

    Raises:
        OutputError: an output is an input (the same path, or a hard or symbolic link to it)
            or inside an input directory; exists (without ``force``); is a directory; is under
            a path that is not a directory; in a directory that cannot be written; an existing
            read-only file. A missing directory is created by the writers (io_utils), as
            every command and the docs' ``--out runs/...`` expect; it is said on stdout, once
            per directory (``estimate --out nodir/e.csv`` made it without a word).
    """
    ins = [Path(p) for p in inputs if p is not None] + robot_inputs(*robots)
    # a log's side file (run.csv -> run.meta.json); a YAML config or mapping, a URDF, a
    # recording have none, so `simulate arm.yaml --out arm.csv` (side file arm.meta.json) next
    # to arm.yaml or arm.urdf is not refused
    ins += [meta_path(p) for p in ins if p.suffix.lower() in WITH_SIDE_FILE and not p.is_dir()]
    missing: list[Path] = []
    for option, out in outputs:
        if out is None:
            continue
        p = Path(out)
        for path in (p, meta_path(p)) if p.suffix.lower() in WITH_SIDE_FILE else (p,):
            _check_output(option, path, ins, force)
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.exists() and parent not in missing:
            missing.append(parent)
            print(f"{option} {p}: the directory {parent} does not exist; it is created")


def _check_output(option: str, p: Path, ins: list[Path], force: bool) -> None:
    for i in ins:
        if _same(p, i) or (i.is_dir() and p.resolve().is_relative_to(i.resolve())):
            raise OutputError(
                f"{option} {p} is an input of this command ({i}); writing it would replace "
                "the input: outputs never replace inputs, choose another path"
            )
    if p.is_dir():
        raise OutputError(f"{option} {p} is a directory; give a file path")
    if p.parent.exists() and not p.parent.is_dir():
        raise OutputError(f"{option} {p}: {p.parent} is not a directory")
    if (p.exists() or p.is_symlink()) and not force:
        raise OutputError(
            f"{option} {p} exists; outputs never overwrite a file unasked: choose another "
            "path, or give --force to overwrite it"
        )
    parent = p.parent if str(p.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{option} {p}: {parent} is not a directory")
    try:
        _probe(parent)
    except OSError as e:
        raise OutputError(
            f"{option} {p}: the directory {parent} is not writable ({e.strerror or e})"
        ) from None
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{option} {p}: the file exists and is not writable")


def require_suffix(option: str, path: str | Path, allowed: Iterable[str]) -> None:
    """Refuse an output path whose suffix is not one of ``allowed`` (e.g. ``(".csv", ".npz")``)."""
    allowed = tuple(allowed)
    if Path(path).suffix.lower() not in allowed:
        raise OutputError(
            f"{option} {path}: the suffix {Path(path).suffix or '(none)'!r} is not allowed; "
            f"give a file ending in {' or '.join(allowed)}"
        )


def config_ref(config: str | Path) -> str:
    """How a log's metadata records the robot config: a file as its absolute path (so that
    ``report`` finds it from any directory), a bundled name as given."""
    p = Path(config)
    return str(p.resolve()) if p.is_file() else str(config)


def finite_positive(text: str) -> float:
    """argparse type: a finite number > 0 (``nan``, ``inf`` and 0 are refused)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return x


def non_negative_int(text: str) -> int:
    """argparse type: a whole number >= 0."""
    try:
        x = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if x < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text}")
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


def ts_tolerance(text: str) -> float:
    """argparse type of ``--ts-tolerance``: a fraction of Ts in (0, 0.5) (from 0.5 on, a
    spacing no longer rounds to one whole number of ticks)."""
    x = finite_positive(text)
    if not x < 0.5:
        raise argparse.ArgumentTypeError(f"must be a fraction of Ts in (0, 0.5), got {text}")
    return x


def add_ts_tolerance(p: argparse.ArgumentParser) -> None:
    """``--ts-tolerance``: how far a time stamp may be off its tick (read_log's ts_tolerance)."""
    p.add_argument(
        "--ts-tolerance",
        type=ts_tolerance,
        default=DEFAULT_TS_TOLERANCE,
        metavar="FRACTION",
        help="allowed |Δt - k·Ts| / Ts of each spacing of k ticks (default "
        f"{DEFAULT_TS_TOLERANCE:g}); for a logger whose stamps jitter: each row is still one "
        "tick of Ts to the online estimators (a spacing of k ticks: k - 1 lost ticks); "
        "docs/log-format.md measures what the jitter changes",
    )


def add_log_options(p: argparse.ArgumentParser, gated: bool = False) -> None:
    """``--unwrap``, ``--ts-tolerance`` (and ``--max-gated`` for the estimator)."""
    add_ts_tolerance(p)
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
    """The log after the unit and direction checks (refused, or unwrapped with each wrap
    printed; each joint whose encoder direction could not be tested named); a
    warning when its side file names another robot (a log of tilt3 read with arm3's config
    has the same columns and was estimated without a word)."""
    recorded = (read_meta(file) or {}).get("robot")
    if isinstance(recorded, str) and recorded != robot.config.name:
        print(
            f"warning: {file}: its side file says it was recorded with robot '{recorded}', "
            f"read here with the config of '{robot.config.name}' (same columns; check that "
            "this is the robot the log is from)",
            file=sys.stderr,
        )
    notes: list[str] = []
    out, wraps = check_units(robot, log, str(file), unwrap_jumps=unwrap, notes=notes)
    for note in notes:
        print(f"{file}: {note}")
    for w in wraps:
        print(f"unwrapped: {w}")
    return out
