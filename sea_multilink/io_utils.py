"""Atomic file writes: a file is either the old one or the complete new one, never half written.

The recipe: write a temporary file in the target's directory (same file system, so the rename
is atomic), flush it and ``os.fsync`` it, ``os.replace`` it onto the target, then fsync the
directory so that the rename itself survives a power cut. On any exception (including
KeyboardInterrupt) the temporary file is removed and the target is left untouched.

The temporary file is called ``.<stem>.<random>.tmp<suffix>`` (hidden, next to the target,
with the target's suffix so that writers choosing a format by extension still work). It is
created with mode 0o666 minus the umask, like ``open(path, "w")`` would; when the target already
exists, its permission bits are kept.

Used by :mod:`sea_multilink.log` (logs and their metadata); meant for every file the package
writes (calibration results, estimates, reports).
"""

from __future__ import annotations

import os
import secrets
import stat
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "atomic_open",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_csv",
    "atomic_write_text",
]

_TMP_SUFFIX = ".tmp"


def _create_temp(target: Path) -> Path:
    """Create (O_EXCL) and close an empty temporary file next to ``target`` (making the
    target's directory if it does not exist yet)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(100):
        tmp = target.with_name(f".{target.stem}.{secrets.token_hex(4)}{_TMP_SUFFIX}{target.suffix}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        try:
            mode = stat.S_IMODE(os.stat(target).st_mode)
        except OSError:
            pass
        else:
            os.chmod(tmp, mode)
        return tmp
    raise FileExistsError(f"cannot create a temporary file next to {target}")  # pragma: no cover


def _fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (no-op where directories cannot be opened)."""
    try:
        fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # pragma: no cover - Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems without directory fsync
        pass
    finally:
        os.close(fd)


def _discard(tmp: Path) -> None:
    with suppress(FileNotFoundError):
        tmp.unlink()


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on a clean exit, it replaces ``path`` atomically.

    For writers that want a file name rather than a file object (``np.save``, a library's
    ``save(path)``). The temporary file exists (empty) when the block starts; the writer may
    overwrite it. On exit it is fsynced, renamed onto ``path`` and the directory fsynced. If the
    block raises, the temporary file is removed and ``path`` is not touched.

    Example::

        with atomic_path("out/result.npy") as tmp:
            np.save(tmp, array)  # tmp ends with .npy too, so np.save keeps the name

    Raises:
        FileNotFoundError: the directory of ``path`` does not exist.
    """
    target = Path(path)
    tmp = _create_temp(target)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        _discard(tmp)
        raise
    _fsync_dir(target.parent)


@contextmanager
def atomic_open(
    path: str | Path,
    mode: str = "w",
    *,
    encoding: str | None = "utf-8",
    newline: str | None = None,
) -> Iterator[IO[Any]]:
    """Open a temporary file for writing; on a clean exit it atomically becomes ``path``.

    ``mode`` is ``"w"`` (text, with ``encoding`` and ``newline`` as for :func:`open`) or
    ``"wb"``. On exit the file is flushed, fsynced, closed and renamed onto ``path``; if the
    block raises, the temporary file is closed and removed and ``path`` keeps its old content.

    Example::

        with atomic_open("log.csv", newline="") as f:
            f.write("t,q.joint\\n")
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', got {mode!r}")
    target = Path(path)
    tmp = _create_temp(target)
    try:
        if mode == "wb":
            f: IO[Any] = open(tmp, "wb")  # noqa: SIM115 - closed below, on both paths
        else:
            f = open(tmp, "w", encoding=encoding, newline=newline)  # noqa: SIM115
        try:
            yield f
            f.flush()
            os.fsync(f.fileno())
        finally:
            f.close()
        os.replace(tmp, target)
    except BaseException:
        _discard(tmp)
        raise
    _fsync_dir(target.parent)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``Path(path)``."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (no newline translation); returns ``Path(path)``."""
    with atomic_open(path, "w", encoding=encoding, newline="") as f:
        f.write(text)
    return Path(path)


_CHUNK_ROWS = 8192  # rows formatted per write call (about 2 MB of text for 13 columns)


def _format_rows(block: np.ndarray) -> str:
    """CSV text of a (rows, cols) block: repr of each float, empty cell for NaN.

    ``repr`` is the shortest decimal that reads back as the same float64. Column 0 (t) is
    never NaN, so every NaN cell is preceded by a comma and ``",nan"`` cannot be anything else.
    """
    rows, cols = block.shape
    fmt = ",".join(["%r"] * cols) + "\n"
    return ((fmt * rows) % tuple(block.ravel().tolist())).replace(",nan", ",")


def atomic_write_csv(path: str | Path, names: Sequence[str], table: np.ndarray) -> Path:
    """Write a float table (rows, len(names)) as CSV with a header, atomically.

    Floats round-trip exactly (``repr``), NaN becomes an empty cell, lines end with ``\\n``;
    the first column must hold no NaN. Formatting is chunked: a Python-level ``%`` over a
    block is about twice as fast as pandas' ``to_csv`` with the same round-trip guarantee.
    """
    table = np.asarray(table, dtype=float)
    with atomic_open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(names) + "\n")
        for start in range(0, table.shape[0], _CHUNK_ROWS):
            f.write(_format_rows(table[start : start + _CHUNK_ROWS]))
    return Path(path)
