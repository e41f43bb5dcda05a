"""Compiled (numba) elementwise parts of the integration step.

Why not numpy here: a step is a dozen elementwise operations on n-vectors (n = 1..7), each
about 0.5 µs of numpy call overhead, which made them cost more than Pinocchio's ABA. The
same arithmetic compiled costs well under a microsecond. tests/test_sim.py checks the physics
(energy, equilibrium, stiction) through them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)


@njit(cache=True)
def link_torque(q, dq, theta, K, C_link, tau_env, tau_sp, tau):  # type: ignore[no-untyped-def]
    """τ_sp = K (θ - q) and the link-side input of ABA, τ = τ_sp - C_link q̇ + τ_env [N·m]."""
    for i in range(len(q)):
        tau_sp[i] = K[i] * (theta[i] - q[i])
        tau[i] = tau_sp[i] - C_link[i] * dq[i] + tau_env[i]


@njit(cache=True)
def semi_implicit_step(q, dq, theta, dtheta, ddq, tau_sp, tau_m, dt, keep, gain, slip):  # type: ignore[no-untyped-def]
    """One semi-implicit Euler step of dt, in place (docs/simulator.md).

    Link: q̇ += dt q̈, then q += dt q̇. Motor: the friction-free implicit velocity
    v = keep θ̇ + gain (τ_m - τ_sp) (viscous friction implicit), then the exact set-valued
    Coulomb step θ̇⁺ = v - clip(v, -slip, slip), then θ += dt θ̇⁺.
    """
    for i in range(len(q)):
        dq[i] += dt * ddq[i]
        q[i] += dt * dq[i]
        v = keep[i] * dtheta[i] + gain[i] * (tau_m[i] - tau_sp[i])
        s = slip[i]
        dtheta[i] = v - min(max(v, -s), s)
        theta[i] += dt * dtheta[i]


@njit(cache=True)
def channel_step(  # type: ignore[no-untyped-def]
    t, x, noise, lp, lp_ready, A, B, step, range_, next_sample, period, eps, line, delay, k,
    sample, out,
):  # fmt: skip
    """One tick of a :class:`~sea_multilink.sim.sensors.SampledChannel` (see its docstring):
    low-pass (s ← A s + B x, output s[0]; lp (m, 2), A (m, 2, 2), B (m, 2) from
    :func:`sea_multilink.sensors.lowpass.discrete_lowpass`), noise, quantisation, saturation,
    sample clock, delay line. In place."""
    depth = line.shape[0]
    row = k % depth
    for c in range(len(x)):
        if lp_ready:
            s0, s1 = lp[c, 0], lp[c, 1]
            lp[c, 0] = A[c, 0, 0] * s0 + A[c, 0, 1] * s1 + B[c, 0] * x[c]
            lp[c, 1] = A[c, 1, 0] * s0 + A[c, 1, 1] * s1 + B[c, 1] * x[c]
        else:  # no filter, or the sensor has settled before the run starts
            lp[c, 0] = x[c]
            lp[c, 1] = 0.0
        v = np.round((lp[c, 0] + noise[c]) / step[c]) * step[c]
        v = min(max(v, -range_[c]), range_[c])
        if t >= next_sample[c] - eps:
            next_sample[c] += period[c]
            if next_sample[c] <= t:  # the loop is slower than the sensor
                next_sample[c] = t + period[c]
            sample[c] = v
        else:
            sample[c] = np.nan
        line[row, c] = sample[c]
        out[c] = line[(k - delay[c]) % depth, c] if k >= delay[c] else np.nan


@njit(cache=True)
def record_tick(  # type: ignore[no-untyped-def]
    k, q, dq, ddq, theta, dtheta, tau_env, link_step, motor_step,
    tq, tdq, tddq, ttheta, tdtheta, text, mq, mtheta,
):  # fmt: skip
    """Row k of the truth (q, q̇, q̈, θ, θ̇, τ_ext = -τ_env) and of the encoders: q and θ
    quantised to their steps (mid-tread: round(x / step) · step, see sensors.py)."""
    for i in range(len(q)):
        tq[k, i] = q[i]
        tdq[k, i] = dq[i]
        tddq[k, i] = ddq[i]
        ttheta[k, i] = theta[i]
        tdtheta[k, i] = dtheta[i]
        text[k, i] = -tau_env[i]
        mq[k, i] = np.round(q[i] / link_step[i]) * link_step[i]
        mtheta[k, i] = np.round(theta[i] / motor_step[i]) * motor_step[i]


@njit(cache=True)
def apply_command(cmd, limit, noise, applied, logged):  # type: ignore[no-untyped-def]
    """Saturate the command at ±limit into ``applied`` and log it with the current-sensing
    noise; returns False (and writes nothing) if any command is not finite."""
    for i in range(len(cmd)):
        if not np.isfinite(cmd[i]):
            return False
    for i in range(len(cmd)):
        applied[i] = min(max(cmd[i], -limit[i]), limit[i])
        logged[i] = applied[i] + noise[i]
    return True
