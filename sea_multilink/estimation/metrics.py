"""How good are the estimates: errors against the truth and the reference sensor, lag, and
false torque, per method and joint (the figures of the estimation issue and of Figure 16-17).

- RMS and max error over all ticks (against ``true.*`` when the log has it).
- Against the reference torque sensor: at the ticks where it delivered a sample.
- Lag behind the truth in stage 3 (pressing): the shift of the estimate that minimises the
  variance of its difference from the truth over the stage (an offset is not a lag),
  refined below one tick by a parabola through the minimum and its neighbours. Positive:
  the estimate is late.
- False torque in stage 6 (free vibration, no contact): the largest |τ̂| there; and the press
  torque, the largest true |τ_ext| in stages 3-5 (contact): what the estimate is there to
  measure. :func:`false_torque_warnings` names the estimates whose false torque is
  FALSE_TORQUE_RATIO of the press torque or more.
- Coverage: the fraction of the comparable ticks (all ticks against the truth, the reference
  sensor's samples against it) at which the estimate is finite. Below :data:`MIN_COVERAGE`
  the RMS and max are not a result: they are NaN, and :func:`refused` lists the rows.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import EstimateSeries
from sea_multilink.estimation.torque_estimators import TORQUE_ESTIMATORS
from sea_multilink.log import SeaLog

FloatArray = NDArray[np.float64]

#: Smallest fraction of the comparable ticks an RMS or max is computed over to count.
MIN_COVERAGE = 0.95
#: A false torque in free swing this fraction of the press torque or more is named: a contact
#: threshold halfway up the press would fire in free motion (:func:`false_torque_warnings`).
FALSE_TORQUE_RATIO = 0.5
#: Joints whose press torque is below this fraction of the most loaded joint's are not
#: compared (the press hardly loads them: there is little to measure).
PRESS_SHARE = 0.25

#: (method, series) of each τ_ext estimator (the registry, torque_estimators.py)
TORQUE_METHODS = tuple((e.key, e.field) for e in TORQUE_ESTIMATORS)
STATE_METHODS = (
    ("q", "ekf", "q"),
    ("dq", "ekf", "dq"),
    ("ddq", "ekf", "ddq"),
    ("dq", "diff", "dq_diff"),
    ("ddq", "diff", "ddq_diff"),
    ("dq", "smooth", "dq_smooth"),
    ("ddq", "smooth", "ddq_smooth"),
)


FOLLOW_RATIO = 0.9
"""``lag_seconds`` is NaN where, at its best shift, the estimate's difference from the truth
still has this share of the truth's standard deviation over the window (the estimate explains
less than 1 − 0.9² = 19 % of the truth's variance there). The estimates that do follow a press
stay far below it: on a user's Kinova the pressing joints' DE at 0.07-0.11, their MOB and RTOB,
lagging by 12-24 ms, at 0.45-0.80."""


def lag_seconds(
    estimate: FloatArray,
    truth: FloatArray,
    window: NDArray[np.bool_],
    Ts: float,
    max_lag: float = 0.1,
) -> float:
    """Delay [s] of ``estimate`` behind ``truth`` over the ticks in ``window``.

    For each shift l (ticks), the variance of the difference estimate[k + l] − truth[k] over
    the window (the shifted samples may come from outside it, non-finite ones left out): how
    far the shifted estimate is from the truth but for a constant offset (a bias is not a
    lag); the best l, the smallest, is refined below one tick by a parabola through it and
    its neighbours. Positive: the estimate repeats the truth later. NaN when the truth
    changes in the window by less than a quarter of its largest magnitude over the whole run
    or less than 10 times the estimate's noise (:func:`noise_rms`): there is nothing to
    follow there; NaN too when the best shift is at the edge of the search (±``max_lag``),
    and when the estimate does not follow the truth at any shift: the difference's standard
    deviation at the best shift is at least ``FOLLOW_RATIO`` of the truth's own over the
    window (a user's Kinova wrist roll: a true τ_ext that changes by 4e-6 N·m at the press,
    round-off of the contact's moment about an axis through the contact, which MOB "led" by
    33 ms with a difference as large as the truth itself; a smooth estimate passes the noise
    test however little of the truth it carries).

    Not the peak of the correlation coefficient, as until 2026-12-17: that is blind to
    scale too (a free gain), so it matches shapes only, and the press window holds the
    contact's ringing (a user's xArm7: a bounce, then ~21 Hz) on a rise: for an estimate that
    rings with it the coefficient peaks once per period, and the peak a period early won:
    −30 ms for the xArm7's causal MOB and RTOB. With the gain fixed at 1 the shift by a
    period leaves the rise a period off.
    """
    idx = np.nonzero(window)[0]
    if idx.size < 3:
        return float("nan")
    # Only where the truth really changes in the window (a joint that presses) and stands
    # well above the estimate's noise: elsewhere the best shift is set by noise and the
    # "lag" means nothing.
    span = np.ptp(truth[idx])
    if span < 0.25 * np.max(np.abs(truth)) or span < 10 * noise_rms(estimate[idx, None], Ts)[0]:
        return float("nan")
    L = round(max_lag / Ts)
    lags = np.arange(-L, L + 1)
    shifted = np.clip(idx[None, :] + lags[:, None], 0, len(estimate) - 1)
    d = estimate[shifted] - truth[idx][None, :]  # (2L + 1, len(window))
    d[~np.isfinite(d)] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a shift without a finite sample
        spread = np.nanvar(d, axis=1)
    spread = np.where(np.isfinite(spread), spread, np.inf)
    i = int(np.argmin(spread))
    if i in (0, len(spread) - 1) or not np.isfinite(spread[i]):
        return float("nan")  # the best shift is at the edge of the search: no clear minimum
    if spread[i] >= FOLLOW_RATIO**2 * np.var(truth[idx]):
        return float("nan")  # no shift makes the estimate follow the truth
    frac = 0.0
    if np.isfinite(spread[i - 1 : i + 2]).all():
        denom = spread[i - 1] - 2 * spread[i] + spread[i + 1]
        if denom > 0:
            frac = 0.5 * (spread[i - 1] - spread[i + 1]) / denom
    return float((lags[i] + frac) * Ts)


def noise_rms(x: FloatArray, Ts: float, window_s: float = 0.05) -> FloatArray:
    """Noise of each column of x (N, n): the RMS of what a zero-phase smoother (cubic
    Savitzky–Golay over ``window_s``) removes, i.e. its high-frequency part, whatever its lag
    or bias. For fewer samples than the window, the whole window shrinks to fit. NaN entries
    (an estimate not made at a tick) are interpolated for the smoother and left out of the
    RMS."""
    length = min(max(5, round(window_s / Ts) | 1), len(x) - (1 - len(x) % 2))
    if length < 5:
        return np.full(x.shape[1], np.nan)
    ok = np.isfinite(x)
    if not ok.all():
        x = np.array(x, float)
        k = np.arange(len(x), dtype=np.float64)
        for j in np.flatnonzero(~ok.all(axis=0)):
            x[:, j] = np.interp(k, k[ok[:, j]], x[ok[:, j], j]) if ok[:, j].any() else np.nan
    smooth = scipy.signal.savgol_filter(x, length, 3, axis=0, mode="interp")
    if ok.all():
        return np.sqrt(np.mean((x - smooth) ** 2, axis=0))
    count = ok.sum(axis=0)
    total = np.where(ok, x - smooth, 0.0) ** 2
    return np.where(count > 0, np.sqrt(total.sum(axis=0) / np.maximum(count, 1)), np.nan)


@dataclass(frozen=True)
class Row:
    """One line of a metrics table (NaN where a figure does not apply)."""

    quantity: str  # "tau_ext", "q", "dq", "ddq"
    method: str  # "de", "mob", "rtob", "ekf", "diff"
    joint: str
    rms_truth: float
    max_truth: float
    rms_ref: float
    max_ref: float
    lag_stage3: float  # [s]
    false_stage6: float  # max |τ̂| in stage 6 [N·m] (torques only)
    coverage: float = 1.0  # fraction of the comparable ticks with a finite estimate
    press: float = float("nan")  # max true |τ_ext| in stages 3-5 [N·m] (torques only)


def _window(
    t: FloatArray, stages: list[list[float]] | None, index: int
) -> NDArray[np.bool_] | None:
    if not stages or len(stages) <= index:
        return None
    t0, t1 = stages[index]
    return (t >= t0) & (t < t1)


def evaluate(
    est: EstimateSeries, log: SeaLog, stages: list[list[float]] | None = None
) -> list[Row]:
    """The metrics table of an estimate against its log (stages from the log's metadata)."""
    if len(est.t) != log.n_ticks or not np.allclose(est.t, log.t):
        raise InputError(
            f"the estimates ({len(est.t)} ticks) do not cover the log's {log.n_ticks} ticks"
        )
    Ts = log.Ts
    truth = log.truth
    press, free = _window(log.t, stages, 2), _window(log.t, stages, 5)
    # stages 3-5: press, hold, leave (the contact)
    contact = (
        (log.t >= stages[2][0]) & (log.t < stages[4][1]) if stages and len(stages) > 4 else None
    )
    rows: list[Row] = []

    cover: list[float] = []

    def stats(x: FloatArray, ref: FloatArray) -> tuple[float, float]:
        comparable = np.isfinite(ref)
        err = (x - ref)[comparable]
        ok = np.isfinite(err)
        if err.size:
            cover.append(float(ok.mean()))
        err = err[ok]
        if err.size == 0 or ok.mean() < MIN_COVERAGE:
            return float("nan"), float("nan")
        return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))

    for j, name in enumerate(log.joint_names):
        for method, attr in TORQUE_METHODS:
            x = est[attr][:, j]
            cover.clear()
            rms_t = max_t = lag = float("nan")
            if truth is not None:
                rms_t, max_t = stats(x, truth.tau_ext[:, j])
                if press is not None and press.sum() > 4:
                    lag = lag_seconds(x, truth.tau_ext[:, j], press, Ts)
            rms_r = max_r = float("nan")
            if log.tau_ext_ref is not None:
                rms_r, max_r = stats(x, log.tau_ext_ref[:, j])
            false = (
                float(np.nanmax(np.abs(x[free])))
                if free is not None and np.isfinite(x[free]).any()
                else float("nan")
            )
            c = min(cover, default=float(np.isfinite(x).mean()))
            pressed = (
                float(np.max(np.abs(truth.tau_ext[contact, j])))
                if truth is not None and contact is not None and contact.any()
                else float("nan")
            )
            rows.append(
                Row("tau_ext", method, name, rms_t, max_t, rms_r, max_r, lag, false, c, pressed)
            )
        if truth is None:
            continue
        for quantity, method, attr in STATE_METHODS:
            x = est[attr][:, j]
            ref = getattr(truth, quantity)[:, j]
            cover.clear()
            rms_t, max_t = stats(x, ref)
            lag = float("nan")
            if press is not None and press.sum() > 4:
                lag = lag_seconds(x, ref, press, Ts)
            nan = float("nan")
            c = min(cover, default=nan)
            rows.append(Row(quantity, method, name, rms_t, max_t, nan, nan, lag, nan, c))
    return rows


def false_torque_warnings(rows: list[Row]) -> list[str]:
    """One line per τ_ext estimate whose false torque in free swing (stage 6) is
    FALSE_TORQUE_RATIO or more of the press torque on that joint, for the joints the press
    loads (press torque at least PRESS_SHARE of the most loaded joint's): there no threshold
    tells the contact from free motion with a margin. Empty without the truth or stages."""
    torque = [r for r in rows if r.quantity == "tau_ext" and np.isfinite(r.press)]
    top = max((r.press for r in torque), default=0.0)
    out = []
    for r in torque:
        if top <= 0 or r.press < PRESS_SHARE * top or not np.isfinite(r.false_stage6):
            continue
        if r.false_stage6 >= FALSE_TORQUE_RATIO * r.press:
            out.append(
                f"warning: {r.method.upper()} on {r.joint}: its false torque in free swing "
                f"(stage 6) is {r.false_stage6:.3g} N·m, {r.false_stage6 / r.press:.2f} × the "
                f"press torque it is there to measure ({r.press:.3g} N·m, stages 3-5); at "
                f"{FALSE_TORQUE_RATIO:g} × or more a contact threshold cannot tell the press "
                "from free motion (docs/estimation.md, 'Metrics')"
            )
    return out


def refused(rows: list[Row]) -> list[Row]:
    """The rows whose coverage is below :data:`MIN_COVERAGE` (their RMS and max are NaN)."""
    return [r for r in rows if r.coverage < MIN_COVERAGE]


def format_table(rows: list[Row]) -> str:
    """A plain-text table of :func:`evaluate`'s rows (lags in ms)."""
    head = (
        f"{'quantity':<8} {'method':<6} {'joint':<14} {'RMS(truth)':>11} {'max(truth)':>11} "
        f"{'RMS(ref)':>10} {'max(ref)':>10} {'lag s3[ms]':>10} {'false s6':>9} {'cover[%]':>8}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.quantity:<8} {r.method:<6} {r.joint:<14} {r.rms_truth:11.4g} {r.max_truth:11.4g} "
            f"{r.rms_ref:10.4g} {r.max_ref:10.4g} {r.lag_stage3 * 1e3:10.2f} {r.false_stage6:9.4g} "
            f"{100 * r.coverage:8.1f}"
        )
    return "\n".join(lines)
