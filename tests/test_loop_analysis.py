"""The linearised sampled arm loop (experiments/loop_analysis.py) predicts what the simulator
does: arm3's shoulder with the paper's poles and the former 60 Hz motor velocity filter is
unstable in both; with the force loop's 200 Hz filter (the fix) it is stable in both and meets
the force-step bounds. The Z1's held wrist, unstable at the paper's poles while the inertial
coupling was inside the compensation's τ_dis, is stable with it taken out, and on one joint the
change is none."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import yaml

from sea_multilink.config import bundled_config_path
from sea_multilink.control import resonance_ratio as rr
from sea_multilink.control.force import ForceController, ForceControlSettings
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator
from sea_multilink.experiments.force_step import (
    UNSTABLE_OSCILLATION,
    ForceStepRun,
    build_force_step,
    force_step_controller,
    force_step_scenario,
    run_force_step,
    sim_variant,
    simulated_stable,
)
from sea_multilink.experiments.loop_analysis import (
    DESIGN_OVERSHOOT,
    HELD_DAMPING_LADDER,
    ROBUST_OVERSHOOT,
    HeldLoop,
    believed_operating_pose,
    design_poles,
    linearise_force_step,
    linearise_loop,
    operating_pose,
    plant_matrices,
)
from sea_multilink.log import read_log, write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import Simulator


@functools.cache
def _arm3() -> SeaRobot:
    return SeaRobot.from_yaml("arm3")


#: The loop as it was when arm3 failed: the force law's θ̇ through the 60 Hz filter, the
#: inertial coupling inside τ_dis.
BEFORE = ForceControlSettings(
    poles=rr.PAPER_POLES, force_velocity_cutoff=60.0, coupling_in_disturbance=True
)
NOW = ForceControlSettings(poles=rr.PAPER_POLES)


#: The compensation before the coupling was taken out: τ_dis = K (θ - q̂) - M_jj q̈̂_j.
COUPLING_IN = dataclasses.replace(NOW, coupling_in_disturbance=True)


@functools.cache
def _run(settings: ForceControlSettings) -> ForceStepRun:
    return run_force_step(_arm3(), settings=settings)


def test_linearisation_predicts_the_paper_poles_instability_on_arm3():
    """Paper poles (1 1 1 1), 60 Hz θ̇ filter: the linearised loop has a growing mode on the
    shoulder's motor (the simulation's chattering), and the simulated step does not settle."""
    lin = linearise_force_step(_arm3(), settings=BEFORE)
    assert not lin.stable
    assert lin.dominant_pole.real > 10.0  # grows, not marginal
    assert _arm3().joint_names[lin.dominant_joint] == "shoulder"
    assert lin.dominant_state == "theta"
    run = _run(BEFORE)
    assert not simulated_stable(run)
    assert run.metrics.oscillation > 4 * UNSTABLE_OSCILLATION * abs(run.scenario.step)


def test_paper_poles_after_the_fix_are_stable_in_both_and_meet_the_bounds():
    lin = linearise_force_step(_arm3(), settings=NOW)
    assert lin.stable and lin.dominant_pole.real < -2.0
    assert lin.step_overshoot(1) <= 0.5
    run = _run(NOW)
    assert simulated_stable(run)
    assert run.metrics.overshoot <= 2.0
    assert run.metrics.steady_state_error <= 1.0


def test_plant_linearisation_matches_the_rig_by_hand():
    """One joint against a plate: F's link row is -(K + K_env + ∂g/∂q)/J, K/J (independent
    closed form from the config: J = M(q), K_env = k (n·∂p/∂q)², ∂g/∂q by finite differences)."""
    rig = SeaRobot.from_yaml("paper_rig")
    from sea_multilink.experiments.force_step import force_step_scenario
    from sea_multilink.experiments.loop_analysis import operating_pose

    sc = force_step_scenario(rig)
    q0 = operating_pose(rig, sc)
    K, J = rig.K[0], rig.mass_matrix(q0)[0, 0]
    h = 1e-6
    dg = (rig.gravity_torque(q0 + h) - rig.gravity_torque(q0 - h))[0] / (2 * h)
    c = rig.config.contacts[0]
    nrm = np.asarray(c.plate.normal, float) / np.linalg.norm(c.plate.normal)
    k_env = c.stiffness * float(nrm @ rig.contact_jacobian(q0, 0)[:, 0]) ** 2
    theta0 = q0 + (rig.gravity_torque(q0) + sc.preload + sc.step) / K
    F, G = plant_matrices(rig, q0, theta0)
    assert F[1, 0] == pytest.approx(-(K + k_env + dg) / J, rel=2e-3)
    assert F[1, 2] == pytest.approx(K / J, rel=1e-6)
    assert F[3, 0] == pytest.approx(K / rig.J_m[0], rel=1e-12)
    assert G[3, 0] == pytest.approx(1 / rig.J_m[0], rel=1e-12)


def test_poles_below_the_bound_are_refused_with_the_bound():
    with pytest.raises(InputError, match=r"1/√6 = 0\.4082"):
        rr.design([280.0], [0.39], [280.0], (0.4,) * 4)
    rr.design([280.0], [0.39], [280.0], (0.41,) * 4)


def test_controller_refuses_an_estimator_of_another_robot():
    rig, arm = SeaRobot.from_yaml("paper_rig"), _arm3()
    zero = lambda t: np.zeros(1)  # noqa: E731
    with pytest.raises(InputError, match="estimator"):
        ForceController(rig, zero, zero, lambda t: np.ones(1, bool), [280.0], OnlineEstimator(arm))


def test_control_log_carries_tau_d_and_reads_back(tmp_path):
    run = _run(NOW)
    log, sc = run.result.log, run.scenario
    assert log.tau_d is not None
    name = _arm3().joint_names[sc.joint]
    active = (log.t >= sc.t_step) & (log.t < sc.t_release)
    np.testing.assert_allclose(log.tau_d[active, sc.joint], sc.preload + sc.step)
    assert np.isnan(log.tau_d[log.t < sc.t_switch, sc.joint]).all()
    assert log.tau_d_joints == (name,)
    path = write_log(tmp_path / "run.csv", log)
    assert f"tau_d.{name}" in path.read_text().splitlines()[0].split(",")
    back = read_log(path, robot=_arm3())
    assert back.tau_d is not None
    np.testing.assert_array_equal(np.isnan(back.tau_d), np.isnan(log.tau_d))
    np.testing.assert_allclose(back.tau_d[active], log.tau_d[active])


def test_normal_jacobian_matches_finite_differences():
    """J_n = nᵀ J_c against central differences of the contact point's depth along n."""
    from sea_multilink.control.contact_force import normal_jacobian
    from sea_multilink.sim.environment import SpringPlates

    arm = _arm3()
    q = np.array([0.1, -0.2, 0.45])
    plates = SpringPlates(arm)
    h = 1e-6
    fd = np.array(
        [
            -(plates.penetration(q + h * e)[0] - plates.penetration(q - h * e)[0]) / (2 * h)
            for e in np.eye(arm.n)
        ]
    )  # depth d = n·(position - p): ∂d/∂q = -nᵀ J_c
    np.testing.assert_allclose(normal_jacobian(arm, q, 0), fd, atol=1e-8)


def test_least_squares_force_recovers_a_known_force():
    from sea_multilink.control.contact_force import estimate_normal_force

    J_n = np.array([0.3, -0.1, 0.25])
    est = estimate_normal_force(J_n, -J_n * 12.5 + np.array([0.0, 0.0, 0.0]))
    assert est.force == pytest.approx(12.5)
    assert est.residual == pytest.approx(0.0, abs=1e-12)
    assert est.jacobian_norm == pytest.approx(np.linalg.norm(J_n))
    # a torque orthogonal to J_n is residual only: the force is unchanged
    off = np.cross(J_n, np.array([0.0, 0.0, 1.0]))
    assert abs(off @ J_n) < 1e-15 and np.linalg.norm(off) > 0.1
    est = estimate_normal_force(J_n, -J_n * 12.5 + off)
    assert est.force == pytest.approx(12.5)
    assert est.residual == pytest.approx(np.linalg.norm(off))
    with pytest.raises(InputError, match="not observable"):
        estimate_normal_force(np.zeros(3), np.ones(3))


def test_contact_force_step_on_the_rig(tmp_path):
    """Normal-force step at the rig's contact: the true force meets the torque step's bounds,
    the least-squares estimate agrees with it, and the log carries f_d.<contact>."""
    from sea_multilink.experiments.contact_force_step import run_contact_force_step

    rig = SeaRobot.from_yaml("paper_rig")
    run = run_contact_force_step(rig)
    m = run.metrics
    assert run.stable and m.overshoot <= 2.0 and m.steady_state_error <= 1.0
    assert run.estimate_error() < 1.0
    log = run.result.log
    assert log.f_d_contacts == ("plate",)
    back = read_log(write_log(tmp_path / "c.csv", log), robot=rig)
    assert back.contact_names == ("plate",) and back.f_d is not None
    np.testing.assert_array_equal(np.isnan(back.f_d), np.isnan(log.f_d))


def test_a_second_order_sensor_filter_is_two_states_per_axis():
    """With filter_order 2 the linearised loop carries two filter states per accelerometer
    axis, whose block is the simulator's discretised Butterworth: its eigenvalues are
    exp(s Ts) at the analogue poles s = ω_c (-1 ± j) / √2 (an independent computation)."""
    cfg = _arm3().config
    accs = [a.model_copy(update={"filter_order": 2}) for a in cfg.accelerometers]
    robot2 = SeaRobot(cfg.model_copy(update={"accelerometers": accs}))
    lin1 = linearise_force_step(_arm3(), settings=NOW)
    lin2 = linearise_force_step(robot2, settings=NOW)
    n, ns, Ts = robot2.n, len(accs), cfg.Ts
    assert lin2.A.shape[0] == lin1.A.shape[0] + 3 * ns
    npl, ny = 4 * n, 6 * ns
    Af = lin2.A[npl : npl + ny, npl : npl + ny]
    w = 2 * np.pi * accs[0].bandwidth
    expect = np.exp(w * np.array([-1 + 1j, -1 - 1j]) / np.sqrt(2) * Ts)
    got = np.linalg.eigvals(Af[:2, :2])
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expect), rtol=1e-9)
    assert np.allclose(Af[2:, :2], 0) and np.allclose(Af[:2, 2:], 0)  # one block per axis
    assert lin2.stable  # 250 Hz, second order: still stable with the fixed loop


def test_the_arm_filter_is_linearised_with_its_own_state():
    """ForceController.memory() holds the state of the filter the estimator runs. With the
    arm filter (arm3's default) the linearised loop used to show modes at exactly z = 1: the
    unused bank's state, held constant, while the arm filter's state was left out. Now no
    mode sits at z = 1 and the dominant mode is the bank's within 1 %."""
    robot = _arm3()
    sc = force_step_scenario(robot)
    dominant = {}
    for kind in ("joint", "arm"):
        est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter=kind))
        controller = force_step_controller(robot, sc, NOW, estimator=est)
        plant = sim_variant(robot)
        t_op = 0.5 * (sc.t_step + sc.t_release)
        lin = linearise_loop(controller, plant, operating_pose(plant, sc), t_op)
        assert lin.stable, kind
        assert np.min(np.abs(lin.z - 1.0)) > 1e-6, kind  # no held, uncoupled state
        dominant[kind] = lin.s[np.argmax(lin.s.real)]
    assert abs(dominant["arm"] - dominant["joint"]) < 0.01 * abs(dominant["joint"])


def test_a_believed_K_off_the_plants_is_linearised_at_the_loops_own_equilibrium(tmp_path):
    """The rig believed with an identified K of 305 N·m/rad against the nominal plant's 280.
    The loop settles where its own τ̂_ext meets the target, not where the plant's τ_ext does:
    linearised at the plant's pose its force joint wound up to the torque limit in the
    warm-up (the DOB integrates τ_d - τ̂_ext), which made the design refuse the paper's poles
    (it took 0.7). At the loop's equilibrium the linearisation is valid at every rung, the
    design takes the paper's poles, and the step delivers K/K̂ of τ_d at steady state, as the
    simulation does (within 4 %: Coulomb friction and gravity's curvature are left out)."""
    from sea_multilink.experiments.force_step import build_force_step

    src = bundled_config_path("paper_rig")
    raw = yaml.safe_load(src.read_text())
    raw["urdf"] = str((src.parent / raw["urdf"]).resolve())
    raw.pop("calibration", None)
    raw["joints"][0]["stiffness"] = 305.0
    path = tmp_path / "believed.yaml"
    path.write_text(yaml.safe_dump(raw))
    believed = SeaRobot.from_yaml(str(path), calibrated=False)
    plant = SeaRobot.from_yaml("paper_rig", calibrated=False)
    sc, controller, sim = build_force_step(believed, settings=NOW, plant=plant)
    t_op = 0.5 * (sc.t_step + sc.t_release)
    at_plant_pose = linearise_loop(controller, sim, operating_pose(sim, sc), t_op)
    assert at_plant_pose.saturated == (0,) and not at_plant_pose.valid
    lin = linearise_force_step(believed, settings=NOW, plant=plant)
    assert lin.valid and lin.stable
    delivered = lin.step_response(0, 2.0)[-1]
    assert delivered == pytest.approx(280.0 / 305.0, rel=0.01)
    design = design_poles(believed, plant=plant)
    assert design.poles == rr.PAPER_POLES and design.robust
    run = run_force_step(believed, settings=NOW, plant=plant, seed=0)
    t, tau = run.result.log.t, run.result.log.truth.tau_ext[:, 0]
    before = tau[(t > sc.t_step - 0.2) & (t < sc.t_step)].mean()
    after = tau[(t > sc.t_release - 0.5) & (t < sc.t_release)].mean()
    assert (after - before) / sc.step == pytest.approx(delivered, rel=0.04)
    # where the models agree, the loop's equilibrium is the plant's pose
    sc, controller, sim = build_force_step(plant, settings=NOW)
    np.testing.assert_allclose(
        believed_operating_pose(controller, sim, operating_pose(sim, sc), t_op),
        operating_pose(sim, sc),
        atol=1e-9,
    )


def test_a_multi_joint_contact_step_is_linearised_at_its_own_equilibrium_too():
    """arm3's contact step with the shoulder and the elbow as force joints, both believed 9 %
    stiffer than the plant: at the plant's pose the warm-up winds a force joint up to its
    limit; at the loop's equilibrium (Newton on both joints) the loop is valid and delivers
    K/K̂ of the step."""
    from sea_multilink.experiments.contact_force_step import build_contact_force_step
    from sea_multilink.experiments.loop_analysis import (
        contact_main_joint,
        contact_operating_pose,
        linearise_contact_force_step,
    )

    plant = SeaRobot.from_yaml("arm3", calibrated=False)
    S = build_contact_force_step(plant, joints="auto").joints
    assert len(S) == 2
    believed = plant.with_joint_values(
        stiffness=np.where(np.isin(np.arange(plant.n), S), 1.09, 1.0) * plant.K
    )
    setup = build_contact_force_step(believed, joints="auto", plant=plant)
    t_op = 0.5 * (setup.scenario.t_step + setup.scenario.t_release)
    q_plant = contact_operating_pose(setup)
    at_plant = linearise_loop(
        setup.controller, setup.plant, q_plant, t_op, reference=np.ones(plant.n)
    )
    assert not at_plant.valid
    lin = linearise_contact_force_step(believed, joints="auto", plant=plant)
    assert lin.valid and lin.stable
    assert lin.step_response(contact_main_joint(setup), 2.0)[-1] == pytest.approx(
        1 / 1.09, rel=0.01
    )


def test_the_coupling_out_of_tau_dis_makes_the_paper_poles_stable_on_the_z1():
    """Paper poles on the Z1 (joint2 on the table): with Σ_{i≠j} M_ji q̈_i inside τ_dis the
    held wrist's elastic mode (joint4's link) grows; with it out every pole decays at the
    design margin and the linearised step meets the design's overshoot (docs/control.md)."""
    z1 = SeaRobot.from_yaml("z1")
    j = force_step_scenario(z1).joint
    before = linearise_force_step(z1, settings=COUPLING_IN)
    assert not before.stable and before.dominant_pole.real > 2.0
    assert (z1.joint_names[before.dominant_joint], before.dominant_state) == ("joint4", "q")
    after = linearise_force_step(z1, settings=NOW)
    assert after.stable and after.dominant_pole.real < -2.0
    assert after.step_overshoot(j) <= 0.5


def test_either_fix_alone_holds_arm3s_motor_mode():
    """arm3, paper's poles: the 60 Hz θ̇ filter with the coupling out of τ_dis, and the 200 Hz
    filter with the coupling in, are each linearised stable (together: BEFORE, unstable)."""
    for settings in (
        dataclasses.replace(NOW, force_velocity_cutoff=60.0),
        dataclasses.replace(NOW, coupling_in_disturbance=True),
    ):
        lin = linearise_force_step(_arm3(), settings=settings)
        assert lin.stable and lin.dominant_pole.real < -2.0


def test_on_one_joint_the_coupling_change_is_none():
    """The paper's rig: τ_dis is Eq. 31's K (θ - q̂) - J q̈̂ either way, so the closed loop
    through the switch to force control and the step is the same to the bit."""
    rig = SeaRobot.from_yaml("paper_rig")
    logs = []
    for settings in (NOW, COUPLING_IN):
        sc, controller, plant = build_force_step(rig, settings=settings)
        sim = Simulator(plant, seed=0)
        sim.reset(q0=sc.q_start)
        log = sim.run(controller, sc.t_step + 0.3).log
        logs.append(log)
    assert np.any(logs[0].t > sc.t_step)
    np.testing.assert_array_equal(logs[0].tau_m, logs[1].tau_m)
    np.testing.assert_array_equal(logs[0].q, logs[1].q)


def test_the_design_holds_the_grids_plates_on_the_ur5():
    """The UR5's nominal loop admits 0.8 ω_link (with the coupling out of τ_dis), but then its
    step on the plate × 2 overshoots 18 % linearised (21 % simulated): the design also asks for
    the grid's plates × 0.5 and × 2 within the grid's bound, and takes 0.6."""
    ur5 = SeaRobot.from_yaml("ur5")
    design = design_poles(ur5)
    rung = {t[0]: t for t in design.tried}
    assert rung[0.8][3] <= DESIGN_OVERSHOOT < rung[0.9][3]
    assert rung[0.8][4] > ROBUST_OVERSHOOT
    assert design.poles == (0.6, 0.6, 0.6, 0.6) and design.robust
    assert rung[0.6][4] <= ROBUST_OVERSHOOT


def test_a_saturated_operating_point_is_reported_not_predicted():
    """Without compensation the resonance-ratio loop cannot hold arm3's plate force at the
    operating pose: its force joint winds up to the torque limit during the warm-up, so the
    linearisation is of the clipped loop (no response to the reference). It says so
    (``saturated``, not ``valid``, overshoot not judged); with compensation it is valid."""
    robot = _arm3()
    j = force_step_scenario(robot).joint
    rr_only = linearise_force_step(robot, settings=dataclasses.replace(NOW, kind="rr"))
    assert rr_only.saturated == (j,) and not rr_only.valid
    assert not np.any(rr_only.B)  # a clipped command does not move with the reference
    assert rr_only.step_overshoot(j) == float("inf")
    full = linearise_force_step(robot, settings=NOW)
    assert full.valid and full.saturated == () and np.any(full.B)


def _soft_environment_script():  # type: ignore[no-untyped-def]
    """scripts/soft_environment.py as a module (its rig variants)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "soft_environment.py"
    spec = importlib.util.spec_from_file_location("soft_environment", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_environment_a_force_joint_sees_is_the_schur_complement_of_the_held_arm():
    """SeenEnvironment's K_env (the series formula) against an independent computation: the
    static joint-space stiffness of the plate (k J_nᵀ J_n) with every held joint a spring
    k_held = K K_p / (K + K_p), condensed onto the force joint (Schur complement)."""
    from sea_multilink.control.force import joint_env_stiffness
    from sea_multilink.control.position import DEFAULT_KP_OVER_K
    from sea_multilink.experiments.scenarios import contact_angle
    from sea_multilink.motion.scenario import home_pose

    for name in ("arm3", "tilt3"):
        robot = SeaRobot.from_yaml(name)
        sc = force_step_scenario(robot)
        j, n = sc.joint, robot.n
        q_c = home_pose(robot)
        q_c[j] = contact_angle(robot, 0, q_c)[1]  # the touch pose, as force_step_scenario
        plate = robot.config.contacts[0]
        nrm = np.asarray(plate.plate.normal) / np.linalg.norm(plate.plate.normal)
        v = nrm @ robot.contact_jacobian(q_c, 0)
        k_held = DEFAULT_KP_OVER_K * robot.K / (1.0 + DEFAULT_KP_OVER_K)
        S = plate.stiffness * np.outer(v, v) + np.diag(np.where(np.arange(n) != j, k_held, 0.0))
        r = [i for i in range(n) if i != j]
        schur = S[j, j] - S[j, r] @ np.linalg.solve(S[np.ix_(r, r)], S[r, j])
        assert sc.seen.K_env == pytest.approx(schur, rel=1e-9)
        assert sc.seen.K_env == pytest.approx(sc.K_env[j], rel=1e-12)
        assert sc.seen.plate_share + sc.seen.held_shares.sum() == pytest.approx(1.0, abs=1e-12)
        assert sc.seen.held_shares[j] == 0.0
        k_plate = joint_env_stiffness(robot, 0, q_c)[j]
        assert k_plate == pytest.approx(sc.seen.K_env / sc.seen.plate_share, rel=1e-12)
    rig = SeaRobot.from_yaml("paper_rig")
    assert force_step_scenario(rig).seen.plate_share == 1.0


def test_no_admissible_poles_names_the_soft_environment_and_a_stiffer_one_is_stable():
    """The paper's rig with ω_link Ts = 0.3: against a plate 360 times softer than its spring
    no rung of the ladder is stable (the design says so and why); against one 5 times softer
    0.8 ω_link gives a stable loop (scripts/soft_environment.py, docs/control.md "Soft
    environments")."""
    soft = _soft_environment_script()
    rig = SeaRobot.from_yaml("paper_rig")
    design = design_poles(soft.variant(rig, 0.3, 360.0))
    assert design.poles is None
    text = design.describe(("joint",))
    assert "K/K_env = 360" in text and "the plate is 100 %" in text
    assert "ω_link Ts = 0.3" in text
    assert all(re > 0 for _, re, *_ in design.tried)
    stiff = linearise_force_step(
        soft.variant(rig, 0.3, 5.0), settings=ForceControlSettings(poles=(0.8, 0.8, 0.8, 0.8))
    )
    assert stiff.dominant_pole.real < -2.0


def test_an_arm_unstable_under_position_control_alone_is_named_as_such():
    """init's iiwa14 as it was on 2026-12-16 (workspace placeholders, link_viscous = 0.01 J_m):
    K/K_env = 16.9, inside what one joint holds, yet no rung is stable, because the loop grows
    before any force control (every joint position-held: +0.75 rad/s at 118 Hz on joint 3); the
    design says so instead of blaming the environment or the poles, names the mode (a link
    ringing on its spring, in which the motor barely moves), and the link damping that holds
    it."""
    from pathlib import Path

    from sea_multilink.control.position import DEFAULT_KP_OVER_K

    robot = SeaRobot.from_yaml(Path(__file__).parent / "data" / "arms" / "iiwa_workspace_sea.yaml")
    design = design_poles(robot)
    assert design.poles is None
    text = design.describe(robot.joint_names)
    assert "under position control alone" in text and "on iiwa_joint_3's dq" in text
    assert "(118 Hz, ω Ts = 1.48)" in text and "the motor moves 3.9 % of the link" in text
    assert "locked-motor link mode ζ = 0.00012 at this pose" in text
    assert "ζ ≥ 0.1 %: -0.16 rad/s, ζ ≥ 0.3 %: -2.27 rad/s: it holds from ζ = 0.3 %" in text
    assert "K/K_env = 16.9" in text and "The softer the environment" not in text
    # the motor's share, independently: joint 3's motor on its spring and PD, driven by the
    # link at the mode's ω (the velocity term left out: it shifts the share by ~10 %)
    j, w = 2, 2 * np.pi * 118.2
    share = robot.K[j] / abs(robot.K[j] * (1 + DEFAULT_KP_OVER_K) - robot.J_m[j] * w**2)
    assert share == pytest.approx(0.039, rel=0.25)


def test_with_link_damping_raises_each_joint_to_the_damping_ratio_asked():
    """with_link_damping: C_link,j = max(C_link,j, 2 ζ √(K_j M_jj(q))), so that
    link_damping_ratio gives at least ζ on every joint, the robot given unchanged."""
    from sea_multilink.experiments.loop_analysis import link_damping_ratio, with_link_damping

    robot = _arm3()
    q = np.array([0.3, -0.4, 0.8])
    before = robot.C_link.copy()
    zeta = link_damping_ratio(robot, q)
    M = robot.mass_matrix(q)
    np.testing.assert_allclose(zeta, before / (2 * np.sqrt(robot.K * np.diag(M))), rtol=1e-12)
    damped = with_link_damping(robot, 0.01, q)
    np.testing.assert_allclose(link_damping_ratio(damped, q), np.maximum(zeta, 0.01), rtol=1e-12)
    np.testing.assert_array_equal(robot.C_link, before)
    # a joint damped above ζ already keeps its value
    strong = with_link_damping(robot, 1e-9, q)
    np.testing.assert_array_equal(strong.C_link, before)


def test_inits_iiwa_holds_under_position_control(tmp_path):
    """What init writes for the iiwa14 now (link_viscous at 1 % of each joint's lowest
    locked-motor link mode): the position-held loop decays at the design's margin, and the
    held-loop analysis raises nothing."""
    from pathlib import Path

    from sea_multilink.experiments.loop_analysis import DECAY_MARGIN, held_loop
    from sea_multilink.scaffold import init_robot

    urdf = Path(__file__).parent / "data" / "arms" / "iiwa14.urdf"
    robot = SeaRobot.from_yaml(init_robot("iiwa", str(urdf), tmp_path).config)
    held = held_loop(robot, force_step_scenario(robot), settings=ForceControlSettings())
    assert held.loop.dominant_pole.real <= -DECAY_MARGIN
    assert held.tried == () and held.holds_from is None


def test_the_reason_for_no_poles_follows_where_the_growing_mode_is():
    """no_poles_reason's three cases on arm3's force step, from synthetic rungs (p, max Re s,
    its joint, ...) and a synthetic position-held loop: unstable alone first, then a held
    joint's mode on some rung, else the environment."""
    from types import SimpleNamespace

    from sea_multilink.experiments.loop_analysis import no_poles_reason

    robot = _arm3()
    sc = force_step_scenario(robot)
    j = sc.joint  # the shoulder
    nan = float("nan")
    own = tuple((p, 5.0, j, nan, nan, nan) for p in (1.0, 0.5))
    mixed = ((1.0, 5.0, j, nan, nan, nan), (0.5, 2.0, 0, nan, nan, nan))

    def held(pole: complex, joint: int, state: str, tried=()) -> HeldLoop:  # type: ignore[no-untyped-def]
        loop = SimpleNamespace(dominant_pole=pole, dominant_joint=joint, dominant_state=state,
                               q0=sc.q_press)  # fmt: skip
        return HeldLoop(loop, np.full(3, 2e-4), 0.05, tried)  # type: ignore[arg-type]

    stable_alone = held(complex(-3.0, 10.0), 0, "q")
    growing_alone = held(complex(0.5, 600.0), 2, "dq", ((0.001, 1.0), (0.003, -3.0)))
    text = no_poles_reason(robot, sc, own, growing_alone)
    assert text.startswith("under position control alone") and "on elbow's dq" in text
    assert "(95 Hz, ω Ts = 1.20)" in text and "the motor moves 5.0 % of the link: the" in text
    assert "ζ ≥ 0.1 %: +1.00 rad/s, ζ ≥ 0.3 %: -3.00 rad/s: it holds from ζ = 0.3 %" in text
    C_ok = 2 * 0.003 * np.sqrt(robot.K[2] * robot.mass_matrix(sc.q_press)[2, 2])
    assert f"elbow's link_viscous {max(C_ok, robot.C_link[2]):.3g} N·m·s/rad" in text
    nothing = held(complex(0.5, 600.0), 2, "dq", tuple((z, 1.0) for z in HELD_DAMPING_LADDER))
    assert "no link damping up to 3 % holds it" in no_poles_reason(robot, sc, own, nothing)
    # a real mode, or one the motor moves in as much as the link: no claim about the PD feeding it
    real = HeldLoop(held(complex(0.5, 0.0), 2, "q").loop, np.full(3, 2e-4), 1.0, ((0.03, 1.0),))
    text = no_poles_reason(robot, sc, own, real)
    assert "(0 Hz, ω Ts = 0.00)" in text and "the motor moves 100.0 % of the link (" in text
    assert "feeds it" not in text
    text = no_poles_reason(robot, sc, mixed, stable_alone)
    assert text.startswith("the growing mode is on the held joint(s) base_yaw at 1 of 2 rungs")
    text = no_poles_reason(robot, sc, own, stable_alone)
    assert text.startswith("shoulder presses an environment of K_env") and "softer" in text


def test_a_residual_the_sensors_explain_is_noise_not_instability():
    """residual_is_noise: a residual oscillation over the instability criterion (5 % of the
    step) is the sensors' noise when the linearised loop is stable and the residual is within
    NOISE_PEAK σ of the σ it predicts (times the run's noise scale); never when the linearised
    loop is unstable or saturated, nor when the simulation is stable anyway."""
    from types import SimpleNamespace

    from sea_multilink.experiments.loop_analysis import NOISE_PEAK, residual_is_noise

    def run(osc: float):  # type: ignore[no-untyped-def]
        return SimpleNamespace(
            metrics=SimpleNamespace(oscillation=osc), scenario=SimpleNamespace(step=5.0, joint=0)
        )

    def lin(sigma: float, stable: bool = True, valid: bool = True):  # type: ignore[no-untyped-def]
        return SimpleNamespace(stable=stable, valid=valid, W=np.zeros((1, 1)),
                               noise_rms=lambda j: sigma)  # fmt: skip

    over = 0.3  # > 0.05 x 5 N·m
    assert residual_is_noise(run(over), lin(over / NOISE_PEAK * 1.01))  # type: ignore[arg-type]
    assert not residual_is_noise(run(over), lin(over / NOISE_PEAK * 0.99))  # type: ignore[arg-type]
    assert residual_is_noise(run(over), lin(over / NOISE_PEAK * 0.6), 2.0)  # type: ignore[arg-type]
    assert not residual_is_noise(run(over), lin(1.0, stable=False))  # type: ignore[arg-type]
    assert not residual_is_noise(run(over), lin(1.0, valid=False))  # type: ignore[arg-type]
    assert not residual_is_noise(run(0.1), lin(1.0))  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def init_z1(tmp_path_factory: pytest.TempPathFactory) -> SeaRobot:
    """The Z1 as `init` configured it until 2026-12-17 (example-robot-data's URDF, PLACEHOLDER
    values, 17-bit link encoders: init now sizes them to the spring, 21/21/20/17/17/17 bits,
    and with those the design takes 0.9, where the simulated step overshoots 10.8 %:
    docs/control.md, "Held motors that stick", not fixed). These tests are of the 17-bit arm."""
    import re

    from sea_multilink.scaffold import init_robot

    res = init_robot(
        "z1", "example-robot-data:z1_description/urdf/z1.urdf", tmp_path_factory.mktemp("z1")
    )
    text = res.config.read_text()
    res.config.write_text(re.sub(r"link_encoder_bits: \d+", "link_encoder_bits: 17", text))
    return SeaRobot.from_yaml(res.config)


def test_a_stuck_motor_is_the_limit_of_an_infinitely_heavy_one():
    """arm3 with the elbow's motor locked (its θ and θ̇ out of the loop) has the spectrum of
    the loop whose elbow motor is 1e9 times as heavy, less that motor's own two modes (an
    independent computation: the lock is exact inside the tick, not only at the samples)."""
    arm3 = _arm3()
    sc, controller, plant = build_force_step(arm3, settings=NOW)
    t_op = 0.5 * (sc.t_step + sc.t_release)
    q0 = operating_pose(plant, sc)
    elbow = arm3.joint_names.index("elbow")
    locked = linearise_loop(controller, plant, q0, t_op, locked=(elbow,))
    assert locked.locked == (elbow,) and locked.A.shape[0] == locked.B.size
    heavy = plant.with_joint_values(
        motor_inertia=np.where(np.arange(plant.n) == elbow, 1e9, 1.0) * plant.J_m
    )
    free = linearise_loop(controller, heavy, q0, t_op)
    assert free.A.shape[0] == locked.A.shape[0] + 2
    # every locked eigenvalue is one of the heavy loop's; the two left over are near z = 1
    rest = list(free.z)
    for z in locked.z:
        k = int(np.argmin(np.abs(np.asarray(rest) - z)))
        assert abs(rest[k] - z) < 1e-6, z
        rest.pop(k)
    assert len(rest) == 2 and all(abs(z - 1.0) < 1e-4 for z in rest)  # the motor, ~1e-6


def test_the_motors_the_loop_linearises_stuck_are_those_the_simulation_holds(init_z1):
    """`stuck_loop` on init's Z1 at 0.7 ω_link: each held motor whose friction can supply what
    the step asks of it stays stuck, the others slide; in the simulation (its stiction model)
    the motors it keeps stuck do not move during the step, and the ones it frees do."""
    j = force_step_scenario(init_z1).joint
    settings = ForceControlSettings(poles=(0.7,) * 4)
    lin = linearise_force_step(init_z1, settings=settings, held_stuck=True)
    need = lin.stick_torque(5.0)
    assert np.all(need <= init_z1.f_c[list(lin.locked)])
    held = set(range(init_z1.n)) - {j}
    assert lin.locked and set(lin.locked) < held  # some stick, some slide
    run = run_force_step(init_z1, settings=settings, seed=0)
    t, theta = run.result.log.t, run.result.log.truth.theta
    during = (t >= run.scenario.t_step) & (t < run.scenario.t_release)
    moved = {k for k in held if np.ptp(theta[during, k]) > 1e-9}
    assert moved == held - set(lin.locked)


def test_the_design_holds_the_step_where_the_held_motors_stick(init_z1):
    """init's Z1: the sliding loop met every requirement at 0.9 ω_link, and the simulated step
    overshot 11.57 % (the held motors stuck: a stiffer arm than the design's). With the held
    motors that can stick stuck the loop at 0.9 grows, at 0.8 overshoots 2.39 %; the design
    takes 0.7, where the simulated step meets the bars."""
    design = design_poles(init_z1)
    assert design.poles == (0.7,) * 4
    stuck = {p: os for p, os, _ in design.stuck}
    assert stuck[0.9] == float("inf") and stuck[0.8] > DESIGN_OVERSHOOT >= stuck[0.7]
    assert "stuck" in design.describe(init_z1.joint_names)
    for poles, meets in (((0.9,) * 4, False), (design.poles, True)):
        m = run_force_step(init_z1, settings=ForceControlSettings(poles=poles), seed=0).metrics
        assert (m.overshoot <= 2.0 and m.steady_state_error <= 1.0) == meets, (poles, m)
