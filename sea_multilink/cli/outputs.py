"""Output checks made before a command reads or computes anything."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from sea_multilink.errors import OutputError


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _probe(out: Path) -> Path:
    """Create (O_EXCL) a hidden file next to ``out``: proof that its directory is writable."""
    probe = out.with_name(f".{out.name}.{os.getpid()}.probe")
    os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    return probe


def check_output_path(path: str | Path, inputs: Sequence[str | Path] = ()) -> Path:
    """Check, before any work, that ``path`` can be written and replaces none of ``inputs``.

    An input may be a directory (a rosbag2 bag): then no file inside it may be the output. The
    directory of ``path`` must exist; a hidden file is created and removed in it to prove that
    it is writable (``os.access`` says yes to root on a read-only mount).

    Raises:
        OutputError: ``path`` is an input or inside an input directory, is a directory, its
            directory does not exist or cannot be written.
    """
    out = Path(path)
    for given in inputs:
        inp = Path(given)
        if _same_file(out, inp) or (inp.is_dir() and out.resolve().is_relative_to(inp.resolve())):
            raise OutputError(
                f"output {str(out)!r} would replace the input {str(inp)!r}: "
                "outputs never replace inputs; choose another path"
            )
    if out.is_dir():
        raise OutputError(f"output {str(out)!r} is a directory; give a file path")
    parent = out.parent
    if not parent.is_dir():
        raise OutputError(f"output {str(out)!r}: the directory {str(parent)!r} does not exist")
    try:
        probe = _probe(out)
    except OSError as e:
        raise OutputError(
            f"output {str(out)!r} cannot be written: {e.strerror or e} (directory {str(parent)!r})"
        ) from None
    probe.unlink()
    return out
