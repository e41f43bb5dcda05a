"""Reading a log from CSV and checking it (docs/log-format.md).

Vectorised (pandas' C parser, no Python loop over rows); a robot, when given, fixes the joint
and sensor order and Ts. Problems raise :class:`~sea_multilink.errors.LogFormatError` with the
line number (the header is line 1) and the column.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from sea_multilink.errors import InputError, LogFormatError
from sea_multilink.log.meta import read_meta
from sea_multilink.log.model import FloatArray, SeaLog, TrueState
from sea_multilink.log.schema import (
    AXES,
    JOINT_GROUPS,
    PATTERNS,
    TRUTH_GROUPS,
    RobotLike,
    columns_for,
    parse_column,
    short_list,
)

__all__ = ["DEFAULT_TS_TOLERANCE", "read_log"]

#: Allowed relative deviation of a tick spacing from Ts.
DEFAULT_TS_TOLERANCE = 0.01

_NA_VALUES = ["", "nan", "NaN", "NAN"]  # read as "no sample"; nothing else is


@dataclass(frozen=True)
class _Layout:
    """Where each array's columns are in the file (indices into the header)."""

    joints: tuple[str, ...]
    sensors: tuple[str, ...]
    t: int
    groups: dict[str, list[int]]  # q, theta, tau_m, true.* -> one index per joint
    acc: list[int]  # sensor-major, x y z
    gyro: dict[int, list[int]]  # sensor index -> its x y z column indices
    ref: dict[int, int]  # joint index -> column index
    has_truth: bool
    tau_d: dict[int, int]  # joint index -> column index
    f_d: dict[str, int]  # contact name -> column index (file order)


def _layout(header: list[str], robot: RobotLike | None, file: Path) -> _Layout:
    parsed = {name: parse_column(name) for name in header}
    pos = {name: i for i, name in enumerate(header)}
    if robot is not None:
        joints, sensors = tuple(robot.joint_names), tuple(robot.sensor_names)
        jset, sset = set(joints), set(sensors)
        unknown = [
            n
            for n, p in parsed.items()
            if p is None
            or (p[0] in ("acc", "gyro") and p[1] not in sset)
            or (p[0] == "f_d" and p[1] not in robot.contact_names)
            or (p[0] not in ("t", "acc", "gyro", "f_d") and p[1] not in jset)
        ]
        required = columns_for(joints, sensors)
        missing = [c for c in required if c not in pos]
        if missing or unknown:
            problems = []
            if missing:
                problems.append(f"missing columns {short_list(missing)}")
            if unknown:
                problems.append(f"unknown columns {short_list(unknown)}")
            raise LogFormatError(
                f"the columns do not match robot '{robot.config.name}' (joints {list(joints)}, "
                f"sensors {list(sensors)}): {'; '.join(problems)}. Expected the columns "
                f"{short_list(required, 40)}, then optionally gyro.<sensor>.x/.y/.z for any of "
                f"these sensors, tau_ext_ref.<joint> and "
                f"tau_d.<joint> for any of these joints, f_d.<contact> for its contacts "
                f"{list(robot.contact_names)}, "
                f"and, for a simulated run, all of "
                f"true.{{{','.join(TRUTH_GROUPS)}}}.<joint>",
                file=file,
                row=1,
                column=(missing or unknown)[0],
            )
    else:
        unknown = [n for n, p in parsed.items() if p is None]
        if unknown:
            raise LogFormatError(
                f"unknown columns {short_list(unknown)}; the format's columns are {PATTERNS}",
                file=file,
                row=1,
                column=unknown[0],
            )
        seen_j: dict[str, None] = {}
        seen_s: dict[str, None] = {}
        for p in parsed.values():
            assert p is not None
            if p[0] == "acc":
                seen_s.setdefault(p[1])
            elif p[0] not in ("t", "f_d", "gyro"):
                seen_j.setdefault(p[1])
        joints, sensors = tuple(seen_j), tuple(seen_s)
        if not joints:
            raise LogFormatError(
                "no joint columns: a log has q.<joint>, theta.<joint> and tau_m.<joint> for "
                "each SEA joint",
                file=file,
                row=1,
            )
        missing = [c for c in columns_for(joints, sensors) if c not in pos]
        if missing:
            raise LogFormatError(
                f"incomplete column groups, missing {short_list(missing)}: the joints in this "
                f"header are {list(joints)} and the sensors {list(sensors)}; every joint needs "
                "t, q.<joint>, theta.<joint>, tau_m.<joint>, every sensor acc.<sensor>.x/.y/.z",
                file=file,
                row=1,
                column=missing[0],
            )
        orphan = [n for n, p in parsed.items() if p and p[0] == "gyro" and p[1] not in seen_s]
        if orphan:
            raise LogFormatError(
                f"gyro columns {short_list(orphan)} name no sensor of this log; a gyro shares "
                f"its accelerometer's name, and the sensors here are {list(sensors)}",
                file=file,
                row=1,
                column=orphan[0],
            )
    gyro: dict[int, list[int]] = {}
    for k, s in enumerate(sensors):
        cols = [f"gyro.{s}.{ax}" for ax in AXES]
        have = [c for c in cols if c in pos]
        if have and len(have) != 3:
            absent = [c for c in cols if c not in pos]
            raise LogFormatError(
                f"incomplete gyro: {have} without {absent}; a gyro has all three of "
                f"gyro.{s}.x/.y/.z or none",
                file=file,
                row=1,
                column=absent[0],
            )
        if have:
            gyro[k] = [pos[c] for c in cols]
    truth_cols = [f"true.{g}.{j}" for g in TRUTH_GROUPS for j in joints]
    present = [c for c in truth_cols if c in pos]
    if present and len(present) != len(truth_cols):
        absent = [c for c in truth_cols if c not in pos]
        raise LogFormatError(
            f"partial ground truth: {len(present)} of the {len(truth_cols)} true.* columns are "
            f"present, missing {short_list(absent)}. A simulated run has all of "
            f"true.{{{','.join(TRUTH_GROUPS)}}}.<joint> for every joint; a real run none",
            file=file,
            row=1,
            column=absent[0],
        )
    groups = {g: [pos[f"{g}.{j}"] for j in joints] for g in JOINT_GROUPS}
    if present:
        groups.update({f"true.{g}": [pos[f"true.{g}.{j}"] for j in joints] for g in TRUTH_GROUPS})
    return _Layout(
        joints=joints,
        sensors=sensors,
        t=pos["t"],
        groups=groups,
        acc=[pos[f"acc.{s}.{ax}"] for s in sensors for ax in AXES],
        gyro=gyro,
        ref={k: pos[f"tau_ext_ref.{j}"] for k, j in enumerate(joints) if f"tau_ext_ref.{j}" in pos},
        has_truth=bool(present),
        tau_d={k: pos[f"tau_d.{j}"] for k, j in enumerate(joints) if f"tau_d.{j}" in pos},
        f_d={p[1]: i for i, p in ((pos[n], parsed[n]) for n in header) if p and p[0] == "f_d"},
    )


def _looks_numeric(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


#: Separators other than ',' that a spreadsheet's export uses, as the message names them.
OTHER_SEPARATORS = ((";", "';'", "';'"), ("\t", "a tab", "'\\t'"), ("|", "'|'", "'|'"))


def _check_separator(path: Path, header: list[str], second: str) -> None:
    """Refuse a header that is one column holding another separator (a ';'-separated export,
    whose missing columns would otherwise be the message), naming the separator and, when the
    next line uses ',' as the decimal mark, that too."""
    if len(header) != 1:
        return
    for sep, name, literal in OTHER_SEPARATORS:
        if sep in header[0]:
            comma = re.search(r"\d,\d", second) is not None
            decimal = " and the numbers use ',' as the decimal mark" if comma else ""
            how = f"sep={literal}" + (", decimal=','" if comma else "")
            raise LogFormatError(
                f"the header is one column, {header[0][:60]!r}...: the separator looks like "
                f"{name}{decimal}; a log is comma-separated with '.' as the decimal mark "
                f"(export it so, or convert it: pandas.read_csv('{path.name}', {how})"
                ".to_csv('out.csv', index=False))",
                file=path,
                row=1,
            )


def _read_header(path: Path) -> list[str]:
    try:
        f = open(path, encoding="utf-8-sig", newline="")  # noqa: SIM115
    except FileNotFoundError:
        raise LogFormatError("log file not found", file=path) from None
    except IsADirectoryError:
        raise LogFormatError("this is a directory, not a log file", file=path) from None
    except OSError as e:
        raise LogFormatError(f"cannot read the log: {e.strerror}", file=path) from None
    with f:
        try:
            first = f.readline()
            second = f.readline()
            more = bool(first) and bool(second)
        except UnicodeDecodeError as e:
            raise LogFormatError(f"not UTF-8 text ({e.reason})", file=path) from None
    if not first.strip():
        if not more:
            raise LogFormatError(
                "the file is empty; a log starts with a header line (t,q.<joint>,...)",
                file=path,
            )
        raise LogFormatError(
            "no header: line 1 is blank; it must name the columns (t,q.<joint>,...)",
            file=path,
            row=1,
        )
    header = [c.strip() for c in next(csv.reader([first]))]
    _check_separator(path, header, second)
    if any(header) and all(_looks_numeric(c) for c in header if c):
        raise LogFormatError(
            f"no header: line 1 holds numbers ({first.strip()[:60]!r}); the first line must "
            "name the columns (t,q.<joint>,theta.<joint>,...)",
            file=path,
            row=1,
        )
    cells2 = next(csv.reader([second])) if second.strip() else []
    if len(header) > 1 and not header[-1] and all(header[:-1]):
        every = " and on line 2" if cells2 and not cells2[-1].strip() else ""
        raise LogFormatError(
            f"trailing comma: the header ends with a comma{every}, which makes an empty last "
            "column; remove the comma at the end of every line",
            file=path,
            row=1,
        )
    for i, c in enumerate(header):
        if not c:
            raise LogFormatError(f"column {i + 1} of the header has no name", file=path, row=1)
    if len(cells2) == len(header) + 1 and not cells2[-1].strip():
        raise LogFormatError(
            f"trailing comma: line 2 has {len(cells2)} cells for the header's {len(header)} "
            "columns, the last one empty; remove the comma at the end of the data lines",
            file=path,
            row=2,
        )
    first_pos: dict[str, int] = {}
    for i, c in enumerate(header):
        if c in first_pos:
            raise LogFormatError(
                f"duplicate column name (header positions {first_pos[c] + 1} and {i + 1}); "
                "each column appears once",
                file=path,
                row=1,
                column=c,
            )
        first_pos[c] = i
    return header


def _locate_non_numeric(path: Path, header: list[str]) -> LogFormatError | None:
    """Slow path, only after the fast parser failed: find the first non-numeric cell."""
    raw = pd.read_csv(
        path,
        header=None,
        skiprows=1,
        names=header,
        dtype=str,
        keep_default_na=False,
        na_values=_NA_VALUES,
        skip_blank_lines=False,
        encoding="utf-8",
    )
    best: tuple[int, str, str] | None = None
    for name in header:
        col = raw[name]
        bad = col.notna() & pd.to_numeric(col, errors="coerce").isna()
        if bad.any():
            k = int(np.argmax(bad.to_numpy()))
            if best is None or k < best[0]:
                best = (k, name, str(col.iloc[k]))
    if best is None:
        return None
    k, name, cell = best
    return LogFormatError(
        f"non-numeric value {cell!r}; cells hold numbers in SI units, or nothing (no sample)",
        file=path,
        row=k + 2,
        column=name,
    )


#: Bytes of the file counted per pass by :func:`_check_row_lengths`.
_ROW_CHECK_CHUNK = 1 << 24


def _check_row_lengths(path: Path, n_cols: int, last_line: int) -> None:
    """Every line up to ``last_line`` but blank ones (header = line 1) has the header's number of
    cells. pandas pads a short row with NaN, which the format reads as "no sample": a logger
    killed mid-line leaves a short last line, and a line cut short in the middle (a writer
    that lost data, an edited file) would pass as a row of empty cells. Counted with numpy
    over the file's bytes (the cells are numbers: no quoted commas), a chunk at a time
    (``benchmarks/bench_long_log.py`` times it beside the whole read)."""
    expected = n_cols - 1  # commas per line
    line = 0  # lines fully counted so far
    carry = b""
    with open(path, "rb") as f:
        while line < last_line:
            chunk = f.read(_ROW_CHECK_CHUNK)
            data = carry + chunk
            if not chunk:  # the last line without a newline
                data += b"\n"
            buf = np.frombuffer(data, dtype=np.uint8)
            ends = np.flatnonzero(buf == 10)
            if ends.size == 0:
                carry = data
                continue
            starts = np.concatenate([[0], ends[:-1] + 1])
            # commas per line: each segment [starts[k], ends[k]] summed (5x faster than a
            # cumulative sum over the chunk)
            counts = np.add.reduceat(buf[: int(ends[-1]) + 1] == 44, starts, dtype=np.int32)
            # blank lines (empty, or a lone \r) are the reader's, not a short row
            lengths = ends - starts
            blank = (lengths == 0) | ((lengths == 1) & (buf[np.maximum(ends - 1, 0)] == 13))
            rows = line + 1 + np.arange(ends.size)
            bad = np.flatnonzero((counts != expected) & ~blank & (rows >= 2) & (rows <= last_line))
            if bad.size:
                k = int(bad[0])
                cells, row = int(counts[k]) + 1, int(rows[k])
                if cells > n_cols:
                    raise LogFormatError(
                        f"{cells} cells where the header has {n_cols} columns", file=path, row=row
                    )
                what = (
                    "the file looks truncated (interrupted writer)"
                    if row == last_line
                    else "a line cut short (a writer that lost data, or an edited file): its "
                    'missing cells are not "no sample"'
                )
                where = "the last line" if row == last_line else f"line {row}"
                raise LogFormatError(
                    f"{where} has {cells} cells but the header has {n_cols}: {what}",
                    file=path,
                    row=row,
                )
            line += ends.size
            carry = data[int(ends[-1]) + 1 :]
            if not chunk:
                break


def _reinsert_missing_ticks(
    columns: list[FloatArray], steps: NDArray[np.int64], layout: _Layout, file: Path
) -> tuple[list[FloatArray], int]:
    """The columns with a row for every tick: a spacing of k ticks gets k - 1 rows in
    between, every cell but t empty, t evenly spaced across the gap (docs/log-format.md,
    "Timing")."""
    if layout.has_truth:
        k = int(np.argmax(steps > 1))
        raise LogFormatError(
            f"a gap of {int(steps[k])} ticks after line {k + 2} in a log with ground truth "
            "(true.*): a simulated run has a row for every tick, so the ticks in between "
            "cannot be reinserted",
            file=file,
            row=k + 3,
            column="t",
        )
    where = np.concatenate([[0], np.cumsum(steps)])  # the tick of each row of the file
    n = int(where[-1]) + 1
    out = []
    for i, c in enumerate(columns):
        if i == layout.t:
            out.append(np.interp(np.arange(n, dtype=np.float64), where.astype(np.float64), c))
        else:
            full = np.full(n, np.nan)
            full[where] = c
            out.append(full)
    return out, n


#: t units other than seconds that a log's spacing may give away: (factor, name).
_TIME_UNITS = ((1e3, "milliseconds"), (1e6, "microseconds"), (1e9, "nanoseconds"))


def _check_time_unit(file: Path, dt: FloatArray, Ts: float, robot: RobotLike | None) -> None:
    """Refuse a t whose median spacing is 1.5 Ts or more: most rows would be ticks apart,
    i.e. t is in another unit (ms: 1000 Ts for t in ms of a log sampled at Ts) or the log
    holds every k-th tick, and the reader would insert millions of lost ticks (a log of
    2000 rows with t in ms read as 1997001 lost of 1999001)."""
    median = float(np.median(dt))
    ratio = median / Ts
    if not ratio >= 1.5:
        return
    unit = next(((f, u) for f, u in _TIME_UNITS if abs(ratio / f - 1.0) < 0.01), None)
    source = f"robot '{robot.config.name}'" if robot is not None else "given"
    hint = (
        f"t looks like it is in {unit[1]}: convert it to seconds (t / {unit[0]:g})"
        if unit is not None
        else "if t is in another unit, convert it to seconds; if the log has one row every "
        f"{ratio:.4g} ticks, it was sampled at {median!r} s, not at Ts"
    )
    raise LogFormatError(
        f"the median spacing of t is {median!r} s, {ratio:.6g} Ts of Ts = {Ts!r} s ({source}), "
        f"and {int(np.sum(dt >= 1.5 * Ts))} of {len(dt)} spacings are 2 ticks or more: a log "
        f"has one row per tick, in seconds; {hint}",
        file=file,
        column="t",
    )


def read_log(
    path: str | Path,
    robot: RobotLike | None = None,
    *,
    ts_tolerance: float | None = DEFAULT_TS_TOLERANCE,
) -> SeaLog:
    """Read a log and check it; returns a SeaLog in the robot's joint and sensor order.

    Args:
        path: the CSV file.
        robot: check the columns against ``robot.joint_names`` and ``robot.sensor_names``
            (each joint needs q, theta, tau_m; each sensor x, y, z; gyro x, y, z are allowed
            for any sensor, tau_ext_ref for any joint; nothing else), and the tick spacing
            against ``robot.config.Ts``. The
            file's column order is free. Without a robot, joints and sensors are taken from the
            header in order of first appearance, and the spacing is checked against the median
            spacing.
        ts_tolerance: allowed |Δt - k·Ts| / Ts for every spacing of k whole ticks (default
            1 %); a spacing of k > 1 ticks is read as k - 1 ticks without a measurement,
            reinserted as rows whose cells are all empty but t. None skips the spacing check
            and reinserts nothing (strictly increasing t is always checked).

    Raises:
        LogFormatError: file missing, unreadable or empty; no header; duplicate, missing,
            unknown columns or incomplete groups; a row with more or fewer cells than the
            header (a short last line: a truncated file); a non-numeric or infinite cell; an
            empty cell in t or true.*; t not strictly increasing; a tick spacing that is not
            a whole number of ticks; a gap of whole ticks in a log with ground truth; a
            side file ``<stem>.meta.json`` that is there but not a JSON object. The message
            names the line (header = line 1) and the column.
        InputError: ``ts_tolerance`` is not a positive number.
    """
    if ts_tolerance is not None and not (math.isfinite(ts_tolerance) and ts_tolerance > 0):
        raise InputError(f"ts_tolerance must be a positive fraction of Ts, got {ts_tolerance}")
    file = Path(path)
    header = _read_header(file)
    layout = _layout(header, robot, file)
    # the optional side file, when there is one, is part of the input: a corrupt one is
    # refused here, before any command computes (docs/log-format.md, "The side file")
    read_meta(file)
    try:
        df = pd.read_csv(
            file,
            header=None,
            skiprows=1,
            names=header,
            dtype=np.float64,
            keep_default_na=False,
            na_values=_NA_VALUES,
            skip_blank_lines=False,
            encoding="utf-8",
            engine="c",
        )
    except pd.errors.ParserError as e:
        m = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", str(e))
        if m:
            raise LogFormatError(
                f"{m.group(3)} cells where the header has {m.group(1)} columns",
                file=file,
                row=int(m.group(2)),
            ) from None
        raise LogFormatError(f"not a valid CSV file: {e}", file=file) from None
    except UnicodeDecodeError as e:
        raise LogFormatError(f"not UTF-8 text ({e.reason})", file=file) from None
    except ValueError as e:
        located = _locate_non_numeric(file, header)
        if located is not None:
            raise located from None
        raise LogFormatError(f"cannot parse the numbers: {e}", file=file) from None
    columns = [df[name].to_numpy(dtype=np.float64, copy=False) for name in header]
    del df
    n = len(columns[0])
    while n > 0 and all(math.isnan(c[n - 1]) for c in columns):  # blank lines at the end
        n -= 1
    if n == 0:
        raise LogFormatError("the log has a header but no data rows", file=file, row=2)
    if n < len(columns[0]):
        columns = [c[:n] for c in columns]
    _check_row_lengths(file, len(header), n + 1)

    for name, c in zip(header, columns, strict=True):
        if np.isinf(c).any():
            k = int(np.argmax(np.isinf(c)))
            raise LogFormatError(
                f"infinite value {c[k]}; cells hold finite numbers, or nothing (no sample)",
                file=file,
                row=k + 2,
                column=name,
            )
    every_tick = [layout.t] + [
        i for g, idx in layout.groups.items() if g.startswith("true.") for i in idx
    ]
    first_empty: tuple[int, int] | None = None
    for i in every_tick:
        nan = np.isnan(columns[i])
        if nan.any():
            k = int(np.argmax(nan))
            if first_empty is None or k < first_empty[0]:
                first_empty = (k, i)
    if first_empty is not None:
        k, i = first_empty
        raise LogFormatError(
            "empty cell (or nan, read as one): t and true.* have a value in every row (ground "
            "truth exists at every tick); the measurement columns (q.*, theta.*, tau_m.*, "
            "acc.*, ...) may be empty",
            file=file,
            row=k + 2,
            column=header[i],
        )

    t = columns[layout.t]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise LogFormatError(
            f"t is not strictly increasing: t = {float(t[k + 1])!r} s after "
            f"t = {float(t[k])!r} s on line {k + 2}",
            file=file,
            row=k + 3,
            column="t",
        )
    if ts_tolerance is not None and n >= 2:
        Ts = float(robot.config.Ts) if robot is not None else float(np.median(dt))
        _check_time_unit(file, dt, Ts, robot)
        steps = np.rint(dt / Ts)
        off = (steps < 1) | (np.abs(dt - steps * Ts) > ts_tolerance * Ts)
        if np.any(off):
            k = int(np.argmax(off))
            worst = float(np.max(np.abs(dt - np.maximum(steps, 1) * Ts))) / Ts
            source = f"robot '{robot.config.name}'" if robot is not None else "the median spacing"
            raise LogFormatError(
                f"tick spacing {float(dt[k])!r} s (from t = {float(t[k])!r} on line {k + 2} to t = "
                f"{float(t[k + 1])!r}) is {float(dt[k]) / Ts:.4g} Ts, not a whole number of ticks "
                f"of Ts = {Ts!r} s ({source}) within {ts_tolerance:g}·Ts; {int(off.sum())} of "
                f"{n - 1} spacings are off, by up to {worst:.3g}·Ts. A log has one row per tick "
                "(empty cells where a sensor had no sample); a gap of exactly k ticks is read as "
                "k - 1 ticks without a measurement. Time stamps that jitter: allow it with "
                "--ts-tolerance on the command line (ts_tolerance= in read_log); each row is "
                "still one tick of Ts",
                file=file,
                row=k + 3,
                column="t",
            )
        if np.any(steps > 1):
            columns, n = _reinsert_missing_ticks(columns, steps.astype(np.int64), layout, file)
            t = columns[layout.t]

    def stack(idx: list[int]) -> FloatArray:
        if not idx:
            return np.empty((n, 0))
        return np.stack([columns[i] for i in idx], axis=1)

    nj, ns = len(layout.joints), len(layout.sensors)
    acc = stack(layout.acc).reshape(n, ns, 3)
    gyro: FloatArray | None = None
    if layout.gyro:
        gyro = np.full((n, ns, 3), np.nan)
        for k, idx in layout.gyro.items():
            gyro[:, k] = stack(idx)
    ref: FloatArray | None = None
    if layout.ref:
        ref = np.full((n, nj), np.nan)
        for k, i in layout.ref.items():
            ref[:, k] = columns[i]
    tau_d: FloatArray | None = None
    if layout.tau_d:
        tau_d = np.full((n, nj), np.nan)
        for k, i in layout.tau_d.items():
            tau_d[:, k] = columns[i]
    f_d = np.stack([columns[i] for i in layout.f_d.values()], axis=1) if layout.f_d else None
    truth = (
        TrueState(*(stack(layout.groups[f"true.{g}"]) for g in TRUTH_GROUPS))
        if layout.has_truth
        else None
    )
    return SeaLog(
        t=t.copy(),
        joint_names=layout.joints,
        sensor_names=layout.sensors,
        q=stack(layout.groups["q"]),
        theta=stack(layout.groups["theta"]),
        tau_m=stack(layout.groups["tau_m"]),
        acc=acc,
        tau_ext_ref=ref,
        truth=truth,
        tau_d=tau_d,
        f_d=f_d,
        contact_names=tuple(layout.f_d),
        gyro=gyro,
    )
