"""External torque estimation from the link-side model: DE, MOB and RTOB (section 3, Figure 4).

Model (the paper's Eq. 1 with the link viscous friction of Eq. 4), joint space, n joints::

    M(q) q̈ + C(q, q̇) q̇ + g(q) + C_link q̇ + τ_ext = τ_sp,      τ_sp = K (θ - q)   (Eq. 3)

τ_ext [N·m] is the torque the link exerts on its environment (pressing into a plate gives
τ_ext > 0). Three estimators of it:

- :func:`direct_estimate` (DE, Eq. 9 generalised, Figure 4c): needs q̈, e.g. from the EKF.
- :class:`MomentumObserver` (MOB, De Luca, Figure 4a): needs q and q̇ only; its output is a
  first-order low-pass of τ_ext with time constant 1/K_O.
- :class:`ReactionTorqueObserver` (RTOB, Ohnishi, Figure 4b): needs q and q̇ only; the
  low-pass of the model torque minus M(q) times a filtered derivative of q̇.

Discretisation (MOB and RTOB, at the control period Ts)
--------------------------------------------------------
Both observers are written as first-order low-passes LPF = g/(s + g) of signals available at
each tick (the MOB through the change of variable z = r + K_O p, see
:class:`MomentumObserver`). Every LPF is discretised by :func:`lowpass_coefficients`::

    y_k = α y_{k-1} + b0 u_k + b1 u_{k-1}

The default rule, ``"foh"``, is the *exact* discretisation of g/(s + g) for an input that is
linear between ticks (first-order hold, triangle hold): α = e^{-g Ts},
b0 = 1 - (1 - α)/(g Ts), b1 = (1 - α) - b0. Why exact rather than Euler: the pole is e^{-g Ts}
for every gain, so the observer has exactly the time constant 1/g it was designed for and its
response to a step of τ_ext is the continuous one sampled (Euler's pole 1 - g Ts drifts from
it as g Ts grows, oscillates above g Ts = 1 and is unstable above 2; Tustin's pole
(2 - g Ts)/(2 + g Ts) turns negative, i.e. rings, above g Ts = 2), the DC gain is exactly 1,
and the input is interpolated to second order (no half-tick lag as with a rectangle rule).
``"tustin"`` (bilinear, Simulink's usual choice; for the MOB it is the trapezoidal rule on
the integral) and ``"euler"`` (the textbook rectangle-rule integral
r_k = K_O[Σ Ts (... - r) - (p_k - p_0)]) are offered for comparison with existing
implementations. ``"foh"`` and ``"tustin"`` are second-order accurate in Ts, ``"euler"``
first-order (tests/test_observers.py measures the orders). Between the two second-order
rules: the MOB's FOH interpolates β + K_O p (see :class:`MomentumObserver`), Tustin only
β - r, so Tustin is the more accurate one when the motion is much slower than the gain
(about K_O/ω times on a sinusoid of frequency ω), FOH when it is faster; on the seven-stage
runs both stay within about 0.2 % of the peak τ_ext from the ideal low-pass at K_O = 40/s.
Euler's half-tick lag on K_O p costs far more: 15 % on the test's arm3 motion (FOH: 0.2 %).
Every observer starts from τ̂_ext = 0 at its first tick (r(0) = 0).

Per tick, the arithmetic of DE, MOB and RTOB is one compiled call each
(:mod:`sea_multilink.estimation.observer_kernels`) on preallocated buffers, after Pinocchio's
passes (RNEA for DE; ``crba``, ``computeCoriolisMatrix`` and ``computeGeneralizedGravity``,
:func:`link_model_terms`, for the observers, shared between them in the online estimator
through ``step_model``). ``step`` checks its inputs (shape, finite); ``step_unchecked`` skips
the checks for inner loops whose inputs are known good.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from sea_multilink.errors import InputError
from sea_multilink.estimation import observer_kernels
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

LowpassMethod = Literal["foh", "tustin", "euler"]
#: Discretisation rules of the first-order low-pass (see the module docstring).
LOWPASS_METHODS: tuple[LowpassMethod, ...] = ("foh", "tustin", "euler")

__all__ = [
    "LOWPASS_METHODS",
    "LowpassMethod",
    "MomentumObserver",
    "ObserverSignals",
    "ReactionTorqueObserver",
    "direct_estimate",
    "direct_estimate_batch",
    "link_model_terms",
    "lowpass_coefficients",
    "observer_signals",
]


# ---------------------------------------------------------------------------- checks
def _vector(x: ArrayLike, robot: SeaRobot, name: str) -> FloatArray:
    """``x`` as a float64 array of shape (n,), finite (no copy when it already is one)."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be an array of floats: {e}") from None
    if a.shape != (robot.n,):
        raise InputError(
            f"{name} must have shape ({robot.n},) in joint order {list(robot.joint_names)}, "
            f"got shape {a.shape}"
        )
    # a·a is finite iff every entry is (or it overflowed: then ask isfinite): 3x cheaper.
    if not math.isfinite(a.dot(a)) and not np.isfinite(a).all():
        raise InputError(f"{name} has non-finite entries: {a.tolist()}")
    return a


def _rows(x: ArrayLike, robot: SeaRobot, name: str, N: int | None = None) -> FloatArray:
    """``x`` as a float64 array of shape (N, n), finite."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be an array of floats: {e}") from None
    if a.ndim != 2 or a.shape[1] != robot.n or (N is not None and a.shape[0] != N):
        want = f"({'N' if N is None else N}, {robot.n})"
        raise InputError(
            f"{name} must have shape {want}, one row per tick in joint order "
            f"{list(robot.joint_names)}, got shape {a.shape}"
        )
    if not np.isfinite(a).all():
        i, j = (int(v) for v in np.argwhere(~np.isfinite(a))[0])
        raise InputError(f"{name} has a non-finite value {a[i, j]} at row {i}, joint {j}")
    return a


def _out(out: FloatArray | None, robot: SeaRobot) -> FloatArray:
    if out is None:
        return np.empty(robot.n)
    if not isinstance(out, np.ndarray) or out.shape != (robot.n,) or out.dtype != np.float64:
        raise InputError(
            f"out must be a float64 numpy array of shape ({robot.n},), got "
            f"{getattr(out, 'dtype', type(out).__name__)} {getattr(out, 'shape', '')}"
        )
    return out


def _per_joint(value: object, robot: SeaRobot, name: str, unit: str) -> FloatArray:
    """A positive finite gain, scalar or (n,), as an (n,) array."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be a number or an array of numbers: {e}") from None
    if a.ndim == 0:
        a = np.full(robot.n, float(a))
    if a.shape != (robot.n,) or not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise InputError(
            f"{name} must be a finite number > 0 [{unit}], or one per joint (shape "
            f"({robot.n},), order {list(robot.joint_names)}); got {np.asarray(value).tolist()}"
        )
    return a.copy()


# ---------------------------------------------------------------------------- low-pass
def lowpass_coefficients(
    gain: ArrayLike, Ts: float, method: LowpassMethod = "foh"
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Coefficients (α, b0, b1) of g/(s + g) discretised at Ts.

    The recursion is y_k = α y_{k-1} + b0 u_k + b1 u_{k-1}.

    With scipy: ``lfilter([b0, b1], [1, -α], u)``. Every rule has DC gain (b0 + b1)/(1 - α) = 1.

    Args:
        gain: g [rad/s] (the cut-off; the time constant is 1/g), scalar or array, > 0.
        Ts: sampling period [s], > 0.
        method: ``"foh"`` exact for an input linear between samples (α = e^{-g Ts});
            ``"tustin"`` bilinear (α = (2 - g Ts)/(2 + g Ts), b0 = b1);
            ``"euler"`` forward Euler (α = 1 - g Ts, b0 = 0, b1 = g Ts), stable only for
            g Ts < 2.

    Returns:
        α, b0, b1 as float arrays of the shape of ``gain``.
    """
    g = np.asarray(gain, dtype=np.float64)
    if not (math.isfinite(Ts) and Ts > 0):
        raise InputError(f"Ts must be a finite number of seconds > 0, got {Ts!r}")
    if not np.all(np.isfinite(g)) or not np.all(g > 0):
        raise InputError(f"gain must be finite and > 0 [rad/s], got {g.tolist()}")
    x = g * Ts
    if method == "foh":
        one_minus_alpha = -np.expm1(-x)
        # b0 = 1 - (1 - e^{-x})/x = x/2 - x²/6 + x³/24 - x⁴/120 + ...: the series avoids the
        # cancellation of the closed form for small x (relative error < x⁴/720 there).
        with np.errstate(divide="ignore", invalid="ignore"):
            closed = (x + np.expm1(-x)) / x
        series = x * (0.5 - x * (1 / 6 - x * (1 / 24 - x / 120)))
        b0 = np.where(x < 1e-3, series, closed)
        return 1.0 - one_minus_alpha, b0, one_minus_alpha - b0
    if method == "tustin":
        b = x / (2.0 + x)
        return (2.0 - x) / (2.0 + x), b, b.copy()
    if method == "euler":
        if np.any(x >= 2.0):
            raise InputError(
                f"forward Euler is unstable for gain·Ts >= 2 (gain {g.tolist()} rad/s, Ts {Ts} "
                f"s); lower the gain below {2 / Ts:g} rad/s or use method='foh'"
            )
        return 1.0 - x, np.zeros_like(x), x
    raise InputError(f"method must be one of {list(LOWPASS_METHODS)}, got {method!r}")


# ---------------------------------------------------------------------------- DE
def direct_estimate(
    robot: SeaRobot,
    q: ArrayLike,
    dq: ArrayLike,
    ddq: ArrayLike,
    theta: ArrayLike,
    out: FloatArray | None = None,
    data: pin.Data | None = None,
) -> FloatArray:
    """Direct model-based estimate (DE, Eq. 9 with link friction), one tick.

        τ̂_ext = K (θ - q) - RNEA(q, q̇, q̈) - C_link q̇,   RNEA = M q̈ + C q̇ + g

    Runs ``pin.rnea`` on ``data`` (a loop passes its own, :meth:`SeaRobot.new_data`;
    default ``robot.data``).

    Args:
        robot: the robot (K, C_link and the Pinocchio model are read at each call).
        q: link angle [rad], (n,). dq: link velocity [rad/s], (n,).
        ddq: link acceleration [rad/s²], (n,). theta: motor angle at the link side [rad], (n,).
        out: optional float64 array (n,) to write the result into (no allocation but the one
            Pinocchio's binding makes for its return value).
        data: the Pinocchio Data to run ``rnea`` on (default ``robot.data``).

    Returns:
        τ̂_ext [N·m], (n,): ``out`` if given, else a new array.
    """
    q, dq = _vector(q, robot, "q"), _vector(dq, robot, "dq")
    ddq, theta = _vector(ddq, robot, "ddq"), _vector(theta, robot, "theta")
    out = _out(out, robot)
    tau_id = pin.rnea(robot.model, robot.data if data is None else data, q, dq, ddq)
    observer_kernels.direct_estimate_tick(robot.K, robot.C_link, theta, q, dq, tau_id, out)
    return out


def direct_estimate_batch(
    robot: SeaRobot, Q: ArrayLike, DQ: ArrayLike, DDQ: ArrayLike, THETA: ArrayLike
) -> FloatArray:
    """:func:`direct_estimate` (Eq. 9) over a log: every argument (N, n), result (N, n) [N·m]."""
    Q = _rows(Q, robot, "Q")
    N = Q.shape[0]
    DQ, DDQ = _rows(DQ, robot, "DQ", N), _rows(DDQ, robot, "DDQ", N)
    THETA = _rows(THETA, robot, "THETA", N)
    model, data = robot.model, robot.new_data()
    K, C_link = robot.K, robot.C_link
    out = np.empty((N, robot.n))
    for k in range(N):
        tau_id = pin.rnea(model, data, Q[k], DQ[k], DDQ[k])
        observer_kernels.direct_estimate_tick(K, C_link, THETA[k], Q[k], DQ[k], tau_id, out[k])
    return out


def link_model_terms(
    model: pin.Model, data: pin.Data, q: FloatArray, dq: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """M(q) (``crba``; the observers read its upper triangle only), C(q, q̇)
    (``computeCoriolisMatrix``) and g(q) (``computeGeneralizedGravity``) on ``data``: what one
    tick of MOB or RTOB needs (:meth:`MomentumObserver.step_model`,
    :meth:`ReactionTorqueObserver.step_model`). Units: kg·m², N·m·s/rad, N·m."""
    M = pin.crba(model, data, q)
    C = pin.computeCoriolisMatrix(model, data, q, dq)
    return M, C, pin.computeGeneralizedGravity(model, data, q)


@dataclass(frozen=True)
class ObserverSignals:
    """What MOB and RTOB read from a log that does not depend on their gains, (N, ·) per tick:
    MOB's p = M q̇ [N·m·s] and β = τ_sp + Cᵀ q̇ - g - C_link q̇ [N·m], RTOB's
    u = τ_sp - (C q̇ + g) - C_link q̇ [N·m], M's upper triangle packed row by row
    (N, n(n+1)/2) [kg·m²] and q̇ [rad/s]. Built once (:func:`observer_signals`, one Pinocchio
    pass per tick), an observer then runs over it at any gain for a few flops per tick
    (:meth:`MomentumObserver.run_signals`, :meth:`ReactionTorqueObserver.run_signals`): what
    the gain search of ``estimation.tuning`` needs, which runs each observer 18 times."""

    p: FloatArray
    beta: FloatArray
    u: FloatArray
    M_upper: FloatArray
    dq: FloatArray

    def __len__(self) -> int:
        return len(self.dq)

    def rows(self, start: int, stop: int) -> ObserverSignals:
        """Ticks start:stop (views)."""
        sl = slice(start, stop)
        return ObserverSignals(self.p[sl], self.beta[sl], self.u[sl], self.M_upper[sl], self.dq[sl])

    @staticmethod
    def empty(N: int, n: int) -> ObserverSignals:
        """Room for N ticks of n joints, filled by :meth:`record`."""
        return ObserverSignals(
            np.empty((N, n)), np.empty((N, n)), np.empty((N, n)),
            np.empty((N, n * (n + 1) // 2)), np.empty((N, n)),
        )  # fmt: skip

    def record(
        self,
        k: int,
        M: FloatArray,
        C: FloatArray,
        g: FloatArray,
        dq: FloatArray,
        tau_sp: FloatArray,
        robot: SeaRobot,
    ) -> None:
        """Tick k's terms from the link model's M, C, g at (q, q̇) (:func:`link_model_terms`),
        q̇ [rad/s] and τ_sp [N·m]."""
        observer_kernels.observer_signals_tick(
            M, C, g, dq, tau_sp, robot.C_link, self.p[k], self.beta[k], self.u[k],
            self.M_upper[k],
        )  # fmt: skip
        self.dq[k] = dq

    @staticmethod
    def concatenate(parts: list[ObserverSignals]) -> ObserverSignals:
        """Consecutive stretches as one."""
        return ObserverSignals(
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in ("p", "beta", "u", "M_upper", "dq")
            )
        )


def observer_signals(
    robot: SeaRobot, Q: ArrayLike, DQ: ArrayLike, TAU_SP: ArrayLike
) -> ObserverSignals:
    """:class:`ObserverSignals` of a log: Q [rad], DQ [rad/s], TAU_SP [N·m], each (N, n);
    per tick :func:`link_model_terms` (the observers' own Pinocchio pass) and
    :func:`~sea_multilink.estimation.observer_kernels.observer_signals_tick`."""
    Q = _rows(Q, robot, "Q")
    N, n = Q.shape
    DQ, TAU_SP = _rows(DQ, robot, "DQ", N), _rows(TAU_SP, robot, "TAU_SP", N)
    model, data = robot.model, robot.new_data()
    out = ObserverSignals.empty(N, n)
    for k in range(N):
        out.record(k, *link_model_terms(model, data, Q[k], DQ[k]), DQ[k], TAU_SP[k], robot)
    return out


# ---------------------------------------------------------------------------- observers
class _Observer(ABC):
    """Common part of MOB and RTOB: inputs, gain, start-up, batch run."""

    def __init__(
        self,
        robot: SeaRobot,
        gain: ArrayLike,
        name: str,
        method: LowpassMethod,
        Ts: float | None,
    ):
        self.robot = robot
        self.n = robot.n
        self.Ts = float(robot.config.Ts if Ts is None else Ts)
        self.gain = _per_joint(gain, robot, name, "rad/s")
        self.method: LowpassMethod = method
        # the low-pass's (α, b0, b1) per joint, (3, n) (observer_kernels' layout)
        self._coef = np.vstack(lowpass_coefficients(self.gain, self.Ts, method))
        self.C_link = robot.C_link.copy()
        self._data = robot.new_data()  # its own: results stay valid between passes
        self._tau = np.zeros(robot.n)  # the last estimate
        self._started = False

    @property
    def tau_ext(self) -> FloatArray:
        """The last estimate τ̂_ext [N·m], (n,) (a copy)."""
        return self._tau.copy()

    def reset(self) -> None:
        """Forget the past: the next tick starts the observer again with τ̂_ext = 0."""
        self._started = False
        self._tau[:] = 0.0

    def step(
        self, q: ArrayLike, dq: ArrayLike, tau_sp: ArrayLike, out: FloatArray | None = None
    ) -> FloatArray:
        """One tick: link angle q [rad], velocity q̇ [rad/s] and spring torque
        τ_sp = K (θ - q) [N·m], each (n,). Returns τ̂_ext [N·m], (n,): ``out`` if given (no
        allocation), else a new array. The first tick after construction or :meth:`reset`
        returns 0."""
        q, dq = _vector(q, self.robot, "q"), _vector(dq, self.robot, "dq")
        tau_sp = _vector(tau_sp, self.robot, "tau_sp")
        out = _out(out, self.robot)
        np.copyto(out, self.step_unchecked(q, dq, tau_sp))
        return out

    def step_unchecked(self, q: FloatArray, dq: FloatArray, tau_sp: FloatArray) -> FloatArray:
        """:meth:`step` without input checks, for inner loops (float64 arrays (n,) in joint
        order); returns the observer's own buffer (overwritten at the next tick: copy it to
        keep it)."""
        M, C, g = link_model_terms(self.robot.model, self._data, q, dq)
        return self.step_model(M, C, g, dq, tau_sp)

    @abstractmethod
    def step_model(
        self, M: FloatArray, C: FloatArray, g: FloatArray, dq: FloatArray, tau_sp: FloatArray
    ) -> FloatArray:
        """One tick with the link model's terms at this tick's (q, q̇) given
        (:func:`link_model_terms`: M [kg·m²] (n, n), upper triangle read; C [N·m·s/rad]
        (n, n); g [N·m] (n,)), so that MOB and RTOB in one loop share one Pinocchio pass;
        q̇ [rad/s] and τ_sp [N·m] (n,), unchecked. Returns the observer's own buffer."""

    def run(self, Q: ArrayLike, DQ: ArrayLike, TAU_SP: ArrayLike) -> FloatArray:
        """Run over a log from its start (as after :meth:`reset`): Q [rad], DQ [rad/s],
        TAU_SP [N·m], each (N, n). Returns τ̂_ext [N·m], (N, n); the same numbers as
        :meth:`step` tick by tick (:meth:`run_signals` on :func:`observer_signals`). The
        observer's own state is not touched."""
        return self.run_signals(observer_signals(self.robot, Q, DQ, TAU_SP))

    @abstractmethod
    def run_signals(self, signals: ObserverSignals) -> FloatArray:
        """τ̂_ext [N·m], (N, n) over a log's :class:`ObserverSignals`, started at its first
        tick; the observer's own state is not touched."""


class MomentumObserver(_Observer):
    """De Luca's generalised-momentum observer (MOB, Figure 4a).

    With p = M(q) q̇ and Ṁ = C + Cᵀ (Pinocchio's C), Eq. 1 gives
    ṗ = τ_sp + Cᵀ q̇ - g - C_link q̇ - τ_ext. The residual

        r = K_O [ ∫ (τ_sp + Cᵀ q̇ - g - C_link q̇ - r) dt - (p - p(0)) ],   r(0) = 0

    obeys ṙ = K_O (τ_ext - r): r is τ_ext through a first-order low-pass of time constant
    1/K_O per joint, without q̈. Implementation: with β = τ_sp + Cᵀ q̇ - g - C_link q̇ and
    z = r + K_O p, ż = K_O (β + K_O p - z), so

        r = LPF(β + K_O p) - K_O p,     LPF = K_O/(s + K_O)

    which is discretised by :func:`lowpass_coefficients` (``method``, default the exact
    first-order-hold rule; ``"euler"`` reproduces the textbook rectangle-rule integral
    exactly). Per tick: :func:`link_model_terms` on the observer's own Data, then one
    compiled step (:func:`~sea_multilink.estimation.observer_kernels.momentum_tick`).

    Args:
        robot: the robot; C_link and Ts (``config.Ts``) are copied at construction.
        gain: K_O [1/s], scalar or one per joint (n,), > 0.
        method: discretisation rule of the low-pass (module docstring).
        Ts: sampling period [s] if not the robot's control period.
    """

    def __init__(
        self,
        robot: SeaRobot,
        gain: ArrayLike,
        *,
        method: LowpassMethod = "foh",
        Ts: float | None = None,
    ):
        super().__init__(robot, gain, "gain K_O", method, Ts)
        self._lowpass = np.zeros((2, robot.n))  # (z, u_prev) of the low-pass
        self._p = np.zeros(robot.n)  # generalised momentum p = M q̇ [kg·m²/s = N·m·s]

    def reset(self) -> None:
        super().reset()
        self._p[:] = 0.0

    @property
    def momentum(self) -> FloatArray:
        """The last generalised momentum p = M(q) q̇ [kg·m²/s], (n,) (a copy)."""
        return self._p.copy()

    def step_model(
        self, M: FloatArray, C: FloatArray, g: FloatArray, dq: FloatArray, tau_sp: FloatArray
    ) -> FloatArray:
        observer_kernels.momentum_tick(
            M, C, g, dq, tau_sp, self.C_link, self.gain, self._coef, self._lowpass, self._p,
            self._tau, self._started,
        )  # fmt: skip
        self._started = True
        return self._tau

    def run_signals(self, signals: ObserverSignals) -> FloatArray:
        out = np.empty_like(signals.p)
        observer_kernels.momentum_run(signals.p, signals.beta, self.gain, self._coef, out)
        return out


class ReactionTorqueObserver(_Observer):
    """Ohnishi's reaction torque observer (RTOB, Figure 4b), generalised to n joints.

        τ̂_ext = LPF(τ_sp - C(q, q̇) q̇ - g(q) - C_link q̇) - M(q) D,   D = LPF(s q̇)

    with LPF = g_r/(s + g_r) per joint and D = g_r (q̇ - LPF(q̇)) (a causal realisation of the
    filtered derivative of q̇, no q̈ needed); both low-passes are discretised by
    :func:`lowpass_coefficients` with the same ``method`` as :class:`MomentumObserver`.

    For constant M (one joint) it is the textbook RTOB LPF(τ_sp - g - C_link q̇ + g_r M q̇) -
    g_r M q̇, which is the MOB with K_O = g_r written in its z-form: both give the same
    numbers. For a configuration-dependent M(q) it differs from LPF(τ_ext) by
    LPF(M q̈) - M LPF(q̈) (M taken out of the filter), which the MOB avoids. Per tick:
    :func:`link_model_terms` on the observer's own Data (C q̇ + g formed from C and g), then
    one compiled step (:func:`~sea_multilink.estimation.observer_kernels.reaction_torque_tick`).

    Args:
        robot: the robot; C_link and Ts (``config.Ts``) are copied at construction.
        cutoff: g_r [rad/s], scalar or one per joint (n,), > 0.
        method: discretisation rule of the low-passes (module docstring).
        Ts: sampling period [s] if not the robot's control period.
    """

    def __init__(
        self,
        robot: SeaRobot,
        cutoff: ArrayLike,
        *,
        method: LowpassMethod = "foh",
        Ts: float | None = None,
    ):
        super().__init__(robot, cutoff, "cutoff g_r", method, Ts)
        n = robot.n
        self.cutoff = self.gain
        self._torque_lowpass = np.zeros((2, n))  # (y, u_prev) of LPF(model torque)
        self._velocity_lowpass = np.zeros((2, n))  # (y, u_prev) of LPF(q̇)
        self._D = np.zeros(n)  # filtered link acceleration [rad/s²]

    def step_model(
        self, M: FloatArray, C: FloatArray, g: FloatArray, dq: FloatArray, tau_sp: FloatArray
    ) -> FloatArray:
        observer_kernels.reaction_torque_tick(
            M, C, g, dq, tau_sp, self.C_link, self.gain, self._coef, self._torque_lowpass,
            self._velocity_lowpass, self._D, self._tau, self._started,
        )  # fmt: skip
        self._started = True
        return self._tau

    def run_signals(self, signals: ObserverSignals) -> FloatArray:
        out = np.empty_like(signals.u)
        observer_kernels.reaction_torque_run(
            signals.M_upper, signals.u, signals.dq, self.gain, self._coef, out
        )
        return out
