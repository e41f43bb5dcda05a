"""CSV streamed to disk one complete row per tick, renamed onto its target at the end.

While a run goes on, its rows are in ``<stem>.partial<suffix>`` next to the target. Each row
is one ``os.write`` of a whole line (no user-space buffer), so a crash of the process leaves
the file readable up to the last complete tick (the kernel's page cache keeps what was
written; :meth:`StreamingCsv.finish` also fsyncs against power loss). :meth:`finish` renames
the partial file onto the target atomically (``os.replace``, then the directory fsynced);
until then an existing target is untouched. Floats as ``repr`` (exact round trip), NaN as an
empty cell, as :func:`sea_multilink.log.write_log` writes them.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sea_multilink.io_utils import _fsync_dir


def partial_path(target: str | Path) -> Path:
    """Where a streamed file lives until it is finished: ``run.csv`` -> ``run.partial.csv``."""
    p = Path(target)
    return p.with_name(f"{p.stem}.partial{p.suffix}")


def _cell(x: float) -> str:
    return "" if x != x else repr(x)


class StreamingCsv:
    """A CSV file written row by row.

    Args:
        target: the final path (its directory is created).
        header: the column names.
    """

    def __init__(self, target: str | Path, header: Sequence[str]):
        self.target = Path(target)
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.path = partial_path(self.target)
        self.n_cols = len(header)
        self.rows = 0
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        os.write(self._fd, (",".join(header) + "\n").encode())

    def write_row(self, row: NDArray[np.float64]) -> None:
        """Append one row (n_cols values; NaN is an empty cell)."""
        assert self._fd is not None and row.size == self.n_cols
        os.write(self._fd, (",".join(map(_cell, row.tolist())) + "\n").encode())
        self.rows += 1

    def finish(self) -> Path:
        """fsync, close and rename onto the target (idempotent); returns the target."""
        if self._fd is not None:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = None
            os.replace(self.path, self.target)
            _fsync_dir(self.target.parent)
        return self.target
