"""The offline pass leaves out what it would overwrite, for the same numbers
(estimator.run_estimator): with ``signals`` the observers run over the recorded terms after the
pass, segment by segment at the restarts; with ``smooth`` DE runs once, on the smoothed states.

The reference for each is computed another way: the pass that runs every estimator each tick
(``signals`` off, the online loop), and DE of the smoothed states by
``observers.direct_estimate_batch`` (its own Pinocchio pass).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import (
    ONLINE_FIELDS,
    EstimatorSettings,
    estimate_log,
    run_estimator,
)
from sea_multilink.estimation.observers import direct_estimate_batch
from sea_multilink.experiments.scenarios import excitation, run_scenario


@pytest.fixture(scope="module")
def arm3_restart():
    """arm3 moving (3 s) from mid-motion, with its elbow encoder dead (1e4 rad) for 0.4 s: the
    gate refuses it, the estimator restarts when it comes back, and a θ sample is missing."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=3.5), seed=2).log.ticks(250)
    q, theta = log.q.copy(), log.theta.copy()
    q[400:600, 2] = 1e4
    theta[900, 1] = np.nan
    return robot, dataclasses.replace(log, q=q, theta=theta)


def test_observers_after_the_pass_equal_the_online_ticks(arm3_restart):
    """MOB and RTOB from the recorded terms equal the ones the online loop computes each tick,
    bit for bit, across the restart (a single run over the whole log would carry the
    observers' state through it and differ after it); every other series is untouched."""
    robot, log = arm3_restart
    settings = EstimatorSettings.from_config(robot, filter="arm")
    ticks = run_estimator(robot, log, settings)
    after = run_estimator(robot, log, settings, signals=True)
    assert ticks.restart_ticks == after.restart_ticks and len(after.restart_ticks) == 1
    for _, attr in ONLINE_FIELDS:
        np.testing.assert_array_equal(after.series[attr], ticks.series[attr], err_msg=attr)
    # counted on a window's own ticks only: the observers still restart where the pass did
    window = run_estimator(robot, log, settings, signals=True, counted=(700, log.n_ticks))
    assert window.restart_ticks == []
    np.testing.assert_array_equal(window.series["tau_mob"], ticks.series["tau_mob"])


def test_de_of_the_smoothed_states_once(arm3_restart):
    """With ``smooth``, DE is the direct estimate of the smoothed q̂, q̇̂, q̈̂ with the held
    motor angle (Eq. 9, computed here by its batch form); the observers, the NIS and the
    baseline are those of the forward pass."""
    robot, log = arm3_restart
    settings = EstimatorSettings.from_config(robot, filter="arm")
    plain = estimate_log(robot, log, settings)
    smooth = estimate_log(robot, log, settings, smooth=True, signals=True)
    de = direct_estimate_batch(
        robot, smooth["q"], smooth["dq"], smooth["ddq"], smooth.observer_theta
    )
    finite = np.isfinite(log.theta)  # DE is NaN where θ had no sample
    np.testing.assert_allclose(smooth["tau_de"][finite], de[finite], rtol=0, atol=1e-12)
    assert np.isnan(smooth["tau_de"][~finite]).all()
    assert np.abs(smooth["q"] - plain["q"]).max() > 1e-6  # the smoothed states differ
    for attr in ("tau_mob", "tau_rtob", "nis", "dq_diff"):
        np.testing.assert_array_equal(smooth[attr], plain[attr], err_msg=attr)
