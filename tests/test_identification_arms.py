"""Identification on arms we did not design (issue 11, part 6): K from dynamic data, the
link side of an arm whose joint origins carry rotations (tests/data/arms/rot3.urdf, not a
bundled robot) from a recording cut mid-motion with a dropout, poorly determined
combinations left at the prior, and the reasons given for everything left out."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sea_multilink.errors import IdentificationError
from sea_multilink.experiments.identification_runs import as_recorded, run_excitation
from sea_multilink.identification import edges
from sea_multilink.identification import link_dynamics as ld
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.pipeline import identify_dynamics
from sea_multilink.identification.states import id_states
from sea_multilink.identification.stiffness import StaticSamples, unloaded_reason
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

ARMS = Path(__file__).parent / "data" / "arms"


@pytest.fixture(scope="module")
def rot3() -> SeaRobot:
    return SeaRobot.from_yaml(ARMS / "rot3_sea.yaml")


@pytest.fixture(scope="module")
def rot3_logs(rot3: SeaRobot) -> tuple[SeaLog, SeaLog]:
    e1 = optimize_excitation(rot3, maxiter=2, seed=0)
    e2 = optimize_excitation(rot3, maxiter=2, seed=1)
    L1 = run_excitation(rot3, e1.scenario(), seed=1).log
    L2 = run_excitation(rot3, e2.scenario(), seed=2).log
    return L1, L2


def test_missing_ticks_in_gaps() -> None:
    t = np.r_[np.arange(10), np.arange(13, 20), np.arange(30, 32)] * 0.002
    assert edges.missing_ticks(t, 0.002) == 3 + 10
    assert [(s.start, s.stop) for s in edges.segments(t, 0.002)] == [(0, 10), (10, 17), (17, 19)]


def test_identification_edges_follow_the_filter_cutoff(rot3_logs: tuple[SeaLog, SeaLog]) -> None:
    """The edge left out is the zero-phase filter's settling time (the calibration's rule,
    edges.settling_time), so a lower cutoff, whose filter rings longer, leaves more out:
    0.48 s at 10 Hz, 0.96 s at 5 Hz."""
    L1, _ = rot3_logs
    for cutoff in (10.0, 5.0):
        S = id_states(L1, cutoff=cutoff)
        settle = edges.settling_time(cutoff, 4)
        assert settle == pytest.approx(0.479 * 10.0 / cutoff, rel=1e-3)
        assert S.edge_s == settle
        assert S.n_edge == 2 * math.ceil(settle / L1.Ts)


def test_rotated_arm_cut_mid_motion_with_dropout(
    rot3: SeaRobot, rot3_logs: tuple[SeaLog, SeaLog]
) -> None:
    """A training log that starts and stops mid-swing and loses 0.3 s: K of every joint
    from the dynamic data within 1 %, the samples near the cuts and the gap left out and
    counted, the link side within 1 % of the torque RMS against the true torque on an
    independent validation log, and nothing left out."""
    L1, L2 = rot3_logs
    cut = as_recorded(L1, 2.0, L1.t[-1] - 2.0, dropout=(6.0, 6.3))
    S = id_states(cut)
    assert S.n_missing == 150
    k = math.ceil(edges.settling_time(10.0, 4) / cut.Ts)  # 0.48 s: 240 ticks at 2 ms
    assert S.n_edge == 4 * k  # at both ends of both stretches
    res = identify_dynamics(rot3, cut, validate=L2)
    for j, jd in enumerate(res.joints):
        assert jd.diagnostics["stiffness"]["source"].startswith("dynamic"), jd.name
        assert abs(jd.params["K"].value / rot3.K[j] - 1) < 0.01, jd.name
        for p, true in (("J_m", rot3.J_m[j]), ("f_v", rot3.f_v[j]), ("f_c", rot3.f_c[j])):
            assert abs(jd.params[p].value / true - 1) < 0.05, (jd.name, p)
    assert res.left_out == []
    for name, v in res.validation.items():
        assert v["link_vs_truth"]["relative_rms"] < 0.01, name
        # the measured torque cannot validate below the encoders' floor
        lk = v["link"]
        assert lk["rms_error"] < max(0.01 * lk["rms_torque"], 1.5 * lk["noise_floor"])
    # the base parameters against the truth, as the torque their error moves
    S = id_states(L2)
    true_tau = ld.predict_link_torque(rot3, ld.nominal_parameters(rot3), S.q, S.dq, S.ddq)
    pred = ld.predict_link_torque(rot3, np.asarray(res.link_parameters), S.q, S.dq, S.ddq)
    rel = np.sqrt(np.mean((pred - true_tau) ** 2, axis=0) / np.mean(true_tau**2, axis=0))
    assert np.all(rel < 0.01), rel


def test_poorly_determined_combinations_left_at_a_wrong_prior(rot3: SeaRobot) -> None:
    """Gentle data see few directions: those are fitted, the others stay at the prior (here
    20 % off the truth) and are named with the reason; 'raise' still rejects."""
    rng = np.random.default_rng(3)
    t = np.linspace(0, 4, 600)[:, None]
    w = np.array([[1.0, 1.7, 2.3]])
    q = 0.3 * np.sin(w * t) + np.array([[0.0, 0.5, 0.2]])
    dq = 0.3 * w * np.cos(w * t)
    ddq = -0.3 * w**2 * np.sin(w * t)
    q[:, 2], dq[:, 2], ddq[:, 2] = 0.2, 0.0, 0.0  # the elbow does not move
    x_true = ld.nominal_parameters(rot3)
    tau = ld.predict_link_torque(rot3, x_true, q, dq, ddq)
    tau += rng.normal(0, 0.002, tau.shape)
    prior = x_true.copy()
    prior[: 10 * rot3.n] *= 1.2  # a consistent but wrong prior
    fit = ld.fit_multilink(rot3, q, dq, ddq, tau, prior=prior)
    assert fit.left_at_prior, "gentle data should leave combinations undetermined"
    assert all("left at the URDF prior (" in s for s in fit.left_at_prior)
    assert any("C_link" in s or "elbow" in s for s in fit.left_at_prior)
    # what the data see is fitted (within 1 % of each joint's torque or 1.5x the noise; the
    # physically consistent body nearest to "seen part true, rest 20 % off" is not exact),
    # the prior alone is 20 % off
    rms = np.sqrt(np.mean(tau**2, axis=0))
    pred = ld.predict_link_torque(rot3, fit.value, q, dq, ddq)
    assert np.all(np.sqrt(np.mean((pred - tau) ** 2, axis=0)) < np.maximum(0.01 * rms, 0.003))
    free = ld.fit_multilink(rot3, q, dq, ddq, tau, prior=prior, physical=False)
    pred = ld.predict_link_torque(rot3, free.value, q, dq, ddq)
    assert np.all(np.sqrt(np.mean((pred - tau) ** 2, axis=0)) < 0.003)  # the noise: 0.002
    prior_pred = ld.predict_link_torque(rot3, prior, q, dq, ddq)
    assert np.all(np.sqrt(np.mean((prior_pred - tau) ** 2, axis=0)) > 0.15 * rms)
    # the directions left out follow the prior, the rest does not move
    prior2 = x_true.copy()
    prior2[: 10 * rot3.n] *= 0.8
    free2 = ld.fit_multilink(rot3, q, dq, ddq, tau, prior=prior2, physical=False)
    pred2 = ld.predict_link_torque(rot3, free2.value, q, dq, ddq)
    assert np.sqrt(np.mean((pred2 - pred) ** 2)) < 0.003
    assert np.max(np.abs(free2.base_value - free.base_value)) > 0.01
    with pytest.raises(IdentificationError, match="condition number inf"):
        ld.fit_multilink(rot3, q, dq, ddq, tau, prior=prior, undetermined="raise")


def test_unloaded_reasons_name_the_cause(rot3: SeaRobot) -> None:
    """A vertical axis is named as such; a horizontal axis with a light link is not blamed
    on a vertical axis (the double pendulum's joint2: 0.33 kg, 0.1 m)."""
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(-1, 1, 9), np.full(9, 0.3), np.full(9, 0.2)])
    empty = np.zeros(9)
    sm = StaticSamples(empty, empty, empty, empty, poses)
    # rot3's base joint: no pose loads it (gravity along its axis), which the reason says
    assert "vertical at every hold" in unloaded_reason(rot3, sm, 0)
    assert "by 0 N·m at most (256 poses), so no hold can" in unloaded_reason(rot3, sm, 0)
    dp = SeaRobot.from_yaml(ARMS / "double_pendulum_sea.yaml")
    poses = np.column_stack([np.full(9, np.pi), np.linspace(-0.3, 0.3, 9)])
    why = unloaded_reason(dp, StaticSamples(empty, empty, empty, empty, poses), 1)
    assert "vertical" not in why
    assert "gravity loads 'joint2' by only" in why and "light" in why
    assert "loads it by up to 0.3" in why and "holds at other poses can" in why  # 0.33 kg, 0.1 m
    none = StaticSamples(empty[:0], empty[:0], empty[:0], empty[:0], np.zeros((0, 2)))
    assert "never came to rest" in unloaded_reason(dp, none, 1)
    one = StaticSamples(empty[:1], empty[:1], empty[:1], empty[:1], poses[:1])
    assert "in only 1 window(s)" in unloaded_reason(dp, one, 1)


def test_too_little_load_keeps_the_config_k_and_says_why(
    rot3: SeaRobot, rot3_logs: tuple[SeaLog, SeaLog]
) -> None:
    L1, _ = rot3_logs
    res = identify_dynamics(rot3, L1, max_k_rel_se=1e-7)
    assert len([s for s in res.left_out if ".K: not identified" in s]) == 3
    assert all("the motion loads it with" in s and "too little" in s for s in res.left_out)
    assert all("K" not in jd.params for jd in res.joints)


def test_one_encoder_glitch_moves_nothing(rot3: SeaRobot, rot3_logs: tuple[SeaLog, SeaLog]) -> None:
    """One 0.05 rad glitch of a link encoder and one of a motor encoder: the glitching ticks
    are found, interpolated through and counted, and every identified parameter moves by
    less than 5 % of its standard error from the clean log's (unfiltered, the glitch moved
    the shoulder's J_m by 4 % and left base_yaw's K unidentified)."""
    L1, _ = rot3_logs
    clean = identify_dynamics(rot3, L1)
    i = L1.n_ticks // 2
    q, th = L1.q.copy(), L1.theta.copy()
    q[i, 1] += 0.05
    th[i + 500, 0] += 0.05
    glitched = replace(L1, q=q, theta=th)
    steps = (rot3.link_encoder_step, rot3.motor_encoder_step)
    assert id_states(glitched, encoder_steps=steps).n_spike == 2
    assert id_states(L1, encoder_steps=steps).n_spike == 0
    res = identify_dynamics(rot3, glitched)
    assert res.samples["training_spike"] == 2
    assert res.left_out == clean.left_out
    for a, b in zip(res.joints, clean.joints, strict=True):
        for p, v in b.params.items():
            assert abs(a.params[p].value - v.value) < 0.05 * v.std_error, (a.name, p)


def test_an_undetermined_motor_side_is_left_out_and_the_other_joints_stand(
    rot3: SeaRobot, rot3_logs: tuple[SeaLog, SeaLog]
) -> None:
    """The user's iiwa: joint 3's motor side (J_m = 0.021 kg·m² against f_c = 3.6 N·m) failed
    the 25 % rule with a message about a condition number of 4.06 'allowed <= 1000' and
    identify stopped, losing every joint. Here the elbow's motor torque carries 1 N·m of extra
    noise (its J_m θ̈ is about 0.1 N·m RMS): its J_m, f_v, f_c are left out, the message names
    the rule and its figures, and the other joints keep their identified values."""
    L1, L2 = rot3_logs
    rng = np.random.default_rng(0)
    tau = L1.tau_m.copy()
    tau[:, 2] += rng.normal(0.0, 1.0, L1.n_ticks)
    res = identify_dynamics(rot3, replace(L1, tau_m=tau), validate=L2)
    motor = [s for s in res.left_out if s.startswith("elbow.J_m, elbow.f_v, elbow.f_c")]
    assert len(motor) == 1, res.left_out
    assert "the regressor is well conditioned (condition number" in motor[0]
    assert "one standard error moves" in motor[0] and "allowed <= 1 %" in motor[0]
    assert "too little excitation" not in motor[0]
    elbow = res.joints[2]
    assert not {"J_m", "f_v", "f_c"} & set(elbow.params) and "C_link" in elbow.params
    for jd in res.joints[:2]:
        assert {"J_m", "f_v", "f_c", "K"} <= set(jd.params), jd.name
    # validated with the config's motor values for the elbow
    assert res.validation["elbow"]["motor"]["relative_rms"] < 0.05


def test_the_stiffness_run_tilts_upstream_joints_to_load_a_joint_vertical_at_home(
    tmp_path: Path,
) -> None:
    """The xArm7 as init configures it is upright at home: joint 5's axis is vertical at every
    hold of its sweep from there (gravity's torque on it spans < 0.5 N·m, and identify left
    its K out). The run now sweeps it from a pose with its upstream joints tilted (within
    their limits, gravity within 80 % of every torque limit, nothing below the base) where
    gravity's torque on it spans >= 1 N·m, and K comes out of the holds within 1 %. Joint 1
    (nothing upstream) and joint 7 (0.011 N·m at most at any pose) keep home, and the
    bundled robots' runs are unchanged."""
    from sea_multilink.experiments.identification_runs import (
        LOADING_SPAN,
        LOADING_TORQUE_SHARE,
        run_stiffness,
        stiffness_steps,
    )
    from sea_multilink.identification.stiffness import fit_stiffness, static_samples
    from sea_multilink.motion.scenario import home_pose
    from sea_multilink.scaffold import init_robot

    robot = SeaRobot.from_yaml(
        init_robot("xarm7", "example-robot-data:xarm_description/urdf/xarm7.urdf", tmp_path).config
    )
    home = home_pose(robot)
    sc, _ = stiffness_steps(robot)
    bases = {k: np.array(v) for k, v in sc.info["bases"].items()}
    j = robot.joint_names.index("joint5")
    offsets = np.linspace(-1.2, 1.2, 9)

    def sweep(base: np.ndarray) -> list[np.ndarray]:
        out = []
        for x in offsets:
            q = base.copy()
            q[j] = np.clip(home[j] + x, robot.q_lower[j] + 0.05, robot.q_upper[j] - 0.05)
            out.append(q)
        return out

    def span(base: np.ndarray) -> float:
        return float(np.ptp([robot.gravity_torque(q)[j] for q in sweep(base)]))

    assert span(home) < 0.5 <= LOADING_SPAN <= span(bases["joint5"])
    for q in sweep(bases["joint5"]):
        assert np.all(q >= robot.q_lower) and np.all(q <= robot.q_upper)
        assert np.all(np.abs(robot.gravity_torque(q)) <= LOADING_TORQUE_SHARE * robot.torque_limit)
    for name in ("joint1", "joint7"):
        np.testing.assert_array_equal(bases[name], home)
    for bundled in ("arm3", "ur5", "panda"):
        other = SeaRobot.from_yaml(bundled, calibrated=False)
        for base in stiffness_steps(other)[0].info["bases"].values():
            np.testing.assert_array_equal(base, home_pose(other))
    # the holds of joint 5 alone, simulated: K from them (the config's 120 N·m/rad)
    log = run_stiffness(robot, joint="joint5", seed=3).log
    sm = static_samples(log, j)
    fit = fit_stiffness(sm.deflection, sm.torque, sm.direction, joint="joint5")
    assert abs(fit.K / robot.K[j] - 1) < 0.01, (fit.K, fit.std_error, fit.n_samples)
