"""The estimates file (``sea-multilink estimate ... --out EST.csv``), docs/estimation.md.

CSV (or, for a path ending in ``.npz``, numpy's uncompressed archive with one float64 array
per column: the same columns and numbers, written 30 times faster (0.6 against 18.8 s for 4
minutes of the Panda, benchmarks/bench_long_log.py), for hour-long logs), one row per log
tick: ``t`` then, for every joint, ``q_hat.<joint>``, ``dq_hat.<joint>``,
``ddq_hat.<joint>``, ``tau_ext.de.<joint>``, ``tau_ext.mob.<joint>``,
``tau_ext.rtob.<joint>``, ``dq_diff.<joint>``, ``ddq_diff.<joint>`` (the differentiation +
filtering baseline), ``nis.<joint>`` (the EKF's normalised innovation squared) and
``gated.<joint>`` (the joint's impossible inputs gated that tick, docs/log-format.md) and
``dq_smooth.<joint>``, ``ddq_smooth.<joint>`` (offline zero-phase smoothing). SI units.
Written atomically, with a side file ``<stem>.meta.json`` holding the gated samples per log
column (``gated``), the samples present per column (``samples``) and the filter restarts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from sea_multilink.errors import LogFormatError
from sea_multilink.estimation.estimator import ESTIMATE_FIELDS, EstimateSeries
from sea_multilink.io_utils import atomic_open, atomic_write_csv
from sea_multilink.log import read_meta, write_meta


def estimate_columns(joint_names: tuple[str, ...]) -> list[str]:
    """Header of an estimates file, in order."""
    return ["t"] + [f"{prefix}.{j}" for prefix, _ in ESTIMATE_FIELDS for j in joint_names]


def _is_npz(path: Path) -> bool:
    return path.suffix.lower() == ".npz"


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path, dtype=float, na_values=[""], keep_default_na=False)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise LogFormatError(f"not an estimates CSV: {e}", file=path) from None


def _read_npz(path: Path) -> pd.DataFrame:
    """The archive's arrays as columns: each one-dimensional, of one length, numeric."""
    try:
        with np.load(path, allow_pickle=False) as z:
            columns = {name: z[name] for name in z.files}
    except (ValueError, OSError, EOFError) as e:  # not a zip, a truncated or pickled entry
        if isinstance(e, FileNotFoundError):
            raise
        raise LogFormatError(f"not an estimates .npz archive: {e}", file=path) from None
    lengths = {name: a.shape for name, a in columns.items()}
    if len({a.shape for a in columns.values()}) > 1 or any(a.ndim != 1 for a in columns.values()):
        raise LogFormatError(
            f"the archive's columns must be 1-D arrays of one length, got shapes {lengths}",
            file=path,
        )
    bad = [n for n, a in columns.items() if not np.issubdtype(a.dtype, np.number)]
    if bad:
        raise LogFormatError(f"columns {bad[:6]} are not numeric", file=path)
    return pd.DataFrame({n: a.astype(float) for n, a in columns.items()})


def write_estimates(path: str | Path, est: EstimateSeries) -> Path:
    """Write estimates atomically (CSV, or an ``.npz`` archive for a path ending in
    ``.npz``), and their side file; returns the path."""
    table = np.column_stack([est.t] + [est[attr] for _, attr in ESTIMATE_FIELDS])
    names = estimate_columns(est.joint_names)
    out = Path(path)
    if _is_npz(out):
        with atomic_open(out, "wb") as f:
            np.savez(f, allow_pickle=False, **{c: table[:, i] for i, c in enumerate(names)})
    else:
        atomic_write_csv(out, names, table)
    write_meta(
        out,
        {
            "kind": "estimates",
            "ticks": len(est.t),
            "gated": est.gated,
            "samples": est.samples,
            "restarts": est.restarts,
        },
    )
    return out


def read_estimates(path: str | Path, joint_names: tuple[str, ...] | None = None) -> EstimateSeries:
    """Read an estimates file; with ``joint_names``, check it holds exactly those joints."""
    path = Path(path)
    try:
        df = _read_npz(path) if _is_npz(path) else _read_csv(path)
    except FileNotFoundError:
        raise LogFormatError("estimates file not found", file=path) from None
    names = list(df.columns)
    if joint_names is None:
        joint_names = tuple(c.split(".", 1)[1] for c in names if c.startswith("q_hat."))
    expected = estimate_columns(joint_names)
    if not any(c.startswith("gated.") for c in names):  # written before gating existed
        for j in joint_names:
            df[f"gated.{j}"] = 0.0
        names = list(df.columns)
    missing = [c for c in expected if c not in names]
    unknown = [c for c in names if c not in expected]
    if missing or unknown:
        raise LogFormatError(
            f"columns do not match joints {list(joint_names)}: missing {missing[:6]}"
            f"{'...' if len(missing) > 6 else ''}, unknown {unknown[:6]}; expected "
            f"{expected[:4]}... (docs/estimation.md)",
            file=path,
        )
    series = {
        attr: df[[f"{prefix}.{j}" for j in joint_names]].to_numpy(dtype=float)
        for prefix, attr in ESTIMATE_FIELDS
    }
    meta = read_meta(path) or {}
    gated, samples = meta.get("gated"), meta.get("samples")
    return EstimateSeries(
        df["t"].to_numpy(dtype=float),
        joint_names,
        series,
        gated={str(k): int(v) for k, v in gated.items()} if isinstance(gated, dict) else {},
        samples={str(k): int(v) for k, v in samples.items()} if isinstance(samples, dict) else {},
        restarts=int(meta.get("restarts", 0)),
    )
