"""The whole-arm calibration excitation designed for information
(identification/calibration_design.py, the ``calibration-arm`` scenario) and the guidance on
the recording length (``MountEstimate.extra["needed_duration_s"]``), on arm3."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sea_multilink.config import load_config
from sea_multilink.experiments.identification_runs import uncalibrated
from sea_multilink.experiments.scenarios import calibration_arm, run_scenario
from sea_multilink.identification import accel_calibration as ac
from sea_multilink.identification.calibration_design import (
    PathLimits,
    design_calibration_path,
    evaluate_path,
)
from sea_multilink.log import SeaLog
from sea_multilink.motion.scenario import Scenario, home_pose
from sea_multilink.motion.trajectory import MinJerkPath
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry

DURATION = 16.0


@pytest.fixture(scope="module")
def robots() -> tuple[SeaRobot, SeaRobot]:
    """arm3 as simulated (truth) and its config with mounts 1-2 cm, 2-3° off, zero bias."""
    return SeaRobot.from_yaml("arm3", calibrated=False), SeaRobot(uncalibrated(load_config("arm3")))


@pytest.fixture(scope="module")
def scenarios(robots) -> dict[str, Scenario]:
    true, _ = robots
    return {
        d: calibration_arm(true, duration=DURATION, design=d) for d in ("information", "random")
    }


def _cut(log: SeaLog) -> SeaLog:
    """Cut mid-move, as the benchmark does: it starts and stops in motion."""
    return log.window(1.9, log.t[-1] - 1.3)


@pytest.fixture(scope="module")
def fits(robots, scenarios) -> dict[str, list[ac.MountEstimate]]:
    """Every sensor calibrated from each path's run (same seed), cut mid-move."""
    true, nominal = robots
    out = {}
    for d, sc in scenarios.items():
        log = _cut(run_scenario(true, sc, seed=7).log)
        v = np.abs(np.gradient(log.q, log.Ts, axis=0))
        assert v[0].max() > 0.3 and v[-1].max() > 0.3  # rad/s: in motion at both cuts
        out[d] = [ac.calibrate_accelerometer(nominal, log, s) for s in true.sensor_names]
    return out


def _worst_ratio(true: SeaRobot, k: int, est: ac.MountEstimate) -> float:
    """Largest standard error / target over the observable parameters."""
    target = ac.MountParameters.of(true, k, est.mode).target
    ok = est.observable
    return float(np.max(est.std_error[ok] / target[ok]))


def _check_within_targets(est: ac.MountEstimate, truth: np.ndarray, target: np.ndarray) -> None:
    """Parameters with a standard error within half the target: error within the target;
    within the target: error within 3 standard errors."""
    err = np.abs(est.value - truth)
    sure = est.observable & (est.std_error <= target / 2)
    det = est.observable & (est.std_error <= target) & ~sure
    assert np.all(err[sure] <= target[sure]), (est.sensor, est.names, err, est.std_error)
    assert np.all(err[det] <= 3 * est.std_error[det]), (est.sensor, est.names, err)


def _truth(true: SeaRobot, nominal: SeaRobot, k: int, mode: str) -> np.ndarray:
    """The true parameters in the fit's form (pose: the rotation against the nominal one)."""
    if mode == "dh":
        return ac.MountParameters.of(true, k, mode).x_prior
    gt, gn = SensorGeometry.from_robot(true), SensorGeometry.from_robot(nominal)
    phi = pin.log3(gn.R0[k].T @ gt.R0[k])
    return np.concatenate([gt.p0[k], phi, true.config.accelerometers[k].bias])


def test_min_jerk_states_are_the_paths_derivatives() -> None:
    rng = np.random.default_rng(0)
    path = MinJerkPath(np.array([0.0, 0.5, 1.3, 2.0]), rng.uniform(-1, 1, (4, 2)))
    t = np.linspace(-0.2, 2.3, 501) + 1.234e-3  # off the via points (jerk steps there)
    q, dq, ddq = path.states(t)
    h = 1e-5
    fd = lambda f: np.array([f(x) for x in t])  # noqa: E731
    np.testing.assert_allclose(q, fd(lambda x: path(x).copy()), atol=1e-12)
    d1 = (fd(lambda x: path(x + h).copy()) - fd(lambda x: path(x - h).copy())) / (2 * h)
    np.testing.assert_allclose(dq, d1, atol=1e-6)
    d2 = (fd(lambda x: path(x + h).copy()) - 2 * q + fd(lambda x: path(x - h).copy())) / h**2
    np.testing.assert_allclose(ddq, d2, atol=2e-4)


def test_designed_path_within_limits(robots) -> None:
    """On a 1 ms grid: poses within ±0.8 rad of home and 0.05 rad inside the URDF limits,
    speeds and accelerations within the config's excitation caps, the motor torque (RNEA +
    J_m q̈ + f_v q̇ + f_c sign q̇) within 80 % of the torque limits; from home at rest back to
    it; deterministic."""
    true, _ = robots
    d = design_calibration_path(true, duration=8.0, seed=3)
    q_home = home_pose(true)
    lim = PathLimits.of(true, q_home, amplitude=0.8)
    exc = true.config.identification.excitation
    t = np.arange(0.0, d.duration, 0.001)
    q, dq, ddq = d.path.states(t)
    assert d.duration == pytest.approx(8.0)
    assert np.all(q >= np.maximum(true.q_lower + 0.05, q_home - 0.8) - 1e-12)
    assert np.all(q <= np.minimum(true.q_upper - 0.05, q_home + 0.8) + 1e-12)
    assert np.abs(dq).max() <= exc.v_max * (1 + 1e-9)
    assert np.abs(ddq).max() <= exc.a_max * (1 + 1e-9)
    assert np.abs(dq).max() > 0.9 * exc.v_max  # it uses them
    data = true.new_data()
    tau = np.array([pin.rnea(true.model, data, *x) for x in zip(q, dq, ddq, strict=True)])
    tau_m = tau + true.J_m * ddq + true.f_v * dq + true.f_c * np.sign(dq)
    assert np.all(np.abs(tau_m) <= lim.tau_max + 1e-9)
    np.testing.assert_allclose(q[[0, -1]], [q_home, q_home], atol=1e-12)
    np.testing.assert_allclose(dq[[0, -1]], 0.0, atol=1e-12)
    again = design_calibration_path(true, duration=8.0, seed=3)
    np.testing.assert_array_equal(again.path.points, d.path.points)


def test_prediction_matches_the_fit(scenarios, fits) -> None:
    """The design's information model (planned states, no simulation) predicts the fit's
    standard errors on the simulated run: within 25 % on every parameter that has one, over
    the stretch of samples the fit used."""
    sc = scenarios["information"]
    true = SeaRobot.from_yaml("arm3", calibrated=False)
    for k, est in enumerate(fits["information"]):
        assert est.residual_t is not None
        t0, t1 = float(est.residual_t[0]), float(est.residual_t[-1])
        ratios, _ = evaluate_path(true, sc.reference, t1, t0=t0)
        par = ac.MountParameters.of(true, k, est.mode)
        ok = est.observable
        pred = ratios[k][ok] * par.target[ok]
        np.testing.assert_allclose(est.std_error[ok], pred, rtol=0.25, err_msg=est.sensor)


def test_designed_beats_random_and_recovers_the_truth(robots, fits) -> None:
    """Same duration, same simulation seed: the designed path's worst standard error (over
    the observable parameters, against the targets) is lower than the random path's on every
    sensor, by 20 % at least; from it every parameter determined to half its target (a miss
    would be a 2-standard-error event) is within the target of the truth, every other
    parameter with a standard error within the target within 3 standard errors, and every
    residual within 1.5 x the spec. (arm3's acc_link1 α_S: standard error 0.91 x its target,
    error 1.6 standard errors on this seed: docs/identification.md.)"""
    true, nominal = robots
    for k, (des, ran) in enumerate(zip(fits["information"], fits["random"], strict=True)):
        assert _worst_ratio(true, k, des) < 0.8 * _worst_ratio(true, k, ran), des.sensor
    for k, est in enumerate(fits["information"]):
        par = ac.MountParameters.of(true, k, est.mode)
        _check_within_targets(est, _truth(true, nominal, k, est.mode), par.target)
        det = est.observable & (est.std_error <= par.target)
        assert np.all(est.spec_ratio < 1.5), est.sensor
        if k > 0:  # an upstream joint tilts the axis: every parameter observable
            assert est.observable.all() and det.all(), est.sensor
    # the first link's (a vertical base axis nothing tilts) tilt is now determined
    first = fits["information"][0]
    assert first.std_error[first.names.index("alpha_S")] <= ac.TARGET_ANGLE


def test_dropout_in_the_designed_run(robots, scenarios) -> None:
    """0.3 s of rows lost in the middle of the designed run: the upper arm's and the
    forearm's sensors still have every parameter's standard error within its target, and the
    errors meet the rule above."""
    true, nominal = robots
    log = _cut(run_scenario(true, scenarios["information"], seed=8).log)
    mid, k = log.n_ticks // 2, 150
    keep = np.r_[0:mid, mid + k : log.n_ticks]
    log = SeaLog(
        log.t[keep], log.joint_names, log.sensor_names, log.q[keep], log.theta[keep],
        log.tau_m[keep], log.acc[keep],
    )  # fmt: skip
    for k_s in (1, 2):  # the upper arm and forearm sensors: every parameter determined
        est = ac.calibrate_accelerometer(nominal, log, true.sensor_names[k_s])
        par = ac.MountParameters.of(true, k_s, est.mode)
        assert est.extra["left_out"]["edge"] > 0  # type: ignore[index]
        assert np.all(est.std_error <= par.target), est.sensor
        _check_within_targets(est, _truth(true, nominal, k_s, est.mode), par.target)
        assert np.all(est.spec_ratio < 1.5), est.sensor


def _repeated(sc: Scenario, m: int) -> Scenario:
    """The same motion m times in a row (each cycle from home at rest back to it)."""
    path = sc.reference
    assert isinstance(path, MinJerkPath)
    times = [t + i * sc.duration for i in range(m) for t in path.times]
    points = [p for _ in range(m) for p in path.points]
    return Scenario("repeated", MinJerkPath(np.array(times), np.array(points)), sc.q0,
                    m * sc.duration, False)  # fmt: skip


def test_guidance_length_is_what_a_longer_run_needs(robots) -> None:
    """A short designed run (5 s) leaves parameters weakly determined; for each one whose
    guidance asks for at most 15 s, a recording of the same motion of that length (the 5 s
    cycle repeated, cut there) gives a standard error within 30 % of its target."""
    true, nominal = robots
    sc = calibration_arm(true, duration=5.0, seed=1)
    log = run_scenario(true, sc, seed=2).log
    asks = []
    for k, s in enumerate(true.sensor_names):
        est = ac.calibrate_accelerometer(nominal, log, s)
        need = est.extra["needed_duration_s"]
        assert isinstance(need, dict)
        for n, v in need.items():
            i = est.names.index(n)
            assert est.std_error[i] > ac.MountParameters.of(true, k, est.mode).target[i]
            assert any(n in w and f"{v:.3g} s" in w for w in est.warnings)  # printed
            if v <= 15.0:
                asks.append((s, k, n, v))
    assert len(asks) >= 2 and max(v for *_, v in asks) > 2 * log.t[-1], asks
    long = run_scenario(true, _repeated(sc, math.ceil(15.0 / sc.duration)), seed=3).log
    for s, k, n, v in asks:
        est = ac.calibrate_accelerometer(nominal, long.window(0.0, v), s)
        i = est.names.index(n)
        target = ac.MountParameters.of(true, k, est.mode).target[i]
        assert est.std_error[i] == pytest.approx(target, rel=0.3), (s, n, v)


def test_information_factor_closed_form() -> None:
    """For a diagonal information H, ((c H + I)⁻¹)_ii = 1 / (c h_i + 1): the factor that
    brings parameter i to target_z is (1 / target_z² - 1) / h_i; 1 when it is already there;
    inf along a direction the data do not see."""
    H = np.diag([4.0, 0.25, 0.0])
    for i, tz in [(0, 0.1), (1, 0.3)]:
        assert ac.information_factor(H, i, tz) == pytest.approx((1 / tz**2 - 1) / H[i, i], 1e-5)
    assert ac.information_factor(H, 0, 0.9) == 1.0
    assert ac.information_factor(H, 2, 0.5) == math.inf
    # coupled: the factor from the full inverse, checked by substitution
    rng = np.random.default_rng(0)
    B = rng.normal(size=(5, 3))
    Hc = B.T @ B
    c = ac.information_factor(Hc, 1, 0.05)
    cov = np.linalg.inv(c * Hc + np.eye(3))
    assert math.sqrt(cov[1, 1]) == pytest.approx(0.05, rel=1e-4)
