"""The log format (sea_multilink.log) and atomic writes (sea_multilink.io_utils)."""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sea_multilink import io_utils
from sea_multilink import log as logmod
from sea_multilink.errors import InputError, LogFormatError
from sea_multilink.io_utils import atomic_open, atomic_path, atomic_write_text
from sea_multilink.log import (
    SeaLog,
    TrueState,
    columns_for,
    gap_report,
    meta_path,
    read_log,
    read_meta,
    write_log,
    write_meta,
)
from sea_multilink.robot import SeaRobot

TS = 0.002
ARRAYS = ("t", "q", "theta", "tau_m", "acc", "tau_ext_ref")


@pytest.fixture(scope="module")
def robot() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


def make_log(
    rng: np.random.Generator,
    n: int = 50,
    joints: tuple[str, ...] = ("joint",),
    sensors: tuple[str, ...] = ("acc",),
    *,
    ref: bool = True,
    truth: bool = True,
    t0: float = 0.0,
) -> SeaLog:
    """A synthetic log: random values, acc missing 3 ticks in 4, reference every 5th tick."""
    nj, ns = len(joints), len(sensors)
    t = t0 + np.arange(n) * TS
    acc = rng.normal(size=(n, ns, 3)) * 3.0
    acc[:, :, 2] += 9.81
    acc[rng.random(n) < 0.75] = np.nan
    tau_ref = None
    if ref:
        tau_ref = np.full((n, nj), np.nan)
        tau_ref[::5, 0] = rng.normal(size=len(range(0, n, 5)))
    state = TrueState(*(rng.normal(size=(n, nj)) for _ in range(5))) if truth else None
    return SeaLog(
        t=t,
        joint_names=joints,
        sensor_names=sensors,
        q=rng.normal(size=(n, nj)),
        theta=rng.normal(size=(n, nj)),
        tau_m=rng.normal(size=(n, nj)) * 10,
        acc=acc,
        tau_ext_ref=tau_ref,
        truth=state,
    )


def assert_same(a: SeaLog, b: SeaLog) -> None:
    """Bit-identical arrays, same NaN positions, same names."""
    assert a.joint_names == b.joint_names
    assert a.sensor_names == b.sensor_names
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        assert y.dtype == np.float64 and x.shape == y.shape, name
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=name)
        np.testing.assert_array_equal(x[~np.isnan(x)], y[~np.isnan(y)], err_msg=name)
    assert (a.truth is None) == (b.truth is None)
    if a.truth is not None and b.truth is not None:
        for g in logmod.TRUTH_GROUPS:
            np.testing.assert_array_equal(getattr(a.truth, g), getattr(b.truth, g), err_msg=g)


def edit_lines(path: Path, edit) -> None:
    """Rewrite a CSV with edit(list of rows as lists of cells), header row included."""
    rows = [line.split(",") for line in path.read_text().splitlines()]
    edit(rows)
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")


def read_error(path: Path, robot=None, **kw) -> LogFormatError:
    with pytest.raises(LogFormatError) as info:
        read_log(path, robot, **kw)
    return info.value


# --------------------------------------------------------------------------- round trip
def test_round_trip_is_bit_identical(tmp_path, robot):
    log = make_log(np.random.default_rng(1))
    path = write_log(tmp_path / "run.csv", log)
    back = read_log(path, robot)
    assert_same(log, back)
    assert back.Ts == pytest.approx(TS)
    assert path.read_text().splitlines()[0] == ",".join(
        columns_for(robot, with_ref=True, with_truth=True)
    )


def test_round_trip_of_arbitrary_float64_bit_patterns(tmp_path):
    rng = np.random.default_rng(2)
    n = 400
    bits = rng.integers(0, 2**64, size=(n, 1), dtype=np.uint64, endpoint=False)
    wild = bits.view(np.float64)
    wild[~np.isfinite(wild)] = 1.0
    special = np.array(
        [
            0.1 + 0.2,
            5e-324,
            2.2250738585072014e-308,
            1.7976931348623157e308,
            -0.0,
            np.pi,
            1e-300,
            123456789.12345678,
        ]
    )
    wild[: len(special), 0] = special
    log = SeaLog(
        t=np.arange(n) * TS,
        joint_names=("j",),
        sensor_names=(),
        q=wild,
        theta=wild[::-1].copy(),
        tau_m=-wild,
        acc=np.empty((n, 0, 3)),
    )
    back = read_log(write_log(tmp_path / "wild.csv", log))
    assert_same(log, back)
    assert np.signbit(back.q[4, 0])  # -0.0 stays negative


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(1, 30),
    nj=st.integers(1, 3),
    ns=st.integers(0, 2),
    seed=st.integers(0, 2**32 - 1),
    ref=st.booleans(),
    truth=st.booleans(),
)
def test_round_trip_property(n, nj, ns, seed, ref, truth):
    rng = np.random.default_rng(seed)
    joints = tuple(f"j{k}" for k in range(nj))
    sensors = tuple(f"s{k}" for k in range(ns))
    log = make_log(rng, n, joints, sensors, ref=ref, truth=truth, t0=rng.uniform(-5, 5))
    if ref and np.all(np.isnan(log.tau_ext_ref)):  # nothing to write: reads back as None
        ref = False
        log = SeaLog(**{**log.__dict__, "tau_ext_ref": None})
    with tempfile.TemporaryDirectory() as d:
        back = read_log(write_log(Path(d) / "p.csv", log))
    assert_same(log, back)


def test_missing_samples_are_empty_cells(tmp_path, robot):
    log = make_log(np.random.default_rng(3), n=40)
    path = write_log(tmp_path / "run.csv", log)
    lines = path.read_text().splitlines()
    cols = lines[0].split(",")
    ax = cols.index("acc.acc.x")
    for k in range(log.n_ticks):
        cells = lines[k + 1].split(",")
        assert len(cells) == len(cols)
        assert (cells[ax] == "") == bool(np.isnan(log.acc[k, 0, 0]))
        assert "nan" not in lines[k + 1]
    back = read_log(path, robot)
    np.testing.assert_array_equal(np.isnan(back.acc), np.isnan(log.acc))
    np.testing.assert_array_equal(np.isnan(back.tau_ext_ref), np.isnan(log.tau_ext_ref))


def test_a_hand_written_rig_file_reads(tmp_path, robot):
    text = (
        "t,q.joint,theta.joint,tau_m.joint,acc.acc.x,acc.acc.y,acc.acc.z,tau_ext_ref.joint\n"
        "0.000,0.1,0.11,1.5,0.0,0.0,9.81,0.25\n"
        "0.002,0.1,0.11,1.5,,,,\n"
        "0.004,0.1,0.11,1.5,NaN,nan,,\n"
    )
    path = tmp_path / "rig.csv"
    path.write_text(text)
    log = read_log(path, robot)
    assert log.truth is None and log.n_ticks == 3
    np.testing.assert_array_equal(log.acc[0, 0], [0.0, 0.0, 9.81])
    assert np.all(np.isnan(log.acc[1:]))
    np.testing.assert_array_equal(log.tau_ext_ref[:, 0], [0.25, np.nan, np.nan])


def test_reference_columns_only_for_joints_with_samples(tmp_path):
    rng = np.random.default_rng(4)
    base = make_log(rng, n=20, joints=("a", "b"), truth=False)
    assert base.ref_joints == ("a",)
    path = write_log(tmp_path / "r.csv", base)
    header = path.read_text().splitlines()[0].split(",")
    assert "tau_ext_ref.a" in header and "tau_ext_ref.b" not in header
    back = read_log(path)
    assert back.tau_ext_ref is not None and np.all(np.isnan(back.tau_ext_ref[:, 1]))
    assert_same(base, back)
    none = SeaLog(**{**base.__dict__, "tau_ext_ref": np.full((20, 2), np.nan)})
    assert read_log(write_log(tmp_path / "n.csv", none)).tau_ext_ref is None


def test_columns_in_any_order(tmp_path, robot):
    log = make_log(np.random.default_rng(5), n=30)
    path = write_log(tmp_path / "run.csv", log)
    perm = np.random.default_rng(0).permutation(len(log.columns))
    edit_lines(
        path, lambda rows: rows.__setitem__(slice(None), [[r[i] for i in perm] for r in rows])
    )
    assert path.read_text().splitlines()[0].split(",")[0] != "t"
    assert_same(log, read_log(path, robot))


def test_arrays_follow_the_robots_joint_order(tmp_path):
    log = make_log(np.random.default_rng(6), n=10, joints=("b", "a"), sensors=("s2", "s1"))
    path = write_log(tmp_path / "run.csv", log)
    assert read_log(path).joint_names == ("b", "a")  # no robot: header order
    stub = SimpleNamespace(
        joint_names=("a", "b"), sensor_names=("s1", "s2"), config=SimpleNamespace(Ts=TS, name="s")
    )
    back = read_log(path, stub)
    assert back.joint_names == ("a", "b") and back.sensor_names == ("s1", "s2")
    np.testing.assert_array_equal(back.q, log.q[:, ::-1])
    np.testing.assert_array_equal(back.truth.tau_ext, log.truth.tau_ext[:, ::-1])
    np.testing.assert_array_equal(back.acc, log.acc[:, ::-1])
    np.testing.assert_array_equal(back.tau_ext_ref, log.tau_ext_ref[:, ::-1])


def test_bom_crlf_and_trailing_blank_lines_are_accepted(tmp_path, robot):
    log = make_log(np.random.default_rng(7), n=5, truth=False)
    path = write_log(tmp_path / "run.csv", log)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes().replace(b"\n", b"\r\n") + b"\r\n\r\n")
    assert_same(log, read_log(path, robot))


# --------------------------------------------------------------------------- file errors
@pytest.fixture
def written(tmp_path) -> Path:
    return write_log(tmp_path / "run.csv", make_log(np.random.default_rng(8), n=30))


def test_missing_column_is_named_with_the_expected_ones(written, robot):
    edit_lines(written, lambda rows: [r.pop(6) for r in rows])  # acc.acc.z
    err = read_error(written, robot)
    assert err.column == "acc.acc.z" and err.row == 1
    assert "missing columns ['acc.acc.z']" in str(err)
    assert "'tau_m.joint'" in str(err) and "Expected" in str(err)
    assert isinstance(err, ValueError)


def test_unknown_columns_are_named(written, robot):
    def add(rows):
        rows[0] += ["foo", "q.elbow"]
        for r in rows[1:]:
            r += ["1", "2"]

    edit_lines(written, add)
    err = read_error(written, robot)
    assert "unknown columns ['foo', 'q.elbow']" in str(err)
    err = read_error(written)  # without a robot, q.elbow opens a joint without theta/tau_m
    assert "unknown columns ['foo']" in str(err)


def test_incomplete_groups_without_robot(tmp_path):
    path = tmp_path / "g.csv"
    path.write_text("t,q.a,theta.a,tau_m.a,q.b,tau_m.b,acc.s.x,acc.s.y\n0,1,1,1,1,1,1,1\n")
    err = read_error(path)
    assert "theta.b" in str(err) and "acc.s.z" in str(err) and err.column == "theta.b"


def test_partial_truth_groups(written, robot):
    edit_lines(written, lambda rows: [r.pop(rows[0].index("true.dq.joint")) for r in rows[::-1]])
    err = read_error(written, robot)
    assert "partial ground truth" in str(err) and err.column == "true.dq.joint"


@pytest.mark.parametrize("row", [2, 3, 17, 31])
def test_non_increasing_time_names_the_line(written, robot, row):
    def repeat_time(rows):
        rows[row - 1][0] = rows[row - 2][0] if row > 2 else "1e9"

    edit_lines(written, repeat_time)
    err = read_error(written, robot)
    bad_line = row if row > 2 else 3  # a huge t on line 2 makes line 3 go back in time
    assert err.row == bad_line and f"line {bad_line}" in str(err)
    assert "strictly increasing" in str(err)


def test_tick_spacing_off_ts(written, robot):
    def gap(rows):
        for r in rows[11:]:
            r[0] = repr(float(r[0]) + 0.5 * TS)

    edit_lines(written, gap)
    err = read_error(written, robot)
    assert err.row == 12 and "line 12" in str(err) and "Ts = 0.002" in str(err)
    assert "1 of 29 spacings" in str(err)
    read_log(written, robot, ts_tolerance=None)  # the check can be switched off
    assert "median" in str(read_error(written))  # without a robot: against the median


def test_spacing_tolerance_is_a_fraction_of_ts(written, robot):
    jitter = np.random.default_rng(9).uniform(-0.004, 0.004, 30) * TS  # up to 0.4 % of Ts

    def shake(rows):
        for k, r in enumerate(rows[1:]):
            r[0] = repr(float(r[0]) + float(jitter[k]) / 2)

    edit_lines(written, shake)
    read_log(written, robot)  # default 1 %
    err = read_error(written, robot, ts_tolerance=0.001)
    assert err.column == "t"
    with pytest.raises(InputError):
        read_log(written, robot, ts_tolerance=-0.1)


def test_non_numeric_cell_names_line_and_column(written, robot):
    edit_lines(written, lambda rows: rows[20].__setitem__(2, "abc"))
    err = read_error(written, robot)
    assert (err.row, err.column) == (21, "theta.joint")
    assert "line 21" in str(err) and "'abc'" in str(err)


def test_infinite_cell(written, robot):
    edit_lines(written, lambda rows: rows[5].__setitem__(4, "inf"))
    err = read_error(written, robot)
    assert (err.row, err.column) == (6, "acc.acc.x") and "infinite" in str(err)


@pytest.mark.parametrize(("col", "line"), [(0, 9), (8, 2), (12, 17)])
def test_empty_cell_in_t_or_the_truth_is_refused(written, robot, col, line):
    edit_lines(written, lambda rows: rows[line - 1].__setitem__(col, ""))
    err = read_error(written, robot)
    header = written.read_text().splitlines()[0].split(",")
    assert (err.row, err.column) == (line, header[col]) and "empty" in str(err)


@pytest.mark.parametrize(("col", "line", "text"), [(1, 4, ""), (2, 10, "nan"), (3, 30, "")])
def test_an_empty_encoder_or_torque_cell_is_no_sample(written, robot, col, line, text):
    """An encoder that skipped a frame (issue: the log was refused with no way on): the cell
    reads as NaN, "no sample", the rest of the row as written."""
    edit_lines(written, lambda rows: rows[line - 1].__setitem__(col, text))
    log = read_log(written, robot)
    x = (log.q, log.theta, log.tau_m)[col - 1][:, 0]
    assert np.isnan(x[line - 2]) and np.isfinite(np.delete(x, line - 2)).all()
    assert log.n_ticks == 30
    gaps = gap_report(log)
    name = ("q", "theta", "tau_m")[col - 1] + ".joint"
    assert gaps.missing == {name: 1} and gaps.lost == 0
    assert gaps.longest[name].start == line - 2


def test_a_nan_text_in_t_is_named_as_such(written, robot):
    """A logger that writes 'nan' for a missing sample was told of an "empty cell" that the
    user could not find in the file: the message says nan is read as one."""
    edit_lines(written, lambda rows: rows[9].__setitem__(0, "nan"))
    err = read_error(written, robot)
    assert err.row == 10 and "empty cell (or nan, read as one)" in str(err)


def test_whole_missing_ticks_are_reinserted_empty_and_counted(tmp_path, robot):
    """A spacing of exactly k·Ts (an older rig log without the rows of its lost ticks, a
    third-party logger) is read as k - 1 ticks without a measurement."""
    log = make_log(np.random.default_rng(21), n=40, truth=False)
    keep = np.r_[0:10, 11:20, 23:40]  # one tick lost at 10, three at 20..22
    cut = log._take(keep)  # type: ignore[arg-type]
    back = read_log(write_log(tmp_path / "cut.csv", cut), robot)
    assert back.n_ticks == 40
    np.testing.assert_allclose(back.t, log.t, rtol=0, atol=1e-15)
    gone = np.setdiff1d(np.arange(40), keep)
    for a in (back.q, back.theta, back.tau_m, back.acc, back.tau_ext_ref):
        assert np.isnan(a[gone]).all()
    np.testing.assert_array_equal(back.q[keep], log.q[keep])
    gaps = gap_report(back)
    assert gaps.lost == 4 and gaps.longest_lost is not None
    assert (gaps.longest_lost.start, gaps.longest_lost.ticks) == (20, 3)
    assert gaps.lines()[0].startswith("ticks lost (no measurement at all): 4 of 40, longest gap 3")
    # switched off, the rows are the file's
    assert read_log(tmp_path / "cut.csv", robot, ts_tolerance=None).n_ticks == 36
    # a simulated run has every tick: a gap there is refused
    with pytest.raises(LogFormatError, match="ground truth"):
        read_log(write_log(tmp_path / "t.csv", make_log(np.random.default_rng(3))._take(keep)))  # type: ignore[arg-type]


@pytest.mark.parametrize("ratio", [1.5, 0.5, 2.02])
def test_a_gap_that_is_not_a_whole_number_of_ticks_is_refused(written, robot, ratio):
    def gap(rows):
        for r in rows[11:]:
            r[0] = repr(float(r[0]) + (ratio - 1) * TS)

    edit_lines(written, gap)
    err = read_error(written, robot)
    assert err.row == 12 and err.column == "t" and "line 12" in str(err)
    assert f"is {ratio:.4g} Ts, not a whole number of ticks" in str(err)


def test_row_with_too_many_cells(written, robot):
    edit_lines(written, lambda rows: rows[7].append("1"))
    err = read_error(written, robot)
    assert err.row == 8 and "14 cells" in str(err)


def test_truncated_last_line(written, robot):
    text = written.read_text()
    written.write_text(text[: text.rstrip("\n").rfind(",")])  # cut inside the last row
    err = read_error(written, robot)
    assert err.row == 31 and "truncated" in str(err)


def test_missing_file(tmp_path):
    err = read_error(tmp_path / "nope.csv")
    assert "not found" in str(err) and err.file == str(tmp_path / "nope.csv")


def test_empty_file_and_no_header(tmp_path, robot):
    path = tmp_path / "e.csv"
    path.write_text("")
    assert "empty" in str(read_error(path, robot))
    path.write_text("0.0,1,2,3,4,5,6\n0.002,1,2,3,4,5,6\n")
    err = read_error(path, robot)
    assert "no header" in str(err) and err.row == 1
    path.write_text("\nt,q.joint\n")
    assert "no header" in str(read_error(path, robot))
    path.write_text(",".join(columns_for(robot)) + "\n")
    assert "no data rows" in str(read_error(path, robot))


def test_duplicate_column(written, robot):
    def dup(rows):
        for r in rows:
            r.append(r[1])

    edit_lines(written, dup)
    err = read_error(written, robot)
    assert err.column == "q.joint" and "duplicate" in str(err) and "positions 2 and 14" in str(err)


# --------------------------------------------------------------------------- atomic writes
def test_interrupted_write_keeps_the_old_file(tmp_path, robot, monkeypatch):
    path = write_log(tmp_path / "run.csv", make_log(np.random.default_rng(10), n=40))
    old = path.read_bytes()
    calls = []
    real = io_utils._format_rows

    def fail_on_third_chunk(block):
        calls.append(len(block))
        if len(calls) == 3:
            raise KeyboardInterrupt  # also BaseException: the temp file must still go
        return real(block)

    monkeypatch.setattr(io_utils, "_CHUNK_ROWS", 8)
    monkeypatch.setattr(io_utils, "_format_rows", fail_on_third_chunk)
    with pytest.raises(KeyboardInterrupt):
        write_log(path, make_log(np.random.default_rng(11), n=40))
    assert len(calls) == 3
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]
    read_log(path, robot)


def test_fsync_happens_before_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(io_utils.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(
        io_utils.os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))
    )
    atomic_write_text(tmp_path / "a.txt", "hello")
    assert events == ["fsync", "replace", "fsync"]  # file, rename, directory
    assert (tmp_path / "a.txt").read_text() == "hello"


def test_failed_rename_leaves_no_temp_file(tmp_path, monkeypatch):
    target = tmp_path / "a.txt"
    target.write_text("old")

    def boom(a, b):
        raise OSError("disk gone")

    monkeypatch.setattr(io_utils.os, "replace", boom)
    with pytest.raises(OSError, match="disk gone"):
        atomic_write_text(target, "new")
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


def test_atomic_helpers_keep_permissions_and_clean_up(tmp_path):
    target = tmp_path / "b.bin"
    target.write_bytes(b"old")
    target.chmod(0o640)
    with atomic_open(target, "wb") as f:
        f.write(b"new")
    assert target.read_bytes() == b"new" and stat.S_IMODE(target.stat().st_mode) == 0o640
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError
    assert target.read_bytes() == b"new" and list(tmp_path.iterdir()) == [target]
    with atomic_path(tmp_path / "c.npy") as tmp:
        np.save(tmp, np.arange(3))
    np.testing.assert_array_equal(np.load(tmp_path / "c.npy"), np.arange(3))
    with pytest.raises(ValueError):
        atomic_open(target, "a").__enter__()


# --------------------------------------------------------------------------- metadata
def test_metadata_sidecar(tmp_path):
    log = make_log(np.random.default_rng(12), n=10)
    meta = {
        "scenario": "seven_stage",
        "seed": np.int64(3),
        "stages": np.array([0.0, 2.5]),
        "config": Path("configs/x.yaml"),
    }
    path = write_log(tmp_path / "run.csv", log, meta=meta)
    assert meta_path(path) == tmp_path / "run.meta.json"
    assert read_meta(path) == {
        "scenario": "seven_stage",
        "seed": 3,
        "stages": [0.0, 2.5],
        "config": "configs/x.yaml",
    }
    write_log(path, log)  # a new log without meta: the old sidecar must not describe it
    assert read_meta(path) is None and not meta_path(path).exists()
    write_meta(path, {"a": 1})
    assert json.loads(meta_path(path).read_text()) == {"a": 1}
    meta_path(path).write_text("{broken")
    with pytest.raises(LogFormatError, match="not valid JSON"):
        read_meta(path)


def test_unserialisable_meta_writes_nothing(tmp_path):
    log = make_log(np.random.default_rng(13), n=10)
    with pytest.raises(InputError, match="JSON"):
        write_log(tmp_path / "run.csv", log, meta={"f": object()})
    with pytest.raises(InputError):
        write_log(tmp_path / "run.csv", log, meta={"x": float("nan")})
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- SeaLog itself
def test_sealog_checks_shapes_and_values():
    log = make_log(np.random.default_rng(14), n=10, truth=False)
    fields = log.__dict__
    with pytest.raises(InputError, match=r"q must have shape \(10, 1\).*got \(10, 2\)"):
        SeaLog(**{**fields, "q": np.zeros((10, 2))})
    with pytest.raises(InputError, match=r"acc must have shape \(10, 1, 3\)"):
        SeaLog(**{**fields, "acc": np.zeros((10, 3))})
    SeaLog(**{**fields, "q": np.full((10, 1), np.nan)})  # no encoder sample: allowed
    with pytest.raises(InputError, match="±inf is not"):
        SeaLog(**{**fields, "tau_m": np.full((10, 1), np.inf)})
    with pytest.raises(InputError, match="strictly increasing"):
        SeaLog(**{**fields, "t": np.r_[0.0, 0.0, np.arange(2, 10) * TS]})
    with pytest.raises(InputError, match="inf"):
        SeaLog(**{**fields, "acc": np.full((10, 1, 3), np.inf)})
    with pytest.raises(InputError, match="CSV header"):
        SeaLog(**{**fields, "joint_names": ("a,b",)})
    with pytest.raises(InputError, match=r"truth arrays must have shape \(10, 1\)"):
        SeaLog(**{**fields, "truth": TrueState(*(np.zeros((9, 1)) for _ in range(5)))})
    with pytest.raises(InputError, match="same shape"):
        TrueState(
            np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 2)), np.zeros((3, 1)), np.zeros((3, 1))
        )


def test_window_ticks_and_properties():
    log = make_log(np.random.default_rng(15), n=100)
    assert log.n_ticks == len(log) == 100 and log.Ts == pytest.approx(TS)
    a, b = log.window(0.0, 0.05), log.window(0.05, 1.0)
    assert a.n_ticks + b.n_ticks == 100 and a.t[-1] < 0.05 <= b.t[0]
    np.testing.assert_array_equal(np.concatenate([a.truth.q, b.truth.q]), log.truth.q)
    assert log.ticks(10, 20).t[0] == log.t[10] and log.ticks(-5).n_ticks == 5
    with pytest.raises(InputError, match="no tick"):
        log.window(5.0, 6.0)
    with pytest.raises(InputError):
        log.ticks(0, 1).Ts  # noqa: B018
    assert log.joint_index("joint") == 0 and log.sensor_index("acc") == 0
    with pytest.raises(InputError, match=r"joints: \['joint'\]"):
        log.joint_index("elbow")
    assert list(log.to_dataframe().columns) == log.columns


def test_columns_for(robot):
    assert columns_for(robot) == [
        "t",
        "q.joint",
        "theta.joint",
        "tau_m.joint",
        "acc.acc.x",
        "acc.acc.y",
        "acc.acc.z",
    ]
    assert columns_for(robot, with_ref=True)[-1] == "tau_ext_ref.joint"
    names = columns_for(["a", "b"], ["s"], with_ref=["b"], with_truth=True)
    assert (
        names[names.index("tau_ext_ref.b") + 1] == "true.q.a" and len(names) == 1 + 6 + 3 + 1 + 10
    )
    with pytest.raises(InputError, match="not joints"):
        columns_for(["a"], with_ref=["z"])


def test_log_package_does_not_import_the_robot_layer():
    """Reading a CSV needs no Pinocchio: no module of sea_multilink/log/ imports robot or pin."""
    import ast

    import sea_multilink.log as pkg

    root = Path(pkg.__file__).parent
    files = sorted(root.glob("*.py"))
    assert {f.name for f in files} >= {"model.py", "schema.py", "csv_reader.py", "csv_writer.py"}
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mods = [node.module or ""]
            else:
                continue
            for m in mods:
                assert not m.startswith(("pinocchio", "sea_multilink.robot")), (f.name, m)


def test_a_line_cut_short_in_the_middle_is_refused_not_read_as_empty_cells(written, robot):
    """A row with fewer cells than the header in the middle of a log (a writer that lost data):
    pandas pads it with NaN, which the format reads as "no sample"; the reader names the line
    instead (a new user's xArm7 log with line 101 cut in half was read with exit 0)."""
    lines = written.read_text().splitlines()
    lines[10] = lines[10][: len(lines[10]) // 2].rstrip(",")
    written.write_text("\n".join(lines) + "\n")
    err = read_error(written, robot)
    assert err.row == 11 and "line 11 has" in str(err) and "a line cut short" in str(err)


def test_the_row_check_reads_a_log_longer_than_its_chunk(written, robot, monkeypatch):
    """The cell count runs a chunk of bytes at a time: lines split across chunks are counted
    whole (a chunk of 7 bytes), and a clean log reads as before."""
    from sea_multilink.log import csv_reader

    clean = read_log(written, robot)
    monkeypatch.setattr(csv_reader, "_ROW_CHECK_CHUNK", 7)
    np.testing.assert_array_equal(read_log(written, robot).q, clean.q)
    lines = written.read_text().splitlines()
    lines[20] = lines[20][: len(lines[20]) // 3].rstrip(",")
    written.write_text("\n".join(lines) + "\n")
    assert read_error(written, robot).row == 21
