"""Gating: input samples that the robot cannot physically produce are treated as missing.

A real recording holds glitches that no filter should believe: a link encoder cell of 1e4 rad
(an int32 counter that wrapped), a motor encoder cell of 1e300, an accelerometer sample far
beyond its range. Fed to the EKF and the observers, one such cell makes the estimates diverge
for the rest of the log (DE at 2.6e263 N·m). Each input is checked against what the robot can
do (docs/log-format.md, "Gating"); a sample that fails is *gated*: replaced by "no sample", so
the filters predict through it, and counted per column.

A sample is impossible when (the factors are :data:`SPEED_FACTOR`, ... below):

- ``q.<joint>``: farther than :func:`limit_margin` outside the URDF limits, or a step from the
  last accepted sample larger than SPEED_FACTOR × the URDF velocity limit × the time between
  them, plus four encoder quanta;
- ``theta.<joint>``: the same, with the limits widened by the largest spring deflection, or a
  spring torque |K (θ - q)| beyond TORQUE_FACTOR × the joint's ``torque_limit`` (online, when
  this tick's q is missing or gated: against the last accepted q, the bound widened by K times
  the largest step the link can have made since);
- ``tau_m.<joint>`` (screened logs only: the estimator does not use it): |τ_m| beyond
  TORQUE_FACTOR × ``torque_limit``;
- ``acc.<sensor>.<axis>``: |a| beyond ACC_FACTOR × the sensor's ``range`` (a sensor cannot
  read beyond its range; readings at the range are *saturated*, a different thing, see
  :data:`SATURATION_MARGIN`). The whole sample of that sensor is gated. And a *stuck*
  sensor: its 3-axis sample equal, to the last bit, to the one before it N times in a row,
  for a sensor whose white noise σ is at least its quantisation step r. Two readings of such
  a live sensor at rest fall in the same step with probability p ≈ r / (2√π σ) ≤ 0.28 per
  axis, so a whole sample repeats with probability p³, and N is the fewest repeats in a row
  whose probability p³ᴺ is below STUCK_FALSE_ALARM (1e-12 per sample: once in 3·10⁵ hours
  of a 1 kHz sensor), at least 2: N = 8 at σ = r, 2 for the bundled sensors' σ = 100 r. A
  dead part reading 0, 0, 0 or its last value repeats for ever. Every sample from the N-th
  repeat on is gated until the reading changes (the first N are believed). A log that holds
  each sensor sample over several ticks (a logger's zero-order hold) repeats it 1/(rate Ts)
  times by itself: N is then that many times longer. The rule applies to recorded and rig
  data (``estimate``, ``run``, the rig runner, :func:`screen_log`), not to the simulated
  controllers and the loop analysis, whose sensors may be noise-free by construction
  (``InputGate(live=False)``, the default).

A link-encoder sample is also gated as a *glitch* (a flipped bit of the count, a bad frame:
possible, but not what the link did) when it lies :data:`GLITCH_COUNTS` encoder counts or more
from the quadratic through the last three accepted samples, extrapolated to this tick: 3 q₁ −
3 q₂ + q₃ when the last one was accepted, two ticks ahead after one sample gated or missing. A
link moves smoothly between ticks: the extrapolation's error is about q⃛ Ts³ plus its
quantisation (σ = 1.29 counts one tick ahead, 3.0 two ticks ahead); the largest departure of
working encoders over the seven-stage and excitation runs of the six bundled robots is 4.0
counts one tick ahead and 9.0 two ticks ahead (benchmarks/encoder_glitch.py). The rule tests a
sample only when the last four accepted came at consecutive ticks and the newest of them lay
within a third of the distance of its own extrapolation: a smaller glitch, which is believed, then
cannot make the rule gate the good samples after it. Below the speed bound, one glitching
sample moved DE by up to 69 N·m for 0.14 s before (the UR5's shoulder lift, arm filter; 0.41
N·m for 0.1 s on arm3 at 32 counts). The quadratic takes q̈ as steady over a tick; a light
link on its spring is not: its spring torque K (θ − q) changes q̈ by M⁻¹ K Δ(θ − q) per tick,
and q's third difference by Ts² times as much (the link mode √(K/M) at ω Ts ≈ 1.2, `init`'s
xArm7 joint7 with K = 50 N·m/rad on 1.4e-4 kg·m², rings after the tip leaves the plate 22
counts off the quadratic: six good samples of a clean log were gated). So the distance grows
by LINK_MODEL_MARGIN (1) times the springs' term Ts² Σ_i |M⁻¹|_ji K_i max|Δ(θ_i − q_i)| over
the last two ticks (|M⁻¹| at its largest over the workspace, :func:`spring_gain`; × 4 two
ticks ahead, a constant jerk's growth), 0 for a link at rest on its spring and at most 30
counts on that xArm7 (its clean departures beyond the term: 8.9 counts at most;
benchmarks/encoder_glitch.py --every). A departure that lasts (a re-homed encoder) is taken
from its third sample on, and the rule resumes once four samples at consecutive ticks refill
the history. The rule is for live data (``live``) and online only: the offline tools find spikes
with both neighbours (identification/edges.py).

A motor-encoder sample is gated as a glitch the same way, against the motor model's prediction
(J_m θ̈ = τ_m − K (θ − q) − friction): the commanded part ψ, the double integral of τ_m / J_m
with each command held over its tick (ψ_k − 2 ψ_(k−1) + ψ_(k−2) = Ts² (τ_(k−1) + τ_(k−2)) /
(2 J_m)), exactly, plus the quadratic extrapolation of θ − ψ (spring and friction: smooth).
The plain quadratic departs from working encoders by up to 39 counts one tick ahead and 139
two ticks ahead at rr+comp's torque steps; the model by 6.3 and 20.7 (where the motor sticks,
Coulomb friction absorbs the commanded change, and the model is as far off as its correction).
So the rule's distance is THETA_GLITCH_COUNTS plus MOTOR_MODEL_MARGIN (1) times the model's
correction |model − quadratic|: a sample gated is 16 counts off both predictions, and the
clean runs' largest departure in that measure is 4.0 counts one tick ahead and 13.0 two ticks
ahead, unchanged with J_m 20 % off (benchmarks/encoder_glitch.py, docs/estimation.md
"Motor-encoder glitches"). The newest sample's own check counts its correction too. The rule
needs the commands (:meth:`InputGate.command` after each tick; an unknown one is taken as the
last held; none: off). A gated or missing θ is replaced by the prediction, when there is one
(two ticks at most), not NaN: DE, MOB and RTOB then carry on from a θ within a few counts,
where a held θ is K θ̇ Ts off.

:class:`InputGate` does it tick by tick (the online estimator owns one); :func:`screen_log`
does it over a whole log, vectorised, for the offline tools (identification, calibration)
that need every tick and so refuse a log with impossible samples instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)
from sea_multilink.errors import InputError
from sea_multilink.log import AXES, SeaLog
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot, workspace_poses

FloatArray = NDArray[np.float64]

#: A step implies a speed beyond this multiple of the URDF velocity limit: impossible.
SPEED_FACTOR = 2.0
#: A spring or motor torque beyond this multiple of ``torque_limit``: impossible.
TORQUE_FACTOR = 3.0
#: An accelerometer reading beyond this multiple of its ``range``: impossible.
ACC_FACTOR = 1.5
#: Axes within this fraction of the range are saturated (left out, counted as saturated): a
#: sensor whose real range is a little under the spec (39.2 against 39.2266 m/s²) still reads
#: as saturated at its real range.
SATURATION_MARGIN = 0.01
#: The largest probability per sample that a live sensor is taken for a stuck one.
STUCK_FALSE_ALARM = 1e-12
#: A joint whose encoder was gated this long [s] restarts the filters when samples come back.
RESET_AFTER_S = 0.1
#: Default largest fraction of gated samples in any column for a run to count as a result.
DEFAULT_MAX_GATED = 0.01
#: Encoder quanta allowed on top of the speed bound (quantisation of both samples).
_STEP_QUANTA = 4.0
#: A link-encoder sample this many counts or more off the extrapolation of the last three
#: is a glitch (module docstring).
GLITCH_COUNTS = 16.0
#: A motor-encoder sample this many counts or more off the motor model's prediction is a
#: glitch (module docstring).
THETA_GLITCH_COUNTS = 16.0
#: The link glitch rule's distance grows by this multiple of the springs' part of the link's
#: motion between ticks (module docstring, :func:`_spring_departure`).
LINK_MODEL_MARGIN = 1.0
#: The θ glitch rule's distance grows by this fraction of the motor model's correction (the
#: part of the prediction that comes from the commanded torque: module docstring).
MOTOR_MODEL_MARGIN = 1.0


#: The rules of the module docstring, in the order of :attr:`InputGate.by_rule`'s columns: how
#: ``estimate`` names the rule that gated a column's samples.
RULES = (
    "far outside the URDF limits",
    "a step beyond the joint's speed limit",
    "the link-encoder glitch rule (GLITCH_COUNTS or more off the extrapolation of the last "
    "samples; docs/log-format.md, 'Gating')",
    f"a spring torque beyond {TORQUE_FACTOR:g} × torque_limit",
    "the motor-encoder glitch rule (THETA_GLITCH_COUNTS or more off the motor model's "
    "prediction; docs/estimation.md, 'Motor-encoder glitches')",
    f"beyond {ACC_FACTOR:g} × the sensor's range",
    "stuck: the same sample repeated too many times in a row",
)
_LIMITS, _SPEED, _GLITCH, _SPRING, _THETA_GLITCH, _RANGE, _STUCK = range(len(RULES))


def spring_gain(robot: SeaRobot) -> FloatArray:
    """(n, n) [1/s²]: |M(q)⁻¹|_ji K_i, each entry's largest over the workspace (q = 0 and
    :func:`~sea_multilink.robot.workspace_poses` within the URDF limits): the link
    acceleration [rad/s²] of joint j per rad of spring deflection of joint i, at most. Its
    diagonal is the squared frequency of joint j's link swinging on its own spring."""
    lo = np.where(robot.q_lower > -1e10, robot.q_lower, -math.pi)
    hi = np.where(robot.q_upper < 1e10, robot.q_upper, math.pi)
    poses = [np.clip(robot.neutral(), lo, hi), *workspace_poses(lo, hi)]
    inverse = np.max([np.abs(np.linalg.inv(robot.mass_matrix(q))) for q in poses], axis=0)
    return np.asarray(inverse * robot.K[None, :], float)


def limit_margin(lower: FloatArray, upper: FloatArray) -> FloatArray:
    """How far [rad] outside the URDF limits a joint angle counts as impossible: 0.5 rad or a
    tenth of the range, the larger (inf for an unbounded joint)."""
    span = upper - lower
    return np.where(np.isfinite(span), np.maximum(0.5, 0.1 * span), np.inf)


def saturation_threshold(robot: SeaRobot) -> FloatArray:
    """|a| at and above which an accelerometer axis is saturated, per sensor [m/s²]."""
    return np.array(
        [
            a.range * (1.0 - SATURATION_MARGIN) - 0.5 * a.resolution
            for a in robot.config.accelerometers
        ],
        float,
    )


@dataclass(frozen=True)
class GateLimits:
    """What the robot can physically produce, per joint (n,) or per sensor (k,).

    Attributes:
        q_lower, q_upper: the link angle's bounds [rad] (URDF limits ± :func:`limit_margin`).
        theta_lower, theta_upper: the motor angle's, widened by the largest deflection [rad].
        speed: largest believable speed [rad/s] (SPEED_FACTOR × URDF velocity limit; inf if
            the URDF gives none).
        q_slack, theta_slack: encoder quanta on top of a step's speed bound [rad].
        K: stiffness [N·m/rad]. torque: largest believable spring or motor torque [N·m].
        acc: largest believable |a| per sensor axis [m/s²].
    """

    q_lower: FloatArray
    q_upper: FloatArray
    theta_lower: FloatArray
    theta_upper: FloatArray
    speed: FloatArray
    q_slack: FloatArray
    theta_slack: FloatArray
    K: FloatArray
    torque: FloatArray
    acc: FloatArray
    #: per accelerometer, the repeats in a row [ticks] that make it stuck (0: not checked)
    acc_stuck: NDArray[np.int64]

    @classmethod
    def from_robot(cls, robot: SeaRobot) -> GateLimits:
        lo = np.where(robot.q_lower > -1e10, robot.q_lower, -np.inf)
        hi = np.where(robot.q_upper < 1e10, robot.q_upper, np.inf)
        margin = limit_margin(lo, hi)
        torque = TORQUE_FACTOR * robot.torque_limit
        deflection = torque / robot.K
        vel = np.asarray(robot.model.velocityLimit, float)
        speed = np.where(np.isfinite(vel) & (vel > 0) & (vel < 1e10), SPEED_FACTOR * vel, np.inf)
        return cls(
            q_lower=lo - margin,
            q_upper=hi + margin,
            theta_lower=lo - margin - deflection,
            theta_upper=hi + margin + deflection,
            speed=speed,
            q_slack=_STEP_QUANTA * robot.link_encoder_step,
            theta_slack=_STEP_QUANTA * robot.motor_encoder_step,
            K=robot.K.copy(),
            torque=torque,
            acc=np.array([ACC_FACTOR * a.range for a in robot.config.accelerometers], float),
            acc_stuck=np.array(
                [
                    _stuck_ticks(a.noise, a.resolution, a.rate, robot.config.Ts)
                    for a in robot.config.accelerometers
                ],
                dtype=np.int64,
            ),
        )


def _stuck_ticks(noise: float, resolution: float, rate: float | None, Ts: float) -> int:
    """Repeats in a row after which a sensor is stuck (module docstring: the fewest whose
    probability for a live sensor is below :data:`STUCK_FALSE_ALARM`, at least 2, times the
    ticks a sample may be held over, 1/(rate Ts)); 0 when its noise is below its quantisation
    step (a quiet live sensor may then repeat its reading)."""
    if noise <= 0.0 or noise < resolution:
        return 0
    p_sample = min(1.0, resolution / (2.0 * math.sqrt(math.pi) * noise)) ** 3
    n = (
        2
        if p_sample <= 0.0
        else max(2, math.ceil(math.log(STUCK_FALSE_ALARM) / math.log(p_sample)))
    )
    held = 1 if rate is None else max(1, math.ceil(1.0 / (rate * Ts) - 1e-9))
    return n * held


def gated_columns(robot: SeaRobot) -> tuple[str, ...]:
    """The columns :class:`InputGate` counts, in its order: q.*, theta.*, acc.*.*."""
    cols = [f"q.{j}" for j in robot.joint_names] + [f"theta.{j}" for j in robot.joint_names]
    cols += [f"acc.{s}.{ax}" for s in robot.sensor_names for ax in AXES]
    return tuple(cols)


class InputGate:
    """The per-tick gate in front of the online estimator.

    ``apply(meas)`` returns a Measurement (its own buffer, reused) in which every impossible
    entry is NaN ("no sample"), counts them in :attr:`counts` (per column of
    :attr:`columns`) and :attr:`gated` (this tick, per joint), and sets :attr:`restart` when
    a joint's encoder comes back after more than RESET_AFTER_S of gated samples.
    """

    def __init__(self, robot: SeaRobot, limits: GateLimits | None = None, live: bool = False):
        self.limits = limits or GateLimits.from_robot(robot)
        # the stuck-sensor and glitch rules are for live data: on for recorded and rig data
        # (estimate, run, the rig runner), off for the simulated controllers and the loop
        # analysis, whose measurements may be noise-free by construction
        self._acc_stuck = self.limits.acc_stuck if live else np.zeros_like(self.limits.acc_stuck)
        off = np.full(robot.n, np.inf)
        self._glitch = GLITCH_COUNTS * robot.link_encoder_step if live else off
        self._theta_glitch = THETA_GLITCH_COUNTS * robot.motor_encoder_step if live else off.copy()
        n, k = robot.n, len(robot.sensor_names)
        self.Ts = float(robot.config.Ts)
        self.columns = gated_columns(robot)
        self.counts = np.zeros(len(self.columns), dtype=np.int64)
        #: the same per rule (columns, len(RULES)): which rule gated them
        self.by_rule = np.zeros((len(self.columns), len(RULES)), dtype=np.int64)
        self.gated = np.zeros(n, dtype=np.int64)
        self.q_gated = np.zeros(n, dtype=bool)  # this tick
        self.restart = False
        self._sensor_joint = np.asarray(robot.sensor_joint_index, dtype=np.int64)
        self._reset_ticks = max(1, math.ceil(RESET_AFTER_S / self.Ts))
        self._n, self._k = n, k
        self.out = Measurement(0.0, np.zeros(n), np.zeros(n), np.zeros((k, 3)), np.zeros(n))
        lim = self.limits
        # the per-joint limits as rows of one array, in _gate_tick's order (one argument)
        rows = (lim.q_lower, lim.q_upper, lim.theta_lower, lim.theta_upper, lim.speed * self.Ts)
        self._bounds = np.vstack((*rows, lim.q_slack, lim.theta_slack, lim.K, lim.torque))
        self._last = np.full((2, n), np.nan)  # last accepted q, theta
        self._since = np.zeros((2, n))  # ticks since then
        self._run = np.zeros((2, n), dtype=np.int64)  # consecutive gated ticks
        # the glitch rule: the last four accepted q (newest first) and how many accepted
        # samples in a row came at consecutive ticks
        self._hist = np.full((4, n), np.nan)
        self._consecutive = np.zeros(n, dtype=np.int64)
        # the same for θ, and the motor model's inputs: the commanded motor torque over each
        # of the last five ticks (row 0: over the tick before this one; NaN: not told,
        # :meth:`command`) and Ts²/(2 J_m)
        self._theta_hist = np.full((4, n), np.nan)
        self._theta_consecutive = np.zeros(n, dtype=np.int64)
        self._tau_m = np.full((5, n), np.nan)
        self._motor_gain = 0.5 * self.Ts**2 / robot.J_m
        self.theta_predicted = np.zeros(n, dtype=bool)  # this tick: θ is the model's
        self._psi = np.empty(6)  # the model's scratch (the per-tick path does not allocate)
        # the link rule's spring term (_spring_departure): off (zero) unless live
        self._spring_gain = (
            LINK_MODEL_MARGIN * self.Ts**2 * spring_gain(robot) if live else np.zeros((n, n))
        )
        self._deflection = np.full(n, np.nan)
        self._deflection_change = np.zeros((2, n))
        self._spring = np.zeros(n)
        self._acc_last = np.full((k, 3), np.nan)  # each accelerometer's last sample
        self._acc_repeats = np.zeros(k, dtype=np.int64)  # how often in a row it repeated

    def reset(self) -> None:
        """Forget the last accepted samples and the counts."""
        self.counts[:] = 0
        self.by_rule[:] = 0
        self._last[:] = np.nan
        self._since[:] = 0
        self._run[:] = 0
        self._hist[:] = np.nan
        self._consecutive[:] = 0
        self._theta_hist[:] = np.nan
        self._theta_consecutive[:] = 0
        self._tau_m[:] = np.nan
        self._acc_last[:] = np.nan
        self._acc_repeats[:] = 0
        self._deflection[:] = np.nan
        self._deflection_change[:] = 0.0

    def apply(self, meas: Measurement) -> Measurement:
        """The measurement with impossible entries set to NaN (see the module's rules)."""
        out = self.out
        out.t = meas.t
        self.restart = _gate_tick(
            meas.q, meas.theta, meas.acc, meas.tau_ext_ref, out.q, out.theta, out.acc,
            out.tau_ext_ref, self._last, self._since, self._run, self._bounds, self.limits.acc,
            self._acc_stuck, self._acc_last, self._acc_repeats, self._sensor_joint,
            self._reset_ticks, self.counts, self.gated, self.q_gated, self._glitch,
            self._hist, self._consecutive, self._theta_glitch, self._theta_hist,
            self._theta_consecutive, self._tau_m, self._motor_gain, self.theta_predicted,
            self._psi, MOTOR_MODEL_MARGIN, self._spring_gain, self._deflection,
            self._deflection_change, self._spring, self.by_rule,
        )  # fmt: skip
        return out

    def command(self, tau_m: FloatArray) -> None:
        """The motor torque [N·m] (n,) commanded after this tick's :meth:`apply`, held over
        the next tick: the motor model's input for the θ glitch rule (module docstring).
        Without it (a caller that never tells) that rule is off. A NaN entry (a log's empty
        ``tau_m`` cell, a tick lost on the wire) is taken as the command before it held:
        what a device does over a tick without a new command (docs/rig.md)."""
        _hold_command(self._tau_m, np.asarray(tau_m, float))


@njit(cache=True, inline="always")
def _glitch_tick(i, x, since, glitch, hist, consecutive, spring):  # type: ignore[no-untyped-def]
    """Whether joint i's encoder sample x [rad] is a glitch (module docstring): at least
    glitch[i] + s(s+1)(s+2)/6 · spring[i] [rad] from the quadratic through the last three
    accepted samples hist[:3, i] (newest first), extrapolated to s = ``since`` (1 or 2) ticks
    after the newest; spring[i]: what the springs' torque changes move the link per tick
    beyond that quadratic (:func:`_spring_departure`; the factor is a constant jerk's growth
    of the quadratic's error from one tick ahead to s). Tested only when the last four
    accepted samples came at consecutive ticks (``consecutive[i]`` ≥ 4) and the newest lies
    within a third of the one-tick distance of the extrapolation through the three before it:
    a departure under that cannot put the extrapolation the whole distance off a good
    sample."""
    if consecutive[i] < 4 or since > 2.0:
        return False
    newest = 3.0 * hist[1, i] - 3.0 * hist[2, i] + hist[3, i]
    if abs(hist[0, i] - newest) >= (glitch[i] + spring[i]) / 3.0:
        return False
    s = since  # Lagrange weights of the points at 0, -1, -2 ticks, at s: (3, -3, 1) at s = 1
    predicted = (
        0.5 * (s + 1.0) * (s + 2.0) * hist[0, i]
        - s * (s + 2.0) * hist[1, i]
        + 0.5 * s * (s + 1.0) * hist[2, i]
    )
    return abs(x - predicted) >= glitch[i] + s * (s + 1.0) * (s + 2.0) / 6.0 * spring[i]


@njit(cache=True)
def _spring_departure(gain, change, out):  # type: ignore[no-untyped-def]
    """out[j] [rad]: how far the springs move link j per tick beyond the quadratic
    extrapolation, LINK_MODEL_MARGIN × Ts² Σ_i |M⁻¹|_ji K_i max|Δ(θ_i − q_i)| over the last
    two ticks (``gain`` (n, n): the margin × Ts² |M⁻¹| K, the inverse inertia's largest
    entries over the workspace; ``change`` (2, n): |Δ(θ − q)| [rad] of the last two ticks).
    The quadratic takes q̈ as steady over a tick; a spring's torque K (θ − q) changes it by
    M⁻¹ K Δ(θ − q) per tick, and that changes q's third difference by Ts² times as much."""
    n = gain.shape[0]
    for j in range(n):
        acc = 0.0
        for i in range(n):
            acc += gain[j, i] * max(change[0, i], change[1, i])
        out[j] = acc


@njit(cache=True)
def _hold_command(tau_m, new):  # type: ignore[no-untyped-def]
    """tau_m[0] = new, its NaN entries the command over the tick before (tau_m[1])."""
    for i in range(len(new)):
        tau_m[0, i] = new[i] if np.isfinite(new[i]) else tau_m[1, i]


@njit(cache=True, inline="always")
def _motor_psi(i, s, tau_m, motor_gain, psi):  # type: ignore[no-untyped-def]
    """The motor torque's part of θ at the ticks T-s-3 ... T (psi[0 ... s+3]) for a target
    tick T, ``s`` (1 or 2) ticks after the newest accepted sample: the double integral of
    τ_m / J_m, zero at the first two (a quadratic in time added to it changes no prediction).
    With τ_m held over each tick, θ's second difference is Ts² / (2 J_m) times the sum of
    the commands over the two ticks before. tau_m[m] is the command over [T-1-m, T-m).
    Returns False when a command it needs is unknown."""
    psi[0] = 0.0
    psi[1] = 0.0
    for u in range(2, s + 4):
        a, b = tau_m[s + 3 - u, i], tau_m[s + 4 - u, i]
        if not (np.isfinite(a) and np.isfinite(b)):
            return False
        psi[u] = 2.0 * psi[u - 1] - psi[u - 2] + motor_gain[i] * (a + b)
    return True


@njit(cache=True, inline="always")
def _theta_prediction(i, since, glitch, hist, consecutive, tau_m, motor_gain, psi, margin):  # type: ignore[no-untyped-def]
    """The motor model's prediction [rad] of joint i's θ ``since`` (1 or 2) ticks after the
    newest accepted sample (module docstring), or NaN when there is none: fewer than four
    accepted samples at consecutive ticks, a command unknown, the rule off (glitch[i] inf),
    or the newest sample itself ``glitch[i]``/3 or more off its own prediction, counted
    with ``margin`` times the model's correction there (as :func:`_theta_threshold` does).
    The part of θ that τ_m does not drive (spring, friction: smooth) is extrapolated as the
    link encoder is (:func:`_glitch_tick`), the commanded part integrated exactly; psi (6,)
    is left holding :func:`_motor_psi`'s values."""
    if not np.isfinite(glitch[i]) or consecutive[i] < 4 or since > 2.0:
        return np.nan
    s = int(since)
    if not _motor_psi(i, s, tau_m, motor_gain, psi):
        return np.nan
    r0, r1 = hist[0, i] - psi[3], hist[1, i] - psi[2]
    r2, r3 = hist[2, i] - psi[1], hist[3, i] - psi[0]
    # the newest sample's own departure, counted as the rule counts it (the model's
    # correction there added: a glitch believed under the model's error must not put the
    # prediction 3 × its size off the good samples after it)
    c = psi[3] - (3.0 * psi[2] - 3.0 * psi[1] + psi[0])
    if abs(r0 - (3.0 * r1 - 3.0 * r2 + r3)) + margin * abs(c) >= glitch[i] / 3.0:
        return np.nan
    f = float(s)
    return psi[s + 3] + (
        0.5 * (f + 1.0) * (f + 2.0) * r0 - f * (f + 2.0) * r1 + 0.5 * f * (f + 1.0) * r2
    )


@njit(cache=True, inline="always")
def _theta_threshold(i, since, glitch, psi, margin):  # type: ignore[no-untyped-def]
    """The θ glitch rule's distance [rad]: glitch[i] plus MOTOR_MODEL_MARGIN times the motor
    model's correction of the plain quadratic extrapolation (how much the prediction leans
    on J_m and on the command's timing; module docstring), psi: what
    :func:`_theta_prediction` left (only called where it gave a prediction); margin: that
    fraction."""
    s = int(since)
    f = float(s)
    quadratic = (
        0.5 * (f + 1.0) * (f + 2.0) * psi[3] - f * (f + 2.0) * psi[2]
        + 0.5 * f * (f + 1.0) * psi[1]
    )  # fmt: skip
    return glitch[i] + margin * abs(psi[s + 3] - quadratic)


@njit(cache=True)
def _gate_tick(  # type: ignore[no-untyped-def]
    q_in, theta_in, acc_in, ref_in, q, theta, acc, ref, last, since, run, bounds, acc_lim,
    acc_stuck, acc_last, acc_repeats, sensor_joint, reset_ticks, counts, gated, q_gated,
    glitch, hist, consecutive, theta_glitch, theta_hist, theta_consecutive, tau_m, motor_gain,
    theta_predicted, psi, model_margin, spring_gain, deflection, deflection_change, spring,
    by_rule,
):  # fmt: skip
    """One tick of :class:`InputGate` (compiled: it runs before every estimator step): the
    inputs (q_in, theta_in, acc_in, ref_in) copied into the gate's measurement (q, theta,
    acc, ref), impossible entries set to NaN there. Row 0 of last/since/run is q, row 1
    theta; bounds (9, n) holds q_lo, q_hi, θ_lo, θ_hi, the largest step per tick, q's and θ's
    slack, K and the torque limit. glitch (n,): the glitch rule's distance [rad] (inf: off);
    hist (4, n) and consecutive (n,) its memory (:func:`_glitch_tick`); theta_glitch,
    theta_hist, theta_consecutive the same for θ, with the motor model's inputs tau_m (5, n)
    and motor_gain (n,) (:func:`_theta_prediction`). A θ sample that is missing or gated is
    replaced by the model's prediction when there is one (theta_predicted set), else NaN.
    spring_gain (n, n), deflection (n,) (the last tick's θ − q, NaN: not known),
    deflection_change (2, n) and spring (n,), scratch: the link rule's spring term
    (:func:`_spring_departure`; a change not known holds the last one known). by_rule
    (columns, len(RULES)): the gated samples counted per column and per rule.
    Returns True when an encoder comes back after more than ``reset_ticks`` gated ticks."""
    q[:], theta[:], acc[:, :], ref[:] = q_in, theta_in, acc_in, ref_in
    _spring_departure(spring_gain, deflection_change, spring)
    q_lo, q_hi, t_lo, t_hi, step = bounds[0], bounds[1], bounds[2], bounds[3], bounds[4]
    q_slack, t_slack, K, torque = bounds[5], bounds[6], bounds[7], bounds[8]
    n = len(q)
    restart = False
    for i in range(n):
        gated[i] = 0
        q_gated[i] = False
        theta_predicted[i] = False
        for row in range(2):
            x = q[i] if row == 0 else theta[i]
            since[row, i] += 1.0
            predicted = np.nan
            if row == 1:
                predicted = _theta_prediction(
                    i, since[1, i], theta_glitch, theta_hist, theta_consecutive, tau_m,
                    motor_gain, psi, model_margin,
                )  # fmt: skip
            if not np.isfinite(x):
                if np.isfinite(predicted):  # a missing θ: predicted through
                    theta[i] = predicted
                    theta_predicted[i] = True
                continue
            lo, hi = (q_lo[i], q_hi[i]) if row == 0 else (t_lo[i], t_hi[i])
            slack = q_slack[i] if row == 0 else t_slack[i]
            bad = x < lo or x > hi
            why = _LIMITS
            if not bad and np.isfinite(last[row, i]):
                bad = abs(x - last[row, i]) > step[i] * since[row, i] + slack
                why = _SPEED
            if not bad and row == 0:
                bad = _glitch_tick(i, x, since[0, i], glitch, hist, consecutive, spring)
                why = _GLITCH
            if not bad and row == 1:
                # the spring torque against this tick's q, or against the last accepted one
                # widened by how far the link may have moved since (an encoder outage must
                # not gate θ, and with it restart the filters, while the arm moves)
                q_ref = q[i] if np.isfinite(q[i]) else last[0, i]
                moved = 0.0 if np.isfinite(q[i]) else K[i] * step[i] * since[0, i]
                bad = np.isfinite(q_ref) and abs(K[i] * (x - q_ref)) > torque[i] + moved
                why = _SPRING
            if not bad and row == 1 and np.isfinite(predicted):
                bad = abs(x - predicted) >= _theta_threshold(
                    i, since[1, i], theta_glitch, psi, model_margin
                )
                why = _THETA_GLITCH
            if bad:
                run[row, i] += 1
                counts[row * n + i] += 1
                by_rule[row * n + i, why] += 1
                gated[i] += 1
                if row == 0:
                    q[i] = np.nan
                    q_gated[i] = True
                elif np.isfinite(predicted):  # predicted through
                    theta[i] = predicted
                    theta_predicted[i] = True
                else:
                    theta[i] = np.nan
            else:
                if run[row, i] > reset_ticks:
                    restart = True
                run[row, i] = 0
                if row == 0:  # the glitch rule's history
                    hist[3, i], hist[2, i], hist[1, i] = hist[2, i], hist[1, i], hist[0, i]
                    hist[0, i] = x
                    consecutive[i] = consecutive[i] + 1 if since[0, i] == 1.0 else 1
                else:
                    t_h = theta_hist
                    t_h[3, i], t_h[2, i], t_h[1, i] = t_h[2, i], t_h[1, i], t_h[0, i]
                    t_h[0, i] = x
                    c = theta_consecutive
                    c[i] = c[i] + 1 if since[1, i] == 1.0 else 1
                last[row, i] = x
                since[row, i] = 0.0
    for i in range(n):  # the spring deflections this tick, for the link rule's next ticks
        d = theta[i] - q[i]
        deflection_change[1, i] = deflection_change[0, i]
        if np.isfinite(d) and np.isfinite(deflection[i]):
            deflection_change[0, i] = abs(d - deflection[i])
        deflection[i] = d
    for r in range(tau_m.shape[0] - 1, 0, -1):  # the command over this tick: not told yet
        tau_m[r] = tau_m[r - 1]
    tau_m[0] = np.nan
    for k in range(acc.shape[0]):
        hit = False
        for r in range(3):
            v = acc[k, r]
            if np.isfinite(v) and abs(v) > acc_lim[k]:  # non-finite: counted as rejected
                counts[2 * n + 3 * k + r] += 1
                by_rule[2 * n + 3 * k + r, _RANGE] += 1
                hit = True
        if not hit and np.isfinite(acc[k]).all():  # stuck: the same sample again and again
            same = True
            for r in range(3):
                same = same and acc[k, r] == acc_last[k, r]
            acc_repeats[k] = acc_repeats[k] + 1 if same else 0
            acc_last[k] = acc[k]
            if acc_stuck[k] > 0 and acc_repeats[k] >= acc_stuck[k]:
                for r in range(3):
                    counts[2 * n + 3 * k + r] += 1
                    by_rule[2 * n + 3 * k + r, _STUCK] += 1
                hit = True
        if hit:
            gated[sensor_joint[k]] += 1
            for r in range(3):
                acc[k, r] = np.nan
    return restart


@dataclass(frozen=True)
class ScreenReport:
    """Impossible samples of a whole log: count per column, and the first of each."""

    n_ticks: int
    counts: dict[str, int] = field(default_factory=dict)
    first: dict[str, tuple[int, float, str]] = field(default_factory=dict)  # tick, value, why

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def describe(self, log: SeaLog) -> str:
        """One line per column with gated samples: count, first tick (time, value, reason)."""
        lines = []
        for col, c in self.counts.items():
            k, v, why = self.first[col]
            lines.append(
                f"{col}: {c} impossible sample(s), the first at t = {float(log.t[k]):.4f} s "
                f"(line {k + 2}): {v:.6g} ({why})"
            )
        return "; ".join(lines)


def _steps(x: FloatArray, t: FloatArray, speed: FloatArray, slack: FloatArray) -> NDArray[np.bool_]:
    """Samples whose step from the previous one is faster than ``speed`` allows."""
    bad = np.zeros(x.shape, dtype=bool)
    with np.errstate(invalid="ignore", over="ignore"):
        bad[1:] = np.abs(np.diff(x, axis=0)) > speed * np.diff(t)[:, None] + slack
    return bad


def _stuck(a: FloatArray, after: int) -> NDArray[np.bool_]:
    """(N,) the samples of a sensor's readings a (N, 3) that repeat the previous finite
    sample ``after`` or more times in a row, as :class:`InputGate` gates them (0: none)."""
    out = np.zeros(len(a), dtype=bool)
    if after <= 0:
        return out
    ok = np.flatnonzero(np.isfinite(a).all(axis=1))
    if len(ok) < 2:
        return out
    same = np.zeros(len(ok), dtype=bool)
    same[1:] = (a[ok[1:]] == a[ok[:-1]]).all(axis=1)
    run = np.zeros(len(ok), dtype=np.int64)  # repeats in a row at each finite sample
    for i in range(1, len(ok)):
        run[i] = run[i - 1] + 1 if same[i] else 0
    out[ok[run >= after]] = True
    return out


def screen_log(robot: SeaRobot, log: SeaLog) -> ScreenReport:
    """Find the impossible samples of a log (the rules of the module docstring, vectorised,
    each step checked against the previous sample; tau_m included)."""
    lim = GateLimits.from_robot(robot)
    counts: dict[str, int] = {}
    first: dict[str, tuple[int, float, str]] = {}

    def note(
        group: str,
        names: tuple[str, ...],
        x: FloatArray,
        masks: list[tuple[NDArray[np.bool_], str]],
    ) -> None:
        for j, name in enumerate(names):
            col = f"{group}.{name}"
            hits = [(m[:, j], why) for m, why in masks]
            any_hit = np.logical_or.reduce([h for h, _ in hits])
            if any_hit.any():
                counts[col] = int(any_hit.sum())
                k = int(np.argmax(any_hit))
                why = next(w for h, w in hits if h[k])
                first[col] = (k, float(x[k, j]), why)

    t = log.t
    joints = log.joint_names
    q, theta = log.q, log.theta
    with np.errstate(invalid="ignore", over="ignore"):
        note("q", joints, q, [
            ((q < lim.q_lower) | (q > lim.q_upper), "far outside the URDF limits"),
            (_steps(q, t, lim.speed, lim.q_slack), "a step beyond the joint's speed limit"),
        ])  # fmt: skip
        spring = np.abs(lim.K * (theta - q)) > lim.torque
        note("theta", joints, theta, [
            ((theta < lim.theta_lower) | (theta > lim.theta_upper), "far outside the URDF limits"),
            (_steps(theta, t, lim.speed, lim.theta_slack), "a step beyond the joint's speed limit"),
            (spring, f"a spring torque beyond {TORQUE_FACTOR:g} × torque_limit"),
        ])  # fmt: skip
        note("tau_m", joints, log.tau_m, [
            (np.abs(log.tau_m) > lim.torque, f"beyond {TORQUE_FACTOR:g} × torque_limit"),
        ])  # fmt: skip
        for s, sensor in enumerate(log.sensor_names):
            a = log.acc[:, s, :]
            stuck = np.repeat(_stuck(a, int(lim.acc_stuck[s]))[:, None], 3, axis=1)
            note("acc", tuple(f"{sensor}.{ax}" for ax in AXES), a, [
                (np.abs(a) > lim.acc[s], f"beyond {ACC_FACTOR:g} × the sensor's range"),
                (stuck, f"stuck: the same sample repeated {lim.acc_stuck[s]} times in a row"),
            ])  # fmt: skip
    return ScreenReport(log.n_ticks, counts, first)


def require_possible(robot: SeaRobot, log: SeaLog, what: str) -> None:
    """Raise InputError naming each column with impossible samples (for tools that need
    every tick: identification, calibration)."""
    report = screen_log(robot, log)
    if report.total:
        raise InputError(
            f"{what}: the log holds samples the robot cannot produce (docs/log-format.md, "
            f"Gating): {report.describe(log)}. Repair or cut them out (`estimate` gates "
            "them and predicts through)"
        )
