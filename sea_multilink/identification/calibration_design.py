"""A whole-arm calibration excitation designed for information (``calibration-arm``).

The path is a sequence of rest-to-rest minimum-jerk moves
(:class:`~sea_multilink.motion.trajectory.MinJerkPath`) from the home pose back to it, every
move as fast as the limits allow: its duration T = max(T_min, 15/8 |Δq_j| / v_max_j,
√(10/√3 |Δq_j| / a_max_j)) over the joints (the peaks of a minimum-jerk move's speed and
acceleration), the poses within ±``amplitude`` of home and ``margin`` inside the joint limits,
and the motor torque the move needs (link side by Pinocchio's RNEA, plus J_m q̈ + f_v q̇ +
f_c sign q̇) within ``torque_fraction`` of each joint's ``torque_limit``.

Which poses: a seeded greedy search. At each move, ``n_candidates`` random poses are scored by
the information the path so far plus that move would give every accelerometer's calibration,
and the best whose move from the previous pose and whose move from it back home (straight
lines in joint space, as a minimum-jerk move is) are clear of self-collision and the floor
(:meth:`~sea_multilink.motion.collisions.CollisionChecker.first_on_segment`, checked in score
order) is taken: the path is clear by construction. The information is that of the
calibration's own fit (:mod:`.accel_calibration`): per sensor, H = Σ J_sᵀ J_s over the planned
states (q, q̇, q̈ of the path itself, no simulation), J_s the data Jacobian at the config's
(nominal) mount in prior standard deviations
(:meth:`~.accel_calibration.MountParameters.jacobian` of the model terms of
:func:`~sea_multilink.sensors.accel_model.affine_in_mount`), divided by the residual's
unit (:func:`~.accel_calibration.residual_unit`), each design sample counting for the log
ticks it stands for. The predicted posterior standard errors are √diag((H + I)⁻¹) times the
prior's. The score is, per sensor, the worst of them against its target (0.5 mm, 0.05°,
0.002 m/s²) over the sensor's determinable parameters (E-optimal on the target-scaled
covariance; a soft maximum, the 8-norm, so that the others count too), summed over the
sensors as logarithms (each sensor's improvement counted relatively, so that a sensor that
cannot reach its target in the time does not take all the motion), at the information rate
of the path so far (scaled to the whole duration, so a move is not preferred for being
long). The determinable parameters are those a rich motion determines: the structurally
unobservable ones (θ_S and d_S about a base axis fixed in space) are left out of the score,
decided on the information of all first-move candidates together.

The sensors' own low-pass filters and the calibration's 10 Hz zero-phase filter are left out
of the prediction (the planned motion is slower than both); tests/test_calibration_design.py
checks the predicted standard errors against the fit's on a simulated run (within 25 %).

Why greedy and not a smooth optimiser: the information is additive over moves and each move's
duration follows from its pose, so a candidate search over the next pose is exact, cheap and
deterministic; the score's maximum over parameters is not smooth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.config import DhMount
from sea_multilink.errors import IdentificationError
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.identification.accel_calibration import MountParameters, residual_unit
from sea_multilink.motion.collisions import checker_for
from sea_multilink.motion.scenario import home_pose
from sea_multilink.motion.trajectory import MinJerkPath
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, affine_in_mount

FloatArray = NDArray[np.float64]

#: Rounds of candidates in which every move collides before the path returns home early.
MAX_REJECTED_ROUNDS = 5
#: peaks of a minimum-jerk move's s'(τ) and s''(τ) (s = 10τ³ - 15τ⁴ + 6τ⁵)
PEAK_SPEED = 15.0 / 8.0
PEAK_ACCEL = 10.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class PathLimits:
    """What a designed path keeps within, per joint (n,): the pose box [lo, hi] [rad], the
    speed v_max [rad/s] and acceleration a_max [rad/s²] caps, the motor torque limit
    tau_max [N·m] (``torque_fraction`` of the config's ``torque_limit``)."""

    lo: FloatArray
    hi: FloatArray
    v_max: FloatArray
    a_max: FloatArray
    tau_max: FloatArray

    @classmethod
    def of(
        cls,
        robot: SeaRobot,
        q_home: FloatArray,
        *,
        amplitude: float,
        margin: float = 0.05,
        v_max: float | None = None,
        a_max: float | None = None,
        torque_fraction: float = 0.8,
    ) -> PathLimits:
        """Poses within ±amplitude [rad] of ``q_home`` and ``margin`` [rad] inside the URDF
        limits; v_max, a_max default to the config's ``identification.excitation`` caps
        (the URDF's velocity limit where it is lower)."""
        exc = robot.config.identification.excitation
        v = exc.v_max if v_max is None else v_max
        a = exc.a_max if a_max is None else a_max
        vel = np.asarray(robot.model.velocityLimit, float)
        v_arr = np.where(vel > 0, np.minimum(vel, v), v)
        lo = np.maximum(robot.q_lower + margin, q_home - amplitude)
        hi = np.minimum(robot.q_upper - margin, q_home + amplitude)
        if np.any(hi < q_home) or np.any(lo > q_home):
            bad = [robot.joint_names[i] for i in np.nonzero((hi < q_home) | (lo > q_home))[0]]
            raise IdentificationError(
                f"home pose {q_home.tolist()} is within {margin} rad of the limits of {bad}: "
                "no room for a calibration path"
            )
        return cls(lo, hi, v_arr, np.full(robot.n, a), torque_fraction * robot.torque_limit)

    def move_time(self, qa: FloatArray, qb: FloatArray, t_min: float) -> float:
        """The shortest rest-to-rest minimum-jerk move from qa to qb within v_max, a_max [s]."""
        d = np.abs(qb - qa)
        return float(
            max(
                t_min,
                np.max(PEAK_SPEED * d / self.v_max),
                np.max(np.sqrt(PEAK_ACCEL * d / self.a_max)),
            )
        )


class CalibrationInformation:
    """The calibration information of planned motion, per accelerometer (its fit's
    parameters: the config's mount form, as ``calibrate --mode auto``).

    Args:
        robot: kinematics, sensors and their specs, the prior mounts (the config's).
        q_ref: pose at which the residual's unit is evaluated [rad] (home).
        dt: design sample period [s]: each sample counts for dt / Ts log ticks.
    """

    def __init__(self, robot: SeaRobot, q_ref: FloatArray, dt: float = 0.02):
        self.robot, self.dt = robot, dt
        self.geom = SensorGeometry.from_robot(robot)
        self.prop = OffsetPropagator(robot, self.geom, "model")
        self.params = [
            MountParameters.of(robot, k, "dh" if isinstance(acc.mount, DhMount) else "pose")
            for k, acc in enumerate(robot.config.accelerometers)
        ]
        self.M = [p.parametrisation_jacobian(p.x_prior) for p in self.params]
        Ts = robot.config.Ts
        self.weight = [
            (dt / Ts) / residual_unit(robot, k, Ts, q_ref) ** 2 for k in range(len(self.params))
        ]

    def of_states(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> list[FloatArray]:
        """H (p, p) per sensor, in prior standard deviations, of the samples q, q̇, q̈ (m, n)."""
        X = np.stack([q, dq, ddq], axis=2)
        m, n = len(q), self.robot.n
        wP, dwP, aP = np.empty((m, n, 3)), np.empty((m, n, 3)), np.empty((m, n, 3))
        for i in range(m):
            self.prop.update_from_states(X[i], None)
            wP[i], dwP[i], aP[i] = self.prop.w_P, self.prop.dw_P, self.prop.a_P
        out = []
        for k, par in enumerate(self.params):
            A, L = affine_in_mount(int(self.geom.joint[k]), self.geom.axis[k], X, wP, dwP, aP)
            J = par.jacobian(A, L, par.x_prior, self.M[k]).reshape(3 * m, len(par.names))
            out.append(self.weight[k] * (J.T @ J))
        return out

    def of_path(self, path: MinJerkPath, t0: float, t1: float) -> list[FloatArray]:
        """H per sensor of the path's samples in [t0, t1) [s]."""
        t = np.arange(t0, t1, self.dt)
        return self.of_states(*path.states(t))

    def ratios(self, H: list[FloatArray]) -> list[FloatArray]:
        """Predicted posterior standard error / target per parameter, per sensor."""
        return [
            np.sqrt(np.diag(np.linalg.inv(h + np.eye(len(h))))) * p.scale / p.target
            for h, p in zip(H, self.params, strict=True)
        ]

    def determinable(self, H: list[FloatArray], rank_tol: float = 1e-6) -> list[NDArray[np.bool_]]:
        """Per sensor, the parameters with under 1 % of their squared weight in a direction
        whose singular value (√ of H's eigenvalue) is below ``rank_tol`` of the largest: the
        calibration's own rule for structural observability."""
        out = []
        for h in H:
            w, V = np.linalg.eigh(h)
            sv = np.sqrt(np.maximum(w, 0.0))
            null = sv < rank_tol * sv.max()
            out.append(np.sum(V[:, null] ** 2, axis=1) <= 0.01)
        return out


@dataclass(frozen=True)
class CalibrationDesign:
    """A designed calibration path and what it is predicted to give.

    Attributes:
        path: the minimum-jerk path (via points at rest). duration [s]: of the scenario
            (the path plus a hold at the end). limits: what it keeps within.
        sensors: names. names: per sensor, its parameters. ratios: per sensor, the
            predicted standard error / target of each parameter (the fit on planned states,
            without noise beyond the spec's). determinable: per sensor, which parameters a
            rich motion determines (the rest are structurally unobservable). worst: the
            largest ratio over the determinable ones.
    """

    path: MinJerkPath
    duration: float
    limits: PathLimits
    sensors: tuple[str, ...]
    names: tuple[tuple[str, ...], ...]
    ratios: tuple[FloatArray, ...]
    determinable: tuple[NDArray[np.bool_], ...]
    worst: float


def _score(ratios: list[FloatArray], mask: list[NDArray[np.bool_]]) -> float:
    """Σ over sensors of log(soft maximum (8-norm) of the sensor's target-scaled standard
    errors over its determinable parameters): the worst-determined parameter of every
    sensor, each sensor's improvement counted relatively (so a sensor that cannot reach its
    target in the time does not take all the motion)."""
    return float(
        sum(
            math.log(float(np.sum(x[m] ** 8)) ** 0.125)
            for x, m in zip(ratios, mask, strict=True)
            if m.any()
        )
    )


def _worst(ratios: list[FloatArray], mask: list[NDArray[np.bool_]]) -> float:
    r = np.concatenate([x[m] for x, m in zip(ratios, mask, strict=True)])
    return float(r.max()) if r.size else 0.0


def _torque_ok(robot: SeaRobot, data: pin.Data, path: MinJerkPath, t: FloatArray,
               tau_max: FloatArray) -> bool:  # fmt: skip
    """Whether the motor torque the path needs at the times t [s] (link side by RNEA, plus
    J_m q̈ + f_v q̇ + f_c sign q̇) stays within tau_max [N·m] on every joint."""
    q, dq, ddq = path.states(t)
    tau = np.array([pin.rnea(robot.model, data, q[i], dq[i], ddq[i]) for i in range(len(t))])
    tau_m = tau + robot.J_m * ddq + robot.f_v * dq + robot.f_c * np.sign(dq)
    return bool(np.all(np.abs(tau_m) <= tau_max))


def evaluate_path(
    robot: SeaRobot, path: MinJerkPath, t1: float, *, t0: float = 0.0, dt: float = 0.02
) -> tuple[list[FloatArray], list[NDArray[np.bool_]]]:
    """Predicted standard error / target per parameter and the determinable mask, per sensor,
    of a path's samples in [t0, t1) [s] (its planned states, the config's mounts)."""
    info = CalibrationInformation(robot, home_pose(robot), dt)
    H = info.of_path(path, t0, t1)
    return info.ratios(H), info.determinable(H)


def design_calibration_path(
    robot: SeaRobot,
    *,
    duration: float = 16.0,
    amplitude: float = 0.8,
    seed: int = 0,
    n_candidates: int = 40,
    t_min: float = 0.4,
    hold: float = 0.5,
    dt: float = 0.02,
    v_max: float | None = None,
    a_max: float | None = None,
    torque_fraction: float = 0.8,
) -> CalibrationDesign:
    """Design the whole-arm calibration path (see the module docstring).

    Args:
        duration: the scenario's length [s] (``--duration``): a hold of ``hold`` [s] at home,
            the moves, the return home, a hold of ``hold``.
        amplitude: poses within ±amplitude [rad] of home (and the joint limits' margin).
        seed: seeds the candidate poses (deterministic). n_candidates: poses tried per move.
        t_min: the shortest move [s]. dt: design sample period [s].
        v_max, a_max, torque_fraction: limits (:class:`PathLimits`; v_max and a_max default
            to the config's ``identification.excitation`` caps).

    Raises:
        IdentificationError: a duration too short for one move out and back, or no pose
            room around home.
    """
    q_home = home_pose(robot)
    lim = PathLimits.of(
        robot, q_home, amplitude=amplitude, v_max=v_max, a_max=a_max,
        torque_fraction=torque_fraction,
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    info = CalibrationInformation(robot, q_home, dt)
    data = robot.new_data()
    end = duration - hold  # the last move must be back home by then
    times, points = [0.0, hold], [q_home.copy(), q_home.copy()]
    H = [np.zeros((len(p.names),) * 2) for p in info.params]
    mask: list[NDArray[np.bool_]] | None = None
    checker = checker_for(robot, q_home)
    rejected = 0  # rounds in which every candidate's move collided
    while True:
        t, q = times[-1], points[-1]
        cand = rng.uniform(lim.lo, lim.hi, (n_candidates, robot.n))
        scored = []
        for c in cand:
            T = lim.move_time(q, c, t_min)
            if t + T + lim.move_time(c, q_home, t_min) > end:
                continue
            seg = MinJerkPath(np.array([0.0, T]), np.array([q, c]))
            ts = np.arange(0.0, T, dt)
            back = MinJerkPath(
                np.array([0.0, lim.move_time(c, q_home, t_min)]), np.array([c, q_home])
            )
            if not (
                _torque_ok(robot, data, seg, ts, lim.tau_max)
                and _torque_ok(robot, data, back, np.arange(0.0, back.duration, dt), lim.tau_max)
            ):
                continue
            scored.append((c, T, info.of_states(*seg.states(ts))))
        if not scored:
            break
        if mask is None:  # what a rich motion determines: all first-move candidates together
            mask = info.determinable(
                [np.sum([h[k] for _, _, h in scored], axis=0) for k in range(len(H))]
            )
        ranked = []
        for c, T, h in scored:
            rate = (end - hold) / (t - hold + T)
            s = _score(info.ratios([rate * (a + b) for a, b in zip(H, h, strict=True)]), mask)
            ranked.append((s, c, T, h))
        ranked.sort(key=lambda r: r[0])
        # the best candidate whose move there and whose move home from there (the path may
        # end at it) are clear of collisions; checked in score order (a pose check costs
        # 0.1-1 ms: checking every candidate's moves would cost seconds per move)
        best = next(
            (
                r
                for r in ranked
                if checker.first_on_segment(q, r[1]) is None
                and checker.first_on_segment(r[1], q_home) is None
            ),
            None,
        )
        if best is None:
            rejected += 1
            if rejected > MAX_REJECTED_ROUNDS:
                break
            continue
        _, c, T, h = best
        H = [a + b for a, b in zip(H, h, strict=True)]
        times.append(t + T)
        points.append(c)
    t, q = times[-1], points[-1]
    if len(points) == 2 and rejected:
        raise IdentificationError(
            f"calibration path: every move of {MAX_REJECTED_ROUNDS + 1} x {n_candidates} "
            f"candidate poses within ±{amplitude:g} rad of home collides "
            f"({checker.describe()}); try a smaller amplitude or another home pose"
        )
    if len(points) == 2:
        raise IdentificationError(
            f"calibration path of {duration:g} s: too short for one move out and back "
            f"(at least {2 * t_min + 2 * hold:g} s)"
        )
    T = lim.move_time(q, q_home, t_min)
    times.append(t + T)
    points.append(q_home.copy())
    path = MinJerkPath(np.array(times), np.array(points))
    total = max(duration, times[-1] + hold)
    H = info.of_path(path, 0.0, total)
    ratios = info.ratios(H)
    assert mask is not None
    return CalibrationDesign(
        path=path,
        duration=total,
        limits=lim,
        sensors=tuple(robot.sensor_names),
        names=tuple(p.names for p in info.params),
        ratios=tuple(ratios),
        determinable=tuple(mask),
        worst=_worst(ratios, mask),
    )
