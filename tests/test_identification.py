"""Identification: regressor layout, base parameters, physical consistency, the rig's
parameters from simulated data, excitation optimisation, too-little-excitation errors,
result files and apply_calibration."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sea_multilink.errors import IdentificationError
from sea_multilink.experiments.identification_runs import run_excitation, run_stiffness
from sea_multilink.identification import link_dynamics as ld
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.pipeline import identify_dynamics, validation_failures
from sea_multilink.identification.stiffness import fit_stiffness, identify_stiffness
from sea_multilink.motion.scenario import Scenario
from sea_multilink.motion.trajectory import FourierTrajectory
from sea_multilink.robot import SeaRobot
from sea_multilink.robot.calibration import apply_calibration, read_result
from sea_multilink.sim.simulator import SimulationResult


@pytest.fixture(scope="module")
def rig() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


@pytest.fixture(scope="module")
def arm3() -> SeaRobot:
    return SeaRobot.from_yaml("arm3", calibrated=False)


@pytest.mark.parametrize("name", ["arm3", "tilt3", "panda"])  # tilt3: rotated origins
def test_regressor_times_parameters_is_rnea(name: str) -> None:
    robot = SeaRobot.from_yaml(name, calibrated=False)
    x = ld.nominal_parameters(robot)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, dq, ddq = rng.normal(size=(3, robot.n))
        tau = robot.inverse_dynamics(q, dq, ddq) + robot.C_link * dq
        np.testing.assert_allclose(
            ld.stacked_regressor(robot, q[None], dq[None], ddq[None]) @ x, tau, atol=1e-10
        )


def pinocchio_base_rank(robot: SeaRobot, states: int = 40, seed: int = 5) -> int:
    """The number of base parameters computed without link_dynamics: the rank (numpy SVD,
    a gap of ~15 decades on the bundled robots) of Pinocchio's joint-torque regressor of a
    model built afresh from the URDF, with one C_link column per joint (τ_j += C_link_j q̇_j),
    stacked over random states."""
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    model.gravity.linear = np.asarray(robot.config.gravity, float)
    data = model.createData()
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(states):
        q, v, a = rng.uniform(-np.pi, np.pi, (3, model.nv))
        Y = np.atleast_2d(pin.computeJointTorqueRegressor(model, data, q, v, a))
        rows.append(np.hstack([Y, np.diag(v)]))
    s = np.linalg.svd(np.vstack(rows), compute_uv=False)
    return int(np.sum(s > 1e-9 * s[0]))


def test_base_parameters_rank(rig: SeaRobot, arm3: SeaRobot) -> None:
    # one revolute joint about a fixed axis: Izz, m c_x, m c_y (gravity) and C_link
    b1 = ld.base_parameters(rig)
    assert b1.rank == 4 == pinocchio_base_rank(rig)
    # the base regressor reproduces the full one: Y x = Y_I β(x) at fresh states
    b = ld.base_parameters(arm3)
    rng = np.random.default_rng(1)
    q, dq, ddq = rng.normal(size=(3, 20, arm3.n))
    W = ld.stacked_regressor(arm3, q, dq, ddq)
    x = ld.nominal_parameters(arm3) * rng.uniform(0.5, 1.5, 33)
    np.testing.assert_allclose(b.columns(W) @ b.project(x), W @ x, atol=1e-9)
    assert b.rank == np.linalg.matrix_rank(W, tol=1e-8 * np.linalg.norm(W, 2))
    assert b.rank < 33


def test_log_cholesky_round_trip_and_consistency(arm3: SeaRobot) -> None:
    x = ld.nominal_parameters(arm3)
    for b in range(arm3.n):
        pi = x[10 * b : 10 * b + 10]
        np.testing.assert_allclose(ld.log_cholesky_to_pi(ld.pi_to_log_cholesky(pi)), pi, atol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(20):  # any log-Cholesky vector is a physically consistent body
        assert ld.is_physically_consistent(ld.log_cholesky_to_pi(rng.normal(size=10)))
    bad = x[:10].copy()
    bad[0] = -1.0
    assert not ld.is_physically_consistent(bad)


def _gentle_states(robot: SeaRobot, N: int = 400) -> tuple[np.ndarray, ...]:
    t = np.linspace(0, 2, N)[:, None]
    q = 0.3 + 0.02 * np.sin(2 * np.pi * t) * np.ones((1, robot.n))
    dq = 0.02 * 2 * np.pi * np.cos(2 * np.pi * t) * np.ones((1, robot.n))
    ddq = -0.02 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * t) * np.ones((1, robot.n))
    return q, dq, ddq


def test_physical_consistency_enforced(arm3: SeaRobot) -> None:
    """Data that leave most directions open and a prior that is not consistent: the
    unconstrained solution is inconsistent, the constrained one is consistent and fits."""
    rng = np.random.default_rng(2)
    q = rng.uniform(-1, 1, (150, 3))
    dq = rng.uniform(-1, 1, (150, 3))
    ddq = rng.uniform(-3, 3, (150, 3))
    x_true = ld.nominal_parameters(arm3)
    tau = ld.predict_link_torque(arm3, x_true, q, dq, ddq) + rng.normal(0, 0.01, (150, 3))
    prior = x_true.copy()
    prior[0] = -0.5  # negative mass of body 1 (a direction the data cannot see: yaw link)
    free = ld.fit_multilink(arm3, q, dq, ddq, tau, prior=prior, physical=False)
    assert not ld.is_physically_consistent(free.value[:30])
    fit = ld.fit_multilink(arm3, q, dq, ddq, tau, prior=prior, physical=True)
    assert fit.consistent and ld.is_physically_consistent(fit.value[:30])
    for b in range(3):
        assert fit.value[10 * b] > 0
    pred = ld.predict_link_torque(arm3, fit.value, q, dq, ddq)
    assert np.sqrt(np.mean((pred - tau) ** 2)) < 0.02


def test_too_gentle_data_raises_naming_cond_and_parameters(arm3: SeaRobot) -> None:
    """undetermined="raise" rejects; the default leaves the combinations at the prior and
    names them (tests/test_identification_arms.py checks the values)."""
    q, dq, ddq = _gentle_states(arm3)
    tau = ld.predict_link_torque(arm3, ld.nominal_parameters(arm3), q, dq, ddq)
    tau = tau + np.random.default_rng(0).normal(0, 0.01, tau.shape)
    with pytest.raises(IdentificationError, match=r"condition number .* undetermined"):
        ld.fit_multilink(arm3, q, dq, ddq, tau, undetermined="raise")
    fit = ld.fit_multilink(arm3, q, dq, ddq, tau)
    assert len(fit.left_at_prior) >= 5 and all("URDF prior" in s for s in fit.left_at_prior)


def test_too_gentle_rig_data_raises(rig: SeaRobot, table4: dict[str, float]) -> None:
    q, dq, ddq = (a[:, 0] for a in _gentle_states(rig))
    tau = ld.rig_regressor(q, dq, ddq) @ np.array(
        [table4[k] for k in ("J_link", "mgl_x", "mgl_y", "C_link")]
    )
    tau = tau + np.random.default_rng(0).normal(0, 0.02, tau.shape)
    with pytest.raises(IdentificationError) as e:
        ld.fit_rig_link(q, dq, ddq, tau)
    msg = str(e.value)
    assert "condition number" in msg and "J_link" in msg


def test_stiffness_fit_and_undetermined() -> None:
    d = np.array([-0.03, -0.01, 0.0, 0.01, 0.03, 0.02, -0.02])
    s = np.array([1, 1, 1, 1, 1, -1, -1.0])
    fit = fit_stiffness(d, 280 * d + 3.6 * s, s)
    assert pytest.approx(280.0) == fit.K
    assert pytest.approx(3.6) == fit.hysteresis
    with pytest.raises(IdentificationError, match="undetermined"):
        fit_stiffness(d * 1e-4, 280 * d * 1e-4, None)
    # with hysteresis the span quoted is the smaller side's, and the message says so (the full
    # span beside the gravity model's over the holds read as two contradicting figures)
    with pytest.raises(IdentificationError, match=r"span 0\.2 N·m \(the smaller of the spans"):
        fit_stiffness(d, 5 * d + 3.6 * s, s, min_torque_span=0.5)  # full span 7.4 N·m


@pytest.fixture(scope="module")
def rig_logs(rig: SeaRobot) -> dict[str, object]:
    exc = optimize_excitation(rig, maxiter=15, seed=0)
    val = optimize_excitation(rig, maxiter=5, seed=4)
    return {
        "stiffness": run_stiffness(rig, seed=11).log,
        "excitation": run_excitation(rig, exc.scenario(), seed=12).log,
        "validation": run_excitation(rig, val.scenario(), seed=13).log,
    }


def test_rig_parameters_recovered(
    rig: SeaRobot, rig_logs: dict[str, object], table4: dict[str, float]
) -> None:
    """The simulated plant's own parameters (Table 4, from the config: tests/conftest.py)
    recovered from an excitation log, validated on another (other trajectory and seed)."""
    stiff = identify_stiffness(rig_logs["stiffness"], 0)  # type: ignore[arg-type]
    assert abs(stiff.K / table4["K"] - 1) < 0.01
    res = identify_dynamics(
        rig,
        rig_logs["excitation"],  # type: ignore[arg-type]
        validate=rig_logs["validation"],  # type: ignore[arg-type]
        stiffness_log=rig_logs["stiffness"],  # type: ignore[arg-type]
    )
    p = res.joints[0].params
    for k in ("J_link", "mgl_x", "mgl_y"):
        assert abs(p[k].value / table4[k] - 1) < 0.02, k
    assert abs(p["C_link"].value / table4["C_link"] - 1) < 0.20
    for k in ("J_m", "f_v", "f_c"):
        assert abs(p[k].value / table4[k] - 1) < 0.10, k
    assert abs(p["K"].value / table4["K"] - 1) < 0.01
    v = res.validation["joint"]
    assert v["link"]["relative_rms"] < 0.02
    assert res.link_parameters is not None
    assert ld.is_physically_consistent(np.array(res.link_parameters[:10]))


def test_short_run_raises_undetermined(rig: SeaRobot) -> None:
    traj = FourierTrajectory(np.zeros(1), np.array([[0.05]]), np.array([[0.0]]), 0.2, 0.2, 2.4)
    log = run_excitation(rig, Scenario("short", traj, np.zeros(1), 2.4, False), seed=0).log
    with pytest.raises(IdentificationError, match="condition number"):
        identify_dynamics(rig, log)


def test_excitation_lowers_condition_number_and_respects_limits(arm3: SeaRobot) -> None:
    exc = optimize_excitation(arm3, maxiter=10, seed=3, v_max=1.5, a_max=6.0)
    assert exc.cond < 0.9 * exc.cond_start
    _, q, dq, ddq = exc.sample(1e-3)
    assert np.all(q >= arm3.q_lower) and np.all(q <= arm3.q_upper)
    assert np.abs(dq).max() <= 1.5 + 1e-6
    assert np.abs(ddq).max() <= 6.0 + 1e-3


def test_excitation_from_a_home_pose_at_a_joint_limit() -> None:
    """init's home moves a joint whose range does not contain 0 just 0.05 rad inside it (the
    Talos arm's shoulder, [0, 2.88] rad): the excitation must still move that joint, inside
    its limits, instead of refusing with 'no room to move'."""
    from sea_multilink import load_config

    cfg = load_config("arm3")
    order = [j.name for j in cfg.joints]
    home = [0.0] * len(order)
    home[order.index("shoulder")] = -1.95  # 0.05 rad inside the shoulder's -2.0 rad limit
    robot = SeaRobot(cfg.model_copy(update={"home": tuple(home)}))
    exc = optimize_excitation(robot, maxiter=2, seed=0)
    _, q, _, _ = exc.sample(1e-3)
    j = robot.joint_names.index("shoulder")
    assert np.all(q >= robot.q_lower) and np.all(q <= robot.q_upper)
    assert np.ptp(q[:, j]) > 0.2  # it moves: the range's tenth each way, from the moved centre
    assert exc.q0[j] > -1.95


def test_the_stiffness_run_keeps_to_the_urdf_velocity_limits(arm3: SeaRobot) -> None:
    """The move from one joint's last pose to the next joint's first carried both by the
    full amplitude in 0.5 s (4.5 rad/s at the peak): on the Talos arm (wrist limits
    1.76-1.95 rad/s) the simulated log held samples `identify --stiffness` refused as beyond
    the joint's speed limit. Every move now keeps the reference within the URDF limits."""
    from sea_multilink.experiments.identification_runs import stiffness_steps

    sc, holds = stiffness_steps(arm3)
    Ts = 2e-3
    q = np.array([np.array(sc.reference(t), copy=True) for t in np.arange(0, sc.duration, Ts)])
    peak = np.abs(np.diff(q, axis=0)).max(axis=0) / Ts
    limit = np.asarray(arm3.model.velocityLimit, float)
    assert np.all(peak <= limit * (1 + 1e-3)), (peak, limit)
    assert np.any(peak > 0.9 * limit)  # the transitions still move at the limit, not slower
    assert len(holds) == 3 * 17


def test_result_file_and_apply_calibration(
    tmp_path, rig: SeaRobot, rig_logs: dict[str, object]
) -> None:
    res = identify_dynamics(
        rig,
        rig_logs["excitation"],  # type: ignore[arg-type]
        stiffness_log=rig_logs["stiffness"],  # type: ignore[arg-type]
        sources={"log": "excitation.csv"},
    )
    d = tmp_path / "calibration" / "paper_rig"
    res.write(d / "dynamics.yaml")
    data = read_result(d / "dynamics.yaml")
    assert data["kind"] == "sea_multilink.dynamics" and data["date"]
    assert data["joints"]["joint"]["J_m"]["std_error"] > 0
    cfg = rig.config.model_copy(update={"calibration": str(d)})
    new, _, info = apply_calibration(cfg)
    assert info is not None and info.joints["joint"]["K"] == new.joints[0].stiffness
    assert new.joints[0].motor_inertia == pytest.approx(res.joints[0].params["J_m"].value)
    assert new.joints[0].stiffness == pytest.approx(res.joints[0].params["K"].value)
    robot = SeaRobot.calibrated(cfg)
    assert robot.calibration is not None and robot.calibration.link_parameters
    x = np.asarray(robot.model.inertias[1].toDynamicParameters())
    np.testing.assert_allclose(x, res.link_parameters[:10])  # type: ignore[index]


def test_cli_excite_and_identify(
    tmp_path, capsys, rig_logs: dict[str, object], table4: dict[str, float]
) -> None:
    """excite writes a trajectory and simulates it; identify fits it and validates on an
    independent log (the module's validation run: another trajectory, another noise seed)."""
    import argparse

    from sea_multilink.cli.identification import register
    from sea_multilink.log import write_log

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))

    def run(*argv: str) -> None:
        args = parser.parse_args(list(argv))
        assert args.func(args) == 0

    traj, log = tmp_path / "traj.csv", tmp_path / "exc.csv"
    run("excite", "paper_rig", "--out", str(traj), "--maxiter", "3", "--simulate", str(log))
    header = traj.read_text().splitlines()[0]
    assert header == "t,q_d.joint,dq_d.joint,ddq_d.joint"
    val = write_log(tmp_path / "val.csv", rig_logs["validation"])  # type: ignore[arg-type]
    out = tmp_path / "calibration" / "paper_rig" / "dynamics.yaml"
    run("identify", "paper_rig", str(log), "--validate", str(val), "--out", str(out))
    data = read_result(out)
    assert data["sources"]["log"] == str(log) and data["sources"]["validate"] == str(val)
    assert abs(data["joints"]["joint"]["J_link"]["value"] / table4["J_link"] - 1) < 0.02
    assert "wrote" in capsys.readouterr().out
    for side in ("link", "motor"):  # Figure 14 beside the result file
        assert (out.parent / f"dynamics_validation_{side}.png").stat().st_size > 10_000
        assert (out.parent / f"dynamics_validation_{side}.pdf").is_file()


def test_arm3_validation_error_below_2_percent(arm3: SeaRobot) -> None:
    e1 = optimize_excitation(arm3, maxiter=10, seed=0)
    e2 = optimize_excitation(arm3, maxiter=5, seed=1)
    L1 = run_excitation(arm3, e1.scenario(), seed=1).log
    L2 = run_excitation(arm3, e2.scenario(), seed=2).log
    res = identify_dynamics(arm3, L1, validate=L2)
    # base parameters, by count (Khalil-Gautier grouping): link 1 turns about a fixed
    # vertical axis, only its Izz acts (1); links 2 and 3 each lose Iyy, m c_z and m, grouped
    # into the links before them (10 - 3 = 7 each); one C_link per joint: 1 + 7 + 7 + 3 = 18,
    # which Pinocchio's regressor rank confirms independently
    assert res.base["rank"] == 1 + 7 + 7 + 3 == pinocchio_base_rank(arm3)
    assert res.base["consistent"]
    for v in res.validation.values():
        assert v["link"]["relative_rms"] < 0.02
    for j, name in enumerate(arm3.joint_names):
        p = res.joints[j].params
        assert abs(p["J_m"].value / arm3.J_m[j] - 1) < 0.10, name
        assert abs(p["f_c"].value / arm3.f_c[j] - 1) < 0.10, name
    # a contact-free log: the fit explains its own training data to the noise
    assert validation_failures(res.training_fit, run="training fit") == []
    for v in res.training_fit.values():
        assert v["link"]["ratio"] < 2.0


def test_a_training_log_with_contact_fails_the_fit_check(
    arm3: SeaRobot, arm3_seven_stage: SimulationResult
) -> None:
    """The seven-stage run presses a plate: the link model (τ_ext = 0) cannot follow it, and
    identification says so instead of writing the parameters that absorb the contact.
    (The run's motors stick 82-95 % of the time: the shoulder's motor side, its only one
    determined, keeps 1.2 % of the torque per standard error after the stick margin, so the
    excitation check is loosened to 2 %: the motor side is not what this test is about.
    Without the margin it read f_v = 1.278 ± 0.018, f_c = 0.967 ± 0.007 against 1.2 and 1.)"""
    res = identify_dynamics(arm3, arm3_seven_stage.log, max_rel_se=0.02)
    lines = validation_failures(res.training_fit, run="training fit")
    pressing = str(arm3_seven_stage.meta["joint"])
    assert res.training_fit[pressing]["link"]["ratio"] > 10.0
    assert any(f"training fit of '{pressing}' link side" in t and "contact" in t for t in lines)
    # the result file records it
    assert res.to_dict()["training_fit"][pressing]["link"]["passed"] is False


def test_identify_says_when_its_log_has_contact(
    arm3: SeaRobot, arm3_seven_stage: SimulationResult, tmp_path: Path
) -> None:
    """`identify` on a seven-stage log failed with 'motor side ... undetermined' and did not
    say the log had contact, which its side file and its reference torque sensor both tell."""
    from sea_multilink.cli.identification import _contact_in
    from sea_multilink.log import write_log

    log = arm3_seven_stage.log
    with_meta = write_log(tmp_path / "ss.csv", log, meta=dict(arm3_seven_stage.meta))
    assert "side file says it has contacts (scenario 'seven-stage')" in _contact_in(
        arm3, log, with_meta
    )
    bare = write_log(tmp_path / "bare.csv", log)  # no side file: the torque sensor tells
    assert "reference torque sensor reads up to" in _contact_in(arm3, log, bare)
    clean = dataclasses.replace(log, tau_ext_ref=None)
    assert _contact_in(arm3, clean, bare) == ""


def test_a_well_conditioned_but_undetermined_term_is_named_with_its_figures() -> None:
    """The user's iiwa joint 3 (J_m 0.021 kg·m² against f_c 3.6 N·m): the message said 'too
    little excitation: condition number 4.06 (allowed <= 1000)', which contradicted itself.
    Now a well-conditioned regressor names the 25 % rule, the value, its standard error and
    the share of the torque its term carries; a large condition number still says so."""
    from sea_multilink.identification.lsq import check_excitation

    rng = np.random.default_rng(0)
    t = np.arange(6000) * 0.002
    dq = np.sin(2 * np.pi * 0.3 * t)
    ddq = 2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * t)
    psi = np.column_stack([ddq, dq, np.sign(dq)])
    y = psi @ [0.021, 0.084, 3.6] + rng.normal(0.0, 0.3, len(t))
    with pytest.raises(IdentificationError) as e:
        check_excitation(psi, y, ["J_m", "f_v", "f_c"], what="m", max_param_rel_se=0.25,
                         samples_per_independent=25.0)  # fmt: skip
    msg = str(e.value)
    assert "well conditioned (condition number" in msg and "too little excitation" not in msg
    assert "J_m = " in msg and "the standard error is" in msg and "allowed <= 25 %" in msg
    assert "of the torque)" in msg
    with pytest.raises(IdentificationError, match="too little excitation: condition number"):
        check_excitation(np.column_stack([dq, dq + 1e-6 * ddq]), dq, ["a", "b"], what="m")


def test_validation_flags_a_motor_model_the_validation_run_refutes(
    tmp_path, capsys, rig: SeaRobot, rig_logs: dict[str, object]
) -> None:
    """identify on the rig's excitation log, validated (a) on the module's validation run: each
    side within VALIDATION_LIMIT x what the noise explains, exit 0; (b) on the same trajectory
    simulated with 1.5 x the motor's Coulomb friction (a plant whose friction changed): the
    motor side fails loudly (stderr, the result file's 'passed', exit 1), the link side not."""
    import argparse

    from sea_multilink.cli.identification import register
    from sea_multilink.identification.pipeline import VALIDATION_LIMIT, validation_failures
    from sea_multilink.log import write_log

    good = identify_dynamics(
        rig,
        rig_logs["excitation"],
        validate=rig_logs["validation"],  # type: ignore[arg-type]
    ).validation["joint"]
    for side in ("link", "motor"):
        assert good[side]["passed"] and good[side]["ratio"] < VALIDATION_LIMIT, (side, good)
    assert good["motor_slow"]["n_samples"] > 0  # left out of the measure, reported apart
    j = rig.config.joints[0]
    sticky = SeaRobot(
        rig.config.model_copy(
            update={"joints": [j.model_copy(update={"motor_coulomb": 1.5 * j.motor_coulomb})]}
        )
    )
    val_scenario = optimize_excitation(rig, maxiter=5, seed=4).scenario()
    wrong = run_excitation(sticky, val_scenario, seed=13).log
    res = identify_dynamics(rig, rig_logs["excitation"], validate=wrong)  # type: ignore[arg-type]
    v = res.validation["joint"]
    assert not v["motor"]["passed"] and v["motor"]["ratio"] > 5 * VALIDATION_LIMIT, v["motor"]
    assert v["link"]["passed"]  # the link side does not see the motor's friction
    (line,) = validation_failures(res.validation)
    assert "'joint' motor side" in line and "friction" in line

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))
    exc = write_log(tmp_path / "exc.csv", rig_logs["excitation"])  # type: ignore[arg-type]
    out = tmp_path / "dynamics.yaml"
    for log, code in ((rig_logs["validation"], 0), (wrong, 1)):
        val = write_log(tmp_path / "val.csv", log)  # type: ignore[arg-type]
        args = parser.parse_args(
            ["identify", "paper_rig", str(exc), "--validate", str(val), "--out", str(out),
             "--force"]  # the same --out twice
        )  # fmt: skip
        assert args.func(args) == code
        err = capsys.readouterr().err
        assert ("validation of 'joint' motor side" in err) == bool(code), err
        saved = read_result(out)["validation"]["joint"]["motor"]
        assert saved["passed"] is (code == 0) and saved["expected_rms"] > 0


def test_expected_validation_rms_is_the_noise_through_the_filter(rig: SeaRobot) -> None:
    """What the validation guard calls the noise, checked against an independent computation:
    white noise of each source's RMS run through the identification's zero-phase filter (the
    RMS measured, not the filter's gain formula), plus K's standard error times the RMS
    deflection and 3 % of f_c, in quadrature."""
    from sea_multilink.identification.pipeline import expected_validation_rms
    from sea_multilink.identification.states import zero_phase

    Ts, cutoff, K, se, defl = 0.002, 10.0, np.array([280.0]), np.array([0.5]), np.array([0.01])
    rng = np.random.default_rng(0)
    white = zero_phase(rng.standard_normal(200_000), Ts, cutoff)[1000:-1000]
    gain = float(np.sqrt(np.mean(white**2)))
    step = float(np.hypot(rig.link_encoder_step[0], rig.motor_encoder_step[0]))
    enc = K[0] * step / np.sqrt(12.0) * gain
    link, motor = expected_validation_rms(rig, K, cutoff, Ts, se, defl)
    assert link[0] == pytest.approx(np.hypot(enc, 0.5 * 0.01), rel=0.02)
    cur = rig.motor_torque_noise[0] * gain
    assert motor[0] == pytest.approx(
        np.sqrt(link[0] ** 2 + cur**2 + (0.03 * rig.f_c[0]) ** 2), rel=0.02
    )
    link0, _ = expected_validation_rms(rig, K, cutoff, Ts)  # a K from the config: floor alone
    assert link0[0] == pytest.approx(enc, rel=0.02)
