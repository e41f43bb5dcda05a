"""What a user's own recordings get wrong and every format check passes: an encoder counting the
other way (sea_multilink/inputs/direction.py), θ on the motor side or negated, encoder counts
(sea_multilink/inputs/units.py). Each mistake is made on a simulated log of a bundled robot,
and each clean log (cut mid-motion, with dropouts) must pass."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sea_multilink.cli import main
from sea_multilink.errors import InputError
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.inputs.direction import direction_check
from sea_multilink.inputs.units import check_units
from sea_multilink.log import SeaLog, write_log
from sea_multilink.robot import SeaRobot


@pytest.fixture(scope="module")
def runs(rig_seven_stage, arm3_seven_stage) -> dict[str, tuple[SeaRobot, SeaLog]]:
    """Clean logs: the rig's and arm3's seven-stage runs, 6 s of excitation of the rig, tilt3
    and the Panda."""
    out = {
        "paper_rig seven-stage": (SeaRobot.from_yaml("paper_rig"), rig_seven_stage.log),
        "arm3 seven-stage": (SeaRobot.from_yaml("arm3"), arm3_seven_stage.log),
    }
    for name in ("paper_rig", "tilt3", "panda"):
        robot = SeaRobot.from_yaml(name)
        out[f"{name} excitation"] = (
            robot,
            run_scenario(robot, excitation(robot, duration=6.0), seed=1).log,
        )
    return out


def negated(log: SeaLog, j: int, *, q: bool = True, theta: bool = True) -> SeaLog:
    qq, th = log.q.copy(), log.theta.copy()
    if q:
        qq[:, j] *= -1
    if theta:
        th[:, j] *= -1
    return dataclasses.replace(log, q=qq, theta=th)


def cut_with_dropout(log: SeaLog) -> SeaLog:
    """The log from 1.3 s on (mid-motion), with 0.3 s of every q, θ and acc cell empty."""
    k0 = int(np.searchsorted(log.t, 1.3))
    q, theta, acc = log.q[k0:].copy(), log.theta[k0:].copy(), log.acc[k0:].copy()
    mid = len(q) // 2
    gap = slice(mid, mid + int(0.3 / (log.t[1] - log.t[0])))
    q[gap], theta[gap], acc[gap] = np.nan, np.nan, np.nan
    return dataclasses.replace(
        log, t=log.t[k0:], q=q, theta=theta, acc=acc, tau_m=log.tau_m[k0:], truth=None,
        tau_ext_ref=None, tau_d=None, f_d=None, contact_names=(), gyro=None,
    )  # fmt: skip


@pytest.mark.parametrize(
    "case",
    [
        "paper_rig seven-stage",
        "arm3 seven-stage",
        "paper_rig excitation",
        "tilt3 excitation",
        "panda excitation",
    ],
)
def test_clean_logs_pass_and_each_reversed_joint_is_named(runs, case):
    robot, log = runs[case]
    for clean in (log, cut_with_dropout(log)):
        res = direction_check(robot, clean)
        assert res is not None and res.reversed == (), (case, res)
        check_units(robot, clean, "clean.csv")
    res = direction_check(robot, log)
    assert res is not None
    tested = [j for j, name in enumerate(robot.joint_names) if name not in res.untested]
    assert tested, (case, res.untested)
    for j in tested:
        name = robot.joint_names[j]
        for bad in (negated(log, j), cut_with_dropout(negated(log, j))):
            found = direction_check(robot, bad)
            assert found is not None and found.reversed == (name,), (case, name, found)
            # the residual once negated is the clean log's, far under the logged one
            assert found.residual[1] < 0.5 * found.residual[0]
        # by the accelerometers; by the limits where negated values leave them (panda_joint4)
        negated_msg = f"q.{name} and theta.{name} look negated|q.{name}: .* once negated"
        with pytest.raises(InputError, match=negated_msg):
            check_units(robot, negated(log, j), "reversed.csv")


def test_two_reversed_joints_are_both_named(runs):
    robot, log = runs["panda excitation"]
    res = direction_check(robot, negated(negated(log, 1), 3))
    assert res is not None and sorted(res.reversed) == ["panda_joint2", "panda_joint4"]


def test_a_joint_that_did_not_move_is_named_as_not_tested(runs):
    robot, log = runs["paper_rig excitation"]
    still = dataclasses.replace(log, q=np.full_like(log.q, 0.3), theta=np.full_like(log.theta, 0.3))
    notes: list[str] = []
    check_units(robot, still, "still.csv", notes=notes)
    assert len(notes) == 1 and "joint not tested" in notes[0] and "moved too little" in notes[0]


def test_the_cli_refuses_a_reversed_joint_before_estimating(runs, tmp_path, capsys):
    _robot, log = runs["arm3 seven-stage"]
    path = write_log(tmp_path / "rev.csv", negated(log, 1))
    out = tmp_path / "e.csv"
    assert main(["estimate", "arm3", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "q.shoulder and theta.shoulder look negated" in err and not out.exists()
    assert main(["log-info", str(path), "--config", "arm3"]) == 2
    assert "look negated" in capsys.readouterr().err


@pytest.mark.parametrize(
    "case", ["tilt3 excitation", "panda excitation", "arm3 seven-stage", "paper_rig seven-stage"]
)
def test_a_reversed_motor_encoder_is_refused(runs, case):
    """θ negated, q not: θ - q ≈ -2q, beyond torque_limit / K where the joint is away from
    zero or swings over more than torque_limit / K (a joint at zero reads the same either
    way)."""
    robot, log = runs[case]
    bound = robot.torque_limit / robot.K
    away = [
        j
        for j in range(robot.n)
        if np.median(np.abs(2 * log.q[:, j])) > 2 * bound[j]
        or np.ptp(np.percentile(2 * log.q[:, j], [1, 99])) > 4 * bound[j]
    ]
    assert away
    for j in away:
        name = robot.joint_names[j]
        with pytest.raises(InputError, match=f"theta.{name} - q.{name} is .* once negated: the"):
            check_units(robot, negated(log, j, q=False), "theta_rev.csv")


def test_a_motor_side_theta_is_named_not_degrees(runs):
    robot, log = runs["paper_rig excitation"]
    N = float(robot.gear_ratio[0])
    bad = dataclasses.replace(log, theta=log.theta * N)
    with pytest.raises(InputError, match="looks like the motor-side angle") as e:
        check_units(robot, bad, "motor_side.csv")
    assert "degrees" not in str(e.value) and f"divide it by {N:g}" in str(e.value)


def test_encoder_counts_are_named_with_the_configured_bits(runs, tmp_path, capsys):
    robot, log = runs["paper_rig excitation"]
    cfg = robot.config.joints[0]
    per_q = 2**cfg.link_encoder_bits / (2 * np.pi)
    per_theta = 2**cfg.motor_encoder_bits * cfg.gear_ratio / (2 * np.pi)
    counts = dataclasses.replace(
        log, q=np.round(log.q * per_q), theta=np.round(log.theta * per_theta)
    )
    path = write_log(tmp_path / "counts.csv", counts)
    assert main(["estimate", "paper_rig", str(path), "--out", str(tmp_path / "e.csv")]) == 2
    err = capsys.readouterr().err
    assert "q.joint looks like encoder counts (integer values" in err
    assert f"2^{cfg.link_encoder_bits}/2π (link_encoder_bits = {cfg.link_encoder_bits})" in err
    assert f"motor_encoder_bits = {cfg.motor_encoder_bits}" in err
    assert main(["log-info", str(path), "--config", "paper_rig"]) == 2
    assert "looks like encoder counts" in capsys.readouterr().err
