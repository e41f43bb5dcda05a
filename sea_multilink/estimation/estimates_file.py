"""The estimates file (``sea-multilink estimate ... --out EST.csv``), docs/estimation.md.

CSV, one row per log tick: ``t`` then, for every joint, ``q_hat.<joint>``,
``dq_hat.<joint>``, ``ddq_hat.<joint>``, ``tau_ext.de.<joint>``, ``tau_ext.mob.<joint>``,
``tau_ext.rtob.<joint>``, ``dq_diff.<joint>``, ``ddq_diff.<joint>`` (the differentiation +
filtering baseline), ``nis.<joint>`` (the EKF's normalised innovation squared) and
``dq_smooth.<joint>``, ``ddq_smooth.<joint>`` (offline zero-phase smoothing). SI units.
Written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from sea_multilink.errors import LogFormatError
from sea_multilink.estimation.estimator import ESTIMATE_FIELDS, EstimateSeries
from sea_multilink.io_utils import atomic_write_csv


def estimate_columns(joint_names: tuple[str, ...]) -> list[str]:
    """Header of an estimates file, in order."""
    return ["t"] + [f"{prefix}.{j}" for prefix, _ in ESTIMATE_FIELDS for j in joint_names]


def write_estimates(path: str | Path, est: EstimateSeries) -> Path:
    """Write estimates as CSV atomically; returns the path."""
    table = np.column_stack([est.t] + [est[attr] for _, attr in ESTIMATE_FIELDS])
    return atomic_write_csv(path, estimate_columns(est.joint_names), table)


def read_estimates(path: str | Path, joint_names: tuple[str, ...] | None = None) -> EstimateSeries:
    """Read an estimates file; with ``joint_names``, check it holds exactly those joints."""
    path = Path(path)
    try:
        df = pd.read_csv(path, dtype=float, na_values=[""], keep_default_na=False)
    except FileNotFoundError:
        raise LogFormatError("estimates file not found", file=path) from None
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise LogFormatError(f"not an estimates CSV: {e}", file=path) from None
    names = list(df.columns)
    if joint_names is None:
        joint_names = tuple(c.split(".", 1)[1] for c in names if c.startswith("q_hat."))
    expected = estimate_columns(joint_names)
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
    return EstimateSeries(df["t"].to_numpy(dtype=float), joint_names, series)
