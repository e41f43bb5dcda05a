"""Linearised closed loop of one joint of :class:`~sea_multilink.control.force.ForceController`
(resonance ratio + compensation + DOB), built from the same functions the controller runs.

Plant (linear, no friction, the environment a spring K_env at the link, Eq. 1-2):

    J_link q̈ = K (θ - q) - K_env q,     J_m θ̈ = τ_m - K (θ - q)

discretised exactly over Ts with τ_m held (zero-order hold, as the simulator holds it).
The controller's pieces (:func:`resonance_ratio.acceleration`,
:func:`compensation.disturbance`, :func:`compensation.acceleration`,
:class:`MotorDisturbanceObserver`) are fed the exact signals: τ_out = K_env q, θ̇, q̇, q̈
and τ_sp = K (θ - q). The closed loop is linear, so its transition matrix is obtained column
by column by stepping those functions from unit states; the poles are s = ln(z) / Ts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from sea_multilink.control import compensation as comp
from sea_multilink.control import resonance_ratio as rr
from sea_multilink.control.dob import MotorDisturbanceObserver

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: State of the linear loop: plant [q, q̇, θ, θ̇], DOB filter state, τ_m of the last tick,
#: the disturbance filter's state.
STATE = ("q", "dq", "theta", "dtheta", "dob_z", "tau_m_prev", "dis_rest")


@dataclass(frozen=True)
class LinearLoop:
    """Discrete closed loop x⁺ = A x + B τ_d, τ_out = C x (x as in ``STATE``).

    Attributes:
        A: transition matrix (7, 7). B: input column of τ_d [N·m] (7,). C: output row of
            τ_out = K_env q (7,). poles: the four poles of the force loop, ln(z) / Ts
            [rad/s] (the plant's modes, the four slowest; the filters' own poles are left out).
        all_poles: every eigenvalue as ln(z) / Ts. omega_link: sqrt(K / J_link) [rad/s].
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    poles: ComplexArray
    all_poles: ComplexArray
    omega_link: float


def linear_loop(
    K: float,
    J_link: float,
    J_m: float,
    K_env: float,
    Ts: float,
    *,
    K_env_design: float | None = None,
    poles: tuple[float, float, float, float] = rr.PAPER_POLES,
    dob_cutoff: float = 250.0,
    dis_cutoff_ratio: float = 10.0,
    compensation: bool = True,
    dob: bool = True,
) -> LinearLoop:
    """Transition matrix and poles of one joint's closed loop (module docstring).

    ``K_env`` is the plant's environment stiffness, ``K_env_design`` (default ``K_env``) the
    controller's."""
    Ke_d = K_env if K_env_design is None else K_env_design
    gains = rr.design([K], [J_link], [Ke_d], poles)
    wl = float(gains.omega_link[0])
    F = np.zeros((5, 5))
    F[0, 1] = 1.0
    F[1, 0], F[1, 2] = -(K + K_env) / J_link, K / J_link
    F[2, 3] = 1.0
    F[3, 0], F[3, 2], F[3, 4] = K / J_m, -K / J_m, 1.0 / J_m
    E = expm(F * Ts)
    Ad, Bd = E[:4, :4], E[:4, 4]
    Kv, Jv, Jmv = np.array([K]), np.array([J_link]), np.array([J_m])
    m = len(STATE)

    def tick(x: FloatArray, tau_d: float = 0.0) -> FloatArray:
        filt = comp.DisturbanceFilter(dis_cutoff_ratio * wl, Ts, 1)
        filt.set_state(x[6:7])
        obs = MotorDisturbanceObserver(Jmv, dob_cutoff, Ts)
        obs.set_state(x[4:5])
        q, dq, th, dth = x[:4]
        tau_sp = Kv * (th - q)
        ddq = (tau_sp - K_env * q) / J_link
        tau_dis, dtau_dis, ddtau_dis = np.zeros(1), np.zeros(1), np.zeros(1)
        comp.disturbance(
            Kv, Jv, np.array([Ke_d]), np.array([th]), np.array([q]), np.array([dq]), ddq,
            tau_dis, dtau_dis, ddtau_dis,
        )  # fmt: skip
        filt.step(tau_dis, np.array([Ke_d]), np.array([q]))
        obs.update(np.array([x[5]]), tau_sp, np.array([dth]))
        a = rr.acceleration(
            gains, np.array([tau_d]), np.array([K_env * q]), np.array([dth]), np.array([dq]),
            tau_sp, np.zeros(1),
        )  # fmt: skip
        if compensation:
            a += comp.acceleration(
                tau_dis, dtau_dis, ddtau_dis, Kv, gains.K_D, gains.K_r, np.zeros(1)
            )
        tau_m = obs.torque(a, tau_sp, np.zeros(1)) if dob else Jmv * a + tau_sp
        out = np.empty(m)
        out[:4] = Ad @ x[:4] + Bd * tau_m[0]
        out[4], out[5], out[6] = obs.z[0], tau_m[0], filt.rest[0]
        return out

    A = np.column_stack([tick(e) for e in np.eye(m)])
    B = tick(np.zeros(m), 1.0)
    C = np.zeros(m)
    C[0] = K_env
    z = np.linalg.eigvals(A)
    z = z[np.abs(z) > 1e-12]  # the held torque's state has z = 0 (no dynamics)
    s = np.log(z.astype(complex)) / Ts
    s = s[np.argsort(np.abs(s))]
    return LinearLoop(A, B, C, s[:4], s, wl)


def step_response(loop: LinearLoop, n: int) -> FloatArray:
    """τ_out [N·m] over n ticks after a unit step of τ_d [N·m] from rest."""
    x = np.zeros(loop.A.shape[0])
    y = np.empty(n)
    for k in range(n):
        y[k] = loop.C @ x
        x = loop.A @ x + loop.B
    return y
