"""Compiled (numba) per-tick recursions of DE (Eq. 9), MOB, RTOB and the differentiation filter.

Each function is the one implementation of its recursion: the classes of
:mod:`sea_multilink.estimation.observers` and :mod:`sea_multilink.estimation.differentiation`
call it for their ``step``, and the online estimator reaches it through those classes. The
Pinocchio terms (RNEA, M, C, g) are computed outside, by Pinocchio, and passed in.

Why our own compiled code and not numpy: per tick each recursion is a few dozen flops on
arrays of n = 1-7 entries, where every numpy call costs about 1 µs of overhead on this
project's machines (the observers were 12-20 numpy calls each, docs/benchmarks.md); one
compiled call costs 1-2 µs for the whole recursion. The tests check them against independent
computations: the low-passes against ``scipy.signal.lfilter`` and the continuous observer
(tests/test_observers.py), the differentiation filter against its vectorised scipy form
(tests/test_differentiation.py).

Layouts (n joints):

- a first-order low-pass (:func:`sea_multilink.estimation.observers.lowpass_coefficients`)
  has coefficients ``coef`` (3, n) = (α, b0, b1) and state ``lp`` (2, n) = (y, u_prev):
  y_k = α y_{k-1} + b0 u_k + b1 u_{k-1};
- a biquad (direct form II transposed, scipy's ``lfilter`` form) has coefficients ``bq`` (5,)
  = (b0, b1, b2, a1, a2) / a0 and state (2, n) = (s1, s2);
- the mass matrix M (n, n) is read from its upper triangle only (Pinocchio 3's ``crba``
  fills only that one).
"""

from __future__ import annotations

import numpy as np
from numba import njit

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)


@njit(cache=True)
def _lowpass(coef, lp, u, i):  # type: ignore[no-untyped-def]
    """One tick of low-pass i: returns its new output y."""
    y = coef[0, i] * lp[0, i] + coef[2, i] * lp[1, i] + coef[1, i] * u
    lp[0, i] = y
    lp[1, i] = u
    return y


@njit(cache=True)
def _upper(M, i, j):  # type: ignore[no-untyped-def]
    """M[i, j] of a symmetric matrix from its upper triangle."""
    return M[i, j] if i <= j else M[j, i]


@njit(cache=True)
def direct_estimate_tick(K, C_link, theta, q, dq, tau_id, out):  # type: ignore[no-untyped-def]
    """DE (Eq. 9): out = K (θ - q) - (RNEA(q, q̇, q̈) + C_link q̇) [N·m], given tau_id = RNEA."""
    for i in range(len(q)):
        out[i] = K[i] * (theta[i] - q[i]) - (tau_id[i] + C_link[i] * dq[i])


@njit(cache=True, inline="always")
def _momentum(M, dq, p):  # type: ignore[no-untyped-def]
    """p = M q̇ into ``p`` (n,): the generalised momentum, gain-independent."""
    n = len(dq)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += _upper(M, i, j) * dq[j]
        p[i] = acc


@njit(cache=True, inline="always")
def _momentum_beta(C, g, dq, tau_sp, C_link, i):  # type: ignore[no-untyped-def]
    """β_i = τ_sp + Cᵀ q̇ - g - C_link q̇ of joint i: the MOB's gain-independent input."""
    ctq = 0.0
    for j in range(len(dq)):
        ctq += dq[j] * C[j, i]  # (Cᵀ q̇)_i
    return ((ctq + tau_sp[i]) - g[i]) - C_link[i] * dq[i]


@njit(cache=True, inline="always")
def _momentum_joint(p_i, beta_i, gain, coef, lp, i, started):  # type: ignore[no-untyped-def]
    """Joint i's r: u = β + K_O p, z = LPF(u), r = z - K_O p; at the first tick (``started``
    False) the low-pass starts at z = K_O p with u as its previous input, so r = 0."""
    kp = gain[i] * p_i
    u = beta_i + kp
    if started:
        z = _lowpass(coef, lp, u, i)
    else:
        lp[0, i] = kp
        lp[1, i] = u
        z = kp
    return z - kp


@njit(cache=True)
def momentum_tick(M, C, g, dq, tau_sp, C_link, gain, coef, lp, p, tau, started):  # type: ignore[no-untyped-def]
    """One tick of the momentum observer in its z-form (observers.MomentumObserver):

        p = M q̇,  u = τ_sp + Cᵀ q̇ - g - C_link q̇ + K_O p,  z = LPF(u),  r = z - K_O p

    writing p and r (into ``tau``). At the first tick (``started`` False) the low-pass starts
    at z = K_O p with u as its previous input, so r = 0."""
    _momentum(M, dq, p)
    for i in range(len(dq)):
        beta_i = _momentum_beta(C, g, dq, tau_sp, C_link, i)
        tau[i] = _momentum_joint(p[i], beta_i, gain, coef, lp, i, started)


@njit(cache=True)
def momentum_run(p, beta, gain, coef, out):  # type: ignore[no-untyped-def]
    """:func:`momentum_tick` over a log from its gain-independent terms p, β (N, n)
    (:func:`observer_signals_tick`), started at the first row; τ̂_ext into out (N, n). The
    same arithmetic as the ticks, so the same numbers."""
    lp = np.zeros((2, p.shape[1]))
    for k in range(len(p)):
        for i in range(p.shape[1]):
            out[k, i] = _momentum_joint(p[k, i], beta[k, i], gain, coef, lp, i, k > 0)


@njit(cache=True, inline="always")
def _reaction_u(C, g, dq, tau_sp, C_link, i):  # type: ignore[no-untyped-def]
    """u_i = τ_sp - (C q̇ + g) - C_link q̇ of joint i: the RTOB's gain-independent input."""
    nle = 0.0
    for j in range(len(dq)):
        nle += C[i, j] * dq[j]
    return (tau_sp[i] - (nle + g[i])) - C_link[i] * dq[i]


@njit(cache=True, inline="always")
def _reaction_joint(u_i, dq_i, gain, coef, lp_torque, lp_velocity, D, i, started):  # type: ignore[no-untyped-def]
    """Joint i's D_i = g_r (q̇ - LPF(q̇)) (into ``D``) and LPF(u) (returned; τ̂ before - M D);
    at the first tick LPF(u) starts at 0 and LPF(q̇) at q̇."""
    if started:
        y_tau = _lowpass(coef, lp_torque, u_i, i)
        y_dq = _lowpass(coef, lp_velocity, dq_i, i)
    else:
        lp_torque[0, i], lp_torque[1, i] = 0.0, u_i
        lp_velocity[0, i], lp_velocity[1, i] = dq_i, dq_i
        y_tau, y_dq = 0.0, dq_i
    D[i] = gain[i] * (dq_i - y_dq)
    return y_tau


@njit(cache=True)
def reaction_torque_tick(  # type: ignore[no-untyped-def]
    M, C, g, dq, tau_sp, C_link, gain, coef, lp_torque, lp_velocity, D, tau, started
):
    """One tick of the reaction torque observer (observers.ReactionTorqueObserver):

        u = τ_sp - (C q̇ + g) - C_link q̇,  D = g_r (q̇ - LPF(q̇)),  τ̂ = LPF(u) - M D

    writing D and τ̂ (into ``tau``). At the first tick LPF(u) starts at 0 and LPF(q̇) at q̇."""
    n = len(dq)
    for i in range(n):
        u_i = _reaction_u(C, g, dq, tau_sp, C_link, i)
        tau[i] = _reaction_joint(u_i, dq[i], gain, coef, lp_torque, lp_velocity, D, i, started)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += _upper(M, i, j) * D[j]
        tau[i] -= acc


@njit(cache=True)
def reaction_torque_run(M_upper, u, dq, gain, coef, out):  # type: ignore[no-untyped-def]
    """:func:`reaction_torque_tick` over a log from its gain-independent terms
    (:func:`observer_signals_tick`): M's upper triangle packed row by row, (N, n(n+1)/2),
    u and q̇ (N, n); started at the first row; τ̂_ext into out (N, n). The same arithmetic
    as the ticks, so the same numbers."""
    n = u.shape[1]
    lp_torque, lp_velocity, D = np.zeros((2, n)), np.zeros((2, n)), np.empty(n)
    packed = np.empty((n, n), dtype=np.int64)  # M[i, j]'s index in a packed row, once
    for i in range(n):
        for j in range(n):
            a, b = (i, j) if i <= j else (j, i)
            packed[i, j] = a * n - a * (a - 1) // 2 + (b - a)
    for k in range(len(u)):
        # the first tick apart: with ``started`` a constant in each branch the loop runs
        # about 5x faster (0.11 against 0.56 µs per tick for 7 joints, measured)
        if k == 0:
            for i in range(n):
                out[k, i] = _reaction_joint(
                    u[k, i], dq[k, i], gain, coef, lp_torque, lp_velocity, D, i, False
                )
        else:
            for i in range(n):
                out[k, i] = _reaction_joint(
                    u[k, i], dq[k, i], gain, coef, lp_torque, lp_velocity, D, i, True
                )
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += M_upper[k, packed[i, j]] * D[j]
            out[k, i] -= acc


@njit(cache=True)
def observer_signals_tick(M, C, g, dq, tau_sp, C_link, p, beta, u, M_upper):  # type: ignore[no-untyped-def]
    """One tick's gain-independent terms of both observers, from the link model's M (upper
    triangle), C, g at (q, q̇): MOB's p, β and RTOB's u (n,) each, and M's upper triangle
    packed row by row (n(n+1)/2,), for :func:`momentum_run` and
    :func:`reaction_torque_run`."""
    _momentum(M, dq, p)
    n, c = len(dq), 0
    for i in range(n):
        beta[i] = _momentum_beta(C, g, dq, tau_sp, C_link, i)
        u[i] = _reaction_u(C, g, dq, tau_sp, C_link, i)
    for i in range(n):
        for j in range(i, n):
            M_upper[c] = M[i, j]
            c += 1


@njit(cache=True)
def _biquad(bq, s, x, i):  # type: ignore[no-untyped-def]
    """One sample of biquad i (direct form II transposed): returns y."""
    y = bq[0] * x + s[0, i]
    s[0, i] = (bq[1] * x + s[1, i]) - bq[3] * y
    s[1, i] = bq[2] * x - bq[4] * y
    return y


@njit(cache=True)
def differentiation_tick(q, Ts, bq, s_velocity, s_acceleration, q_prev, dq, ddq, started):  # type: ignore[no-untyped-def]
    """One tick of "differentiation + filtering" (differentiation.DifferentiationFilter):

        q̇ = BW(Δq / Ts),   q̈ = BW(Δq̇ / Ts)

    with the differences taken as 0 at the first tick (``started[0]`` False; a (1,) bool
    array, set True here). Updates q_prev (to q), dq and ddq in place."""
    first = not started[0]
    for i in range(len(q)):
        raw = 0.0 if first else (q[i] - q_prev[i]) / Ts
        q_prev[i] = q[i]
        dq_prev = dq[i]
        dq[i] = _biquad(bq, s_velocity, raw, i)
        raw = 0.0 if first else (dq[i] - dq_prev) / Ts
        ddq[i] = _biquad(bq, s_acceleration, raw, i)
    started[0] = True


__all__ = [
    "differentiation_tick",
    "direct_estimate_tick",
    "momentum_tick",
    "reaction_torque_tick",
]
