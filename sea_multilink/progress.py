"""Progress bars for the command line (tqdm): on a terminal only, off with ``--quiet``."""

from __future__ import annotations

import sys
from collections.abc import Callable

Progress = Callable[[int, int], None]


def progress_bar(enabled: bool, desc: str) -> tuple[Progress | None, Callable[[], None]]:
    """A ``progress(done, total)`` callback drawing a tqdm bar on stderr, and its closer.

    The callback is None (nothing drawn) when ``enabled`` is False or stderr is not a
    terminal, so logs and pipes stay clean."""
    if not enabled or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=0, desc=desc, unit="tick", leave=False)

    def update(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    return update, bar.close
