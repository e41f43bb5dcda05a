"""The model-based arm filter (estimation.filter: arm-dynamics): its matrix exponential, its
process model against Pinocchio and an ODE solver, its measurement Jacobian against finite
differences, DE on its states against its own τ_ext, and τ_ext recovered from a pressing arm."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate
import scipy.linalg

from sea_multilink import SeaRobot
from sea_multilink.errors import InputError
from sea_multilink.estimation.dynamics_kernels import expm_taylor
from sea_multilink.estimation.estimator import (
    EstimatorSettings,
    OnlineEstimator,
    estimate_log,
    measurements_of,
)
from sea_multilink.estimation.metrics import evaluate

_ARM3 = SeaRobot.from_yaml("arm3", calibrated=False)


def _filter(robot: SeaRobot) -> OnlineEstimator:
    return OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm-dynamics"))


@pytest.mark.parametrize("scale", [1e-3, 0.3, 5.0, 80.0])
def test_expm_taylor_equals_scipy(scale):
    rng = np.random.default_rng(int(scale * 10))
    for size in (3, 11, 23):
        Z = rng.normal(size=(size, size)) * scale / size
        ref = scipy.linalg.expm(Z)
        np.testing.assert_allclose(expm_taylor(Z), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def _state(robot: SeaRobot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n = robot.n
    q = robot.neutral() + rng.uniform(-0.5, 0.5, n)
    x = np.concatenate([q, rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)])
    theta = q + rng.uniform(-2.0, 2.0, n) / robot.K  # a spring torque of ±2 N·m
    return x, theta


def _f(robot: SeaRobot, x: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """q̈ = ABA(q, q̇, K(θ - q) - C_link q̇ - τ_ext), straight from Pinocchio."""
    n = robot.n
    q, dq, tau = x[:n], x[n : 2 * n], x[2 * n :]
    u = robot.K * (theta - q) - robot.C_link * dq - tau
    return pin.aba(robot.model, robot.model.createData(), q, dq, u)


@pytest.mark.parametrize("name", ["arm3", "panda"])
def test_process_jacobian_against_finite_differences(name):
    """∂q̈/∂[q, q̇, τ_ext] of the filter equals central differences of Pinocchio's ABA
    (the spring's -K, the link damping's -C_link and -M⁻¹ included)."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    dyn = _filter(robot).dynamics
    assert dyn is not None
    rng = np.random.default_rng(1)
    for _ in range(3):
        x, theta = _state(robot, rng)
        dyn.xd[:] = x
        dyn._jacobians(theta)
        np.testing.assert_allclose(dyn._ddq, _f(robot, x, theta), atol=1e-10)
        eps = 1e-6
        fd = np.column_stack(
            [
                (_f(robot, x + eps * e, theta) - _f(robot, x - eps * e, theta)) / (2 * eps)
                for e in np.eye(len(x))
            ]
        )
        np.testing.assert_allclose(dyn._J, fd, atol=1e-5 * np.abs(fd).max())


def test_prediction_against_an_ode_solver():
    """One prediction with θ ramping over the tick equals integrating the nonlinear dynamics
    (solve_ivp, rtol 1e-11) to within the linearisation's second-order error, far below what
    an explicit Euler step makes of the same tick."""
    robot = _ARM3
    dyn = _filter(robot).dynamics
    assert dyn is not None
    n, Ts = robot.n, robot.config.Ts
    rng = np.random.default_rng(2)
    for _ in range(3):
        x, theta0 = _state(robot, rng)
        theta1 = theta0 + rng.uniform(-1.0, 1.0, n) / robot.K
        dyn.xd[:], dyn.theta[:] = x, theta0
        dyn.Pd[:] = np.eye(3 * n)
        dyn.predict(theta1)

        def rhs(t, y, theta0=theta0, theta1=theta1):
            th = theta0 + (theta1 - theta0) * t / Ts
            return np.concatenate([y[n : 2 * n], _f(robot, y, th), np.zeros(n)])

        ref = scipy.integrate.solve_ivp(rhs, (0, Ts), x, rtol=1e-11, atol=1e-13).y[:, -1]
        euler = x + Ts * rhs(0.0, x)
        err = np.abs(dyn.xd - ref)[: 2 * n].max()
        err_euler = np.abs(euler - ref)[: 2 * n].max()
        assert err < 1e-3 * err_euler, (err, err_euler)  # measured: 2e-5 to 3e-4 of it
        assert np.allclose(dyn.Pd, dyn.Pd.T) and np.linalg.eigvalsh(dyn.Pd).min() > 0


def _h_of(dyn, x: np.ndarray) -> np.ndarray:
    """The measurement prediction (n, m) of a dynamic state x, through the filter's model."""
    n = dyn.n
    dyn.xd[:] = x
    dyn._jacobians(dyn.theta)
    dyn.kin.x[:, 0], dyn.kin.x[:, 1], dyn.kin.x[:, 2], dyn.kin.x[:, 3] = (
        x[:n], x[n : 2 * n], dyn._ddq, 0.0
    )  # fmt: skip
    dyn.kin.measurement()
    return dyn.kin.predicted[0].copy()


@pytest.mark.parametrize("name", ["arm3", "tilt3"])
def test_measurement_jacobian_against_finite_differences(name):
    """H = ∂h/∂[q, q̇, τ_ext] (the chain rule through q̈ = f(x; θ)) equals central
    differences of h(x), every encoder and accelerometer axis. tilt3: rotated joint origins,
    a sensor close to the base axis."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    est = _filter(robot)
    dyn = est.dynamics
    assert dyn is not None
    rng = np.random.default_rng(4)
    x, theta = _state(robot, rng)
    dyn.theta[:] = theta
    dyn.xd[:], dyn.Pd[:] = x, np.eye(3 * robot.n)
    used = np.zeros_like(est._used)
    dyn.correct(est._z, used)  # nothing used: the posterior is the prior, H is left at x
    H = dyn._H.copy()
    eps = 1e-6
    for a in range(len(x)):
        e = np.zeros(len(x))
        e[a] = eps
        fd = (_h_of(dyn, x + e) - _h_of(dyn, x - e)) / (2 * eps)
        np.testing.assert_allclose(H[:, :, a], fd, atol=1e-5 * max(1.0, np.abs(fd).max()))


@pytest.fixture(scope="module")
def arm3_dynamics_estimates(arm3_seven_stage):
    log = arm3_seven_stage.log
    settings = EstimatorSettings.from_config(_ARM3, filter="arm-dynamics")
    return estimate_log(_ARM3, log, settings)


def test_de_on_its_states_is_its_tau_ext(arm3_seven_stage):
    """DE (Eq. 9) on the filter's q̂, q̇̂, q̈̂ = f(x̂; θ) inverts the filter's own model, so it
    returns the filter's τ̂_ext state, tick after tick (a wrong sign or a missing term in
    either would break the identity)."""
    log = arm3_seven_stage.log
    est = _filter(_ARM3)
    at = measurements_of(log)
    for k in range(400):
        out = est.step(at(k))
        assert est.dynamics is not None
        np.testing.assert_allclose(out.tau_de, est.dynamics.tau_ext, atol=1e-9)


def test_recovers_the_plate_torque(arm3_dynamics_estimates, arm3_seven_stage):
    """On arm3's seven stages (plate presses, free swings), DE's error on the filter's
    states against the true τ_ext stays within the issue's targets: RMS ≤ 0.05 N·m,
    max ≤ 0.4 N·m, |lag| ≤ 2 ms while pressing, false torque ≤ 0.15 N·m in free swing."""
    rows = [
        r
        for r in evaluate(arm3_dynamics_estimates, arm3_seven_stage.log,
                          arm3_seven_stage.meta["stages"])
        if r.quantity == "tau_ext" and r.method == "de"
    ]  # fmt: skip
    assert len(rows) == _ARM3.n
    for r in rows:
        assert r.rms_truth <= 0.05 and r.max_truth <= 0.4, r
        assert abs(r.lag_stage3) <= 0.002 and r.false_stage6 <= 0.15, r


def test_refusals():
    settings = EstimatorSettings.from_config(_ARM3, filter="arm-dynamics", sensor_delay=True)
    with pytest.raises(InputError, match="sensor_delay"):
        OnlineEstimator(_ARM3, settings)
    with pytest.raises(InputError, match=r"smoothing needs the arm filter .* not .arm-dynamics"):
        OnlineEstimator(
            _ARM3, EstimatorSettings.from_config(_ARM3, filter="arm-dynamics"), record=True
        )


def test_scaled_links_scale_the_dynamics_exactly():
    """M(q) and g(q) are linear in the inertial parameters π: a robot with π × 1.05 has
    exactly 1.05 M(q) and 1.05 g(q); the factor must be positive."""
    heavy = _ARM3.with_scaled_links(1.05)
    q = _ARM3.neutral() + 0.3
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.05 * _ARM3.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(
        heavy.gravity_torque(q), 1.05 * _ARM3.gravity_torque(q), rtol=1e-12, atol=1e-12
    )
    with pytest.raises(InputError, match="> 0"):
        _ARM3.with_scaled_links(0.0)


def test_cli_estimate_with_the_model_based_filter(arm3_seven_stage, tmp_path, capsys):
    """`estimate --filter arm-dynamics` with its densities on the command line writes the
    estimates file that `evaluate` reads; a density ≤ 0 is refused naming the setting."""
    from sea_multilink.cli import main
    from sea_multilink.log import read_log, write_log

    log_path = tmp_path / "log.csv"
    short = arm3_seven_stage.log.window(0.0, 1.2)
    n_ticks = short.n_ticks
    write_log(log_path, short, meta={"config": "arm3"})
    out = tmp_path / "est.csv"
    args = ["estimate", "arm3", str(log_path), "--out", str(out), "--quiet"]
    assert main([*args, "--filter", "arm-dynamics", "--tau-ext-psd", "2", "--model-torque-psd",
                 "1e-5"]) == 0  # fmt: skip
    assert "filter arm-dynamics" in capsys.readouterr().out
    assert main(["evaluate", str(out), str(log_path)]) == 0
    assert read_log(log_path).n_ticks == n_ticks  # the input is untouched
    bad = ["estimate", "arm3", str(log_path), "--out", str(tmp_path / "b.csv"), "--quiet"]
    assert main([*bad, "--filter", "arm-dynamics", "--tau-ext-psd", "-1"]) != 0
    assert not (tmp_path / "b.csv").exists()
    assert "tau_ext_psd" in capsys.readouterr().err


def test_the_closed_loop_is_linearised_with_its_own_state():
    """A force controller reading the model-based filter: ForceController.memory() holds that
    filter's (q, q̇, τ_ext) and last motor angle (not the kinematic view it derives), and the
    linearised torque step on arm3 with the paper's poles is stable with its dominant mode
    within 1 % of the bank's (measured -11.77 rad/s for both; the simulated step settles at
    the same torque)."""
    from sea_multilink.control import resonance_ratio as rr
    from sea_multilink.control.force import ForceControlSettings
    from sea_multilink.experiments.force_step import (
        force_step_controller,
        force_step_scenario,
        sim_variant,
    )
    from sea_multilink.experiments.loop_analysis import linearise_loop, operating_pose

    robot = SeaRobot.from_yaml("arm3")
    sc = force_step_scenario(robot)
    settings = ForceControlSettings(poles=rr.PAPER_POLES)
    plant = sim_variant(robot)
    t_op = 0.5 * (sc.t_step + sc.t_release)
    dominant = {}
    for kind in ("joint", "arm-dynamics"):
        est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter=kind))
        controller = force_step_controller(robot, sc, settings, estimator=est)
        lin = linearise_loop(controller, plant, operating_pose(plant, sc), t_op)
        assert lin.stable, kind
        assert np.min(np.abs(lin.z - 1.0)) > 1e-6, kind  # no held, uncoupled state
        dominant[kind] = lin.s[np.argmax(lin.s.real)]
        if kind == "arm-dynamics":  # what ForceController.memory() holds of the filter
            memory = est.filter_memory()
            assert memory["filter.x"] is est.dynamics.xd
            assert memory["filter.theta"] is est.dynamics.theta
    assert abs(dominant["arm-dynamics"] - dominant["joint"]) < 0.01 * abs(dominant["joint"])


@pytest.mark.parametrize("name", ["tilt3", "panda", "ur5"])
def test_joint_levers_are_distances_from_the_axes(name):
    """ℓ_j from the centre-of-mass Jacobians equals the largest |a_j × (c_b − o_j)| over the
    bodies b that joint j moves (a_j its world axis, o_j its origin, c_b the body's centre of
    mass), from the placements alone; the default τ_ext density follows it (UR5 wrists: the
    5 cm floor)."""
    from sea_multilink.estimation.arm_dynamics_ekf import (
        MIN_LEVER,
        TAU_EXT_FORCE_PSD,
        default_tau_ext_psd,
        joint_levers,
    )
    from sea_multilink.motion.scenario import home_pose

    robot = SeaRobot.from_yaml(name, calibrated=False)
    model, data = robot.model, robot.model.createData()
    q = home_pose(robot) + 0.2
    pin.forwardKinematics(model, data, q)
    expected = np.zeros(robot.n)
    for j in range(robot.n):
        a = data.oMi[j + 1].rotation @ robot.joint_axis(j)
        o = data.oMi[j + 1].translation
        for b in range(1, model.njoints):
            chain, i = [], b
            while i > 0:
                chain.append(i)
                i = model.parents[i]
            if j + 1 in chain:
                c = data.oMi[b].act(model.inertias[b].lever)
                expected[j] = max(expected[j], np.linalg.norm(np.cross(a, c - o)))
    np.testing.assert_allclose(joint_levers(robot, q), expected, atol=1e-12)
    lever = np.maximum(joint_levers(robot, home_pose(robot)), MIN_LEVER)
    np.testing.assert_allclose(default_tau_ext_psd(robot), TAU_EXT_FORCE_PSD * lever**2)
