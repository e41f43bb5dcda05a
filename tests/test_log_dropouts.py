"""Encoder dropouts (empty q.* / theta.* cells) and lost ticks in a CSV log: read, estimated
through, counted, and refused only when a stretch is too long (docs/log-format.md, "Empty
cells"). The paper's rig mid-swing (3 s of excitation, seed 1)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from sea_multilink.cli import main
from sea_multilink.estimation.estimates_file import read_estimates
from sea_multilink.estimation.estimator import (
    ONLINE_FIELDS,
    EstimatorSettings,
    estimate_log,
)
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import SeaLog, read_log, write_log
from sea_multilink.robot import SeaRobot

START = 1000  # the dropout's first tick (t = 2.0 s, mid-swing)
SETTLE = 50  # ticks after the encoder is back before "outside the dropout" starts [0.1 s]


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> tuple[SeaRobot, SeaLog, Path]:
    """The rig moving (3 s of excitation, 1500 ticks, truth) and its log file."""
    robot = SeaRobot.from_yaml("paper_rig")
    res = run_scenario(robot, excitation(robot, duration=3.0), seed=1)
    path = write_log(tmp_path_factory.mktemp("rig") / "log.csv", res.log, meta=res.meta)
    return robot, res.log, path


@pytest.fixture(scope="module")
def rig_long() -> SeaLog:
    """The rig moving for 8 s (identification leaves 0.48 s at each end and around a gap)."""
    robot = SeaRobot.from_yaml("paper_rig")
    return run_scenario(robot, excitation(robot, duration=8.0), seed=1).log


def without(log: SeaLog, group: str, ticks: int) -> SeaLog:
    """The log with ``ticks`` empty cells of ``group`` (q or theta) from START."""
    x = getattr(log, group).copy()
    x[START : START + ticks] = np.nan
    return dataclasses.replace(log, **{group: x})


def errors(robot: SeaRobot, log: SeaLog, attr: str, sl: np.ndarray, **kw: object) -> float:
    est = estimate_log(robot, log, EstimatorSettings.from_config(robot, **kw))
    assert log.truth is not None
    truth = {"tau_de": log.truth.tau_ext, "q": log.truth.q, "ddq": log.truth.ddq}[attr]
    return float(np.max(np.abs(est[attr] - truth)[sl]))


@pytest.mark.parametrize("ticks", [1, 50])
@pytest.mark.parametrize("kw", [{"filter": "joint"}, {"filter": "arm"}, {"filter": "arm-dynamics"}])
def test_an_encoder_dropout_mid_swing_is_predicted_through(rig, tmp_path, ticks, kw):
    """1 and 50 ticks without a link-encoder sample, mid-swing: read from the CSV, the filter
    predicts through them on its accelerometer, and outside the dropout (after SETTLE ticks)
    every estimate stays within its healthy error (the clean run's largest, +2 %)."""
    robot, log, _ = rig
    path = write_log(tmp_path / "drop.csv", without(log, "q", ticks))
    back = read_log(path, robot)
    assert int(np.isnan(back.q).sum()) == ticks
    outside = np.r_[200:START, START + ticks + SETTLE : log.n_ticks]  # the start settles too
    for attr in ("tau_de", "q", "ddq"):
        healthy = errors(robot, log, attr, outside, **kw)
        damaged = errors(robot, back, attr, outside, **kw)
        assert damaged <= 1.02 * healthy + 1e-9, (attr, damaged, healthy)
    est = estimate_log(robot, back, EstimatorSettings.from_config(robot, **kw))
    for _, attr in ONLINE_FIELDS:  # every estimate exists through the dropout
        assert np.isfinite(est[attr]).all(), attr
    inside = slice(START, START + ticks)
    q_err = np.max(np.abs(est["q"] - log.truth.q)[inside])  # type: ignore[union-attr]
    assert q_err < 20 * robot.link_encoder_step[0]  # the accelerometer keeps q̂ on track


def test_the_smoother_steps_through_a_dropout(rig):
    robot, log, _ = rig
    outside = np.r_[200:START, START + 50 + SETTLE : log.n_ticks - 200]
    clean = estimate_log(
        robot, log, EstimatorSettings.from_config(robot, filter="arm"), smooth=True
    )
    est = estimate_log(
        robot, without(log, "q", 50), EstimatorSettings.from_config(robot, filter="arm"),
        smooth=True,
    )  # fmt: skip
    assert log.truth is not None
    for attr, truth in (("tau_de", log.truth.tau_ext), ("q", log.truth.q)):
        assert np.isfinite(est[attr]).all()
        healthy = np.max(np.abs(clean[attr] - truth)[outside])
        assert np.max(np.abs(est[attr] - truth)[outside]) <= 1.02 * healthy + 1e-9, attr
    # the zero-phase reference has no value where there was no sample
    assert np.isnan(est["dq_smooth"][START : START + 50]).all()
    assert np.isfinite(np.delete(est["dq_smooth"], np.s_[START : START + 50], axis=0)).all()


def test_no_torque_estimate_where_the_motor_angle_has_no_sample(rig):
    """A missing θ: the recursions carry the last one through, but no τ_ext is presented
    from it (it would be K·Δθ off); the ticks after are the clean run's within what the
    observers' memory of those ticks leaves."""
    robot, log, _ = rig
    clean = estimate_log(robot, log)
    est = estimate_log(robot, without(log, "theta", 5))
    for _, attr in (("", "tau_de"), ("", "tau_mob"), ("", "tau_rtob")):
        assert np.isnan(est[attr][START : START + 5]).all(), attr
        assert np.isfinite(np.delete(est[attr], np.s_[START : START + 5], axis=0)).all()
    after = slice(START + 5, None)
    np.testing.assert_array_equal(est["tau_de"][after], clean["tau_de"][after])  # memoryless
    np.testing.assert_array_equal(est["q"], clean["q"])  # the filter does not read θ


def test_the_cli_counts_the_dropout_and_refuses_a_long_one(rig, tmp_path, capsys):
    robot, log, _ = rig
    short = write_log(tmp_path / "short.csv", without(log, "q", 50))
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(short), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "inputs left out: 50 empty q cells (predicted through), 0 empty theta cells" in text
    assert "0 non-finite" in text
    assert "empty q.joint: 50 of 1500 ticks (3.33 %), longest 50 tick(s) (0.1 s)" in text
    back = read_estimates(out, robot.joint_names)
    assert back.samples["q.joint"] == 1450
    assert main(["evaluate", str(out), str(short)]) == 0
    text = capsys.readouterr().out
    assert "input coverage (samples present and not gated): q.joint 96.67 %" in text
    # the estimates against another log of the same ticks (no dropout): its coverage is not
    # that log's, and the table would compare the other log's estimates: refused
    whole = write_log(tmp_path / "whole.csv", log)
    assert main(["evaluate", str(out), str(whole)]) == 2
    assert "was not estimated from" in capsys.readouterr().err
    assert main(["log-info", str(short)]) == 0
    assert "empty q.joint: 50 of 1500 ticks" in capsys.readouterr().out
    # 0.3 s without the link encoder: not a result, naming the column and the stretch
    long = write_log(tmp_path / "long.csv", without(log, "q", 150))
    assert main(["estimate", "paper_rig", str(long), "--out", str(out), "--quiet", "--force"]) == 1
    err = capsys.readouterr().err
    assert (
        "not a result: q.joint: no sample for 150 tick(s) (0.3 s), t = 2.0000..2.2980 s "
        "(ticks 1000-1149), longer than --max-gap 0.1 s" in err
    )
    assert main(["estimate", "paper_rig", str(long), "--out", str(out), "--quiet",
                 "--max-gap", "0.5", "--force"]) == 0  # fmt: skip


@pytest.mark.parametrize("command", ["identify", "calibrate"])
def test_identify_and_calibrate_leave_an_empty_encoder_cell_out(
    rig_long, tmp_path, capsys, command
):
    """An empty q cell is a gap: the CLI names the column, and the samples within the filter's
    settling time of it are left out and counted (identification/edges.py)."""
    log = rig_long
    path = write_log(tmp_path / "drop.csv", without(log, "q", 1))
    args = ["--sensor", "acc"] if command == "calibrate" else []
    out = tmp_path / "result.yaml"
    assert main([command, "paper_rig", str(path), "--out", str(out), *args]) in (0, 1)
    text = capsys.readouterr().out
    assert "empty q.joint: 1 of 4000 ticks" in text
    assert out.exists()
    if command == "identify":
        assert "for empty q cells: 1 empty, 480 within that of one" in text
    else:
        assert "1 empty, 480 near empty" in text


def test_identify_says_how_little_is_left_by_column_and_stretch(rig, tmp_path, capsys):
    """Empty q cells that leave less than 1 s to fit: exit 2, naming the column, the stretch
    and how much usable log remains (3 s of log, q empty for ticks 600-749: 0.48 s (240
    ticks) left out at each end and on each side of the gap leaves ticks 240-359 and
    990-1259, 0.78 s)."""
    _robot, log, _ = rig
    q = log.q.copy()
    q[600:750] = np.nan
    path = write_log(tmp_path / "drop.csv", dataclasses.replace(log, q=q))
    out = tmp_path / "result.yaml"
    assert main(["identify", "paper_rig", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "150 with an empty q cell" in err
    assert "usable: 0.78 s" in err
    assert "q.joint: no sample for 150 tick(s) (0.3 s), t = 1.2000..1.4980 s" in err
    assert not out.exists()


def test_a_bus_error_on_an_arm_is_predicted_through_by_the_arm_filter():
    """arm3 (a base yaw whose axis is vertical: its accelerometer says nothing of its angle),
    every link encoder missing for 50 ticks mid-swing: the arm filter keeps q̂ within a few
    encoder steps on the other links' sensors, DE inside the dropout within twice its healthy
    error, and outside it the clean run's errors (benchmarks/encoder_dropout.py --robot arm3
    prints the table for longer dropouts)."""
    robot = SeaRobot.from_yaml("arm3")
    log = run_scenario(robot, excitation(robot, duration=3.0), seed=1).log
    assert log.truth is not None
    damaged = without(log, "q", 50)
    settings = EstimatorSettings.from_config(robot, filter="arm")
    clean, est = estimate_log(robot, log, settings), estimate_log(robot, damaged, settings)
    outside = np.r_[200:START, START + 50 + SETTLE : log.n_ticks]
    inside = slice(START, START + 50)
    for attr, truth in (("tau_de", log.truth.tau_ext), ("q", log.truth.q), ("ddq", log.truth.ddq)):
        healthy = np.max(np.abs(clean[attr] - truth)[outside])
        assert np.max(np.abs(est[attr] - truth)[outside]) <= 1.02 * healthy + 1e-9, attr
    q_steps = np.abs(est["q"] - log.truth.q)[inside] / robot.link_encoder_step
    assert q_steps.max() < 5.0
    de_healthy = np.max(np.abs(clean["tau_de"] - log.truth.tau_ext)[outside])
    assert np.max(np.abs(est["tau_de"] - log.truth.tau_ext)[inside]) < 2 * de_healthy
