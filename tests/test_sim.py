"""Physics and sensor tests of the simulator (each can fail on a wrong model)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from pinocchio_reference import specific_force as pinocchio_specific_force

from sea_multilink import SeaRobot, SimulationError
from sea_multilink.config import RobotConfig
from sea_multilink.control import MotorPositionPD
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.sim import Measurement, Simulator, zero_torque


def _variant(
    cfg: RobotConfig, joint: dict | None = None, acc: dict | None = None, **top
) -> SeaRobot:
    """The robot with some fields of every joint / accelerometer / the top level replaced."""
    joints = [j.model_copy(update=joint or {}) for j in cfg.joints]
    accs = [a.model_copy(update=acc or {}) for a in cfg.accelerometers]
    return SeaRobot(cfg.model_copy(update={"joints": joints, "accelerometers": accs, **top}))


def _lossless(name: str) -> SeaRobot:
    cfg = SeaRobot.from_yaml(name, calibrated=False).config
    return _variant(cfg, joint={"motor_viscous": 0.0, "motor_coulomb": 0.0, "link_viscous": 0.0})


def _energy_error(
    robot: SeaRobot, substeps: int, q0, theta0, duration: float
) -> tuple[float, float]:
    sim = Simulator(robot, substeps=substeps, contacts=False)
    sim.reset(q0=q0, theta0=theta0)
    res = sim.run(zero_torque, duration)
    tr = res.log.truth
    E = np.array(
        [
            robot.energy(tr.q[k], tr.dq[k], tr.theta[k], res.dtheta[k])
            for k in range(0, len(tr.q), 4)
        ]
    )
    spring0 = 0.5 * float(np.sum(robot.K * (np.asarray(theta0) - np.asarray(q0)) ** 2))
    return float(np.abs(E - E[0]).max()), spring0


@pytest.mark.parametrize("name", ["paper_rig", "arm3"])
def test_energy_is_conserved_to_first_order_in_the_step(name):
    """Without friction, damping and inputs, energy is conserved up to the integrator's error.

    Semi-implicit Euler has a bounded energy error of order ω·dt times the oscillating energy
    (no drift). So (i) the error is below ω_max·dt·E_spring(0), and (ii) halving dt halves it
    (first order), which a wrong force (e.g. a sign in the spring coupling) would break."""
    robot = _lossless(name)
    q0 = np.full(robot.n, 0.3)
    theta0 = q0 + 0.2
    M = robot.mass_matrix(q0)
    Kfull = np.block([[np.diag(robot.K), -np.diag(robot.K)], [-np.diag(robot.K), np.diag(robot.K)]])
    B = np.block([[M, np.zeros_like(M)], [np.zeros_like(M), np.diag(robot.J_m)]])
    omega_max = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(B, Kfull)).real)))
    sub = robot.config.sim.substeps
    err1, e_spring = _energy_error(robot, sub, q0, theta0, 3.0)
    err2, _ = _energy_error(robot, 2 * sub, q0, theta0, 3.0)
    dt = robot.config.Ts / sub
    assert err1 < omega_max * dt * e_spring, (err1, omega_max * dt * e_spring)
    assert 1.6 < err1 / err2 < 2.5, (err1, err2)


@pytest.mark.parametrize("name", ["paper_rig", "arm3"])
def test_static_equilibrium_under_gravity(name):
    """Held by τ_m = g(q0) from the default equilibrium state, nothing moves and
    K (θ - q) = g(q) holds at every tick; with damping the robot settles back to it after
    a disturbance of the initial motor angle."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    q0 = np.linspace(0.2, -0.3, robot.n)
    g0 = robot.gravity_torque(q0)
    sim = Simulator(robot, contacts=False)
    sim.reset(q0=q0)
    res = sim.run(lambda m: g0, 1.0)
    tr = res.log.truth
    np.testing.assert_allclose(tr.q, np.broadcast_to(q0, tr.q.shape), atol=1e-9)
    residual = robot.K * (tr.theta[-1] - tr.q[-1]) - robot.gravity_torque(tr.q[-1])
    np.testing.assert_allclose(residual, 0.0, atol=1e-8)

    # Disturbed start, regulated by the motor-side PD with gravity compensation (Tomei):
    # without Coulomb friction its only equilibrium is q = q0 with K (θ - q) = g(q).
    # Encoders at 32 bits so that quantisation does not keep a limit cycle alive.
    ideal = {"link_encoder_bits": 32, "motor_encoder_bits": 32}
    soft = _variant(robot.config, joint={"motor_coulomb": 0.0, "link_viscous": 1.0, **ideal})
    sim = Simulator(soft, contacts=False)
    sim.reset(q0=q0 + 0.1, theta0=q0 + g0 / soft.K + 0.05)
    res = sim.run(MotorPositionPD(soft, lambda t: q0), 6.0)
    tr = res.log.truth
    assert np.abs(tr.dq[-1]).max() < 1e-5  # settled
    np.testing.assert_allclose(tr.q[-1], q0, atol=1e-6)
    np.testing.assert_allclose(
        soft.K * (tr.theta[-1] - tr.q[-1]), soft.gravity_torque(tr.q[-1]), atol=1e-5
    )


def test_coulomb_friction_sticks_without_chattering():
    """A motor torque imbalance smaller than f_c leaves the motor exactly at rest (stiction);
    a larger one moves it in the right direction."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    q0 = np.array([0.1])
    g0 = robot.gravity_torque(q0)
    for extra, moves in ((0.9 * robot.f_c, False), (1.5 * robot.f_c, True)):
        sim = Simulator(robot, contacts=False)
        sim.reset(q0=q0)
        res = sim.run(lambda m, e=extra: g0 + e, 0.5)
        if moves:
            assert res.dtheta[-1, 0] > 1e-3
        else:
            assert np.all(res.dtheta == 0.0)


@pytest.fixture(scope="module")
def rig_run(rig_seven_stage):
    """The rig's seven-stage run (tests/conftest.py)."""
    return SeaRobot.from_yaml("paper_rig", calibrated=False), rig_seven_stage


def test_link_side_equation_holds_on_true_columns(rig_run):
    """M q̈ + C q̇ + g + C_link q̇ + τ_ext = K (θ - q) on every logged tick (Eq. 1), and q̈ is
    the time derivative of q̇ (one-step differences, error O(Ts·jerk))."""
    robot, res = rig_run
    tr = res.log.truth
    lhs = np.array(
        [robot.inverse_dynamics(tr.q[k], tr.dq[k], tr.ddq[k]) for k in range(0, len(tr.q), 7)]
    )
    lhs += robot.C_link * tr.dq[::7] + tr.tau_ext[::7]
    rhs = robot.K * (tr.theta[::7] - tr.q[::7])
    assert np.abs(lhs - rhs).max() < 1e-9
    Ts = robot.config.Ts
    fd = np.diff(tr.dq, axis=0) / Ts
    mid = 0.5 * (tr.ddq[1:] + tr.ddq[:-1])
    assert np.sqrt(np.mean((fd - mid) ** 2)) < 0.05 * np.sqrt(np.mean(mid**2))


def test_seven_stage_contacts_and_sign(rig_run):
    """The press gives τ_ext > 0 (pressing in +q, Eq. 1's sign), about K_env (q - q_touch) in
    the hold stage; no external torque outside contact; contact force never negative."""
    _, res = rig_run
    tr, stages = res.log.truth, res.meta["stages"]
    t = res.log.t
    hold = (t >= stages[3][0] + 0.5) & (t < stages[3][1])
    q_touch = res.meta["q_touch"]
    np.testing.assert_allclose(tr.tau_ext[hold, 0], 280.0 * (tr.q[hold, 0] - q_touch), rtol=0.02)
    assert tr.tau_ext[hold, 0].min() > 3.0
    free = (t >= stages[5][0]) & (t < stages[6][1])
    assert np.all(tr.tau_ext[free] == 0.0)
    assert np.all(res.contact_force >= 0.0)
    # free vibration after leaving the plate (stage 6) is visible in the link acceleration
    assert np.abs(tr.ddq[(t >= stages[5][0]) & (t < stages[5][1])]).max() > 5.0


def test_sensor_channels_follow_their_specs(rig_run):
    """Encoders quantised to their counts, accelerometer at 500 Hz (every tick at 2 ms),
    torque sensor at 100 Hz with one tick of latency, resolution steps, noise level."""
    robot, res = rig_run
    log = res.log
    tr = log.truth
    step_q = robot.link_encoder_step[0]
    np.testing.assert_allclose(log.q / step_q, np.round(log.q / step_q), atol=1e-6)
    assert np.abs(log.q - tr.q).max() <= 0.5 * step_q + 1e-12
    step_th = robot.motor_encoder_step[0]
    assert np.abs(log.theta - tr.theta).max() <= 0.5 * step_th + 1e-12
    assert np.isfinite(log.acc).all()
    ref = log.tau_ext_ref[:, 0]
    got = np.nonzero(np.isfinite(ref))[0]
    assert got[0] == 1 and np.all(np.diff(got) == 5)  # 100 Hz at Ts = 2 ms, 2 ms latency
    res_ref = robot.config.joints[0].torque_sensor.resolution
    np.testing.assert_allclose(ref[got] / res_ref, np.round(ref[got] / res_ref), atol=1e-6)
    # stage 1 is at rest: the accelerometer's spread is its white noise (0.02 m/s²)
    rest = log.t < 0.9
    std = np.std(log.acc[rest, 0], axis=0)
    np.testing.assert_allclose(std, 0.02, rtol=0.15)


def test_true_q_moves_half_a_step_ahead_of_the_state_velocity():
    """The logged true q moves at the integrator's state velocity q̇ (the truth row's, at
    which Eq. 1 holds exactly) plus dt/2 q̈ (five-point difference of the true q, error
    O(dt²)): the semi-implicit step moves q with the step's new velocity. The sensors read
    that velocity (with the state's, the UR5's wrist accelerometers lagged the encoders by
    3 mm/s² RMS: docs/identification.md, "Residual at the true mount"). On arm3's excitation
    the five-point velocity must be within 2 % of the lag dt/2 q̈ of q̇ + dt/2 q̈, and the
    lag itself must show (the state's q̇ misses by all of it)."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    res = run_scenario(robot, excitation(robot, duration=3.0), seed=0)
    tr, Ts = res.log.truth, robot.config.Ts
    dt = Ts / res.meta["substeps"]
    q = tr.q
    dq5 = (q[:-4] - 8.0 * q[1:-3] + 8.0 * q[3:-1] - q[4:]) / (12.0 * Ts)
    lag = 0.5 * dt * tr.ddq[2:-2]

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x**2)))

    assert rms(dq5 - tr.dq[2:-2]) > 0.9 * rms(lag) > 1e-5
    err = rms(dq5 - (tr.dq[2:-2] + lag))
    assert err < 0.02 * rms(lag), (err, rms(lag))


def test_accelerometer_output_is_the_specific_force_plus_bias():
    """With noise, quantisation and filtering off, the logged accelerometer equals the
    model's specific force at the true state plus the configured bias, at the velocity the
    true q moves with at the tick (the integrator's state q̇ + dt/2 q̈,
    :func:`test_true_q_moves_half_a_step_ahead_of_the_state_velocity`)."""
    cfg = SeaRobot.from_yaml("arm3", calibrated=False).config
    robot = _variant(cfg, acc={"noise": 0.0, "resolution": 0.0, "bandwidth": 1e9, "range": 1e3})
    res = run_scenario(robot, excitation(robot, duration=1.0))
    tr = res.log.truth
    bias = np.array([a.bias for a in robot.config.accelerometers])
    dq = tr.dq + 0.5 * robot.config.Ts / res.meta["substeps"] * tr.ddq
    for k in range(0, len(tr.q), 50):
        expect = pinocchio_specific_force(robot, tr.q[k], dq[k], tr.ddq[k]) + bias
        np.testing.assert_allclose(res.log.acc[k], expect, atol=1e-9)


def test_accelerometer_rate_latency_and_saturation():
    cfg = SeaRobot.from_yaml("paper_rig", calibrated=False).config
    robot = _variant(cfg, acc={"rate": 250.0, "latency": 0.006, "range": 5.0, "noise": 0.0})
    sim = Simulator(robot, contacts=False)
    sim.reset(q0=[0.0])
    res = sim.run(lambda m: robot.gravity_torque([0.0]), 0.1)
    acc = res.log.acc[:, 0]
    got = np.nonzero(np.isfinite(acc[:, 0]))[0]
    assert got[0] == 3 and np.all(np.diff(got) == 2)  # 6 ms latency = 3 ticks, 250 Hz
    # at rest the sensor's up axis (-x) would read ~9.8 > range 5: saturated at -5
    np.testing.assert_allclose(acc[got, 0], -5.0)


def test_same_seed_same_log_other_seed_other_noise():
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    runs = []
    for seed in (1, 1, 2):
        sim = Simulator(robot, seed=seed)
        sim.reset(q0=[0.1])
        runs.append(sim.run(lambda m: robot.gravity_torque([0.1]), 0.2).log)
    np.testing.assert_array_equal(runs[0].acc, runs[1].acc)
    np.testing.assert_array_equal(runs[0].tau_m, runs[1].tau_m)
    assert not np.array_equal(runs[0].acc, runs[2].acc)


def test_bad_controller_output_is_a_simulation_error():
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    sim = Simulator(robot)
    sim.reset()
    with pytest.raises(SimulationError, match="controller returned"):
        sim.run(lambda m: np.zeros(2), 0.01)
    with pytest.raises(SimulationError, match="finite"):
        sim.run(lambda m: np.full(robot.n, np.nan), 0.01)


def test_torque_limit_saturates_the_command():
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    sim = Simulator(robot, contacts=False)
    sim.reset()
    res = sim.run(lambda m: np.array([1e6]), 0.01)
    np.testing.assert_allclose(res.tau_m_applied, robot.torque_limit[0])


def test_measurement_matches_the_log():
    """The controller sees exactly what is logged at its tick."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    seen: list[np.ndarray] = []

    def ctrl(m: Measurement) -> np.ndarray:
        seen.append(np.concatenate([[m.t], m.q, m.theta, m.acc.ravel()]))
        return pin.computeGeneralizedGravity(robot.model, robot.data, m.q)

    sim = Simulator(robot)
    sim.reset(q0=[0.2])
    log = sim.run(ctrl, 0.05).log
    expect = np.column_stack([log.t, log.q, log.theta, log.acc.reshape(len(log.t), -1)])
    np.testing.assert_array_equal(np.array(seen), expect)


def test_monitor_is_decimated_to_its_rate():
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    sim = Simulator(robot)
    sim.reset(q0=[0.2])
    seen: list[float] = []
    sim.run(
        lambda m: robot.gravity_torque([0.2]),
        1.0,
        monitor=lambda t, q: seen.append(t),
        monitor_rate=25.0,
    )
    assert len(seen) == 25 and np.allclose(np.diff(seen), 0.04)


def test_a_robot_without_accelerometers_or_torque_sensors():
    """Sensors are optional: the log then has no acc.* / tau_ext_ref.* columns and the
    estimator falls back to the encoders alone."""
    from sea_multilink.estimation.estimator import estimate_log

    cfg = SeaRobot.from_yaml("paper_rig", calibrated=False).config
    joints = [j.model_copy(update={"torque_sensor": None}) for j in cfg.joints]
    robot = SeaRobot(cfg.model_copy(update={"joints": joints, "accelerometers": []}))
    sim = Simulator(robot)
    sim.reset(q0=[0.2])
    log = sim.run(lambda m: robot.gravity_torque([0.2]) + 0.5, 0.5).log
    assert log.acc.shape == (250, 0, 3) and log.tau_ext_ref is None
    est = estimate_log(robot, log)
    assert np.isfinite(est["tau_de"]).all()
    assert np.abs(est["q"] - log.truth.q).max() < 1e-3


def test_a_seven_stage_run_that_never_touches_its_plate_fails_loudly(rig_run, tmp_path):
    """A joint held by a Coulomb friction its loop cannot overcome (init's Solo leg: f_c =
    20 N·m from the URDF's placeholder effort of 1000 N·m) never reaches the plate: simulate
    printed seven stages of zeros and exited 0. It now exits 1, saying how far the joint got,
    and writes the log for inspection."""
    import yaml

    from sea_multilink.cli import main
    from sea_multilink.config import bundled_config_path
    from sea_multilink.experiments.scenarios import seven_stage_failure

    _, res = rig_run
    assert seven_stage_failure(res, res.meta) is None
    data = yaml.safe_load(bundled_config_path("paper_rig").read_text())
    data["urdf"] = str(bundled_config_path("paper_rig").parent.parent / "urdf" / "paper_rig.urdf")
    data.pop("calibration", None)
    data["joints"][0]["motor_coulomb"] = 100.0  # > torque_limit 40 N·m: the motor never moves
    cfg = tmp_path / "stuck.yaml"
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "stuck.csv"
    assert (
        main(["simulate", str(cfg), "--scenario", "seven-stage", "--out", str(out), "--quiet"]) == 1
    )
    assert out.is_file()
