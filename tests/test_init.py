"""``sea-multilink init``: a config for a user's robot from its URDF, and the calibration loop
that closes on its own directory (init → simulate → calibrate → identify → estimate)."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.errors import InputError
from sea_multilink.experiments.force_step import force_step_scenario
from sea_multilink.scaffold import implausible_values, init_robot, placeholders

#: Every fixed-base arm URDF example-robot-data ships (the starting points docs/config.md lists).
ARM_URDFS = (
    "ur_description/urdf/ur3_robot.urdf",
    "ur_description/urdf/ur5_robot.urdf",
    "ur_description/urdf/ur10_robot.urdf",
    "ur_description/urdf/ur5_gripper.urdf",
    "panda_description/urdf/panda.urdf",
    "z1_description/urdf/z1.urdf",
    "xarm_description/urdf/xarm7.urdf",
    "kinova_description/robots/kinova.urdf",
    "so_arm_description/urdf/so100.urdf",
    "so_arm_description/urdf/so101.urdf",
    "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "asr_twodof_description/urdf/TwoDofs.urdf",
    "talos_data/robots/talos_left_arm.urdf",
)

#: A user's arm as CAD exports write them: rotations in every joint origin, a tilted axis, a
#: fixed flange, a two-finger prismatic gripper, no <visual>, a <transmission> block.
USER_URDF = """<?xml version="1.0"?>
<robot name="user_arm">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.03 0 0.1"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.12 0 0"/><mass value="0.8"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial></link>
  <link name="flange"><inertial><mass value="0.1"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="finger_l"><inertial><mass value="0.05"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="finger_r"><inertial><mass value="0.05"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="2"/></joint>
  <joint name="shoulder" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2" rpy="1.5707963 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="60" velocity="2"/></joint>
  <joint name="elbow" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0" rpy="0.1 -0.2 0.4"/><axis xyz="0.1 0.2 0.97"/></joint>
  <joint name="flange_fixed" type="fixed"><parent link="l3"/><child link="flange"/>
    <origin xyz="0.25 0 0" rpy="0 1.5707963 0"/></joint>
  <joint name="finger_l_joint" type="prismatic"><parent link="flange"/><child link="finger_l"/>
    <origin xyz="0 0.02 0.03"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
  <joint name="finger_r_joint" type="prismatic"><parent link="flange"/><child link="finger_r"/>
    <origin xyz="0 -0.02 0.03"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
  <transmission name="t_yaw"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yaw"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="m_yaw"><mechanicalReduction>100</mechanicalReduction></actuator>
  </transmission>
</robot>
"""


def _erd_available(rel: str) -> bool:
    files = importlib.metadata.files("example-robot-data") or []
    return any(str(f).endswith("robots/" + rel) for f in files)


@pytest.mark.parametrize("rel", ARM_URDFS)
def test_init_then_check_loads_every_example_robot_data_arm(rel: str, tmp_path: Path) -> None:
    assert _erd_available(rel), f"example-robot-data no longer ships {rel}"
    name = Path(rel).stem
    res = init_robot(name, f"example-robot-data:{rel}", tmp_path)
    assert main(["check", str(res.config)]) == 0
    robot = SeaRobot.from_yaml(res.config)
    # every movable joint is an SEA joint or locked; a sensor per moving link; a contact
    assert set(robot.joint_names) == set(res.sea_joints)
    assert len(robot.sensor_names) == robot.n and robot.contact_names == ("plate",)
    assert placeholders(res.config), "init's stand-in values must be marked"
    # substeps from the elastic modes: ω_max · Ts / substeps ≤ 0.05 (docs/config.md)
    M = robot.mass_matrix(np.array(robot.config.home))  # home: in velocity order (init)
    n = robot.n
    stiff = np.block([[np.diag(robot.K), -np.diag(robot.K)], [-np.diag(robot.K), np.diag(robot.K)]])
    mass = np.block([[M, np.zeros((n, n))], [np.zeros((n, n)), np.diag(robot.J_m)]])
    w_max = np.sqrt(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real.max())
    assert w_max * robot.config.Ts / res.substeps <= 0.05 + 1e-12
    # the force step reaches init's plate within the joint limits: on the Z1, whose joint3 sits
    # at home 0.05 rad below its upper limit, init put the plate 0.1 rad beyond it
    # (double_pendulum.urdf's joints have lower = upper = 0: check says so, no step can run)
    if np.any(robot.q_upper - robot.q_lower < 0.2):
        assert any("leave it 0 rad of motion" in w for w in implausible_values(robot))
        return
    # what check warns about is what init noted: a wrist link so light that init's floors
    # put its mode near the sampling rate (the xArm7's joint 7, the SO-100/101 wrist rolls)
    assert implausible_values(robot) == [n for n in res.notes if "ω·Ts" in n or "J_m =" in n]
    sc = force_step_scenario(robot)
    assert np.all(sc.q_press >= robot.q_lower) and np.all(sc.q_press <= robot.q_upper)


def test_check_warns_about_placeholders(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = tmp_path / "user_arm.urdf"
    urdf.write_text(USER_URDF)
    res = init_robot("user_arm", urdf, tmp_path)
    assert main(["check", str(res.config)]) == 0
    err = capsys.readouterr().err
    assert "PLACEHOLDER" in err and "stiffness" in err


def test_init_user_urdf_layout_locking_and_refusals(tmp_path: Path) -> None:
    urdf = tmp_path / "user_arm.urdf"
    urdf.write_text(USER_URDF)
    res = init_robot("user_arm", urdf, tmp_path)
    assert res.config == tmp_path / "configs" / "user_arm.yaml"
    assert res.calibration_dir.is_dir()
    assert res.sea_joints == ("yaw", "shoulder", "elbow")
    assert set(res.locked_joints) == {"finger_l_joint", "finger_r_joint"}
    data = yaml.safe_load(res.config.read_text())
    assert data["calibration"] == "../calibration/user_arm"
    assert data["urdf"] == "../user_arm.urdf"
    robot = SeaRobot.from_yaml(res.config)
    # every sensor and the contact sit off their joint axes (the motion moves them)
    for name, j in zip(robot.sensor_names, robot.sensor_joint_index, strict=True):
        dq = np.zeros(robot.n)
        dq[j] = 0.1
        moved = (
            robot.sensor_placement(dq, name).translation
            - robot.sensor_placement(np.zeros(robot.n), name).translation
        )
        assert np.linalg.norm(moved) > 0.1 * 0.04, name  # ≥ 4 cm lever (init keeps ≥ 5 cm)
    # nothing is overwritten
    with pytest.raises(InputError, match="never overwrites"):
        init_robot("user_arm", urdf, tmp_path)
    with pytest.raises(InputError, match="not allowed"):
        init_robot("../evil", urdf, tmp_path)
    # a period in ms, and a directory for the URDF: refused before anything is written (the
    # first wrote a config, reloaded it, deleted it and said "please report it")
    for Ts in (2.0, 0.0):
        with pytest.raises(InputError, match=r"--Ts .* in seconds, in \(0, 0.1\]"):
            init_robot("other", urdf, tmp_path, Ts=Ts)
    with pytest.raises(InputError, match="is a directory"):
        init_robot("other", tmp_path, tmp_path)
    assert not (tmp_path / "configs" / "other.yaml").exists()


@pytest.mark.slow
def test_init_robot_runs_the_main_job(tmp_path: Path) -> None:
    urdf = tmp_path / "user_arm.urdf"
    urdf.write_text(USER_URDF)
    res = init_robot("user_arm", urdf, tmp_path, copy_urdf=True)
    assert (tmp_path / "urdf" / "user_arm.urdf").is_file()
    out = tmp_path / "runs"
    code = main(["run", str(res.config), "--out", str(out), "--quiet", "--estimation-only"])
    assert code == 0
    run_dir = out / "user_arm-seven-stage"
    assert (run_dir / "estimates.csv").is_file() and (run_dir / "report.html").is_file()


def test_identify_refuses_to_replace_a_bundled_robots_results(tmp_path: Path) -> None:
    from sea_multilink.config import load_config
    from sea_multilink.identification.results import default_result_path

    with pytest.raises(InputError, match="init my_paper_rig --from paper_rig"):
        default_result_path(load_config("paper_rig"), "dynamics.yaml")


def test_init_does_not_hold_frames_across_add_frame():
    """Pinocchio's binding returns frames that point into model.frames; addFrame reallocates
    it. init held a link placement across an addFrame and, now and then, wrote a contact
    point of NaN (seen once in CI on TwoDofs). The placement init keeps survives 500 frames
    added after it and fresh allocations (the former code failed 19 of 20 such trials)."""
    import pinocchio as pin

    from sea_multilink.scaffold import _child_link

    for _ in range(5):
        model = pin.buildSampleModelManipulator()
        jid = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "extra")
        model.addFrame(pin.Frame("b", jid, pin.SE3(np.eye(3), np.array([0.1, 0.2, 0.3])),
                                 pin.FrameType.BODY), False)  # fmt: skip
        _, placement = _child_link(model, jid)
        for i in range(500):
            model.addFrame(pin.Frame(f"x{i}", 1, pin.SE3.Random(), pin.FrameType.OP_FRAME))
        _junk = [np.random.default_rng(i).random(100) for i in range(1000)]
        np.testing.assert_array_equal(placement.translation, [0.1, 0.2, 0.3])


def test_init_from_a_bundled_robot_names_the_joint_the_experiments_press_with(
    tmp_path: Path,
) -> None:
    """``init --from`` prints the joint the seven-stage experiment and the force steps press
    with: the one that moves the contact most along its plate's normal at home (the
    scenarios' ``contact_angle``). It used the largest contact-Jacobian column at q = 0 and
    named joint3 for the Z1, which presses its table with joint2."""
    from sea_multilink import bundled_names
    from sea_multilink.experiments.scenarios import contact_angle
    from sea_multilink.motion.scenario import home_pose
    from sea_multilink.scaffold import copy_bundled, press_joint

    res = copy_bundled("my_z1", "z1", tmp_path)
    assert res.press_joint == "joint2"
    for name in bundled_names():
        robot = SeaRobot.from_yaml(name, calibrated=False)
        if robot.contact_names:
            assert press_joint(robot) == contact_angle(robot, 0, home_pose(robot))[0], name


@pytest.mark.parametrize(
    "option", [["--Ts", "0.005"], ["--copy-urdf"], ["--tip", "link2"], ["--joints", "shoulder"]]
)
def test_init_from_refuses_the_options_it_would_ignore(
    option: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``init NAME --from paper_rig --Ts 0.005`` wrote the rig's Ts = 0.002 s and said nothing:
    a user asking for a 200 Hz loop got a 500 Hz config. It is refused, and nothing written."""
    code = main(["init", "mine", "--from", "paper_rig", "--dir", str(tmp_path), *option])
    assert code == 2
    assert f"{option[0]} apply to --urdf only" in capsys.readouterr().err
    assert not (tmp_path / "configs" / "mine.yaml").exists()


def test_init_does_not_take_a_placeholder_effort_limit_for_the_actuators(tmp_path: Path) -> None:
    """solo12.urdf gives every joint effort="1000" (N·m, on 0.3 kg legs): init made that the
    torque limit and derived f_c = 20 N·m from it, which held the legs still (the seven-stage
    run never touched its plate). An effort far above what the joint needs is now replaced,
    marked PLACEHOLDER and reported; the UR5's real efforts are kept."""
    solo, ur5 = "solo_description/robots/solo12.urdf", "ur_description/urdf/ur5_robot.urdf"
    if not (_erd_available(solo) and _erd_available(ur5)):
        pytest.skip("example-robot-data without Solo or the UR5")
    res = init_robot("solo", f"example-robot-data:{solo}", tmp_path)
    robot = SeaRobot.from_yaml(res.config)
    assert len(res.notes) == robot.n == 12 and "1000 N·m" in res.notes[0]
    assert robot.torque_limit.max() <= 10.0 and robot.f_c.max() <= 0.2
    text = res.config.read_text()
    assert text.count("the URDF's effort 1000 looks like a placeholder") == 12
    assert sum(t.startswith("torque_limit:") for _, t in placeholders(res.config)) == 12
    res = init_robot("ur5", f"example-robot-data:{ur5}", tmp_path)
    assert res.notes == ()
    limits = SeaRobot.from_yaml(res.config).torque_limit
    np.testing.assert_allclose(limits, [150, 150, 150, 28, 28, 28])


def test_init_on_the_talos_arm_gives_a_config_excite_can_plan_for(tmp_path: Path) -> None:
    """The Talos arm's shoulder ([0, 2.88] rad) and elbow ([-2.36, 0] rad) have home 0.05 rad
    inside a limit: `excite` (and so `identify` and `run`) refused with 'no room to move'."""
    from sea_multilink.identification.excitation import optimize_excitation

    rel = "talos_data/robots/talos_left_arm.urdf"
    if not _erd_available(rel):
        pytest.skip("example-robot-data without the Talos arm")
    robot = SeaRobot.from_yaml(init_robot("talos", f"example-robot-data:{rel}", tmp_path).config)
    exc = optimize_excitation(robot, maxiter=1)
    _, q, _, _ = exc.sample(2e-3)
    assert np.all(q >= robot.q_lower) and np.all(q <= robot.q_upper)
    assert np.all(np.ptp(q, axis=0) > 0.1)  # every joint moves


def test_output_into_a_closed_pipe_stops_quietly() -> None:
    """``sea-multilink check panda | true``: the reader is gone before the first line; the
    command stops with 141 (128 + SIGPIPE), as shell tools do, and no traceback (it printed
    one: BrokenPipeError, found with ``evaluate ... | head``)."""
    cmd = f"{sys.executable} -m sea_multilink check panda | true; exit ${{PIPESTATUS[0]}}"
    done = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300)
    assert done.returncode == 141, done.stderr
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr


ARMS = Path(__file__).parent / "data" / "arms"


@pytest.mark.parametrize(
    "rel",
    [
        "ur_description/urdf/ur5_robot.urdf",
        "panda_description/urdf/panda.urdf",
        "talos_data/robots/talos_left_arm.urdf",
        "kinova_description/robots/kinova.urdf",
        str(ARMS / "iiwa14.urdf"),
    ],
)
def test_init_placeholders_are_plausible_over_the_workspace(rel: str, tmp_path: Path) -> None:
    """K and J_m come from each joint's largest inertia over the workspace, not the home pose:
    on the user's iiwa14 (upright at home) joint 1 had K = 910 N·m/rad against joint 2's
    46 000 (its mode 2.2 Hz where its inertia is largest) and a torque limit of 10 N·m (the
    URDF's 320 taken for a placeholder: no gravity load, a tiny inertia at home). Now check
    finds nothing implausible in what init writes, every joint's lowest locked-motor mode is
    at 15 Hz (above 50 N·m/rad) and damped by 1 %, and the iiwa keeps its URDF efforts."""
    from sea_multilink.scaffold import _max_inertia, implausible_values, workspace_poses

    urdf = rel if rel.startswith("/") else f"example-robot-data:{rel}"
    if not rel.startswith("/") and not _erd_available(rel):
        pytest.skip(f"example-robot-data without {rel}")
    robot = SeaRobot.from_yaml(init_robot("arm", urdf, tmp_path).config)
    assert implausible_values(robot) == []
    data = robot.model.createData()
    lo = np.maximum(robot.q_lower, -np.pi)
    hi = np.minimum(robot.q_upper, np.pi)
    M_max = _max_inertia(robot.model, data, [np.array(robot.config.home), *workspace_poses(lo, hi)])
    mode = np.sqrt(robot.K / M_max) / (2 * np.pi)
    np.testing.assert_allclose(mode[robot.K > 50.0], 15.0, rtol=0.06)  # 2 significant digits
    # link_viscous damps that mode by 1 % (at least 1 % at every other pose): with 0.01 J_m
    # (ζ ≈ 1e-4) the iiwa held by its motor PD grew at 118 Hz (test_loop_analysis.py)
    zeta = robot.C_link / (2 * np.sqrt(robot.K * M_max))
    np.testing.assert_allclose(zeta, 0.01, rtol=0.08)  # 2 significant digits of C and K
    # each sensor sits at its link's COM, moved at most 5 cm off (to 5 cm from the axis):
    # a COM on the axis (the iiwa's link 7) put the sensor and the contact 0.95 m away
    for fid in robot.sensor_frame_ids:
        f = robot.model.frames[fid]
        com = robot.model.inertias[f.parentJoint].lever
        assert np.linalg.norm(f.placement.translation - com) <= 0.05 + 1e-9
    # link encoders sized to the spring (docs/robots.md, "Encoders"): K·2π/2^bits at most
    # 0.1 % of the torque limit, with the fewest bits from 17 (the Kinova's joint 2 had 17 bits
    # at K = 13 000: 0.62 N·m a count, and its force step failed)
    step = robot.K * robot.link_encoder_step / robot.torque_limit
    bits = np.array([j.link_encoder_bits for j in robot.config.joints])
    assert np.all((step <= 1e-3) | (bits == 23)), step
    assert np.all((bits == 17) | (2 * step > 1e-3)), (bits, step)
    if "iiwa" in rel:
        assert robot.K[1] / robot.K[0] < 1.5  # was 46 000 / 910 = 51
        np.testing.assert_allclose(robot.torque_limit, [320, 320, 180, 180, 110, 40, 40])


def test_check_warns_about_implausible_k_and_torque_limits(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The config init wrote for the iiwa before (tests/data/arms/iiwa_sea.yaml): check
    names joints 1 and 3, whose modes sit 7 and 4.5 x below the others' 15 Hz, and joint 1's
    10 N·m limit, which leaves 2 rad/s² for its 5 kg·m²."""
    assert main(["check", str(ARMS / "iiwa_sea.yaml")]) == 0
    err = capsys.readouterr().err
    k_lines = [ln for ln in err.splitlines() if "puts its link mode at" in ln]
    assert len(k_lines) == 2 and "'iiwa_joint_1'" in k_lines[0] and "'iiwa_joint_3'" in k_lines[1]
    assert "2.2 Hz" in k_lines[0] and "7.0x below" in k_lines[0]
    limit = [ln for ln in err.splitlines() if "torque_limit 10 N·m leaves" in ln]
    assert len(limit) == 1 and "'iiwa_joint_1'" in limit[0]


def _mode_lines(warnings: list[str], joint: str) -> list[str]:
    return [w for w in warnings if f"joint '{joint}'" in w and ("ω·Ts" in w or "J_m =" in w)]


def test_init_and_check_name_a_very_light_links_mode_near_the_sampling_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The xArm7's joint 7 turns a flange of M_77 = 1.4e-4 kg·m²: init's floors (K >= 50,
    J_m >= 0.01) put its link mode at 95 Hz (ω·Ts = 1.20 at Ts = 2 ms, the bound π/4) and J_m
    at 143x the rule, and neither init nor check said so. Both now name the joint, the
    figures (checked here against an independent computation), the bound and the
    consequence; no other joint is named, and what check warns about is what init noted."""
    from sea_multilink.scaffold import _max_inertia, workspace_poses

    rel = "xarm_description/urdf/xarm7.urdf"
    if not _erd_available(rel):
        pytest.skip(f"example-robot-data without {rel}")
    assert (
        main(["init", "xarm7", "--urdf", f"example-robot-data:{rel}", "--dir", str(tmp_path)]) == 0
    )
    printed = capsys.readouterr().out
    config = tmp_path / "configs" / "xarm7.yaml"
    robot = SeaRobot.from_yaml(config)
    data = robot.model.createData()
    lo, hi = np.maximum(robot.q_lower, -np.pi), np.minimum(robot.q_upper, np.pi)
    M_max = _max_inertia(robot.model, data, [np.array(robot.config.home), *workspace_poses(lo, hi)])
    assert robot.K[6] == 50.0 and robot.J_m[6] == 0.01  # the floors
    warnings = implausible_values(robot)
    lines = _mode_lines(warnings, "joint7")
    assert lines == warnings and len(lines) == 2, warnings
    w_Ts = np.sqrt(50 / M_max[6]) * robot.config.Ts  # independent of the warning's own figure
    assert f"ω·Ts = {w_Ts:.2f}" in lines[0] and "link mode" in lines[0] and "95.2 Hz" in lines[0]
    assert "> π/4" in lines[0] and "K ≤ 21.6 N·m/rad" in lines[0]
    assert f"{0.01 / (0.5 * M_max[6]):.3g}x init's rule" in lines[1] and "ζ = 1.02%" in lines[1]
    for line in lines:
        assert f"note: {line}" in printed
    assert main(["check", str(config)]) == 0
    err = capsys.readouterr().err
    assert all(line in err for line in lines)


def test_check_warns_about_a_spring_mode_near_the_sampling_rate_on_a_bundled_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """arm3 as bundled: no such warning. Its elbow with K = 40 000 N·m/rad (link mode 806
    rad/s, ω·Ts = 1.61; its motor mode 1.41) and its base with J_m = 0.001 kg·m² (motor mode
    1095 rad/s, 0.003x the rule): check names both joints, the value and the bound, and exits
    0 (a warning)."""
    from sea_multilink.scaffold import _max_inertia

    root = Path(__file__).resolve().parents[1]
    bundled = SeaRobot.from_yaml(root / "configs" / "arm3.yaml")
    assert all("ω·Ts" not in w and "J_m =" not in w for w in implausible_values(bundled))
    data = yaml.safe_load((root / "configs" / "arm3.yaml").read_text())
    data["urdf"] = str(root / "urdf" / "arm3.urdf")
    data["joints"][2]["stiffness"] = 40000.0
    data["joints"][0]["motor_inertia"] = 0.001
    path = tmp_path / "arm3_stiff.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    robot = SeaRobot.from_yaml(path)
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    elbow = _mode_lines(err.splitlines(), "elbow")
    base = _mode_lines(err.splitlines(), "base_yaw")
    # the last joint's M_jj does not depend on q
    M = _max_inertia(robot.model, robot.model.createData(), [np.zeros(3)])[2]
    # the elbow's link mode and, with its J_m = 0.08, its motor mode (707 rad/s) too
    assert len(elbow) == 2 and f"ω·Ts = {np.sqrt(40000 / M) * 0.002:.2f}" in elbow[0]
    assert "link mode" in elbow[0] and "K ≤" in elbow[0] and "> π/4" in elbow[0]
    assert "motor mode" in elbow[1] and f"ω·Ts = {np.sqrt(40000 / 0.08) * 0.002:.2f}" in elbow[1]
    assert len(base) == 2 and "motor mode" in base[0] and "init's rule" in base[1]
    assert f"ω·Ts = {np.sqrt(1200 / 0.001) * 0.002:.2f}" in base[0]


def test_init_refuses_a_mimic_joint_that_follows_an_sea_joint(tmp_path: Path) -> None:
    """A ``<mimic>`` joint moves with another; init does not make it an SEA joint of its own
    (it was configured as an independent one), and following a joint that would be an SEA
    joint the coupling cannot be kept: refused."""
    root = Path(__file__).resolve().parents[1]
    urdf = (root / "urdf" / "arm3.urdf").read_text()
    mimic = urdf.replace(
        '<axis xyz="0 0.8660254037844386 0.5"/>',
        '<axis xyz="0 0.8660254037844386 0.5"/><mimic joint="shoulder" multiplier="1"/>',
    )
    assert mimic != urdf
    path = tmp_path / "mimic.urdf"
    path.write_text(mimic)
    with pytest.raises(InputError, match="'elbow' mimics the joint 'shoulder'"):
        init_robot("mimic_arm", path, tmp_path)


def test_init_tip_and_joints_choose_the_sea_joints_of_one_arm(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A two-armed robot or a legged one: ``--tip LINK`` makes SEA joints of the chain from the
    root to LINK only (Baxter's left arm: 7 of its 15 revolute joints), ``--joints`` of the
    named ones; every other joint is locked, and the config loads with that many joints.
    A link or a joint that is not there is refused, naming what is."""
    baxter = "example-robot-data:baxter_description/urdf/baxter.urdf"
    res = init_robot("left", baxter, tmp_path, tip="left_gripper")
    left = ("left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2")
    assert res.sea_joints == left
    assert {"right_s0", "head_pan"} <= set(res.locked_joints)
    assert tuple(SeaRobot.from_yaml(res.config).joint_names) == left
    assert main(["init", "two", "--urdf", baxter, "--dir", str(tmp_path),
                 "--joints", "right_e0, right_s1"]) == 0  # fmt: skip
    assert "SEA joints ['right_s1', 'right_e0']" in capsys.readouterr().out  # the model's order
    with pytest.raises(InputError, match=r"'left_hand' is not a link.*left_gripper"):
        init_robot("bad", baxter, tmp_path, tip="left_hand")
    with pytest.raises(InputError, match=r"--joints left_s9: .*allowed.*left_s0"):
        init_robot("bad", baxter, tmp_path, joints=["left_s0", "left_s9"])
    with pytest.raises(InputError, match="--tip 'base': no revolute joint"):
        init_robot("bad", baxter, tmp_path, tip="base")


def test_the_scenarios_keep_within_the_urdf_velocity_limits(tmp_path: Path) -> None:
    """The ASR two-DOF arm's URDF limits its joints to 1 rad/s. The one-joint calibration swings
    reached 3.5 rad/s, so `calibrate` refused the simulator's own log as glitches (a step
    beyond twice the speed limit); the random excitation was capped at 1.5 rad/s only. Both
    now keep within the URDF's limit, and the documented sequence runs."""
    from sea_multilink.experiments.scenarios import calibration, excitation

    res = init_robot("asr", "example-robot-data:asr_twodof_description/urdf/TwoDofs.urdf", tmp_path)
    robot = SeaRobot.from_yaml(res.config, calibrated=False)
    limit = np.asarray(robot.model.velocityLimit)
    assert np.allclose(limit, 1.0)
    cal = calibration(robot)
    assert set(cal.info["slowed"]) == {"J1", "J2"}  # type: ignore[arg-type]
    for sc in (cal, excitation(robot, duration=10.0)):
        t = np.arange(0.0, sc.duration, 1e-3)
        q = np.array([sc.reference(x).copy() for x in t])
        speed = np.abs(np.diff(q, axis=0)).max(axis=0) / 1e-3
        assert np.all(speed <= limit * (1 + 1e-3)), (sc.name, speed)
        assert np.all(speed >= 0.5 * limit), (sc.name, speed)  # and still near it
    log = tmp_path / "cal.csv"
    assert main(["simulate", str(res.config), "--scenario", "calibration", "--out", str(log)]) == 0
    out = tmp_path / "acc1.yaml"
    args = ["calibrate", str(res.config), str(log), "--sensor", "acc_Link1", "--out", str(out)]
    assert main(args) == 0 and out.is_file()


def test_init_configures_a_robot_that_is_one_finger(tmp_path: Path) -> None:
    """example-robot-data's finger_edu: its three revolute joints are named finger_*, which
    init took for a gripper's and then said 'no revolute joint'. A robot whose every revolute
    joint is named so gets them as SEA joints (its lower link, a thin rod, loads too)."""
    res = init_robot(
        "finger", "example-robot-data:finger_edu_description/robots/finger_edu.urdf", tmp_path
    )
    assert len(res.sea_joints) == 3 and not res.locked_joints
    assert SeaRobot.from_yaml(res.config).n == 3


def test_check_names_the_link_encoder_bits_a_stiff_spring_needs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`check` prints each joint's spring-torque step per link-encoder count against the torque
    limit, and where it is above 0.1 % the bits that would meet it (the Kinova's joint 2 at 17
    bits: 0.62 N·m a count on an 80 N·m joint); init's own encoders meet it."""
    res = init_robot("kinova", "example-robot-data:kinova_description/robots/kinova.urdf", tmp_path)
    assert main(["check", str(res.config)]) == 0
    assert "would meet it" not in capsys.readouterr().out
    text = res.config.read_text()
    coarse = tmp_path / "configs" / "coarse.yaml"
    coarse.write_text(re.sub(r"link_encoder_bits: \d+", "link_encoder_bits: 17", text))
    assert main(["check", str(coarse)]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.strip().startswith("j2s6s200_joint_2:"))
    assert "0.623 N·m" in line and "20 bits would meet it" in line
