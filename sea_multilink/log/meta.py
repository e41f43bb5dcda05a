"""The metadata side file of a log: ``run.csv`` -> ``run.meta.json`` (JSON, atomic)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.errors import InputError, LogFormatError
from sea_multilink.io_utils import atomic_write_text

__all__ = ["META_SUFFIX", "meta_path", "meta_text", "read_meta", "write_meta"]

#: Sidecar suffix: ``run.csv`` -> ``run.meta.json``.
META_SUFFIX = ".meta.json"


def meta_path(path: str | Path) -> Path:
    """The metadata sidecar of a log: ``run.csv`` -> ``run.meta.json``."""
    p = Path(path)
    return p.with_name(p.stem + META_SUFFIX)


def _json_default(o: object) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def meta_text(meta: Mapping[str, Any]) -> str:
    if not isinstance(meta, Mapping):
        raise InputError(f"meta must be a mapping (dict), got {type(meta).__name__}")
    try:
        return json.dumps(dict(meta), indent=2, allow_nan=False, default=_json_default) + "\n"
    except (TypeError, ValueError) as e:
        raise InputError(
            f"meta cannot be written as JSON ({e}); use str, numbers (finite), bools, None, "
            "lists and dicts (numpy arrays and scalars and Paths are converted)"
        ) from None


def write_meta(path: str | Path, meta: Mapping[str, Any]) -> Path:
    """Write the metadata sidecar of log ``path`` atomically; returns the sidecar's path."""
    return atomic_write_text(meta_path(path), meta_text(meta))


def read_meta(path: str | Path) -> dict[str, Any] | None:
    """The metadata sidecar of log ``path`` (or the sidecar's own path), None if there is none.

    Raises:
        LogFormatError: the sidecar is not valid JSON or not a JSON object.
    """
    p = Path(path)
    side = p if p.name.endswith(META_SUFFIX) else meta_path(p)
    try:
        text = side.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as e:
        raise LogFormatError(f"cannot read the metadata: {e.strerror}", file=side) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise LogFormatError(
            f"not valid JSON: {e.msg} (the log's metadata side file; it is optional: repair "
            "it, or remove it to read the log without it)",
            file=side,
            row=e.lineno,
        ) from None
    if not isinstance(data, dict):
        raise LogFormatError(
            f"the metadata must be a JSON object, got {type(data).__name__} (the log's "
            "optional side file: repair it, or remove it)",
            file=side,
        )
    return data
