"""Contact-force control with several force joints (control/contact_force.py,
experiments/contact_force_step.py's multi-joint mode, its linearisation in loop_analysis.py):
the true plate force on arm3 settles within 1 % of f_d with the null-space posture held, the
linearised loop agrees with a noise-free simulation, on one joint the mode is the single-joint
one exactly, the selection rules refuse what they cannot do, the log's columns read back."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sea_multilink.cli import main as cli_main
from sea_multilink.control.contact_force import (
    MAX_ENV_OVER_K,
    NEGLIGIBLE_RATIO,
    ContactForceReference,
    multi_joint_K_env,
    normal_jacobian,
    select_force_joints,
)
from sea_multilink.control.force import ForceController
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import OnlineEstimator
from sea_multilink.experiments.contact_force_step import (
    ContactForceStepRun,
    build_contact_force_step,
    plan_contact_force,
    run_contact_force_step,
)
from sea_multilink.experiments.loop_analysis import (
    contact_main_joint,
    contact_operating_pose,
    linearise_contact_force_step,
)
from sea_multilink.log import read_log, write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sim.environment import SpringPlates

#: arm3's force joints in the tests: the two that move the point most, what "auto" picks.
ARM3_JOINTS = "shoulder,elbow"


@functools.cache
def _arm3() -> SeaRobot:
    return SeaRobot.from_yaml("arm3")


@functools.cache
def _arm3_run() -> ContactForceStepRun:
    return run_contact_force_step(_arm3(), joints=ARM3_JOINTS, seed=3)


def test_several_force_joints_hold_the_plate_force_and_the_posture_on_arm3():
    """The physical claim: the true plate force within 1 % of f_d at the end, no overshoot
    beyond 2 %, the posture on the null space of J_n held within 5 mrad, the held joint
    (base_yaw) within 10 mrad of its reference."""
    run = _arm3_run()
    m = run.metrics
    assert run.joints == (1, 2)
    assert run.stable
    assert m.steady_state_error <= 1.0, m
    assert m.overshoot <= 2.0, m
    assert np.isfinite(m.settling_time)
    assert run.posture_error < 5e-3
    assert m.max_other_position_error < 1e-2  # the single-joint mode: 13.3 mrad
    sc, t = run.scenario, run.result.log.t
    last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
    f = run.result.contact_force[last, 0].mean()
    target = run.plan.preload + run.plan.step
    assert abs(f - target) <= 0.01 * target


def test_the_posture_term_does_not_change_the_commanded_force():
    """J_n,S N_Sᵀ = 0: the least-squares force of τ_d is f_d whatever the posture error."""
    arm = _arm3()
    plan = plan_contact_force(arm)
    q = np.array([0.05, -0.1, 0.2])
    for pose in ("planned", "estimated"):
        ref = ContactForceReference(
            arm, 0, (0, 1, 2), lambda t: 7.0, np.zeros(3), [300.0, 200.0, 100.0], plan.J_n, pose
        )
        tau = ref(0.0, q)
        J = plan.J_n if pose == "planned" else normal_jacobian(arm, q, 0)
        np.testing.assert_allclose(ref.normal_jacobian(q), J, atol=1e-12)
        assert -J @ tau / (J @ J) == pytest.approx(7.0, rel=1e-12)
        assert np.linalg.norm(tau + J * 7.0) > 1.0  # the posture term is there
    P = ref.environment_projector()  # at the planned pose
    np.testing.assert_allclose(P @ P, P, atol=1e-12)
    np.testing.assert_allclose(P @ plan.J_n, plan.J_n, atol=1e-12)
    np.testing.assert_allclose(ref.null_projector(q) @ J, 0.0, atol=1e-12)


def test_the_linearised_multi_joint_loop_agrees_with_a_noise_free_simulation():
    """The linearised loop's step response (about the final pose) against the simulated step of
    the true force from the preload, both normalised to their final values, noise off: the same
    shape within 3 % of the step, and the loop stable in both."""
    arm = _arm3()
    lin = linearise_contact_force_step(arm, joints=ARM3_JOINTS)
    assert lin.stable and lin.valid
    setup = build_contact_force_step(arm, joints=ARM3_JOINTS)
    j = contact_main_joint(setup)
    run = run_contact_force_step(arm, joints=ARM3_JOINTS, noise_scale=0.0, seed=1)
    sc, t = run.scenario, run.result.log.t
    k0 = int(np.searchsorted(t, sc.t_step))
    n = round(0.6 / lin.Ts)
    y = lin.step_response(j, 2.0)
    y_lin = y[:n] / y[-1]
    f = run.result.contact_force[:, 0]
    y_sim = (f[k0 + 1 : k0 + 1 + n] - run.plan.preload) / run.plan.step
    assert np.abs(y_sim - y_lin).max() < 0.03


def test_the_operating_pose_presses_with_the_target_force():
    setup = build_contact_force_step(_arm3(), joints=ARM3_JOINTS, jacobian="planned")
    q = contact_operating_pose(setup)
    plates = SpringPlates(setup.plant)
    plates.generalized_force(q, np.zeros(3), np.zeros(3))
    assert plates.force[0] == pytest.approx(setup.plan.preload + setup.plan.step, rel=1e-9)
    assert setup.reference is not None
    dq = (q - setup.scenario.q_press)[[1, 2]]
    assert np.linalg.norm(dq) > 0  # pressed deeper than the preload
    np.testing.assert_allclose(setup.reference.null_projector(q) @ dq, 0.0, atol=1e-12)
    assert q[0] == setup.scenario.q_press[0]  # the held joint at its reference


def test_on_one_joint_the_multi_joint_mode_is_the_single_joint_one():
    """On the rig S = {joint}: the same design K_env, no null space, with J_n at the planned
    pose the same loop tick for tick (the true force identical)."""
    rig = SeaRobot.from_yaml("paper_rig")
    one = run_contact_force_step(rig, seed=2)
    many = run_contact_force_step(rig, joints="all", seed=2, jacobian="planned")
    assert many.joints == (0,)
    np.testing.assert_allclose(many.result.contact_force, one.result.contact_force, atol=1e-9)
    np.testing.assert_allclose(many.result.log.tau_d, one.result.log.tau_d, atol=1e-12)


def test_auto_keeps_the_shared_stiffness_within_twice_every_spring_and_why():
    """arm3: base_yaw moves the point (|J_n| 0.52 of the largest) but with it the shared K_env
    (2599 N·m/rad) exceeds 2 K of the elbow (600): "auto" leaves it out, and the linearised
    loop says why: with all three the plate at half its stiffness is unstable, with the two
    it is stable."""
    arm = _arm3()
    J = plan_contact_force(arm).J_n
    assert select_force_joints(arm, J, "auto") == (1, 2)
    assert select_force_joints(arm, J, "all") == (0, 1, 2)
    assert multi_joint_K_env(arm, 0, J, (0, 1, 2)) > MAX_ENV_OVER_K * arm.K[2]
    assert multi_joint_K_env(arm, 0, J, (1, 2)) <= MAX_ENV_OVER_K * arm.K[2]
    assert not linearise_contact_force_step(arm, joints="all", env_scale=0.5).stable
    assert linearise_contact_force_step(arm, joints="auto", env_scale=0.5).stable


def test_force_joint_selection_rules_and_their_errors():
    z1 = SeaRobot.from_yaml("z1")
    J = plan_contact_force(z1).J_n  # joint1 (the base) does not move the point: J_n = 0
    top = np.abs(J).max()
    assert select_force_joints(z1, J, "auto") == tuple(
        int(i) for i in np.flatnonzero(np.abs(J) >= 0.25 * top)
    )
    assert select_force_joints(z1, J, "all") == tuple(
        int(i) for i in np.flatnonzero(np.abs(J) >= NEGLIGIBLE_RATIO * top)
    )
    assert select_force_joints(z1, J, "joint3, joint2") == (1, 2)
    with pytest.raises(InputError, match=r"'joint1' has J_n .*does not move"):
        select_force_joints(z1, J, ["joint1", "joint2"])
    with pytest.raises(InputError, match=r"'wrist' is not an SEA joint.*'auto', 'all'"):
        select_force_joints(z1, J, "wrist")
    with pytest.raises(InputError, match="ratio"):
        select_force_joints(z1, J, "auto", ratio=0.0)
    with pytest.raises(InputError, match="contact joints ''"):
        select_force_joints(z1, J, "")
    with pytest.raises(InputError, match="Jacobian pose 'now'"):
        run_contact_force_step(z1, joints="auto", jacobian="now")
    rig = SeaRobot.from_yaml("paper_rig")
    zero = lambda t: np.zeros(1)  # noqa: E731
    with pytest.raises(InputError, match=r"env_projector must be an \(1, 1\) projector"):
        ForceController(
            rig, zero, zero, lambda t: np.ones(1, bool), [280.0], OnlineEstimator(rig),
            env_projector=[[2.0]],
        )  # fmt: skip


def test_the_cli_refuses_contact_joints_without_the_contact_scenario(capsys):
    poles = ["--poles", "1", "1", "1", "1"]
    assert cli_main(["control", "paper_rig", "--contact-joints", "auto", *poles]) != 0
    assert "--contact-joints 'auto' needs --scenario force-step-contact" in capsys.readouterr().err
    contact = ["--scenario", "force-step-contact", "--contact-joints", "nope"]
    assert cli_main(["control", "arm3", *contact, *poles]) != 0
    assert "'nope' is not an SEA joint" in capsys.readouterr().err


def test_the_multi_joint_log_carries_tau_d_of_every_force_joint_and_reads_back(tmp_path):
    run = _arm3_run()
    log = run.result.log
    assert log.tau_d is not None and log.f_d is not None
    sc, t = run.scenario, log.t
    active = (t >= sc.t_switch) & (t < sc.t_release)
    assert np.all(np.isfinite(log.tau_d[active][:, [1, 2]]))
    assert np.all(np.isnan(log.tau_d[:, 0]))  # base_yaw is held
    assert np.all(np.isnan(log.tau_d[~active]))
    # the posture term is orthogonal to J_n(q̂): τ_d's least-squares force through the planned
    # J_n is f_d but for J_n's change over the press (the pose moves by mrad)
    J = run.plan.J_n
    f_of_tau = -log.tau_d[active][:, [1, 2]] @ J[[1, 2]] / (J[[1, 2]] @ J[[1, 2]])
    np.testing.assert_allclose(f_of_tau, log.f_d[active, 0], rtol=1e-2)
    back = read_log(write_log(tmp_path / "m.csv", log), robot=_arm3())
    assert back.tau_d is not None and back.f_d is not None
    np.testing.assert_array_equal(np.isnan(back.tau_d), np.isnan(log.tau_d))
    np.testing.assert_allclose(back.tau_d[active][:, [1, 2]], log.tau_d[active][:, [1, 2]])
    np.testing.assert_allclose(back.f_d[active], log.f_d[active])
