"""Stretches without any measurement (lost ticks) on an arm, a time column in the wrong unit,
and what the gap report counts (the new-user trial of issue #12's estimator): no division by
zero after a long prediction, the refusal before estimating, the restart after a lost stretch
with its estimates not presented, the observers' gains matched away from the gaps.
arm3 swinging (3 s of excitation, seed 1, 1500 ticks)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sea_multilink.cli import main
from sea_multilink.errors import LogFormatError
from sea_multilink.estimation import kernels
from sea_multilink.estimation.estimator import (
    ONLINE_FIELDS,
    RECOVERY_S,
    EstimatorSettings,
    OnlineEstimator,
    estimate_log,
    lost_stretches,
    measurements_of,
)
from sea_multilink.estimation.tuning import (
    match_observer_gains,
    settling_after_gaps,
    with_matched_observers,
)
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import SeaLog, gap_report, read_log, write_log
from sea_multilink.robot import SeaRobot

START, STOP = 600, 1000  # the lost stretch: t = 1.2..2.0 s, mid-swing (0.8 s)


@pytest.fixture(scope="module")
def arm3() -> tuple[SeaRobot, SeaLog]:
    robot = SeaRobot.from_yaml("arm3")
    return robot, run_scenario(robot, excitation(robot, duration=3.0), seed=1).log


def lose(log: SeaLog, start: int, stop: int, *, tau_m: bool = False) -> SeaLog:
    """Every measurement cell of ticks start:stop empty (q, θ, the accelerometers; the
    command τ_m too with ``tau_m``), as the rig runner writes a tick lost on the wire."""
    q, theta, acc, cmd = log.q.copy(), log.theta.copy(), log.acc.copy(), log.tau_m.copy()
    q[start:stop] = theta[start:stop] = acc[start:stop] = np.nan
    if tau_m:
        cmd[start:stop] = np.nan
    return dataclasses.replace(log, q=q, theta=theta, acc=acc, tau_m=cmd)


def rows_of(log: SeaLog, idx: np.ndarray) -> SeaLog:
    """The ticks idx of a log without truth (rows left out of the file)."""
    return dataclasses.replace(
        log, t=log.t[idx], q=log.q[idx], theta=log.theta[idx], tau_m=log.tau_m[idx],
        acc=log.acc[idx],
        tau_ext_ref=None if log.tau_ext_ref is None else log.tau_ext_ref[idx],
    )  # fmt: skip


def test_a_singular_innovation_block_gives_nan_not_a_division_by_zero():
    """grouped_nis of a block that is not numerically positive definite (the second pivot of
    [[1, 1], [1, 1]] is exactly 0: the compiled kernel raised ZeroDivisionError) is NaN; a
    positive definite block gives νᵀ S⁻¹ ν."""
    nu = np.array([1.0, 2.0])
    out = np.zeros(1)
    group = np.zeros(2, dtype=np.int64)
    kernels.grouped_nis(nu, np.ones((2, 2)), group, 1, out)
    assert np.isnan(out[0])
    S = np.array([[2.0, 0.5], [0.5, 1.0]])
    kernels.grouped_nis(nu, S, group, 1, out)
    assert out[0] == pytest.approx(nu @ np.linalg.solve(S, nu))


def test_the_arm_filter_survives_long_predictions(arm3):
    """The arm filter itself (no restart: that is the estimator's) through 6 s of prediction
    without any measurement, then a tick with every sensor, four times (the trial's logs with
    t in ms: one row every 1000 ticks). The prior grows until R is lost to rounding in
    H P Hᵀ + R: on main the fourth such tick raised ZeroDivisionError in the compiled
    arm_tick (a Cholesky pivot of exactly 0 in the grouped NIS); now the NIS that is not
    defined is NaN, λ is kept where no NIS is finite, and the state stays finite."""
    robot, log = arm3
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    at = measurements_of(log)
    est.step(at(0))
    arm = est.arm
    assert arm is not None
    nothing = np.zeros_like(est._used)
    undefined = 0
    for _ in range(4):
        for _ in range(2999):
            assert arm.tick(est._z, nothing)
        scale = arm.jerk_scale.copy()
        est._measurements(at(0))
        arm.tick(est._z, est._used)  # must not raise
        assert np.isfinite(arm.x).all() and np.isfinite(arm.P).all()
        bad = ~np.isfinite(arm.nis)
        undefined += int(bad.sum())
        np.testing.assert_array_equal(arm.jerk_scale[bad], scale[bad])
    assert undefined > 0  # the case that divided by zero was reached


@pytest.mark.parametrize("kind", ["arm", "joint", "arm-dynamics"])
def test_a_lost_stretch_restarts_the_filters_and_is_not_presented(arm3, kind):
    """0.8 s of every measurement lost mid-swing: each filter restarts on the first tick
    after it; the estimates inside it and RECOVERY_S after it are NaN, finite elsewhere; after
    that DE's error is the clean run's (before: the elbow's q̂ ran to 15.8 rad during a 1.2 s
    loss, DE 967 N·m off 0.1 s after it, docs/estimation.md)."""
    robot, log = arm3
    settings = EstimatorSettings.from_config(robot, filter=kind)
    clean = estimate_log(robot, log, settings)
    est = estimate_log(robot, lose(log, START, STOP), settings)
    assert est.restarts == 1 and est.restart_ticks == (STOP,)
    settle = round(RECOVERY_S / log.Ts)
    hidden = np.zeros(log.n_ticks, bool)
    hidden[START : STOP + settle] = True
    np.testing.assert_array_equal(lost_stretches(lose(log, START, STOP)), hidden)
    for _, attr in ONLINE_FIELDS:
        if attr in ("nis", "gated"):
            continue
        assert np.isnan(est[attr][hidden]).all(), attr
        assert np.isfinite(est[attr][~hidden]).all(), attr
    assert log.truth is not None
    after = slice(STOP + settle, log.n_ticks)
    for attr, truth in (("tau_de", log.truth.tau_ext), ("q", log.truth.q)):
        healthy = np.abs(clean[attr] - truth)[after].max()
        assert np.abs(est[attr] - truth)[after].max() <= 1.05 * healthy + 1e-9, attr


def test_online_the_estimate_says_when_it_is_not_to_be_used(arm3):
    """A controller reading OnlineEstimator.step during a lost stretch saw q̂ drift (its jerk
    random walk) with nothing to tell it apart: Estimate.valid is False from the tick the
    stretch passes lost_ticks until RECOVERY_S after the restart, the offline pass's NaN
    mask less the stretch's first lost_ticks ticks (online not yet known to be one)."""
    from sea_multilink.estimation.estimator import lost_ticks

    robot, log = arm3
    lossy = lose(log, START, STOP)
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot))
    at = measurements_of(lossy)
    valid = np.array([est.step(at(k)).valid for k in range(lossy.n_ticks)])
    expected = ~lost_stretches(lossy)
    expected[START : START + lost_ticks(log.Ts)] = True
    np.testing.assert_array_equal(valid, expected)
    assert (~valid).sum() == STOP - START - lost_ticks(log.Ts) + round(RECOVERY_S / log.Ts)


def test_the_observer_gains_are_matched_away_from_the_gaps(arm3):
    """20 ticks with every cell empty (τ_m included) and a 0.8 s lost stretch: the matched MOB
    gains and RTOB cutoffs are the clean log's within 15 % (before: the observers' transient
    after the gap entered the noise comparison, MOB 51 -> 4.6 1/s on the trial's log)."""
    robot, log = arm3
    clean = estimate_log(robot, log, signals=True)
    k_clean, g_clean, _ = match_observer_gains(robot, log, clean)
    for damaged in (lose(log, START, START + 20, tau_m=True), lose(log, START, STOP)):
        est = estimate_log(robot, damaged, signals=True)
        k_o, g_r, _ = match_observer_gains(robot, damaged, est)
        # (the noise of 0.8 s less log: within 11 % here)
        np.testing.assert_allclose(k_o, k_clean, rtol=0.15)
        np.testing.assert_allclose(g_r, g_clean, rtol=0.15)
    matched, _ = with_matched_observers(robot, damaged, est)
    assert np.isnan(matched["tau_mob"][START:STOP]).all()


def test_frequent_dropouts_leave_most_of_the_log_to_the_noise_comparison(arm3):
    """One q cell missing every 40 ticks: 0.1 s of settling after each would leave nothing
    to compare; then only the ticks without a sample are left out."""
    _, log = arm3
    q = log.q.copy()
    q[::40, 1] = np.nan
    sparse = dataclasses.replace(log, q=q)
    left_out = settling_after_gaps(sparse)[:, 0]
    np.testing.assert_array_equal(left_out, ~np.isfinite(q).all(axis=1))
    once = settling_after_gaps(lose(log, START, START + 20))[:, 0]
    assert once.sum() == 20 + round(RECOVERY_S / log.Ts)  # the gap and 0.1 s after it


def test_estimate_refuses_a_six_second_loss_before_estimating(arm3, tmp_path, capsys):
    """6 s of every measurement lost (the trial's SO-101 and l27 logs: a traceback, exit 1):
    the project's 'not a result' before the filters run, nothing written; with --max-gap
    raised, the estimate is made, the stretch named and left out, exit 0."""
    robot, log = arm3
    n_lost = 3000
    tail = log.ticks(START)
    cut = log.ticks(0, START)
    N = START + n_lost + tail.n_ticks
    nan = np.full((n_lost, robot.n), np.nan)
    long = SeaLog(
        t=np.arange(N) * log.Ts,
        joint_names=log.joint_names,
        sensor_names=log.sensor_names,
        q=np.concatenate([cut.q, nan, tail.q]),
        theta=np.concatenate([cut.theta, nan, tail.theta]),
        tau_m=np.concatenate([cut.tau_m, np.repeat(cut.tau_m[-1:], n_lost, 0), tail.tau_m]),
        acc=np.concatenate([cut.acc, np.full((n_lost, *log.acc.shape[1:]), np.nan), tail.acc]),
    )
    path = write_log(tmp_path / "lost6s.csv", long)
    out = tmp_path / "est.csv"
    assert main(["estimate", "arm3", str(path), "--out", str(out), "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert (
        "not a result: q.base_yaw: no sample for 3000 tick(s) (6 s), t = 1.2000..7.1980 s "
        "(ticks 600-3599), longer than --max-gap 0.1 s" in captured.err
    )
    assert "nothing estimated" in captured.err
    assert "ticks lost (no measurement at all): 3000 of" in captured.out
    assert not out.exists()
    assert main(["estimate", "arm3", str(path), "--out", str(out), "--quiet",
                 "--max-gap", "10"]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "filters restarted 1 time(s) after a long gated or lost stretch" in text
    assert f"no estimates at {n_lost + round(RECOVERY_S / log.Ts)} ticks" in text


def test_a_time_column_in_milliseconds_is_refused(arm3, tmp_path, capsys):
    """t × 1000 (ms) was read as 1997001 lost ticks of 1999001; now refused naming the file,
    t, the median spacing, Ts and the unit. One row every 3 ticks: refused with the spacing.
    A log that lost 40 % of its ticks (its median spacing Ts) is still read."""
    robot, log = arm3
    ms = write_log(tmp_path / "ms.csv", dataclasses.replace(log, t=log.t * 1000.0, truth=None))
    with pytest.raises(LogFormatError) as e:
        read_log(ms, robot)
    text = str(e.value)
    for part in ("ms.csv", "column 't'", "median spacing of t is 2.0 s", "1000 Ts",
                 "Ts = 0.002 s", "milliseconds", "t / 1000"):  # fmt: skip
        assert part in text, part
    assert main(["log-info", str(ms), "--config", "arm3"]) != 0
    assert "milliseconds" in capsys.readouterr().err
    rows = dataclasses.replace(log, truth=None)
    with pytest.raises(LogFormatError, match="one row every 3 ticks"):
        read_log(write_log(tmp_path / "sparse.csv", rows_of(rows, np.arange(0, 1500, 3))), robot)
    holes = np.ones(rows.n_ticks, bool)
    holes[100:700] = False  # 600 of 1500 ticks missing from the file
    gappy = rows_of(rows, np.flatnonzero(holes))
    back = read_log(write_log(tmp_path / "gappy.csv", gappy), robot)
    assert back.n_ticks == rows.n_ticks and gap_report(back).lost == 600


def test_lost_ticks_are_those_without_any_measurement(arm3):
    """Only q and θ empty, the accelerometers sampling: not lost (the trial's so101
    exc-mid-drop printed 'ticks lost (no measurement at all): 30'); every cell empty: lost."""
    _, log = arm3
    encoders = dataclasses.replace(
        log,
        q=np.where(np.arange(log.n_ticks)[:, None] // 30 == 20, np.nan, log.q),
        theta=np.where(np.arange(log.n_ticks)[:, None] // 30 == 20, np.nan, log.theta),
    )
    report = gap_report(encoders)
    assert report.lost == 0 and report.missing["q.shoulder"] == 30
    assert not any(line.startswith("ticks lost") for line in report.lines())
    assert gap_report(lose(log, 600, 630)).lost == 30
