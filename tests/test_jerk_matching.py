"""The arm filter's innovation-matched jerk density (``estimation.jerk_psd_window``,
``kernels.match_process_noise``): its arithmetic against numpy, what it does on a simulated
jerk-random-walk signal whose density is known, and its settings."""

from __future__ import annotations

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.errors import InputError
from sea_multilink.estimation import kernels
from sea_multilink.estimation.arm_ekf import JERK_SCALE_BOUNDS
from sea_multilink.estimation.ekf import discretise
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import write_log


def test_match_process_noise_against_numpy():
    """λ_j = clip(mean NIS / mean entries, bounds) over exponentially weighted means, Q_j =
    λ_j Q0_j; a joint with no entry keeps its state; gain 0 changes nothing."""
    rng = np.random.default_rng(3)
    n, a = 4, 0.3
    Q0 = rng.standard_normal((n, 4, 4))
    Q0 = Q0 @ Q0.transpose(0, 2, 1)
    adapt = np.vstack([rng.uniform(1, 8, n), rng.uniform(2, 4, n), np.ones(n)])
    adapt[0, 1] = 1e-3
    nis = np.array([4000.0, 1e-4, 3.0, 5.0])  # far above, far below, ordinary; joint 3 unused
    n_used = np.array([4, 4, 3, 0])
    mean_nis = adapt[0] + a * (nis - adapt[0])
    mean_used = adapt[1] + a * (n_used - adapt[1])
    lam = np.clip(mean_nis / mean_used, *JERK_SCALE_BOUNDS)
    before = adapt.copy()
    Q = Q0.copy()
    kernels.match_process_noise(nis, n_used, Q0, Q, adapt, np.array([a, *JERK_SCALE_BOUNDS]))
    np.testing.assert_allclose(adapt[:, :3], np.vstack([mean_nis, mean_used, lam])[:, :3])
    np.testing.assert_array_equal(adapt[:, 3], before[:, 3])
    np.testing.assert_allclose(Q[:3], lam[:3, None, None] * Q0[:3])
    np.testing.assert_array_equal(Q[3], Q0[3])
    assert lam[0] == JERK_SCALE_BOUNDS[1] and lam[1] == JERK_SCALE_BOUNDS[0]
    frozen = adapt.copy()
    kernels.match_process_noise(nis, n_used, Q0, Q, adapt, np.array([0.0, *JERK_SCALE_BOUNDS]))
    np.testing.assert_array_equal(adapt, frozen)


def _random_walk_run(true_psd: float, psd: float, window: float, ticks: int = 3000, seed: int = 0):
    """The rig's arm filter (jerk density ``psd``) on a signal that is the filter's own model:
    a jerk random walk of density ``true_psd`` discretised exactly, read by the encoder and
    the accelerometer with their configured white noise (the filter's R). Returns the scale
    λ and the NIS per tick after the first fifth."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    settings = EstimatorSettings.from_config(
        robot, filter="arm", jerk_psd=psd, jerk_psd_window=window
    )
    arm = OnlineEstimator(robot, settings).arm
    assert arm is not None
    rng = np.random.default_rng(seed)
    A, Q = discretise(robot.config.Ts, true_psd)
    L = np.linalg.cholesky(Q)
    x = np.zeros(4)
    arm.initialise(x[None], np.diag([robot.link_encoder_step[0] ** 2, 1e-2, 1e-2, 1e-2])[None])
    used = np.zeros((1, arm.m), dtype=bool)
    used[0, :4] = True  # the encoder and the accelerometer's three axes
    sd = np.sqrt(arm.R[0, :4])
    lam, nis = np.empty(ticks), np.empty(ticks)
    z = np.zeros((1, arm.m))
    for k in range(ticks):
        x = A @ x + L @ rng.standard_normal(4)
        prior = arm.x.copy()
        arm.x[0] = x  # the measurement model at the true state
        arm.measurement()
        z[0, :4] = arm.predicted[0][0, :4] + sd * rng.standard_normal(4)
        arm.x[:] = prior
        assert arm.tick(z, used)
        lam[k], nis[k] = arm.jerk_scale[0], arm.nis[0]
    return lam[ticks // 5 :], nis[ticks // 5 :]


def test_scale_stays_near_one_when_the_density_is_right():
    """The signal is the filter's own model: λ's geometric mean within 15 % of 1 and the
    mean NIS within 5 % of its 4 degrees of freedom (the scaling adds nothing where the
    model fits: no noise at rest from it)."""
    lam, nis = _random_walk_run(1e4, 1e4, 0.01)
    assert abs(np.exp(np.mean(np.log(lam))) - 1.0) < 0.15
    assert abs(np.mean(nis) - 4.0) < 0.2


def test_scale_moves_towards_a_wrong_density_and_the_nis_towards_its_dof():
    """A density 20x too low raises λ and brings the mean NIS closer to 4 than the fixed
    density does (5.62 against 6.07); 20x too high lowers λ (the NIS, 3.63 with the fixed
    density, hardly moves: the innovations barely see too much process noise). The direct
    matching recovers only part of the factor (λ's geometric mean 1.33 of 20 and 0.89 of
    0.05, docs/estimation.md), since the NIS grows slower than 1/λ."""
    lam, nis = _random_walk_run(1e4, 5e2, 0.01)
    _, nis_fixed = _random_walk_run(1e4, 5e2, 0.0)
    assert np.exp(np.mean(np.log(lam))) > 1.2
    assert abs(np.mean(nis) - 4.0) < abs(np.mean(nis_fixed) - 4.0) - 0.2
    lam, _ = _random_walk_run(1e4, 2e5, 0.01)
    assert np.exp(np.mean(np.log(lam))) < 0.95


def test_window_setting_is_checked():
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    with pytest.raises(InputError, match=r"^estimation setting jerk_psd_window: .*-0\.5"):
        EstimatorSettings.from_config(robot, jerk_psd_window=-0.5)
    with pytest.raises(InputError, match="jerk_psd_window"):
        EstimatorSettings.from_config(robot, jerk_psd_window=float("inf"))
    assert EstimatorSettings.from_config(robot, jerk_psd_window=0.0).jerk_psd_window == 0.0


def test_cli_jerk_psd_window(tmp_path, capsys):
    """``estimate --jerk-psd-window``: 0 and a window run, a negative one is refused naming
    the setting and the value."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=0.3), seed=2).log
    log_path = tmp_path / "log.csv"
    write_log(log_path, log, meta={"config": "arm3"})
    args = ["estimate", "arm3", str(log_path), "--out", str(tmp_path / "est.csv"), "--quiet",
            "--force"]  # fmt: skip
    outs = {}
    for w in ("0", "0.01"):
        assert main([*args, "--jerk-psd-window", w]) == 0
        outs[w] = (tmp_path / "est.csv").read_text()
    assert outs["0"] != outs["0.01"]  # the option reaches the filter
    capsys.readouterr()
    assert main([*args, "--jerk-psd-window", "-1"]) != 0
    err = capsys.readouterr().err
    assert "jerk_psd_window" in err and "-1" in err
