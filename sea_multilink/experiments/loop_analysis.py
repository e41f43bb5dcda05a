"""Linearisation of the whole sampled force-control loop of an arm, as the simulator runs it.

The closed loop of a force step (``force_step.py``) is linearised about its operating point,
the pressing pose with τ_d at its final value, and its eigenvalues predict whether the
simulation is stable. What goes in is what the real loop has, each part from the code it runs:

- **Plant** (continuous, all n joints, exact ZOH over Ts with τ_m held over the tick, as the
  simulator holds it): M(q₀) q̈ = K (θ - q) - ∂(g + τ_plate)/∂q δq - (C_link + ∂τ_plate/∂q̇) q̇,
  J_m θ̈ = τ_m - K (θ - q) - f_v θ̇. M(q₀) is the full mass matrix at the operating pose: the
  coupling between the joints is in. The Jacobians of the link-side force are central
  differences of Pinocchio's ABA with the simulator's own plate model (gravity's and the
  plate's stiffness and damping, geometric terms included). Coulomb friction is left out (a
  constant in motion; the DOB cancels it).
- **Sensors**: encoders exact (quantisation left out), accelerometers the linearised
  specific force of the one accelerometer model
  (:class:`~sea_multilink.sensors.accel_model.TreeAccelModel`, bias included) through their
  low-pass (``bandwidth`` and ``filter_order``, the simulator's discretisation
  :func:`~sea_multilink.sensors.lowpass.discrete_lowpass`, one state per order and axis).
  Latency and rates below 1/Ts are not modelled (refused).
- **Controller with its estimator**: the real :class:`ForceController` (the EKF bank with its
  converged covariance, offset propagation and sweeps, DE, the motor velocity filter, the
  DOB, the disturbance filter, the gains recomputed from M(q̂)), linearised by central
  differences of one tick with respect to its memory (:meth:`ForceController.memory`) and
  to the measurement, after a warm-up on the operating point's noise-free measurements so
  that the filters' covariances have converged. The torque it returns at tick k is applied
  over [t_k, t_k + Ts); the DOB sees it at tick k + 1.

The closed-loop transition matrix A acts on [q, q̇, θ, θ̇ (4n), accelerometer filters
(filter_order states per axis), controller memory]; the loop is predicted stable when its
spectral radius is < 1.
Poles are reported as s = ln(z)/Ts [rad/s]; the dominant one (largest |z|) says which joint
and which state carry it (its eigenvector's largest plant entries).

The sensors' errors enter as inputs of the same loop (``W``, ``noise_std``): the encoders'
quantisation as white noise of step/√12, the accelerometers' noise and resolution; the
stationary σ of the true τ_ext they drive (:meth:`LoopLinearisation.noise_rms`) is what
:func:`design_poles` bounds (:data:`NOISE_BOUND`), and :func:`sensor_limit` names the sensor
that sets it (docs/control.md, "The Talos left arm").
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm, solve_discrete_lyapunov

from sea_multilink.control.contact_force import AUTO_RATIO
from sea_multilink.control.force import ForceController, ForceControlSettings
from sea_multilink.control.position import DEFAULT_KP_OVER_K
from sea_multilink.errors import InputError
from sea_multilink.experiments.contact_force_step import ContactForceSetup, build_contact_force_step
from sea_multilink.experiments.force_step import (
    ForceStepRun,
    ForceStepScenario,
    build_force_step,
    force_step_scenario,
    simulated_stable,
)
from sea_multilink.inputs.gating import SPEED_FACTOR
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel
from sea_multilink.sensors.lowpass import discrete_lowpass
from sea_multilink.sim.environment import SpringPlates

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Ticks of warm-up on the operating point before linearising (the EKFs' covariances converge
#: within a few hundred ticks at Ts = 2 ms).
WARMUP_TICKS = 400
#: Relative step of the central differences.
FD_STEP = 1e-6


@dataclass(frozen=True)
class LoopLinearisation:
    """The linearised sampled loop and what its eigenvalues say.

    Attributes:
        A: closed-loop transition matrix over one tick.
        z: its eigenvalues, largest |z| first. s: ln(z)/Ts [rad/s] (same order).
        spectral_radius: max |z| (< 1: stable). stable: spectral_radius < 1.
        dominant_joint: index of the joint whose plant states carry most of the dominant mode.
        dominant_state: which plant state of that joint ("q", "dq", "theta", "dtheta").
        q0: operating pose [rad]. Ts: period [s].
        B: the state's response to a unit change of τ_d along the reference direction [1/N·m].
        C: true τ_ext (n) [N·m] = C x.
        saturated: the joints whose motor command sits at its torque limit at the operating
            point after the warm-up: the loop has no equilibrium there (it winds up to the
            limit: the resonance-ratio law without compensation on arm3, whose force joint
            reached 60 N·m), so this linearises the clipped loop, whose eigenvalues and step
            response say nothing about the real one (:attr:`valid` False).
        W: the state's response to a unit error of each measured channel at one tick
            (N, n_meas), channels [link encoders, motor encoders, accelerometer axes].
        noise_std: the standard deviation of each channel's error per tick (n_meas,):
            the encoders' quantisation step / √12 (the additive-noise model of a mid-tread
            quantiser), the accelerometers' noise and resolution / √12 (:meth:`noise_rms`).
        locked: the joints whose motor was linearised stuck (:func:`plant_matrices`); their
            θ and θ̇ are not states of A (the state is [q, q̇, θ, θ̇] without them, ...).
        stick, stick_direct: the friction torque each stuck motor must supply,
            τ_m - K (θ - q) = stick x + stick_direct δτ_d [N·m] (len(locked), N) and
            (len(locked),) (:meth:`stick_torque`).
    """

    A: FloatArray
    z: ComplexArray
    s: ComplexArray
    spectral_radius: float
    stable: bool
    dominant_joint: int
    dominant_state: str
    q0: FloatArray
    Ts: float
    B: FloatArray
    C: FloatArray
    saturated: tuple[int, ...] = ()
    W: FloatArray | None = None
    noise_std: FloatArray | None = None
    locked: tuple[int, ...] = ()
    stick: FloatArray | None = None
    stick_direct: FloatArray | None = None

    @property
    def valid(self) -> bool:
        """False when the operating point is saturated (:attr:`saturated`)."""
        return not self.saturated

    def step_response(self, joint: int, duration: float) -> FloatArray:
        """τ_ext of ``joint`` [N·m per N·m of step] over ``duration`` [s] after a unit step of
        τ_d along the reference direction, from the operating point."""
        x = np.zeros(self.A.shape[0])
        out = np.empty(round(duration / self.Ts))
        for k in range(out.size):
            x = self.A @ x + self.B
            out[k] = self.C[joint] @ x
        return out

    def stick_torque(self, step: float, duration: float = 2.0) -> FloatArray:
        """The largest |change| [N·m] of the friction torque each stuck motor
        (:attr:`locked`) must supply to stay stuck over ``duration`` [s] after a step of
        ``step`` [N·m] of τ_d: the motor sticks through the step while it stays below its
        Coulomb friction f_c."""
        if self.stick is None or self.stick_direct is None:
            raise InputError("this linearisation has no stuck motors")
        x = np.zeros(self.A.shape[0])
        peak = np.zeros(len(self.locked))
        for _ in range(round(duration / self.Ts)):
            np.maximum(peak, np.abs(self.stick @ x + self.stick_direct), out=peak)
            x = self.A @ x + self.B
        return cast(FloatArray, peak * abs(step))

    def peak_speeds(self, step: float, duration: float = 2.0) -> tuple[FloatArray, FloatArray]:
        """The largest |q̇| and |θ̇| [rad/s] per joint ((n,), (n,); 0 for a stuck motor's θ̇)
        of the linearised response to a step of ``step`` [N·m] of τ_d over ``duration`` [s]:
        what the step asks of the joints' speeds (:func:`speed_limits`). inf if the loop is
        unstable or saturated."""
        n = self.q0.size
        if not (self.stable and self.valid):
            return np.full(n, np.inf), np.full(n, np.inf)
        free = [j for j in range(n) if j not in self.locked]
        x = np.zeros(self.A.shape[0])
        peak = np.zeros(self.A.shape[0])
        for _ in range(round(duration / self.Ts)):
            x = self.A @ x + self.B
            np.maximum(peak, np.abs(x), out=peak)
        dtheta = np.zeros(n)
        dtheta[free] = peak[2 * n + len(free) : 2 * n + 2 * len(free)]
        return peak[n : 2 * n] * abs(step), dtheta * abs(step)

    def step_overshoot(self, joint: int, duration: float = 2.0) -> float:
        """Overshoot [%] of :meth:`step_response` over its final value: inf if the loop is
        unstable, or if its final value is below :data:`MIN_DELIVERED` of the step (then an
        overshoot cannot be judged: a response identically 0 would otherwise read 0 %), or if
        the operating point is saturated (not :attr:`valid`)."""
        if not (self.stable and self.valid):
            return float("inf")
        y = self.step_response(joint, duration)
        final = float(y[-1])
        if not (math.isfinite(final) and final >= MIN_DELIVERED):
            return float("inf")
        return max(0.0, (float(y.max()) / final - 1.0) * 100.0)

    def noise_variances(self, joint: int) -> FloatArray:
        """Share of each measured channel in the stationary variance [N·m²] of the true τ_ext
        of ``joint`` (n_meas,), the channels' errors :attr:`noise_std` white and independent
        per tick: σ_i² w_iᵀ Q w_i, with Q = Aᵀ Q A + cᵀ c (the output's discrete Lyapunov
        equation, one solve for every channel), w_i the column of :attr:`W`, c the row of
        :attr:`C`. Their sum is cᵀ P c with P = A P Aᵀ + W Σ Wᵀ (tested). inf if the loop is
        unstable or saturated."""
        if self.W is None or self.noise_std is None:
            raise InputError("this linearisation carries no measurement-noise model")
        if not (self.stable and self.valid):
            return np.full(self.noise_std.size, np.inf)
        c = self.C[joint]
        Q = solve_discrete_lyapunov(self.A.T, np.outer(c, c))
        return cast(FloatArray, np.einsum("ij,ik,kj->j", self.W, Q, self.W) * self.noise_std**2)

    def noise_rms(self, joint: int) -> float:
        """Stationary standard deviation [N·m] of the true τ_ext of ``joint`` that the
        sensors' noise and the encoders' quantisation drive through the linearised loop
        (:meth:`noise_variances`; inf if unstable or saturated)."""
        return float(np.sqrt(max(0.0, float(np.sum(self.noise_variances(joint))))))

    @property
    def dominant_pole(self) -> complex:
        """The pole of largest |z| as s [rad/s]."""
        return complex(self.s[0])


def _jacobian(f, x0: FloatArray, scale: FloatArray | None = None) -> FloatArray:  # type: ignore[no-untyped-def]
    """Central-difference Jacobian of a vector function f at x0."""
    x0 = np.asarray(x0, float)
    h = FD_STEP * (np.maximum(1.0, np.abs(x0)) if scale is None else scale)
    cols = []
    for i in range(x0.size):
        e = np.zeros_like(x0)
        e[i] = h[i]
        cols.append((np.asarray(f(x0 + e)) - np.asarray(f(x0 - e))) / (2 * h[i]))
    return np.column_stack(cols)


def plant_matrices(
    plant: SeaRobot,
    q0: FloatArray,
    theta0: FloatArray,
    *,
    coupled: bool = True,
    locked: Sequence[int] = (),
) -> tuple[FloatArray, FloatArray]:
    """Continuous linear plant ẋ = F x + G τ_m about (q₀, q̇ = 0, θ₀, θ̇ = 0),
    x = [q, q̇, θ, θ̇] (module docstring). Returns (F (4n, 4n), G (4n, n)).

    ``coupled=False`` (a diagnostic) replaces M(q₀) by its diagonal in the link equation,
    the inertial coupling between the joints removed (each link sees M_jj). ``locked``: the
    joints whose motor is held by its Coulomb friction (stiction: θ̇ = 0, θ at θ₀ whatever
    τ_m and the spring do, as long as |τ_m - K (θ - q)| < f_c); their θ and θ̇ rows and their
    column of G are zero."""
    n = plant.n
    plates = SpringPlates(plant)
    tau_env = np.zeros(n)

    def ddq(v: FloatArray) -> FloatArray:
        q, dq, th = v[:n], v[n : 2 * n], v[2 * n :]
        plates.generalized_force(q, dq, tau_env)
        tau = plant.K * (th - q) - plant.C_link * dq + tau_env
        return plant.forward_dynamics(q, dq, tau)

    D = _jacobian(ddq, np.concatenate([q0, np.zeros(n), theta0]))
    if not coupled:
        M = plant.mass_matrix(q0)
        D = (M @ D) / np.diag(M)[:, None]
    F = np.zeros((4 * n, 4 * n))
    F[:n, n : 2 * n] = np.eye(n)
    F[n : 2 * n, :n] = D[:, :n]
    F[n : 2 * n, n : 2 * n] = D[:, n : 2 * n]
    F[n : 2 * n, 2 * n : 3 * n] = D[:, 2 * n :]
    F[2 * n : 3 * n, 3 * n :] = np.eye(n)
    Jm = plant.J_m
    F[3 * n :, :n] = np.diag(plant.K / Jm)
    F[3 * n :, 2 * n : 3 * n] = np.diag(-plant.K / Jm)
    F[3 * n :, 3 * n :] = np.diag(-plant.f_v / Jm)
    G = np.zeros((4 * n, n))
    G[3 * n :] = np.diag(1.0 / Jm)
    for j in locked:
        F[[2 * n + j, 3 * n + j]] = 0.0
        G[3 * n + j] = 0.0
    return F, G


def _zoh(F: FloatArray, G: FloatArray, Ts: float) -> tuple[FloatArray, FloatArray]:
    m, k = F.shape[0], G.shape[1]
    block = np.zeros((m + k, m + k))
    block[:m, :m], block[:m, m:] = F, G
    E = expm(block * Ts)
    return E[:m, :m], E[:m, m:]


def linearise_loop(
    controller: ForceController,
    plant: SeaRobot,
    q0: FloatArray,
    t_op: float,
    *,
    coupled: bool = True,
    reference: FloatArray | None = None,
    locked: Sequence[int] = (),
) -> LoopLinearisation:
    """Linearise the sampled loop of ``controller`` on ``plant`` about the static pose ``q0``
    [rad] (in contact), with the references the controller has at time ``t_op`` [s]
    (module docstring). ``controller`` is left untouched (a copy is warmed up).

    ``reference``: the direction (n,) of the τ_d change whose response ``B`` describes
    (default: every joint the controller has under force control at ``t_op``).
    ``locked``: joints whose motor sticks (:func:`plant_matrices`); their θ and θ̇ stay at
    the operating point, so those two states are left out of the loop (A, B, W, C and the
    eigenvalues are over the others).
    """
    n, Ts = plant.n, plant.config.Ts
    accs = plant.config.accelerometers
    for a in accs:
        if abs(a.rate * Ts - 1.0) > 1e-9 or round((a.latency or 0.0) / Ts) != 0:
            raise InputError(
                f"loop analysis models accelerometers sampled every tick without latency; "
                f"'{a.name}' has rate {a.rate} Hz, latency {a.latency} s (Ts = {Ts} s)"
            )
    q0 = np.asarray(q0, float)
    ns = len(accs)
    point = _StaticPoint(plant, q0)
    plates, theta0, acc0 = point.plates, point.theta, point.acc
    S = _jacobian(point.specific, point.state)  # (3 ns, 4n)

    meas = point.measurement(t_op)
    ctrl = copy.deepcopy(controller)
    for _ in range(WARMUP_TICKS):
        meas.t = t_op
        tau_op = ctrl(meas)
    limit = np.asarray(ctrl.robot.torque_limit, float)
    saturated = tuple(int(j) for j in np.flatnonzero(np.abs(tau_op) >= limit * (1.0 - 1e-9)))
    names = list(ctrl.memory())
    sizes = [ctrl.memory()[k].size for k in names]
    m0 = np.concatenate([ctrl.memory()[k].ravel() for k in names])
    mu0 = np.concatenate([q0, theta0, acc0])
    d, nm = m0.size, mu0.size
    ref_dir = (
        np.asarray(ctrl.force_mask(t_op), float) if reference is None else np.asarray(reference)
    )
    base_ref = ctrl.tau_ref

    def tick(v: FloatArray) -> FloatArray:
        c = copy.deepcopy(ctrl)
        c.tau_ref = lambda t: np.asarray(base_ref(t), float) + v[-1] * ref_dir
        mem = c.memory()
        i = 0
        for k, sz in zip(names, sizes, strict=True):
            mem[k].ravel()[:] = v[i : i + sz]
            i += sz
        mu = v[d:-1]
        acc = mu[2 * n :].reshape(ns, 3).copy()
        m = Measurement(t_op, mu[:n].copy(), mu[n : 2 * n].copy(), acc, np.full(n, np.nan))
        tau = c(m)
        after = c.memory()
        return np.concatenate([np.concatenate([after[k].ravel() for k in names]), tau])

    x0 = np.concatenate([m0, mu0, [0.0]])
    Jc = _jacobian(tick, x0, np.maximum(1.0, np.abs(x0)))
    Xm, Xu, Xr = Jc[:d, :d], Jc[:d, d:-1], Jc[:d, -1]  # memory⁺ = Xm memory + Xu μ + Xr δτ_d
    Tm, Tu, Tr = Jc[d:, :d], Jc[d:, d:-1], Jc[d:, -1]  # τ = Tm memory + Tu μ + Tr δτ_d

    F, G = plant_matrices(plant, q0, theta0, coupled=coupled, locked=locked)
    Ad, Bd = _zoh(F, G, Ts)
    # the accelerometers' filters, channel by channel: y_k = Af y_{k-1} + Bf S p_k, and the
    # reading is the first state of each channel's block (Cf)
    blocks = [discrete_lowpass(a.bandwidth, a.filter_order, Ts) for a in accs for _ in range(3)]
    ny = sum(f.order for f in blocks)
    Af, Bf, Cf = np.zeros((ny, ny)), np.zeros((ny, 3 * ns)), np.zeros((3 * ns, ny))
    i = 0
    for c, f in enumerate(blocks):
        r = f.order
        Af[i : i + r, i : i + r], Bf[i : i + r, c], Cf[c, i] = f.A[:r, :r], f.B[:r], 1.0
        i += r
    # μ_k = Cp p_k + Cy y_{k-1}: encoders, and the filtered accelerometers
    Cp = np.zeros((nm, 4 * n))
    Cp[:n, :n] = np.eye(n)
    Cp[n : 2 * n, 2 * n : 3 * n] = np.eye(n)
    Cp[2 * n :] = Cf @ Bf @ S
    Cy = np.zeros((nm, ny))
    Cy[2 * n :] = Cf @ Af
    npl = 4 * n
    N = npl + ny + d
    A = np.zeros((N, N))
    # plant
    A[:npl, :npl] = Ad + Bd @ Tu @ Cp
    A[:npl, npl : npl + ny] = Bd @ Tu @ Cy
    A[:npl, npl + ny :] = Bd @ Tm
    # accelerometer filters' states
    A[npl : npl + ny, :npl] = Bf @ S
    A[npl : npl + ny, npl : npl + ny] = Af
    # controller memory
    A[npl + ny :, :npl] = Xu @ Cp
    A[npl + ny :, npl : npl + ny] = Xu @ Cy
    A[npl + ny :, npl + ny :] = Xm
    B = np.zeros(N)
    B[:npl] = Bd @ Tr
    B[npl + ny :] = Xr
    # a measurement error w_k (encoders, accelerometer readings) enters like μ_k
    W = np.zeros((N, nm))
    W[:npl] = Bd @ Tu
    W[npl + ny :] = Xu
    noise_std = np.concatenate(
        [
            plant.link_encoder_step / math.sqrt(12.0),
            plant.motor_encoder_step / math.sqrt(12.0),
            np.repeat([math.hypot(a.noise, a.resolution / math.sqrt(12.0)) for a in accs], 3),
        ]
    )
    # the true τ_ext (Eq. 1: minus the plate's generalised force on the links)
    env = _jacobian(
        lambda v: -plates.generalized_force(v[:n], v[n:], np.zeros(n)),
        np.zeros(2 * n) + np.r_[q0, np.zeros(n)],
    )
    C = np.zeros((n, N))
    C[:, : 2 * n] = env
    # what a stuck motor's friction must supply, τ_m - K (θ - q) with θ fixed: the motor
    # command τ_k = Tm m_k + Tu μ_k + Tr δτ_d, plus K δq
    L = list(locked)
    stick = np.zeros((len(L), N))
    stick[:, :npl] = Tu[L] @ Cp
    stick[:, npl : npl + ny] = Tu[L] @ Cy
    stick[:, npl + ny :] = Tm[L]
    stick[np.arange(len(L)), L] += plant.K[L]
    # a stuck motor's θ and θ̇ stay at the operating point (their rows of A are unit rows):
    # the loop is the rest of the state
    keep = np.setdiff1d(np.arange(N), [k * n + j for j in locked for k in (2, 3)])
    A, B, W, C = A[np.ix_(keep, keep)], B[keep], W[keep], C[:, keep]
    stick = stick[:, keep]
    z, Vk = np.linalg.eig(A)
    order = np.argsort(-np.abs(z))
    z = z[order]
    V = np.zeros((N, keep.size), complex)
    V[keep] = Vk[:, order]
    zc = z.astype(complex)
    with np.errstate(divide="ignore"):
        s = cast(ComplexArray, np.log(np.where(np.abs(zc) > 1e-300, zc, 1e-300) + 0j) / Ts)
    v0 = np.abs(V[:npl, 0]).reshape(4, n) * np.array([1.0, Ts, 1.0, Ts])[:, None]
    state, joint = np.unravel_index(int(np.argmax(v0)), v0.shape)
    rho = float(np.abs(z[0]))
    return LoopLinearisation(
        A,
        z,
        s,
        rho,
        rho < 1.0,
        int(joint),
        ("q", "dq", "theta", "dtheta")[state],
        q0,
        Ts,
        B,
        C,
        saturated,
        W,
        noise_std,
        tuple(int(j) for j in locked),
        stick,
        Tr[L],
    )


class _StaticPoint:
    """The plant at rest at pose ``q0`` [rad] in contact: the motor angles θ [rad] whose
    springs hold gravity and the plate, and the accelerometers' specific force there."""

    def __init__(self, plant: SeaRobot, q0: FloatArray):
        n = plant.n
        self.plant, self.q = plant, q0
        self.plates = SpringPlates(plant)
        self._tau_env = self.plates.generalized_force(q0, np.zeros(n), np.zeros(n))
        if not np.any(self.plates.force > 0):
            raise InputError(f"loop analysis: the pose {q0.tolist()} is not in contact")
        self.theta = q0 + (plant.gravity_torque(q0) - self._tau_env) / plant.K
        self._acc_model = TreeAccelModel(plant, SensorGeometry.on_bodies(plant))
        self.state = np.concatenate([q0, np.zeros(n), self.theta, np.zeros(n)])
        self.acc = self.specific(self.state)

    def specific(self, v: FloatArray) -> FloatArray:
        """Accelerometer truth (3 n_s) at plant state v = [q, q̇, θ, θ̇] (θ̇ unused)."""
        plant, n = self.plant, self.plant.n
        q, dq, th = v[:n], v[n : 2 * n], v[2 * n : 3 * n]
        tau_env = self._tau_env
        self.plates.generalized_force(q, dq, tau_env)
        tau = plant.K * (th - q) - plant.C_link * dq + tau_env
        a = plant.forward_dynamics(q, dq, tau)
        h, _ = self._acc_model.evaluate(np.column_stack([q, dq, a]), jacobian=False)
        return cast(FloatArray, h.ravel().copy())

    def measurement(self, t: float) -> Measurement:
        """The noise-free measurement of this point at time ``t`` [s]."""
        n = self.plant.n
        acc = self.acc.reshape(-1, 3).copy()
        return Measurement(t, self.q.copy(), self.theta.copy(), acc, np.full(n, np.nan))


def operating_pose(plant: SeaRobot, sc: ForceStepScenario, iterations: int = 20) -> FloatArray:
    """The static pose at the end of the step: the held joints at their reference, the force
    joint j pressed until the plate's τ_ext,j (Eq. 1 sign) equals the target [rad]."""
    plates = SpringPlates(plant)
    j, target = sc.joint, sc.preload + sc.step
    q = sc.q_press.copy()
    buf = np.zeros(plant.n)

    def tau_ext(x: float) -> float:
        qq = q.copy()
        qq[j] = x
        return -float(plates.generalized_force(qq, np.zeros(plant.n), buf)[j])

    x = float(q[j])
    for _ in range(iterations):
        h = 1e-6
        k = (tau_ext(x + h) - tau_ext(x - h)) / (2 * h)
        if k == 0:
            raise InputError(f"operating pose: joint {j} does not press the plate at q = {x}")
        dx = (target - tau_ext(x)) / k
        x += dx
        if abs(dx) < 1e-12:
            break
    q[j] = x
    return q


def linearise_force_step(
    robot: SeaRobot,
    *,
    settings: ForceControlSettings | None = None,
    env_scale: float = 1.0,
    friction_scale: float = 1.0,
    step: float = 5.0,
    preload: float = 0.5,
    contact: int = 0,
    coupled: bool = True,
    plant: SeaRobot | None = None,
    held_stuck: bool = False,
) -> LoopLinearisation:
    """:func:`linearise_loop` of the force step ``run_force_step`` simulates with the same
    arguments, about its final operating point (:func:`believed_operating_pose`);
    ``coupled`` as in :func:`plant_matrices`. ``held_stuck``: the motors of the joints under
    position control stuck (their Coulomb friction holds them, :func:`plant_matrices`)."""
    sc, controller, plant = build_force_step(
        robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
        step=step, preload=preload, contact=contact, plant=plant,
    )  # fmt: skip
    t_op = 0.5 * (sc.t_step + sc.t_release)
    q0 = believed_operating_pose(controller, plant, operating_pose(plant, sc), t_op)

    def loop(locked: tuple[int, ...]) -> LoopLinearisation:
        return linearise_loop(controller, plant, q0, t_op, coupled=coupled, locked=locked)

    return stuck_loop(loop, controller, plant, t_op, sc.step) if held_stuck else loop(())


def stuck_loop(
    loop: Callable[[tuple[int, ...]], LoopLinearisation],
    controller: ForceController,
    plant: SeaRobot,
    t_op: float,
    step: float,
) -> LoopLinearisation:
    """The loop with the motors of the position-held joints stuck where their friction can
    hold them through the step: ``loop(locked)`` linearised with every held joint's motor
    stuck, then each motor whose friction torque would have to change by more than its
    Coulomb friction f_c (:meth:`LoopLinearisation.stick_torque`, step ``step`` [N·m]) set
    free, until the stuck ones are consistent (stick-slip's sticking phase, which the
    sliding linearisation leaves out: docs/control.md, "Held motors that stick").

    The margin taken is f_c itself: the friction torque at the operating point is taken as
    0 (it is anywhere in ±f_c after position control stops the motor)."""
    locked = tuple(int(j) for j in np.flatnonzero(~np.asarray(controller.force_mask(t_op), bool)))
    while True:
        lin = loop(locked)
        if not locked or not (lin.stable and lin.valid):
            return lin
        need = lin.stick_torque(step)
        held = tuple(j for j, t in zip(locked, need, strict=True) if t <= plant.f_c[j])
        if held == locked:
            return lin
        locked = held


def believed_operating_pose(
    controller: ForceController,
    plant: SeaRobot,
    q_start: FloatArray,
    t_op: float,
    iterations: int = 8,
) -> FloatArray:
    """The closed loop's static pose at the end of the step [rad]: the held joints as in
    ``q_start``, the joints under force control at ``t_op`` moved until the controller's own
    estimate τ̂_ext (a copy of the controller warmed up on the plant at rest there) equals its
    reference τ_d (with the posture term of a multi-joint contact step).

    The resonance-ratio law with the DOB integrates τ_d - τ̂_ext (at rest the motor torque
    grows by J_m K_P (τ_d - τ̂_ext) per tick), so its equilibrium is where the controller
    believes the target is met, not where the plant's τ_ext is (``q_start``:
    :func:`operating_pose`, :func:`contact_operating_pose`). With a believed model that
    differs from the plant (an identified K 9 % off the nominal plant's) the two differ, and
    a loop linearised at the plant's pose wound its force joint up to the torque limit during
    the warm-up (tests/test_loop_analysis.py). Newton steps from ``q_start`` (Jacobian by
    differences of 1e-5 rad); where the models agree the two poses agree to the estimator's
    numerical precision and one evaluation decides it."""
    S = np.flatnonzero(np.asarray(controller.force_mask(t_op), bool))
    q = np.asarray(q_start, float).copy()

    def residual(x: FloatArray) -> FloatArray:
        qq = q.copy()
        qq[S] = x
        ctrl = copy.deepcopy(controller)
        meas = _StaticPoint(plant, qq).measurement(t_op)
        for _ in range(WARMUP_TICKS):
            meas.t = t_op
            ctrl(meas)
        # τ_d and τ̂_ext depend on the measurements alone, not on the motor torque (which
        # winds up at a pose that is not the equilibrium)
        return cast(FloatArray, ctrl.tau_d[S] - ctrl.estimator.out.tau_de[S])

    x = q[S].copy()
    r = residual(x)
    tol = 1e-6 * max(1.0, float(np.max(np.abs(controller.tau_ref(t_op)))))
    h = 1e-5  # [rad]: τ̂_ext is close to affine in q over the Newton steps
    for _ in range(iterations):
        if np.max(np.abs(r)) <= tol:
            break
        J = np.column_stack([(residual(x + h * e) - r) / h for e in np.eye(S.size)])
        x = x - np.linalg.lstsq(J, r, rcond=None)[0]
        r = residual(x)
    if not np.max(np.abs(r)) <= 1e3 * tol:
        names = [plant.joint_names[k] for k in S]
        raise InputError(
            f"operating pose: the controller's τ̂_ext of {names} does not reach its reference "
            f"near the plant's pose (left {np.round(r, 4).tolist()} N·m)"
        )
    q[S] = x
    return q


def contact_operating_pose(setup: ContactForceSetup, iterations: int = 20) -> FloatArray:
    """The static pose at the end of a multi-joint contact-force step [rad]: the held joints
    at their reference, the force joints S at q_post + α J_n,S (J_n at the planned pose: no
    null-space posture error with the planned J_n; with J_n at q̂ the error is of second order
    in α) with α such that the plate's normal force is f_d (Newton)."""
    plan, sc, plant = setup.plan, setup.scenario, setup.plant
    plates = SpringPlates(plant)
    d = np.zeros(plant.n)
    d[list(setup.joints)] = plan.J_n[list(setup.joints)]
    target, buf = plan.preload + plan.step, np.zeros(plant.n)

    def force(a: float) -> float:
        plates.generalized_force(sc.q_press + a * d, np.zeros(plant.n), buf)
        return float(plates.force[plan.contact])

    # pressing deeper is -J_n (the depth grows along -J_n δq: τ_ext = -J_nᵀ f, Eq. 1)
    a = 0.0
    for _ in range(iterations):
        h = 1e-7
        k = (force(a + h) - force(a - h)) / (2 * h)
        if k == 0:
            raise InputError("contact operating pose: the force joints do not press the plate")
        da = (target - force(a)) / k
        a += da
        if abs(da) < 1e-14:
            break
    return sc.q_press + a * d


def linearise_contact_force_step(
    robot: SeaRobot,
    *,
    settings: ForceControlSettings | None = None,
    env_scale: float = 1.0,
    friction_scale: float = 1.0,
    step: float | None = None,
    preload: float | None = None,
    contact: int = 0,
    plant: SeaRobot | None = None,
    joints: str | Sequence[str] | None = None,
    joint_ratio: float = AUTO_RATIO,
    jacobian: str = "estimated",
    held_stuck: bool = False,
) -> LoopLinearisation:
    """:func:`linearise_loop` of the contact-force step ``run_contact_force_step`` simulates
    with the same arguments (``held_stuck`` as in :func:`linearise_force_step`). One force
    joint (``joints`` None): the torque step of its force joint (:func:`linearise_force_step`,
    the same loop). Several: about the loop's equilibrium (:func:`believed_operating_pose`
    from :func:`contact_operating_pose`), ``B`` the response to a change of f_d, scaled so
    that the force joint j of the plan gets a unit change of τ_d,j (``step_response(j)`` reads
    as the torque step's)."""
    setup = build_contact_force_step(
        robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
        step=step, preload=preload, contact=contact, plant=plant, joints=joints,
        joint_ratio=joint_ratio, jacobian=jacobian,
    )  # fmt: skip
    plan, sc = setup.plan, setup.scenario
    if setup.reference is None:
        return linearise_force_step(
            robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
            step=plan.torque_step, preload=plan.torque_preload, contact=contact, plant=plant,
            held_stuck=held_stuck,
        )  # fmt: skip
    main = contact_main_joint(setup)
    direction = np.zeros(robot.n)
    S = list(setup.joints)
    direction[S] = plan.J_n[S] / plan.J_n[main]  # τ_d,S per unit of τ_d,main
    t_op = 0.5 * (sc.t_step + sc.t_release)
    q0 = believed_operating_pose(setup.controller, setup.plant, contact_operating_pose(setup), t_op)

    def loop(locked: tuple[int, ...]) -> LoopLinearisation:
        return linearise_loop(
            setup.controller, setup.plant, q0, t_op, reference=direction, locked=locked
        )

    if not held_stuck:
        return loop(())
    return stuck_loop(loop, setup.controller, setup.plant, t_op, plan.J_n[main] * plan.step)


def contact_main_joint(setup: ContactForceSetup) -> int:
    """The force joint whose τ_ext the linearised contact step reports: the plan's force joint
    if it is in S, else the joint of S with the largest |J_n,j|."""
    S = list(setup.joints)
    if setup.plan.joint in S:
        return setup.plan.joint
    return S[int(np.argmax(np.abs(setup.plan.J_n[S])))]


#: Share of a unit force step the linearised loop must deliver at its end for its overshoot to
#: be judged (:meth:`LoopLinearisation.step_overshoot`).
MIN_DELIVERED = 0.5
#: Pole locations (units of ω_link) tried by :func:`design_poles`, fastest first: the paper's
#: 1, then slower in steps of 0.1 down to 0.5 (above the bound 1/√6 ≈ 0.41 of K_r > 0).
POLE_LADDER = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)
#: Decay a design must show [rad/s]: every pole of the linearised loop at Re s <= -this
#: (slowest time constant 0.5 s), a margin over the boundary Re s = 0 for what the
#: linearisation leaves out (Coulomb friction, quantisation, contact switching).
DECAY_MARGIN = 2.0
#: Largest overshoot [%] of the linearised loop's force step a design may show: the simulated
#: plant adds friction, quantisation and noise, and overshot the linear prediction by up to
#: 1.2 points of the step on the Panda (0.83 % linear, 2.06 % simulated at p = 0.9), so the
#: 2 % bound of the simulated step is kept with 0.5 % on the linear one.
DESIGN_OVERSHOOT = 0.5
#: Plate stiffness factors of the robustness grid (``control --table``) a design must also hold:
#: the linearised loop stable and its step's overshoot at most :data:`ROBUST_OVERSHOOT` [%] on a
#: plate this much softer and stiffer than designed. The UR5 designed on the nominal plate alone
#: got 0.8 ω_link (with the coupling out of τ_dis) and overshot 21.3 % at K_env × 2 (linearised
#: 18.2 %); the rig's paper poles give 8.6 % (linearised) at × 0.5 (docs/control.md).
ROBUST_ENV_SCALES = (2.0, 0.5)
#: Largest linearised overshoot [%] at :data:`ROBUST_ENV_SCALES`: the grid's bound (issue 13).
ROBUST_OVERSHOOT = 10.0


#: Largest standard deviation of the true τ_ext, as a fraction of the step, that the sensors'
#: noise and the encoders' quantisation may drive through the linearised loop of a design
#: (:meth:`LoopLinearisation.noise_rms`): two σ inside the 2 % settling band of the step.
#: The bundled robots' designs are at 0.06-0.61 % (the UR5's, from its accelerometers); the
#: Talos left arm as ``init`` configures it at 1.10 %, 69 % of the variance from the 17-bit
#: link encoder of its force joint (K Δq = 0.575 N·m, 11.5 % of the step; docs/control.md).
NOISE_BOUND = 0.01
#: Most extra encoder bits :func:`sensor_limit` tries before it gives up.
MAX_EXTRA_BITS = 8


def speed_limits(robot: SeaRobot) -> FloatArray:
    """The URDF velocity limits [rad/s] (n,), inf where the URDF gives none: a design
    requirement on the linearised step's link and motor speeds
    (:meth:`LoopLinearisation.peak_speeds`). Beyond ``gating.SPEED_FACTOR`` times the limit
    the estimator's input gate takes an encoder step for impossible and drops the sample;
    the loop then runs on the filters' predictions, which the linearisation does not see
    (the ASR two-DOF at the paper's poles: 3.4 times its 1 rad/s, spun J1 by 124 rad)."""
    vel = np.asarray(robot.model.velocityLimit, float)
    return cast(FloatArray, np.where(np.isfinite(vel) & (vel > 0) & (vel < 1e10), vel, np.inf))


def speed_ratio(lin: LoopLinearisation, limits: FloatArray, step: float) -> tuple[float, int, str]:
    """(largest peak speed / URDF velocity limit over the joints' links and motors, that
    joint, "link" or "motor") of ``lin``'s step of ``step`` [N·m]; inf if unstable."""
    dq, dtheta = lin.peak_speeds(step)
    link, motor = dq / limits, dtheta / limits
    j_link, j_motor = int(np.argmax(link)), int(np.argmax(motor))
    if motor[j_motor] > link[j_link]:
        return float(motor[j_motor]), j_motor, "motor"
    return float(link[j_link]), j_link, "link"


def noise_channels(robot: SeaRobot) -> tuple[str, ...]:
    """Names of the measured channels of :attr:`LoopLinearisation.noise_std`, in order."""
    return (
        *(f"link encoder of {j}" for j in robot.joint_names),
        *(f"motor encoder of {j}" for j in robot.joint_names),
        *(f"accelerometer {a} {ax}" for a in robot.sensor_names for ax in "xyz"),
    )


def with_encoder_bits(
    robot: SeaRobot, kind: str, bits: int, joints: Sequence[int] | None = None
) -> SeaRobot:
    """A copy of ``robot`` (its calibration kept) whose ``kind`` ("link" or "motor") encoders
    on ``joints`` (default: every joint) have ``bits`` bits per revolution; ``robot`` is left
    unchanged."""
    if kind not in ("link", "motor"):
        raise InputError(f"encoder kind must be 'link' or 'motor', got {kind!r}")
    which = range(robot.n) if joints is None else joints
    names = {robot.joint_names[i] for i in which}
    cfg_joints = [
        j.model_copy(update={f"{kind}_encoder_bits": bits}) if j.name in names else j
        for j in robot.config.joints
    ]
    out = copy.copy(robot)
    out.config = robot.config.model_copy(update={"joints": cfg_joints})
    attr = f"{kind}_encoder_step"
    step = getattr(robot, attr).copy()
    for i in which:
        step[i] = 2 * math.pi / 2**bits / (robot.gear_ratio[i] if kind == "motor" else 1.0)
    setattr(out, attr, step)
    return out


@dataclass(frozen=True)
class SensorLimit:
    """What bounds the sensor-driven residual of a design (:func:`sensor_limit`).

    Attributes:
        channel: the measured channel with the largest share of the variance
            (:func:`noise_channels`). share: that share [-].
        sigma: the linearised σ of the true τ_ext [% of the step].
        resolution: for an encoder, K Δq of its joint [N·m] (the spring torque one count
            stands for; nan for an accelerometer) and ``resolution_pct`` the same [% of step].
        bits, bits_needed: the encoder's bits and the fewest that, on every joint's encoder of
            that kind, bring σ within :data:`NOISE_BOUND` (re-linearised with them; None: not an
            encoder, or not within :data:`MAX_EXTRA_BITS` more). sigma_needed: σ [% of the
            step] with ``bits_needed``. Every joint's, not only the dominant one's: the
            quantisers of the held joints add little to the linearised σ, but in the
            simulation of the Talos arm each of them alone left at 17 bits, the others at 18,
            keeps the step above its bars (2.3-2.5 % overshoot; docs/control.md).
    """

    channel: str
    share: float
    sigma: float
    resolution: float
    resolution_pct: float
    bits: int | None
    bits_needed: int | None
    sigma_needed: float

    def describe(self) -> str:
        what = f"{self.share * 100:.0f} % of its variance from the {self.channel}" + (
            ""
            if math.isnan(self.resolution)
            else f" (K Δq = {self.resolution:.3g} N·m, {self.resolution_pct:.1f} % of the step, "
            f"{self.bits} bits)"
        )
        fix = (
            f"{self.channel.split(' of ')[0]}s of {self.bits_needed} bits on every joint would "
            f"give {self.sigma_needed:.2f} % (linearised)"
            if self.bits_needed is not None
            else f"no finer encoder within {MAX_EXTRA_BITS} bits brings it there"
        )
        return (
            f"the sensors drive σ(τ_ext) = {self.sigma:.2f} % of the step through the loop "
            f"(bound {NOISE_BOUND * 100:g} %), {what}: no pole location fixes a sensor's "
            f"resolution; {fix}"
        )


def sensor_limit(
    lin: LoopLinearisation,
    joint: int,
    step: float,
    relinearise: Callable[[SeaRobot, SeaRobot], LoopLinearisation],
    robot: SeaRobot,
    plant: SeaRobot,
) -> SensorLimit:
    """The channel that dominates ``lin``'s sensor-driven σ of τ_ext on ``joint`` (step
    ``step`` [N·m]) and, when it is an encoder, the fewest bits that bring σ within
    :data:`NOISE_BOUND` with every joint's encoder of that kind at those bits
    (:attr:`SensorLimit.bits_needed`): first estimated from the quantisation variance's
    4^-bits scaling, then checked by ``relinearise(robot', plant')`` with those encoders on both
    robots (the estimator's encoder variance changes with them), one bit more at a time."""
    var = lin.noise_variances(joint)
    step = abs(step)
    k = int(np.argmax(var))
    names = noise_channels(plant)
    sigma = 100.0 * math.sqrt(float(var.sum())) / step
    n = plant.n
    if k >= 2 * n:
        return SensorLimit(names[k], float(var[k] / var.sum()), sigma, math.nan, math.nan,
                           None, None, math.nan)  # fmt: skip
    kind, i = ("link", k) if k < n else ("motor", k - n)
    bits = int(getattr(plant.config.joint(plant.joint_names[i]), f"{kind}_encoder_bits"))
    q_step = float(getattr(plant, f"{kind}_encoder_step")[i])
    resolution = float(plant.K[i]) * q_step
    bound2 = (NOISE_BOUND * step) ** 2
    rest = float(var.sum() - var[k])
    extra = 1
    if rest < bound2:
        extra = max(1, math.ceil(0.5 * math.log2(float(var[k]) / (bound2 - rest))))
    needed, sigma_needed = None, math.nan
    while extra <= MAX_EXTRA_BITS:
        b = bits + extra
        finer = relinearise(with_encoder_bits(robot, kind, b), with_encoder_bits(plant, kind, b))
        sigma_b = 100.0 * finer.noise_rms(joint) / step
        if sigma_b <= NOISE_BOUND * 100.0:
            needed, sigma_needed = b, sigma_b
            break
        extra += 1
    return SensorLimit(
        names[k], float(var[k] / var.sum()), sigma, resolution, 100.0 * resolution / step,
        bits, needed, sigma_needed,
    )  # fmt: skip


@dataclass(frozen=True)
class PoleDesign:
    """Outcome of :func:`design_poles`.

    Attributes:
        poles: the chosen four poles (units of ω_link), or None if no rung passed.
        tried: (p, largest Re s [rad/s] of the linearised loop, its joint, the linearised
            step's overshoot [%], the largest linearised overshoot [%] at
            :data:`ROBUST_ENV_SCALES` (nan where not evaluated), the sensor-driven σ of τ_ext
            [% of the step]) per rung tried.
        robust: whether the chosen poles also hold :data:`ROBUST_ENV_SCALES` (False: no rung
            did, and the poles are the fastest that meet the nominal requirements).
        quiet: whether the chosen poles keep the sensor-driven σ within :data:`NOISE_BOUND`
            (False: no rung does; ``limit`` says which sensor sets it).
        limit: :class:`SensorLimit` of the chosen rung when not ``quiet``.
        environment: when no rung is stable (the force step), why: the loop unstable already
            under position control alone, or the held joints that carry the growing mode, or
            what the force joint presses (:meth:`SeenEnvironment.describe` and ω_link Ts);
            else None.
        stuck: (p, the linearised step's overshoot [%] with the held motors that can stick
            stuck (:func:`stuck_loop`), those joints) per rung where it was evaluated.
        speeds: (p, the largest peak speed of the linearised step over the URDF velocity
            limit (:func:`speed_ratio`), its joint, "link" or "motor") per rung; a rung above
            1 is not admissible.
    """

    poles: tuple[float, float, float, float] | None
    tried: tuple[tuple[float, float, int, float, float, float], ...]
    robust: bool = True
    quiet: bool = True
    limit: SensorLimit | None = None
    environment: str | None = None
    stuck: tuple[tuple[float, float, tuple[int, ...]], ...] = ()
    speeds: tuple[tuple[float, float, int, str], ...] = ()

    def describe(self, joint_names: tuple[str, ...]) -> str:
        stuck = {p: (os, locked) for p, os, locked in self.stuck if locked}

        def held(p: float) -> str:
            return f" (held motors stuck: {stuck[p][0]:.2f} %)" if p in stuck else ""

        over = {p: (r, j, part) for p, r, j, part in self.speeds if r > 1.0}

        def fast(p: float) -> str:
            if p not in over or not math.isfinite(over[p][0]):
                return ""
            r, j, part = over[p]
            return f", {part} speed {r:.2f} × {joint_names[j]}'s URDF velocity limit"

        rungs = ", ".join(
            f"p = {p:g}: max Re s = {re:+.1f} rad/s ({joint_names[j]}), overshoot {os:.2f} %"
            + held(p)
            + (
                ""
                if math.isnan(rob) or stuck.get(p, (0.0,))[0] > DESIGN_OVERSHOOT
                else f" (K_env x0.5/x2: {rob:.2f} %)"
            )
            + ("" if math.isnan(sig) else f", sensor σ {sig:.2f} %")
            + fast(p)
            for p, re, j, os, rob, sig in self.tried
        )
        chosen = f"poles {self.poles[0]:g} × ω_link" if self.poles else "NO admissible poles"
        if self.poles and not self.robust:
            chosen += (
                f" (the fastest nominal rung: NONE holds the plate x0.5 and x2 within "
                f"{ROBUST_OVERSHOOT:g} % and the held motors stuck within "
                f"{DESIGN_OVERSHOOT:g} %)"
            )
        at = self.poles[0] if self.poles and self.poles[0] in stuck else next(iter(stuck), None)
        if at is not None:
            names = "+".join(joint_names[k] for k in stuck[at][1])
            rungs += f"; the held motors whose friction holds them through the step: {names}"
        out = (
            f"{chosen} (linearised sampled loop; {rungs}; required max Re s ≤ "
            f"-{DECAY_MARGIN:g} rad/s and overshoot ≤ {DESIGN_OVERSHOOT:g} % (also with the "
            f"held motors that can stick stuck), ≤ {ROBUST_OVERSHOOT:g} % with the plate x0.5 "
            f"and x2, sensor σ ≤ {NOISE_BOUND * 100:g} % of the step"
            + (", link and motor speeds ≤ the URDF velocity limits" if over else "")
            + ")"
        )
        if self.environment:
            out += f"\nwhy: {self.environment}"
        if self.poles and not self.quiet:
            out += (
                "\nWARNING: NO pole location keeps the sensor-driven residual within "
                f"{NOISE_BOUND * 100:g} % of the step"
                + (f": {self.limit.describe()}" if self.limit else "")
                + "; the step is expected to miss its 2 % band"
            )
        return out


#: The largest excursion, in σ, that the sensors' noise explains in the residual oscillation
#: (half peak-to-peak over the last 0.5 s of the hold, 250 ticks): Gaussian noise's expected
#: half peak-to-peak over 250 samples is 2.8 σ; 3.5 leaves room for the linearised σ being
#: short of the simulated one (docs/control.md, "Limitations").
NOISE_PEAK = 3.5


def residual_is_noise(run: ForceStepRun, lin: LoopLinearisation, noise_scale: float = 1.0) -> bool:
    """Whether a simulated force step whose residual oscillation exceeds the instability
    criterion (:func:`~sea_multilink.experiments.force_step.simulated_stable`) is the sensors'
    noise instead: the linearised loop ``lin`` is valid and stable and the residual is within
    :data:`NOISE_PEAK` σ of the sensor-driven σ of τ_ext it predicts
    (:meth:`LoopLinearisation.noise_rms`, times max(1, ``noise_scale``), the run's sensor noise
    against the nominal: a bound, the quantisers are not scaled). A noise-limited arm (the
    iiwa14 as init configures it: σ 4.6 % of the step) is then not reported as unstable."""
    if simulated_stable(run) or not (lin.valid and lin.stable) or lin.W is None:
        return False
    sigma = lin.noise_rms(run.scenario.joint) * max(1.0, noise_scale)
    return bool(math.isfinite(sigma) and run.metrics.oscillation <= NOISE_PEAK * sigma)


#: Damping ratios of every joint's locked-motor link mode (at the operating pose) tried, in
#: this order, when the position-held loop grows (:func:`held_loop`): which link-side damping
#: would hold it.
HELD_DAMPING_LADDER = (0.001, 0.003, 0.01, 0.03)


def link_damping_ratio(robot: SeaRobot, q: FloatArray) -> FloatArray:
    """ζ_j = C_link,j / (2 √(K_j M_jj(q))) (n,): the damping ratio ``link_viscous`` gives joint
    j's locked-motor link mode at pose q [rad] (the link on its spring, the motor and the other
    joints held)."""
    return robot.C_link / (2.0 * np.sqrt(robot.K * np.diag(robot.mass_matrix(q))))


def with_link_damping(robot: SeaRobot, zeta: float, q: FloatArray) -> SeaRobot:
    """``robot`` with each joint's ``link_viscous`` raised to at least ``zeta`` of its
    locked-motor link mode at pose q (:func:`link_damping_ratio`); ``robot`` is unchanged."""
    C = np.maximum(robot.C_link, 2.0 * zeta * np.sqrt(robot.K * np.diag(robot.mass_matrix(q))))
    return robot.with_joint_values(link_viscous=C)


@dataclass(frozen=True)
class HeldLoop:
    """The force step's loop before the switch to force control (every joint position-held by
    the motor PD) and, when it grows, what link-side damping would hold it.

    Attributes:
        loop: its linearisation (:func:`linearise_loop`).
        zeta: each joint's :func:`link_damping_ratio` at the operating pose (n,).
        motor_share: |δθ_j| / |δq_j| in the dominant mode's eigenvector, j its joint: how much
            the motor moves in it against the link (a motor that barely moves cannot damp it).
        tried: (ζ, max Re s [rad/s]) per rung of :data:`HELD_DAMPING_LADDER`, every joint's
            ``link_viscous`` raised to that ζ, up to the first that decays at
            :data:`DECAY_MARGIN` (empty when the loop does not grow).
    """

    loop: LoopLinearisation
    zeta: FloatArray
    motor_share: float
    tried: tuple[tuple[float, float], ...] = ()

    @property
    def holds_from(self) -> float | None:
        """The smallest ζ tried that decays at :data:`DECAY_MARGIN`, or None."""
        ok = [z for z, re in self.tried if re <= -DECAY_MARGIN]
        return ok[0] if ok else None


def held_loop(robot: SeaRobot, sc: ForceStepScenario, *, settings: ForceControlSettings,
              contact: int = 0, plant: SeaRobot | None = None) -> HeldLoop:  # fmt: skip
    """Linearise the force step's loop at its operating pose before the switch (every joint
    under :class:`~sea_multilink.control.position.MotorPositionPD`) and, when it grows, the
    same loop with every joint's link damping raised along :data:`HELD_DAMPING_LADDER`."""

    def alone(sim_robot: SeaRobot) -> LoopLinearisation:
        _, ctrl, sim = build_force_step(robot, settings=settings, contact=contact, plant=sim_robot)
        return linearise_loop(ctrl, sim, q0, 0.5 * (sc.t_touch + sc.t_switch))

    base = plant or robot
    q0 = operating_pose(base, sc)
    loop = alone(base)
    n, j = robot.n, loop.dominant_joint
    z, V = np.linalg.eig(loop.A)
    v = V[:, int(np.argmax(np.abs(z)))]
    share = float(abs(v[2 * n + j]) / max(abs(v[j]), 1e-300))
    tried: list[tuple[float, float]] = []
    if not loop.dominant_pole.real < 0.0:
        for zeta in HELD_DAMPING_LADDER:
            re = float(alone(with_link_damping(base, zeta, q0)).dominant_pole.real)
            tried.append((zeta, re))
            if re <= -DECAY_MARGIN:
                break
    return HeldLoop(loop, link_damping_ratio(base, q0), share, tuple(tried))


def no_poles_reason(
    robot: SeaRobot,
    sc: ForceStepScenario,
    tried: tuple[tuple[float, float, int, float, float, float], ...],
    held: HeldLoop,
) -> str:
    """Why no rung of the force step's design is stable (:attr:`PoleDesign.environment`), from
    the rungs ``tried`` and ``held``, the same loop before the switch to force control (every
    joint position-held), in this order: the arm unstable under position control alone (no
    pole of the force loop fixes it; the mode, how much the motor moves in it, the link damping
    that would hold it); the growing mode on held joints at some rung (the force loop drives
    them through the coupling); else what the force joint presses
    (:class:`~sea_multilink.experiments.force_step.SeenEnvironment`: a soft environment,
    docs/control.md "Soft environments")."""
    j = sc.joint
    Ts = robot.config.Ts
    omega_ts = math.sqrt(robot.K[j] / robot.mass_matrix(sc.q_press)[j, j]) * Ts
    seen = f"{sc.seen.describe(robot)}; ω_link Ts = {omega_ts:.3g}"
    alone = held.loop
    if not alone.dominant_pole.real < 0.0:
        k = alone.dominant_joint
        name, w = robot.joint_names[k], abs(alone.dominant_pole.imag)
        rungs = ", ".join(f"ζ ≥ {z * 100:g} %: {re:+.2f} rad/s" for z, re in held.tried)
        z_ok = held.holds_from
        if z_ok is None:
            remedy = f"no link damping up to {HELD_DAMPING_LADDER[-1] * 100:g} % holds it"
        else:
            C_ok = 2.0 * z_ok * math.sqrt(robot.K[k] * robot.mass_matrix(alone.q0)[k, k])
            remedy = (
                f"it holds from ζ = {z_ok * 100:g} % ({name}'s link_viscous "
                f"{max(C_ok, robot.C_link[k]):.3g} N·m·s/rad)"
            )
        share = f"In that mode the motor moves {held.motor_share * 100:.1f} % of the link"
        if w > 0.0 and held.motor_share < 0.5:  # a link ringing the motor barely takes part in
            share += (
                f": the held joints' motor PD (K_p = {DEFAULT_KP_OVER_K:g} K on the motor angle, "
                f"sampled at Ts = {Ts:g} s) feeds it faster than the link's damping takes it out"
            )
        return (
            "under position control alone (every joint held, before the switch to force "
            f"control) the linearised loop already grows at {alone.dominant_pole.real:+.2f} "
            f"rad/s ({w / (2 * math.pi):.0f} Hz, ω Ts = {w * Ts:.2f}) on {name}'s "
            f"{alone.dominant_state}: no pole of the force loop fixes that. {share} "
            f"(link_viscous = {robot.C_link[k]:.3g} N·m·s/rad gives {name}'s locked-motor link "
            f"mode ζ = {held.zeta[k]:.2g} at this pose). With every joint's link damping raised "
            f"to {rungs}: {remedy}. Measure link_viscous (sea-multilink identify) rather than "
            f"keep a placeholder, or shorten Ts ({seen})"
        )
    held_joints = sorted({int(t[2]) for t in tried if t[1] > -DECAY_MARGIN and int(t[2]) != j})
    if held_joints:
        p, re, k = tried[-1][:3]
        return (
            f"the growing mode is on the held joint(s) "
            f"{', '.join(robot.joint_names[i] for i in held_joints)} at "
            f"{sum(int(t[2]) != j for t in tried)} of {len(tried)} rungs (at p = {p:g}: "
            f"{re:+.1f} rad/s on {robot.joint_names[k]}): the force loop drives the "
            'position-held joints through the coupling (docs/control.md, "The UR5 and the '
            f'Z1", "Soft environments"); {seen}; what helps: stiffer held joints, poles '
            "slower than the ladder's"
        )
    return (
        f"{seen}. The softer the environment is against the spring and the larger ω_link Ts, "
        'the slower the fastest stable poles (one joint: docs/control.md, "Soft '
        'environments"); what helps: a stiffer plate or stiffer held joints, a shorter Ts'
    )


#: The SEA parameters :func:`model_differences` compares: (attribute, name, unit).
_SEA_PARAMETERS = (
    ("K", "K", "N·m/rad"), ("J_m", "J_m", "kg·m²"), ("f_v", "f_v", "N·m·s/rad"),
    ("f_c", "f_c", "N·m"), ("C_link", "C_link", "N·m·s/rad"),
)  # fmt: skip


def model_differences(believed: SeaRobot, plant: SeaRobot, rel: float = 1e-6) -> list[str]:
    """The SEA parameters where the controller's model ``believed`` (calibrated) and the
    ``plant`` (simulated, nominal) differ by more than ``rel``, one "K of joint4: 3700
    believed, 4100 simulated N·m/rad" per parameter and joint, and a line for the link
    inertias (URDF masses and inertias the calibration replaced).

    What they mean for the force loop: the loop settles where its own τ̂_ext meets τ_d
    (:func:`believed_operating_pose`), so a K off by ε moves the true τ_ext by ε times the
    spring's whole torque (gravity and preload included), not just ε of the step.
    """
    out = []
    for attr, name, unit in _SEA_PARAMETERS:
        b, p = getattr(believed, attr), getattr(plant, attr)
        for j in np.flatnonzero(np.abs(b - p) > rel * np.maximum(np.abs(p), 1e-12)):
            out.append(
                f"{name} of {believed.joint_names[j]}: {b[j]:.4g} believed, {p[j]:.4g} "
                f"simulated {unit}"
            )
    links = zip(believed.model.inertias, plant.model.inertias, strict=True)
    if any(not np.allclose(a.toDynamicParameters(), b.toDynamicParameters(), rtol=rel)
           for a, b in links):  # fmt: skip
        out.append("link masses or inertias (the calibrated link parameters)")
    return out


def design_poles(
    robot: SeaRobot,
    *,
    contact: int = 0,
    settings: ForceControlSettings | None = None,
    plant: SeaRobot | None = None,
    contact_joints: str | Sequence[str] | None = None,
    joint_ratio: float = AUTO_RATIO,
    jacobian: str = "estimated",
) -> PoleDesign:
    """The fastest four equal poles on :data:`POLE_LADDER` whose linearised force-step loop
    (:func:`linearise_force_step`, nominal plant) decays at least at :data:`DECAY_MARGIN`,
    whose linearised step overshoots by at most :data:`DESIGN_OVERSHOOT`, also with the
    position-held motors that their friction can hold stuck (:func:`stuck_loop`), which stays
    stable with at most :data:`ROBUST_OVERSHOOT` on the plate scaled by
    :data:`ROBUST_ENV_SCALES`, and whose sensor-driven σ of τ_ext stays within
    :data:`NOISE_BOUND` of the step: the paper's ω_link where the sampled, coupled loop allows
    it, slower where it does not (docs/control.md, "Why arm3 was unstable"). If no rung is
    quiet enough, the fastest that meets the rest, marked not ``quiet``, with the
    :class:`SensorLimit` that sets the residual (docs/control.md, "The Talos left arm"); if
    no rung holds the scaled plates, the fastest rung that meets the nominal requirements,
    marked not robust.

    ``contact_joints`` (not None): the same on the multi-joint contact-force step
    (:func:`linearise_contact_force_step` with ``joint_ratio`` and ``jacobian``)."""
    base = settings or ForceControlSettings()
    simulated = plant or robot

    def linearise(
        s: ForceControlSettings,
        env_scale: float = 1.0,
        believed: SeaRobot = robot,
        sim: SeaRobot = simulated,
        held_stuck: bool = False,
    ) -> LoopLinearisation:
        if contact_joints is None:
            return linearise_force_step(
                believed, settings=s, contact=contact, plant=sim, env_scale=env_scale,
                held_stuck=held_stuck,
            )  # fmt: skip
        return linearise_contact_force_step(
            believed, settings=s, contact=contact, plant=sim, env_scale=env_scale,
            joints=contact_joints, joint_ratio=joint_ratio, jacobian=jacobian,
            held_stuck=held_stuck,
        )  # fmt: skip

    if contact_joints is None:
        sc = force_step_scenario(robot, contact=contact)
        j, step = sc.joint, abs(sc.step)
    else:
        setup = build_contact_force_step(
            robot, contact=contact, joints=contact_joints, joint_ratio=joint_ratio
        )
        j = contact_main_joint(setup)
        step = abs(setup.plan.J_n[j] * setup.plan.step)
    tried = []
    stuck: list[tuple[float, float, tuple[int, ...]]] = []
    speeds: list[tuple[float, float, int, str]] = []
    limits = speed_limits(simulated)
    nominal: tuple[float, float, float, float] | None = None
    noisy: tuple[tuple[float, float, float, float], LoopLinearisation] | None = None
    for p in POLE_LADDER:
        s = dataclasses.replace(base, poles=(p, p, p, p))
        lin = linearise(s)
        re = float(lin.dominant_pole.real)
        os = lin.step_overshoot(j)
        sigma = 100.0 * lin.noise_rms(j) / step
        speeds.append((p, *speed_ratio(lin, limits, step)))
        robust = math.nan
        if re <= -DECAY_MARGIN and os <= DESIGN_OVERSHOOT and speeds[-1][1] <= 1.0:
            nominal = nominal or (p, p, p, p)
            # the held motors that their friction holds through the step (stick-slip's
            # sticking phase): the init Z1 overshot 11.57 % at 0.9 with the sliding loop's
            # 0.02 % (docs/control.md, "Held motors that stick")
            sticky = linearise(s, held_stuck=True)
            stuck.append((p, sticky.step_overshoot(j), sticky.locked))
            robust = 0.0 if stuck[-1][1] <= DESIGN_OVERSHOOT else math.inf
            for scale in ROBUST_ENV_SCALES:
                if robust > ROBUST_OVERSHOOT:
                    break
                robust = max(robust, linearise(s, scale).step_overshoot(j))
        tried.append((p, re, lin.dominant_joint, os, robust, sigma))
        if robust <= ROBUST_OVERSHOOT:
            if sigma <= NOISE_BOUND * 100.0:
                return PoleDesign(
                    (p, p, p, p), tuple(tried), stuck=tuple(stuck), speeds=tuple(speeds)
                )
            noisy = noisy or ((p, p, p, p), lin)
    if noisy is not None:
        poles, lin = noisy
        chosen = dataclasses.replace(base, poles=poles)
        limit = sensor_limit(
            lin, j, step, lambda b, sim: linearise(chosen, believed=b, sim=sim), robot,
            simulated,
        )  # fmt: skip
        return PoleDesign(
            poles, tuple(tried), quiet=False, limit=limit, stuck=tuple(stuck),
            speeds=tuple(speeds),
        )  # fmt: skip
    sig = {t[0]: t[5] for t in tried}
    quiet = nominal is None or sig[nominal[0]] <= NOISE_BOUND * 100.0
    environment = None
    too_fast = [
        (p, r, k, part)
        for (p, re, _, os, _, _), (_, r, k, part) in zip(tried, speeds, strict=True)
        if re <= -DECAY_MARGIN and os <= DESIGN_OVERSHOOT and r > 1.0
    ]
    if nominal is None and too_fast:
        environment = too_fast_reason(robot, too_fast[-1], step, limits)
    elif nominal is None and contact_joints is None:
        # the same loop before the switch to force control: every joint position-held
        held = held_loop(robot, sc, settings=base, contact=contact, plant=simulated)
        environment = no_poles_reason(robot, sc, tuple(tried), held)
    return PoleDesign(
        nominal, tuple(tried), robust=nominal is None, quiet=quiet, environment=environment,
        stuck=tuple(stuck), speeds=tuple(speeds),
    )  # fmt: skip


def too_fast_reason(
    robot: SeaRobot, slowest: tuple[float, float, int, str], step: float, limits: FloatArray
) -> str:
    """Why no rung is admissible when the slowest one that meets the loop's other nominal
    requirements asks a joint for more than its URDF velocity limit (``slowest``: an entry of
    :attr:`PoleDesign.speeds`), and the largest step that would keep within it (the
    linearised speeds are proportional to the step) [N·m]."""
    p, ratio, k, part = slowest
    name = robot.joint_names[k]
    return (
        f"at p = {p:g} the linearised step of {step:g} N·m drives {name}'s {part} at "
        f"{ratio * limits[k]:.3g} rad/s, {ratio:.2f} × its URDF velocity limit "
        f"{limits[k]:g} rad/s (beyond {SPEED_FACTOR:g} × the estimator's input gate drops the "
        f"encoder samples as impossible and the loop runs on its predictions); a step of at "
        f"most {step / ratio:.3g} N·m keeps within it, or raise the URDF's velocity limit if "
        f"the joint is rated faster"
    )


__all__ = [
    "DESIGN_OVERSHOOT",
    "HELD_DAMPING_LADDER",
    "MAX_EXTRA_BITS",
    "MIN_DELIVERED",
    "NOISE_BOUND",
    "NOISE_PEAK",
    "POLE_LADDER",
    "ROBUST_ENV_SCALES",
    "ROBUST_OVERSHOOT",
    "HeldLoop",
    "LoopLinearisation",
    "PoleDesign",
    "SensorLimit",
    "believed_operating_pose",
    "contact_main_joint",
    "contact_operating_pose",
    "design_poles",
    "held_loop",
    "linearise_contact_force_step",
    "linearise_force_step",
    "linearise_loop",
    "link_damping_ratio",
    "model_differences",
    "no_poles_reason",
    "noise_channels",
    "operating_pose",
    "plant_matrices",
    "residual_is_noise",
    "sensor_limit",
    "speed_limits",
    "speed_ratio",
    "stuck_loop",
    "too_fast_reason",
    "with_encoder_bits",
    "with_link_damping",
]
