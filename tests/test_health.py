"""The NIS check (estimation/health.py): a sensor that reads something other than the config
describes is found from the filter's innovations, named, and can be left out."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sea_multilink.cli import main
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.health import (
    NIS_FAULT_LIMIT,
    inconsistent_stretches,
    isolate_fault,
    quiet_joints,
    without_sensors,
)
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import SeaLog, write_log
from sea_multilink.robot import SeaRobot


def test_stretches_follow_the_block_medians() -> None:
    """χ²(4) NIS throughout with a fault (1e4) from 3.0 s to 5.0 s on joint b: one stretch on
    b over exactly the blocks of the fault; a 0.2 s burst of 1e5 (an impact) and a whole
    block at 900 (below the limit) are no fault; the short last block is left out."""
    Ts = 0.002
    t = np.arange(int(8.3 / Ts)) * Ts
    nis = np.random.default_rng(0).chisquare(4, (len(t), 2))
    nis[(t >= 3.0) & (t < 5.0), 1] = 1e4
    nis[(t >= 6.0) & (t < 6.2), 0] = 1e5
    nis[(t >= 7.0) & (t < 8.0), 0] = 900.0
    nis[(t >= 8.0), 0] = 1e6  # 0.3 s: shorter than half a block
    found = inconsistent_stretches(t, nis, ("a", "b"))
    assert len(found) == 1
    s = found[0]
    assert (s.joint, s.name) == (1, "b")
    assert s.t0 == pytest.approx(3.0) and s.t1 == pytest.approx(5.0 - Ts)
    assert s.median == pytest.approx(1e4) and s.peak == pytest.approx(1e4)
    assert inconsistent_stretches(t, nis, ("a", "b"), limit=800.0)[0].name == "a"
    # less than half a block: not checked (a transient, not a fault)
    assert inconsistent_stretches(t[:200], np.full((200, 2), 1e6), ("a", "b")) == []


@pytest.fixture(scope="module")
def arm3_dead(tmp_path_factory) -> tuple[SeaRobot, SeaLog, SeaLog, Path, Path]:
    """arm3's 6 s excitation, and the same log with the shoulder's sensor dead (its noise
    around zero), both written as CSV."""
    r = SeaRobot.from_yaml("arm3")
    log = run_scenario(r, excitation(r, duration=6.0, seed=2), seed=1).log
    acc = log.acc.copy()
    fin = np.isfinite(acc[:, 1, 0])
    acc[fin, 1] = np.random.default_rng(0).normal(0.0, 0.01, (int(fin.sum()), 3))
    dead = replace(log, acc=acc)
    d = tmp_path_factory.mktemp("health")
    write_log(d / "clean.csv", log)
    write_log(d / "dead.csv", dead)
    return r, log, dead, d / "clean.csv", d / "dead.csv"


def test_a_dead_sensor_is_found_and_dropping_it_restores_the_estimate(arm3_dead) -> None:
    """With the shoulder's accelerometer dead the arm filter's DE is wrong by newton-metres
    and the NIS medians are far above the limit on every joint (the filter couples them);
    left out, the NIS is consistent again and DE is within 3x its clean error (it lost a
    sensor) and far from the faulty one. The clean log has no stretch."""
    r, log, dead, _, _ = arm3_dead
    st = EstimatorSettings.from_config(r, filter="arm")
    assert log.truth is not None

    def run(lg: SeaLog):
        e = estimate_log(r, lg, st)
        err = np.sqrt(np.mean((e["tau_de"] - log.truth.tau_ext) ** 2, axis=0))
        return err, inconsistent_stretches(e.t, e["nis"], r.joint_names)

    err_clean, found = run(log)
    assert found == []
    err_dead, found = run(dead)
    assert {s.name for s in found} == set(r.joint_names)
    assert max(s.median for s in found) > 10 * NIS_FAULT_LIMIT
    assert np.all(err_dead > 20 * err_clean), (err_dead, err_clean)
    acc = dead.acc.copy()
    acc[:, 1] = np.nan
    err_drop, found = run(replace(dead, acc=acc))
    assert found == []
    assert np.all(err_drop < 3 * err_clean) and np.all(err_drop < 0.1 * err_dead)


def test_cli_estimate_refuses_a_faulty_sensor_and_drops_it(arm3_dead, tmp_path, capsys) -> None:
    """``estimate`` exits 1 with the stretches, the sensor whose removal clears them and the
    way out; ``--drop-sensor acc_link2`` exits 0; an unknown name is refused (2) naming the
    sensors; the clean log exits 0 without the message."""
    _, _, _, clean, dead = arm3_dead
    out = tmp_path / "e.csv"
    assert main(["estimate", "arm3", str(dead), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "a sensor is faulty" in err and "joint shoulder" in err
    assert "without acc_link2 every joint is consistent again" in err
    assert "--drop-sensor acc_link2" in err
    assert out.exists()  # written: the estimates are what one diagnoses with
    out2 = tmp_path / "e2.csv"
    cmd = ["estimate", "arm3", str(dead), "--out", str(out2), "--quiet"]
    assert main([*cmd, "--drop-sensor", "acc_link2"]) == 0
    assert "readings of acc_link2 left out" in capsys.readouterr().out
    out3 = tmp_path / "e3.csv"
    bad = ["estimate", "arm3", str(dead), "--out", str(out3), "--drop-sensor", "acc_link9"]
    assert main(bad) == 2
    assert "no accelerometer 'acc_link9'" in capsys.readouterr().err and not out3.exists()
    assert main(["estimate", "arm3", str(clean), "--out", str(out3), "--quiet"]) == 0
    assert "faulty" not in capsys.readouterr().err


def test_the_faulty_sensor_is_isolated_where_the_largest_nis_points_elsewhere(arm3_dead) -> None:
    """With the bank, arm3's dead shoulder sensor gives the *elbow* the largest NIS (its
    measured offsets carry the shoulder's readings there), so the largest NIS would name the
    wrong sensor; estimating again without each sensor in turn names acc_link2 alone, with
    the bank and with the arm filter."""
    r, _, dead, _, _ = arm3_dead
    for kind in ("joint", "arm"):
        st = EstimatorSettings.from_config(r, filter=kind)
        e = estimate_log(r, dead, st)
        found = inconsistent_stretches(e.t, e["nis"], r.joint_names)
        worst = max(found, key=lambda s: s.median)
        if kind == "joint":
            assert worst.name == "elbow"  # the largest NIS is not on the faulty link
        left = isolate_fault(r, dead, st, worst)
        assert [n for n, v in left.items() if v <= NIS_FAULT_LIMIT] == ["acc_link2"], left
    with pytest.raises(InputError, match="no accelerometer 'acc_x'"):
        without_sensors(dead, ["acc_x"])


def test_the_online_monitor_is_the_sliding_median_and_trips_on_every_offline_stretch():
    """OnlineHealth against numpy: at every tick a joint is bad exactly when more than half of
    the finite NIS values of its last window exceed the limit, which is the window's median
    exceeding it where their count is odd (NaN values left out, as nanmedian does); it goes
    bad once per stretch; and on every block the offline rule (inconsistent_stretches)
    marks bad it is bad by that block's end."""
    from sea_multilink.estimation.health import OnlineHealth, inconsistent_stretches

    rng = np.random.default_rng(5)
    Ts, window = 0.01, 0.51  # 51 ticks
    N, names = 2000, ("a", "b")
    nis = rng.chisquare(3, (N, 2))
    nis[300:320, 0] = 1e5  # a burst shorter than half a window: not a fault
    nis[700:1000, 0] = rng.uniform(1e3, 1e5, 300)  # a fault
    nis[1200:1260, 1] = 2e4  # straddling the blocks at 1224
    nis[rng.random((N, 2)) < 0.05] = np.nan
    t = np.arange(N) * Ts
    mon = OnlineHealth(names, Ts, window_s=window, limit=1000.0)
    w = mon.window
    assert w == 51
    bad, newly = np.zeros((N, 2), bool), np.zeros((N, 2), bool)
    for k in range(N):
        mon.update(nis[k])
        bad[k], newly[k] = mon.bad, mon.newly
        if k + 1 >= w:
            win = nis[k + 1 - w : k + 1]
            with np.errstate(all="ignore"):
                med = np.nanmedian(win, axis=0)
                over = 2 * (win > 1000.0).sum(axis=0) > np.isfinite(win).sum(axis=0)
            np.testing.assert_array_equal(bad[k], over)
            odd = np.isfinite(win).sum(axis=0) % 2 == 1
            np.testing.assert_array_equal(bad[k][odd], (med > 1000.0)[odd])
        else:
            assert not bad[k].any()
    starts = np.diff(bad.astype(int), axis=0, prepend=0) == 1
    np.testing.assert_array_equal(newly, starts)
    assert not bad[:700, 0].any() and bad[700:1000, 0].any() and bad[1200:1300, 1].any()
    for s in inconsistent_stretches(t, nis, names, window_s=window, limit=1000.0):
        first_block_end = int(np.searchsorted(t, s.t0)) + w - 1
        assert bad[: first_block_end + 1, s.joint].any()


def test_a_filter_far_less_certain_than_its_errors_is_named() -> None:
    """The NIS median of a consistent filter is at least χ²₁'s 0.45; one whose process noise is
    far too large for a joint reads ~0.003 (a user's SO-101 with arm-dynamics)."""
    rng = np.random.default_rng(0)
    names = ("a", "b", "c")
    dof = np.array([1, 4, 7])
    nis = rng.chisquare(dof, (5000, 3))
    assert quiet_joints(nis, names) == []
    nis[:, 1] *= 0.003
    nis[::3, 2] = 0.0  # ticks without a measurement: not counted
    ((name, med),) = quiet_joints(nis, names)
    assert name == "b" and med == pytest.approx(0.003 * 3.36, rel=0.1)


def test_no_filter_of_the_clean_log_is_named_too_uncertain(arm3_dead, tmp_path, capsys) -> None:
    """The warning of :func:`quiet_joints` on `estimate`: none on arm3's clean log with any
    of the three filters (their NIS medians 2-4)."""
    _, _, _, clean, _ = arm3_dead
    for f in ("joint", "arm", "arm-dynamics"):
        out = tmp_path / f"{f}.csv"
        assert (
            main(["estimate", "arm3", str(clean), "--quiet", "--filter", f, "--out", str(out)]) == 0
        )
        assert "NIS median is" not in capsys.readouterr().err, f
