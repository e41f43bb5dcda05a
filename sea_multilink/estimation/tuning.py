"""A fair comparison: give MOB and RTOB the gains that match DE's noise level.

A higher observer gain follows τ_ext faster and passes more noise, so comparing methods at
arbitrary gains says little. Here the noise of an estimate is the RMS of what a zero-phase
smoother (Savitzky–Golay, 50 ms, cubic) removes from it: the high-frequency part, whatever
the estimate's lag or bias. For each joint, the MOB gain K_O and the RTOB cutoff g_r are
found by bisection (in log scale; the noise grows with the gain) so that their noise equals
DE's on the same log. Each trial runs the observer over the whole log with the encoders and
the differentiation + filtering velocity, exactly as the online estimator feeds it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sea_multilink.estimation.estimator import EstimateSeries
from sea_multilink.estimation.metrics import noise_rms
from sea_multilink.estimation.observers import MomentumObserver, ReactionTorqueObserver
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


def match_observer_gains(
    robot: SeaRobot,
    log: SeaLog,
    est: EstimateSeries,
    *,
    lo: float = 1.0,
    hi: float | None = None,
    iterations: int = 18,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(K_O, g_r, target) per joint: MOB gain and RTOB cutoff [1/s] whose noise equals DE's.

    Args:
        robot, log: the robot and the log the estimates ``est`` came from.
        lo, hi: search interval [1/s] (default hi: 0.5 / Ts). Where even ``hi`` stays below
            DE's noise, ``hi`` is returned (the observer cannot be made as noisy as DE).
    """
    Ts = log.Ts
    hi = 0.5 / Ts if hi is None else hi
    target = noise_rms(est["tau_de"], Ts)
    q = log.q
    dq = est["dq_diff"]
    tau_sp = robot.K * (log.theta - log.q)
    gains = []
    for cls in (MomentumObserver, ReactionTorqueObserver):
        a = np.full(robot.n, np.log(lo))
        b = np.full(robot.n, np.log(hi))
        for _ in range(iterations):
            mid = 0.5 * (a + b)
            noise = noise_rms(cls(robot, np.exp(mid)).run(q, dq, tau_sp), Ts)
            low = noise < target
            a = np.where(low, mid, a)
            b = np.where(low, b, mid)
        gains.append(np.exp(0.5 * (a + b)))
    return gains[0], gains[1], target
