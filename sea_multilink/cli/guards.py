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

from sea_multilink.errors import OutputError
from sea_multilink.inputs.gating import DEFAULT_MAX_GATED
from sea_multilink.inputs.units import check_units
from sea_multilink.log import SeaLog, meta_path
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


#: Suffixes of the YAML inputs (configs, mappings), which have no metadata side file.
YAML = (".yaml", ".yml")


def check_outputs(
    outputs: Iterable[tuple[str, str | Path | None]],
    inputs: Iterable[str | Path | None],
) -> None:
    """Refuse, before any work, an output that would replace an input, and one that cannot
    be written.

    Args:
        outputs: (option name, path) of each file the command will write (None: not asked).
            A CSV output (a log or an estimates file) is checked with its side file.
        inputs: the files or directories (a rosbag2 bag) it reads, with their side files;
            None and bundled robot names are skipped.

    Raises:
        OutputError: an output is an input (the same path, or a hard or symbolic link to it)
            or inside an input directory; a directory; under a path that is not a directory;
            in a directory that cannot be written; an existing read-only file. Missing
            directories are fine: the writers (io_utils) create them.
    """
    ins = [Path(p) for p in inputs if p is not None]
    # a log's side file (run.csv -> run.meta.json); a YAML config or mapping has none, so
    # `simulate arm.yaml --out arm.csv` (side file arm.meta.json) is not refused
    ins += [meta_path(p) for p in ins if not p.is_dir() and p.suffix.lower() not in YAML]
    for option, out in outputs:
        if out is None:
            continue
        p = Path(out)
        for path in (p, meta_path(p)) if p.suffix.lower() == ".csv" else (p,):
            _check_output(option, path, ins)


def _check_output(option: str, p: Path, ins: list[Path]) -> None:
    for i in ins:
        if _same(p, i) or (i.is_dir() and p.resolve().is_relative_to(i.resolve())):
            raise OutputError(
                f"{option} {p} is an input of this command ({i}); writing it would replace "
                "the input: outputs never replace inputs, choose another path"
            )
    if p.is_dir():
        raise OutputError(f"{option} {p} is a directory; give a file path")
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
