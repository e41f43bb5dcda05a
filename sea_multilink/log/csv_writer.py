"""Writing a log as CSV, atomically (docs/log-format.md)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.errors import InputError
from sea_multilink.io_utils import atomic_write_csv, atomic_write_text
from sea_multilink.log.meta import meta_path, meta_text
from sea_multilink.log.model import SeaLog

__all__ = ["write_log"]


def write_log(path: str | Path, log: SeaLog, meta: Mapping[str, Any] | None = None) -> Path:
    """Write ``log`` to ``path`` as CSV, atomically; returns ``Path(path)``.

    Columns in the order of :func:`columns_for`; ``tau_ext_ref.<joint>`` only for the joints
    whose column holds at least one sample (``log.ref_joints``), so an all-NaN column is not
    written (and an all-NaN ``tau_ext_ref`` reads back as None). Floats are written as their
    ``repr`` (round-trips float64 exactly), NaN as an empty cell, lines end with ``\\n``.

    With ``meta``, the sidecar ``<stem>.meta.json`` is written too (atomically, after the log).
    Without it, a sidecar left by an earlier log at this path is removed, since it would
    describe the wrong data. The directory must exist.

    Raises:
        InputError: ``log`` is not a SeaLog, or ``meta`` is not JSON-serialisable.
        OSError: the file cannot be written (the old file, if any, is left intact).
    """
    if not isinstance(log, SeaLog):
        raise InputError(f"write_log needs a SeaLog, got {type(log).__name__}")
    target = Path(path)
    text = meta_text(meta) if meta is not None else None  # fail before touching files
    names, arrays = zip(*log._column_arrays(), strict=True)
    table = np.column_stack(arrays)
    atomic_write_csv(target, names, table)
    sidecar = meta_path(target)
    if text is not None:
        atomic_write_text(sidecar, text)
    else:
        sidecar.unlink(missing_ok=True)
    return target
