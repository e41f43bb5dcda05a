"""A fair comparison: give MOB and RTOB the gains that match DE's noise level.

A higher observer gain follows τ_ext faster and passes more noise, so comparing methods at
arbitrary gains says little. Here the noise of an estimate is the RMS of what a zero-phase
smoother (Savitzky–Golay, 50 ms, cubic) removes from it: the high-frequency part, whatever
the estimate's lag or bias. For each joint, the MOB gain K_O and the RTOB cutoff g_r are
found by bisection (in log scale; the noise grows with the gain) so that their noise equals
DE's on the same log, away from its gaps (:func:`settling_after_gaps`). Each trial runs the
observer over the whole log with the encoders and the differentiation + filtering velocity,
exactly as the online estimator feeds it: the link model's terms are computed once
(``observers.ObserverSignals``: one Pinocchio pass per tick), each trial is then a compiled
recursion over them.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from sea_multilink.estimation.estimator import (
    RECOVERY_S,
    EstimateSeries,
    held_motor_angle,
    lost_stretches,
    without_lost_stretches,
    without_motor_angle,
)
from sea_multilink.estimation.metrics import noise_rms
from sea_multilink.estimation.observers import (
    MomentumObserver,
    ObserverSignals,
    ReactionTorqueObserver,
    observer_signals,
)
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


def _observer_inputs(
    robot: SeaRobot, log: SeaLog, est: EstimateSeries
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(q, q̇, τ_sp) as the online estimator fed the observers: its recorded inputs (gated
    samples replaced), or, for estimates read from a file, the log's encoders with the
    filter's q̂ where they had no sample and the motor angle held."""
    if est.observer_q is not None and est.observer_theta is not None:
        q, theta = est.observer_q, est.observer_theta
    else:
        q = np.where(np.isfinite(log.q), log.q, est["q"])
        theta = held_motor_angle(log.theta, q[0])
    return q, est["dq_diff"], robot.K * (theta - q)


def _run(
    observer: MomentumObserver | ReactionTorqueObserver,
    est: EstimateSeries,
    signals: ObserverSignals,
) -> FloatArray:
    """The observer over the log, restarted where the online estimator restarted it."""
    N = len(signals)
    edges = [0, *(k for k in est.restart_ticks if 0 < k < N), N]
    parts = [observer.run_signals(signals.rows(a, b)) for a, b in pairwise(edges)]
    return np.concatenate(parts) if parts else np.empty_like(signals.dq)


def _signals(robot: SeaRobot, log: SeaLog, est: EstimateSeries) -> ObserverSignals:
    """The observers' gain-independent terms of the log, as the online estimator fed them:
    recorded by its pass (``estimate_log(..., signals=True)``), or built here."""
    if est.observer_signals is not None and len(est.observer_signals) == len(est.t):
        return est.observer_signals
    return observer_signals(robot, *_observer_inputs(robot, log, est))


def settling_after_gaps(log: SeaLog) -> NDArray[np.bool_]:
    """(N, 1) True at the ticks left out of the noise comparison: where a link or motor
    encoder of any joint had no sample (no τ_ext is presented there; the observers run on
    q̂ and a held θ), the lost stretches (:func:`~.estimator.lost_stretches`), and the
    :data:`~.estimator.RECOVERY_S` after each such tick, while the observers settle from
    the step in their inputs when the samples return (20 ticks of arm3 without any sample:
    MOB's noise over the whole log 4 to 11 times its clean figure, so the matched gain fell
    from 51 to 4.6 1/s, docs/estimation.md). When that would leave less than half the log
    (gaps closer together than twice the settling time), only the ticks without a sample and
    the lost stretches are left out: a noise figure from a small part of the log would not
    stand for it."""
    N = log.n_ticks
    k = np.arange(N)
    gap = ~(np.isfinite(log.q).all(axis=1) & np.isfinite(log.theta).all(axis=1))
    last = np.maximum.accumulate(np.where(gap, k, -(10**9)))
    lost = lost_stretches(log)
    out = (k - last <= round(RECOVERY_S / log.Ts)) | lost
    if out.mean() > 0.5:
        out = gap | lost
    return out[:, None]


def match_observer_gains(
    robot: SeaRobot,
    log: SeaLog,
    est: EstimateSeries,
    *,
    lo: float = 1.0,
    hi: float | None = None,
    iterations: int = 18,
    signals: ObserverSignals | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(K_O, g_r, target) per joint: MOB gain and RTOB cutoff [1/s] whose noise equals DE's.

    Args:
        robot, log: the robot and the log the estimates ``est`` came from.
        lo, hi: search interval [1/s] (default hi: 0.5 / Ts). Where even ``hi`` stays below
            DE's noise, ``hi`` is returned (the observer cannot be made as noisy as DE).
        signals: the log's :class:`ObserverSignals` if already built (one Pinocchio pass
            per tick; every trial then costs a few flops per tick).
    """
    Ts = log.Ts
    hi = 0.5 / Ts if hi is None else hi
    settling = settling_after_gaps(log)
    target = noise_rms(np.where(settling, np.nan, est["tau_de"]), Ts)
    signals = _signals(robot, log, est) if signals is None else signals
    gains = []
    for cls in (MomentumObserver, ReactionTorqueObserver):
        a = np.full(robot.n, np.log(lo))
        b = np.full(robot.n, np.log(hi))
        for _ in range(iterations):
            mid = 0.5 * (a + b)
            tau = _run(cls(robot, np.exp(mid)), est, signals)
            noise = noise_rms(np.where(settling, np.nan, tau), Ts)
            low = noise < target
            a = np.where(low, mid, a)
            b = np.where(low, b, mid)
        gains.append(np.exp(0.5 * (a + b)))
    return gains[0], gains[1], target


def with_matched_observers(
    robot: SeaRobot, log: SeaLog, est: EstimateSeries
) -> tuple[EstimateSeries, str]:
    """``est`` with MOB and RTOB rerun at the gains of :func:`match_observer_gains`, and the
    sentence that states the rule and the gains.

    The observers see what the online estimator feeds them (the link encoder, the filter's q̂
    where the encoder gave no sample, the held motor angle and the differentiation +
    filtering velocity), so the result equals rerunning the estimator with those gains; the
    filter itself is not rerun (its states do not depend on the observers)."""
    signals = _signals(robot, log, est)
    k_o, g_r, noise = match_observer_gains(robot, log, est, signals=signals)
    series = dict(est.series)
    series["tau_mob"] = _run(MomentumObserver(robot, k_o), est, signals)
    series["tau_rtob"] = _run(ReactionTorqueObserver(robot, g_r), est, signals)
    without_motor_angle(series, ~np.isfinite(log.theta))  # as estimate_log leaves them
    without_lost_stretches(series, lost_stretches(log))
    text = (
        f"MOB gain {np.round(k_o, 1).tolist()} 1/s and RTOB cutoff "
        f"{np.round(g_r, 1).tolist()} rad/s, matched to DE's noise "
        f"{np.round(noise, 4).tolist()} N·m"
    )
    return replace(est, series=series), text
