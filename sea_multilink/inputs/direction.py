"""Which way each encoder counts: a joint logged with the other sign (both q and θ negated, as
when the user's encoder counts the other way) passes every format and unit check and corrupts
every joint's estimates (measured on the ASR two-DOF with J2 reversed: J1's DE RMS 0.0035 ->
0.034 N·m, the seven-stage false torque 0.024 -> 0.50 N·m).

The accelerometers see the encoders' motion through the kinematic tree, so the log says which
way each joint turns. :func:`direction_check` takes encoder-derived states (a zero-phase
low-pass of q and its central differences) on a subsample of the log, evaluates the project's
one accelerometer model (:class:`~sea_multilink.sensors.accel_model.TreeAccelModel`, bias
removed as a per-axis mean) with each joint as logged and negated, and compares the residuals
with the measured accelerations (the same low-pass). Decided by the physics, no tuned level:

- joint j is negated when that takes away at least half of d_j² from the residual's square,
  r² - r_j² ≥ d_j² / 2, where d_j is the RMS change of the predicted readings when joint j
  alone is negated (the midpoint between "as logged" and "negated": a correct joint gains
  about -d_j², a reversed one +d_j²), and d_j is at least :data:`TESTABLE` times the sensor
  noise through the filter; several joints may be reversed: each step negates the one joint
  or pair of joints that passes this test with the smallest residual (pairs: two reversed
  joints can hide each other, measured on the Panda with joints 2 and 4 reversed, where no
  single flip passes and flipping joint 3 alone gains most), until none passes;
- a joint counts as tested only where d_j, at the final signs, is at least :data:`TESTABLE`
  times the residual left (the model's error here: mount, bias drift, filter) and the noise;
  what did not move, or only about a vertical axis with sensors near it, cannot tell: it is
  named as not tested, with d_j, and never reported as reversed.

Cost: the filter over at most :data:`MAX_WINDOWS` windows of :data:`WINDOW` s and the model
at :data:`MAX_SAMPLES` samples per sign vector tried (docs/log-format.md measures it on a
10-minute log).

The motor encoder alone reversed (θ negated, q not), or θ logged on the motor side (not divided
by the gear ratio), is the other half (:func:`~.units.theta_mistake`): θ - q is the spring's
deflection, τ/K, which the torque limit bounds; θ's median deflection beyond
torque_limit / K means θ is not the link-side motor angle, and -θ or θ / N within it says which.

Our own filter here (scipy's butter/filtfilt and numpy.gradient) rather than
identification's ``zero_phase_segments``: the input checks sit below identification in the
layers (docs/architecture.md); the same 4th-order Butterworth at 10 Hz.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from sea_multilink.inputs.gating import limit_margin
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel

FloatArray = NDArray[np.float64]

#: The zero-phase low-pass of q and of the accelerations: a Butterworth of this order at CUTOFF.
CUTOFF_HZ, ORDER = 10.0, 4
#: Samples within this time of a window's ends are left out (the filter's settling time at
#: 10 Hz, 4th order, to 1e-5: identification/edges.settling_time).
EDGE_S = 0.5
#: Windows [s] the test reads, at most MAX_WINDOWS of them spread over the log.
WINDOW, MAX_WINDOWS = 4.0, 12
#: Samples the model is evaluated at per sign vector.
MAX_SAMPLES = 600
#: A joint is tested when negating it changes the predictions by this many times the residual.
TESTABLE = 3.0


@dataclass(frozen=True)
class DirectionResult:
    """What :func:`direction_check` found.

    Attributes:
        reversed: names of the joints whose q (and θ) look negated.
        untested: joint name -> why it was not tested.
        residual: RMS residual [m/s²] as logged and with the reversed joints negated.
        separation: joint name -> d_j [m/s²], the RMS change of the predictions when negated.
        samples: the number of samples the test used.
    """

    reversed: tuple[str, ...]
    untested: dict[str, str]
    residual: tuple[float, float]
    separation: dict[str, float]
    samples: int


def _windows(ok: NDArray[np.bool_], n_win: int, n_edge: int) -> list[slice]:
    """Up to MAX_WINDOWS slices of n_win ticks inside runs of ``ok``, spread evenly."""
    d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    cands = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        if b - a < 2 * n_edge + 10:
            continue
        k = max(1, (b - a) // n_win)
        step = (b - a) / k
        cands += [slice(int(a + i * step), int(min(b, a + (i + 1) * step))) for i in range(k)]
    if len(cands) > MAX_WINDOWS:
        cands = [cands[i] for i in np.linspace(0, len(cands) - 1, MAX_WINDOWS).astype(int)]
    return cands


def _samples(robot: SeaRobot, log: SeaLog) -> tuple[FloatArray, FloatArray]:
    """Encoder states x (N, n, 3) and the low-passed accelerations (N, m, 3) on a subsample."""
    Ts = float(robot.config.Ts)
    # possible samples only (an encoder glitch, an accelerometer's 1e300 would spread over its
    # window through the filter): |q| within the larger |limit| plus the margin (so that a
    # negated q, beyond one-sided limits, is still read), |acc| within 1.5 x range
    lo = np.where(robot.q_lower > -1e10, robot.q_lower, -np.inf)
    hi = np.where(robot.q_upper < 1e10, robot.q_upper, np.inf)
    reach = np.maximum(np.abs(lo), np.abs(hi)) + limit_margin(lo, hi)
    rng = np.array([a.range for a in robot.config.accelerometers]).reshape(1, -1, 1)
    with np.errstate(invalid="ignore"):
        ok = (np.abs(log.q) <= reach).all(axis=1)
        ok &= (np.abs(log.acc) <= 1.5 * rng).all(axis=(1, 2))
    n_edge = math.ceil(EDGE_S / Ts)
    wins = _windows(np.asarray(ok, dtype=bool), round(WINDOW / Ts), n_edge)
    if not wins:
        return np.empty((0, robot.n, 3)), np.empty((0, len(log.sensor_names), 3))
    per = max(1, MAX_SAMPLES // len(wins))
    b, a = signal.butter(ORDER, CUTOFF_HZ * 2 * Ts)
    xs, accs = [], []
    for w in wins:
        q = signal.filtfilt(b, a, log.q[w], axis=0)
        dq = np.gradient(q, Ts, axis=0)
        ddq = np.gradient(dq, Ts, axis=0)
        f = signal.filtfilt(b, a, log.acc[w], axis=0)
        inner = np.arange(n_edge, len(q) - n_edge)
        if inner.size == 0:
            continue
        pick = inner[np.linspace(0, inner.size - 1, min(per, inner.size)).astype(int)]
        xs.append(np.stack([q[pick], dq[pick], ddq[pick]], axis=2))
        accs.append(f[pick])
    return np.concatenate(xs), np.concatenate(accs)


def _noise_gain(Ts: float) -> float:
    """The low-pass's gain on white noise (std out / std in): the root of the sum of squares of
    its zero-phase impulse response."""
    b, a = signal.butter(ORDER, CUTOFF_HZ * 2 * Ts)
    n = int(4 * EDGE_S / Ts)
    impulse = np.zeros(n)
    impulse[n // 2] = 1.0
    return float(np.sqrt(np.sum(signal.filtfilt(b, a, impulse) ** 2)))


def _predict(model: TreeAccelModel, x: FloatArray, sign: FloatArray) -> FloatArray:
    """Predicted readings (N, m, 3) with each joint's states multiplied by ``sign``."""
    out = np.empty((len(x), len(model.geometry.joint), 3))
    for k in range(len(x)):
        out[k] = model.evaluate(x[k] * sign[:, None], jacobian=False)[0]
    return out


def _centred(r: FloatArray) -> FloatArray:
    """Per sensor axis minus its mean: an unknown constant bias is no evidence."""
    return r - r.mean(axis=0)


def direction_check(robot: SeaRobot, log: SeaLog) -> DirectionResult | None:
    """Which joints' encoders count the other way, from the accelerometers (module doc).

    None when the log has no accelerometer or no stretch long enough to filter."""
    if not log.sensor_names:
        return None
    x, meas = _samples(robot, log)
    if len(x) < 50:
        return None
    no_bias = np.zeros((len(log.sensor_names), 3))  # removed as the residual's mean instead
    model = TreeAccelModel(robot, SensorGeometry.on_bodies(robot, no_bias))
    noise = max(a.noise for a in robot.config.accelerometers) * _noise_gain(robot.config.Ts)
    sign = np.ones(robot.n)
    pred = _predict(model, x, sign)

    def rms(r: FloatArray) -> float:
        return float(np.sqrt(np.mean(_centred(r) ** 2)))

    r_logged = rms(meas - pred)
    names = list(robot.joint_names)
    moves = [(j,) for j in range(robot.n)] + list(itertools.combinations(range(robot.n), 2))
    flipped_joints: set[int] = set()
    for _ in range(robot.n):
        r = rms(meas - pred)
        best: tuple[int, ...] = ()
        best_pred, best_r = pred, r
        for move in moves:
            s = sign.copy()
            s[list(move)] *= -1
            p = _predict(model, x, s)
            d, r_move = rms(p - pred), rms(meas - p)
            if d >= TESTABLE * noise and r**2 - r_move**2 >= d**2 / 2 and r_move < best_r:
                best, best_pred, best_r = move, p, r_move
        if not best:
            break
        sign[list(best)] *= -1
        pred = best_pred
        flipped_joints ^= set(best)
    separation = {}
    for j in range(robot.n):
        s = sign.copy()
        s[j] = -s[j]
        separation[names[j]] = rms(_predict(model, x, s) - pred)
    r_final = rms(meas - pred)
    floor = TESTABLE * max(r_final, noise)
    untested = {
        names[j]: (
            f"negated, it changes the predicted accelerations by {separation[names[j]]:.3g} "
            f"m/s² RMS, under {TESTABLE:g}x the model's residual {max(r_final, noise):.3g} "
            "m/s² (it moved too little, or about an axis its accelerometers barely feel)"
        )
        for j in range(robot.n)
        if separation[names[j]] < floor
    }
    reversed_ = [names[j] for j in sorted(flipped_joints) if names[j] not in untested]
    return DirectionResult(
        reversed=tuple(reversed_),
        untested=untested,
        residual=(r_logged, rms(meas - pred)),
        separation=separation,
        samples=len(x),
    )


def direction_mistakes(robot: SeaRobot, log: SeaLog) -> tuple[list[str], list[str]]:
    """(problems, notes): one problem naming the reversed joints, and a note per joint the
    test could not judge."""
    res = direction_check(robot, log)
    if res is None:
        return [], [
            "direction check: no accelerometer or no stretch of 1 s with every q and "
            "acc sample: the encoders' directions were not tested"
        ]
    notes = [f"direction check: {j} not tested: {why}" for j, why in res.untested.items()]
    if not res.reversed:
        return [], notes
    cols = ", ".join(f"q.{j} and theta.{j}" for j in res.reversed)
    seps = ", ".join(f"{j} {res.separation[j]:.3g}" for j in res.reversed)
    return [
        f"{cols} look negated (the encoder counts the other way): the accelerometers disagree "
        f"with the encoders' motion as logged (RMS residual {res.residual[0]:.3g} m/s² over "
        f"{res.samples} samples) and agree with it once negated ({res.residual[1]:.3g} m/s²; "
        f"negating changes the predictions by {seps} m/s² RMS); negate those columns "
        "(or fix the encoder's direction) and run again"
    ], notes
