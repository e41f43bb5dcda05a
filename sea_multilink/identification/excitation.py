"""Excitation trajectories: finite Fourier series per joint whose coefficients minimise the
condition number of the stacked link-side regressor, under joint limits.

    q_j(t) = q0_j + Σ_l [a_jl / ω_l sin(ω_l t) - b_jl / ω_l cos(ω_l t)] + const,  ω_l = 2π f0 l

(:class:`~sea_multilink.motion.trajectory.FourierTrajectory`, with a cosine start/stop
window so it starts and ends at rest.) The objective is log cond of the column-scaled
regressor at ``n_points`` instants of one period: the paper's Eq. 6 regressor
[q̈, sin q, -cos q, q̇] for one joint, the base-parameter regressor (:mod:`.link_dynamics`)
for an arm. Limits are met by construction: every candidate's coefficients of joint j are
scaled by s_j <= 1 so that |q - q0| <= the position span (URDF limits, minus a margin),
|q̇| <= v_max (the URDF velocity limit or the given one) and |q̈| <= a_max; the windowed
trajectory is checked on a 1 ms grid and scaled down once more if its ramps exceed them.
Optimiser: ``scipy.optimize.minimize`` (L-BFGS-B, numerical gradient) from a seeded random
start. The optimised path is then made clear of self-collision and the floor: moved to a
clear centre, optimised again about it and kept if better conditioned
(:mod:`sea_multilink.motion.clear_fourier`; docs/identification.md, "Collisions").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from sea_multilink.errors import IdentificationError
from sea_multilink.identification.link_dynamics import (
    BaseParameters,
    base_parameters,
    rig_regressor,
    stacked_regressor,
)
from sea_multilink.identification.states import noise_gain
from sea_multilink.io_utils import atomic_write_text
from sea_multilink.motion.clear_fourier import clear_fourier
from sea_multilink.motion.collisions import checker_for
from sea_multilink.motion.scenario import Scenario, home_pose, pose_with_room
from sea_multilink.motion.trajectory import FourierTrajectory
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Limits:
    """Per-joint limits: span of |q - q0| [rad], v_max [rad/s], a_max [rad/s²], (n,) each."""

    span: FloatArray
    v_max: FloatArray
    a_max: FloatArray


def joint_limits(
    robot: SeaRobot,
    q0: FloatArray,
    *,
    v_max: float = 2.0,
    a_max: float = 10.0,
    margin: float = 0.1,
    max_span: float = 1.5,
) -> Limits:
    """Limits from the URDF (position, velocity) and the given caps."""
    span = np.minimum(robot.q_upper - q0, q0 - robot.q_lower) - margin
    span = np.minimum(span, max_span)
    if np.any(span <= 0):
        bad = [robot.joint_names[i] for i in np.nonzero(span <= 0)[0]]
        raise IdentificationError(
            f"joints {bad} have no room to move around q0 = {q0.tolist()} within their limits"
        )
    vel = np.asarray(robot.model.velocityLimit, float)
    vel = np.where(vel > 0, np.minimum(vel, v_max), v_max)
    return Limits(span, vel, np.full(robot.n, a_max))


@dataclass(frozen=True)
class Excitation:
    """An excitation trajectory and what it was optimised for.

    Attributes:
        q0 [rad] (n,); a, b [rad/s] (n, L); f0 [Hz]; ramp, duration [s];
        cond: condition number reached; cond_start: at the random start; joint_names.
    """

    q0: FloatArray
    a: FloatArray
    b: FloatArray
    f0: float
    ramp: float
    duration: float
    cond: float
    cond_start: float
    joint_names: tuple[str, ...]
    collisions: str = ""  # what was changed to clear collisions ("" if nothing)
    clear: bool = True  # False: no clear excitation was found (the commands' check says so)

    def trajectory(self) -> FourierTrajectory:
        return FourierTrajectory(self.q0, self.a, self.b, self.f0, self.ramp, self.duration)

    def scenario(self) -> Scenario:
        """The trajectory as a simulator scenario (contact-free)."""
        return Scenario(
            "excitation",
            self.trajectory(),
            self.q0,
            self.duration,
            contacts=False,
            info={"cond": self.cond, "f0": self.f0, "collisions": self.collisions},
        )

    def sample(self, Ts: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """t, q_d, q̇_d, q̈_d on a grid of Ts [s] (derivatives by central differences)."""
        t = np.arange(0.0, self.duration + 0.5 * Ts, Ts)
        traj = self.trajectory()
        q = np.array([traj(x) for x in t])
        dq = np.gradient(q, Ts, axis=0)
        return t, q, dq, np.gradient(dq, Ts, axis=0)

    def write_csv(self, path: str | Path, Ts: float) -> Path:
        """CSV a real rig can follow: t, q_d.<joint>, dq_d.<joint>, ddq_d.<joint> [SI]."""
        t, q, dq, ddq = self.sample(Ts)
        cols = ["t"] + [f"{g}.{j}" for g in ("q_d", "dq_d", "ddq_d") for j in self.joint_names]
        data = np.column_stack([t, q, dq, ddq])
        lines = [",".join(cols)] + [",".join(repr(float(v)) for v in row) for row in data]
        atomic_write_text(path, "\n".join(lines) + "\n")
        return Path(path)


def _series(
    a: FloatArray, b: FloatArray, w: FloatArray, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """q - q0 (without the constant), q̇, q̈ of the un-windowed series at times t, (T, n)."""
    wt = np.outer(t, w)  # (T, L)
    s, c = np.sin(wt), np.cos(wt)
    q = s @ (a / w).T - c @ (b / w).T
    dq = c @ a.T + s @ b.T
    ddq = -s @ (a * w).T + c @ (b * w).T
    return q, dq, ddq


def _scale(a: FloatArray, b: FloatArray, w: FloatArray, t: FloatArray, lim: Limits) -> FloatArray:
    q, dq, ddq = _series(a, b, w, t)
    q = q - 0.5 * (q.max(axis=0) + q.min(axis=0))  # centred: the window adds the constant
    amp = np.maximum(np.abs(q).max(axis=0), 1e-12)
    vel = np.maximum(np.abs(dq).max(axis=0), 1e-12)
    acc = np.maximum(np.abs(ddq).max(axis=0), 1e-12)
    return np.asarray(np.minimum.reduce([lim.span / amp, lim.v_max / vel, lim.a_max / acc]))


def excitation_cond(
    robot: SeaRobot, q: FloatArray, dq: FloatArray, ddq: FloatArray, base: BaseParameters | None
) -> float:
    """Condition number of the column-scaled link-side regressor at the given states."""
    if robot.n == 1:
        Y = rig_regressor(q[:, 0], dq[:, 0], ddq[:, 0])
    else:
        assert base is not None
        Y = base.columns(stacked_regressor(robot, q, dq, ddq))
    norms = np.linalg.norm(Y, axis=0)
    if np.any(norms == 0):
        return float("inf")
    s = np.linalg.svd(Y / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def optimize_excitation(
    robot: SeaRobot,
    *,
    harmonics: int | None = None,
    f0: float | None = None,
    duration: float | None = None,
    ramp: float = 1.0,
    v_max: float | None = None,
    a_max: float | None = None,
    n_points: int = 80,
    maxiter: int = 40,
    seed: int = 0,
    q0: FloatArray | None = None,
    recentre: bool = True,
) -> Excitation:
    """Optimise Fourier coefficients for the regressor's condition number (module docstring).

    Args:
        harmonics: L. f0: base frequency [Hz] (period 1/f0). duration: [s] (default one
            period plus the two ramps). v_max [rad/s], a_max [rad/s²]: caps. None: the
            robot config's ``identification.excitation`` (defaults 5, 0.1 Hz, 2 rad/s,
            10 rad/s²).
        n_points: instants of the period the regressor is evaluated at.
        q0: the centre [rad] (n,); None: the home pose, moved inside the limits where a
            joint has too little room to swing (:func:`.scenario.pose_with_room`).
        recentre: an optimised excitation whose path collides is moved to a clear centre
            (:func:`~sea_multilink.motion.clear_fourier.clear_fourier`, the best condition
            number of the first clear ones); with ``recentre`` its coefficients are then
            optimised again about that centre and the result kept if it is clear and better
            conditioned.
    """
    defaults = robot.config.identification.excitation
    harmonics = defaults.harmonics if harmonics is None else harmonics
    f0 = defaults.f0 if f0 is None else f0
    v_max = defaults.v_max if v_max is None else v_max
    a_max = defaults.a_max if a_max is None else a_max
    n = robot.n
    q0 = pose_with_room(robot, home_pose(robot)) if q0 is None else np.asarray(q0, float)
    lim = joint_limits(robot, q0, v_max=v_max, a_max=a_max)
    duration = 1.0 / f0 + 2 * ramp if duration is None else float(duration)
    w = np.asarray(2 * math.pi * f0 * np.arange(1, harmonics + 1), dtype=np.float64)
    t = np.linspace(0.0, 1.0 / f0, n_points, endpoint=False)
    base = base_parameters(robot) if n > 1 else None
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, 2 * n * harmonics)

    def coeffs(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        a = x[: n * harmonics].reshape(n, harmonics)
        b = x[n * harmonics :].reshape(n, harmonics)
        s = _scale(a, b, w, t, lim)
        return a * s[:, None], b * s[:, None]

    def cost(x: FloatArray) -> float:
        a, b = coeffs(x)
        q_, dq_, ddq_ = _series(a, b, w, t)
        c = excitation_cond(robot, q0 + q_, dq_, ddq_, base)
        return math.log(c) if math.isfinite(c) else 1e3

    c_start = math.exp(cost(x0))
    # One BLAS thread for the optimiser: its cost is the SVD of a small regressor (560 x 50 on
    # the Panda), which OpenBLAS splits over every core; on a shared, loaded 2-core machine the
    # threads' contention made a call 0.14-0.28 s against 7.7 ms on one (the same condition
    # numbers, bit for bit; docs/identification.md, "Collisions")
    with threadpool_limits(limits=1, user_api="blas"):
        res = minimize(cost, x0, method="L-BFGS-B", options={"maxiter": maxiter})
    x = res.x if res.fun <= cost(x0) else x0
    a, b = coeffs(x)
    exc = Excitation(q0, a, b, f0, ramp, duration, math.exp(cost(x)), c_start, robot.joint_names)
    # the window's ramps: check on a 1 ms grid, scale down where a limit is exceeded
    _, q, dq, ddq = exc.sample(1e-3)
    over = np.maximum.reduce(
        [
            np.abs(q - q0).max(axis=0) / lim.span,
            np.abs(dq).max(axis=0) / lim.v_max,
            np.abs(ddq).max(axis=0) / lim.a_max,
        ]
    )
    s = np.where(over > 1.0, 0.999 / over, 1.0)
    if np.any(s < 1.0):
        exc = Excitation(
            q0, a * s[:, None], b * s[:, None], f0, ramp, duration, exc.cond, c_start,
            robot.joint_names,
        )  # fmt: skip

    def cond_of(traj: FourierTrajectory) -> float:
        q_, dq_, ddq_ = _series(traj.a, traj.b, w, t)
        return excitation_cond(robot, traj.q0 + q_, dq_, ddq_, base)

    clear = clear_fourier(
        robot, checker_for(robot, home_pose(robot)), exc.trajectory(), seed=seed, score=cond_of
    )
    if not clear.note:
        return exc
    # moved (and scaled): the condition number at the new centre
    traj = clear.trajectory
    c = cond_of(traj)
    moved = Excitation(
        traj.q0, traj.a, traj.b, f0, ramp, duration, c, c_start, robot.joint_names,
        f"{clear.note} (condition number {exc.cond:.3g} -> {c:.3g})", clear.clear,
    )  # fmt: skip
    if not (recentre and clear.clear):
        return moved
    # the coefficients were optimised for the old centre: optimised again at the new one
    # (and cleared again), kept if clear and better conditioned
    try:
        again = optimize_excitation(
            robot, harmonics=harmonics, f0=f0, duration=duration, ramp=ramp, v_max=v_max,
            a_max=a_max, n_points=n_points, maxiter=maxiter, seed=seed, q0=traj.q0,
            recentre=False,
        )  # fmt: skip
    except IdentificationError:  # no room around the new centre
        return moved
    if not (again.clear and again.cond < moved.cond):
        return moved
    note = (
        f"{clear.note}, optimised again there (condition number {exc.cond:.3g} -> {again.cond:.3g})"
    )
    if again.collisions:
        note += f"; then {again.collisions}"
    return Excitation(
        again.q0, again.a, again.b, f0, ramp, duration, again.cond, c_start, robot.joint_names,
        note, True,
    )  # fmt: skip


#: The motor side's residual beyond the current noise, as a share of f_c: the filtered
#: Coulomb step at the reversals (measured on the user's iiwa14, 12 s optimised excitation:
#: the motor fit's residual RMS was 1-5 % of f_c on its seven joints; docs/identification.md).
FRICTION_RESIDUAL = 0.03
#: The largest standard error / value identify accepts for a motor parameter (lsq's rule).
MAX_PARAM_REL_SE = 0.25


def motor_side_outlook(
    robot: SeaRobot,
    exc: Excitation,
    *,
    cutoff: float = 10.0,
    min_speed: float = 0.05,
    a_max: float | None = None,
) -> list[str]:
    """What the planned motion lets identify determine on each joint's motor side (Eq. 7):
    the standard errors of (J_m, f_v, f_c) predicted from the planned q̈, q̇, sign q̇ (the
    motor follows the link within the spring's deflection), the samples slower than
    ``min_speed`` left out as identify does, a residual of the motor torque noise through the
    ``cutoff`` filter plus :data:`FRICTION_RESIDUAL` f_c, one independent sample per
    1/(2 cutoff Ts). Returns one line per joint whose predicted standard error of a parameter
    exceeds :data:`MAX_PARAM_REL_SE` of the config's value (identify would leave it out),
    with the torque the term carries, the q̈ (or q̇) RMS that would determine it and whether
    the acceleration cap ``a_max`` [rad/s²] (default: the config's) allows it."""
    Ts = robot.config.Ts
    a_cap = robot.config.identification.excitation.a_max if a_max is None else a_max
    _, _, dq, ddq = exc.sample(Ts)
    per_independent = 1.0 / (2.0 * cutoff * Ts)
    out = []
    for j, name in enumerate(robot.joint_names):
        fast = np.abs(dq[:, j]) >= min_speed
        psi = np.column_stack([ddq[fast, j], dq[fast, j], np.sign(dq[fast, j])])
        value = np.array([robot.J_m[j], robot.f_v[j], robot.f_c[j]])
        sigma = math.hypot(
            robot.config.joints[j].motor_torque_noise * noise_gain(Ts, cutoff),
            FRICTION_RESIDUAL * robot.f_c[j],
        )
        if len(psi) <= 3:
            out.append(f"'{name}' motor side: the motion never moves the joint faster than "
                       f"{min_speed:g} rad/s: J_m, f_v, f_c cannot be identified")  # fmt: skip
            continue
        cov = np.linalg.pinv(psi.T @ psi) * sigma**2 * per_independent
        rel = np.sqrt(np.maximum(np.diag(cov), 0.0)) / np.where(value > 0, value, np.nan)
        rms = np.sqrt(np.mean(psi[:, :2] ** 2, axis=0))  # q̈, q̇ RMS over the samples used
        parts = []
        for i, (p, unit, col) in enumerate((("J_m", "rad/s²", 0), ("f_v", "rad/s", 1))):
            if not rel[i] > MAX_PARAM_REL_SE:
                continue
            need = rms[col] * rel[i] / MAX_PARAM_REL_SE  # the standard error ∝ 1 / RMS
            term = value[i] * rms[col]
            txt = (
                f"{p} = {value[i]:.3g}: predicted standard error {100 * rel[i]:.0f} % of it "
                f"(> {100 * MAX_PARAM_REL_SE:g} %); its term carries {term:.2g} N·m RMS "
                f"against f_c = {robot.f_c[j]:.3g} N·m and a residual of about {sigma:.2g} "
                f"N·m; q̈ RMS {rms[col]:.2g} {unit} here, about {need:.2g} {unit} needed"
                if p == "J_m"
                else f"{p} = {value[i]:.3g}: predicted standard error {100 * rel[i]:.0f} % "
                f"of it (> {100 * MAX_PARAM_REL_SE:g} %); q̇ RMS {rms[col]:.2g} {unit} here, "
                f"about {need:.2g} {unit} needed"
            )
            if p == "J_m":
                txt += (
                    f" ({'beyond' if need > a_cap / math.sqrt(2) else 'within'} what the cap "
                    f"of {a_cap:g} rad/s² allows, about {a_cap / math.sqrt(2):.2g} RMS)"
                )
            parts.append(txt)
        if parts:
            out.append(
                f"'{name}' motor side: identify is likely to leave it out: " + "; ".join(parts)
            )
    return out
