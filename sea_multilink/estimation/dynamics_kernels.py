"""Compiled (numba) per-tick algebra of the model-based arm filter (:mod:`.arm_dynamics_ekf`):
its matrix exponential, its prediction and the chain rule of its measurement Jacobian.

Why our own code: the filter's tick is a few dozen products of matrices of 3n + 2 and 6n
rows; in numpy each costs 1-3 µs of call overhead and scipy's ``expm`` solves a linear system
that this machine's threaded LAPACK makes 1.6 ms long under load (45 µs single-threaded, for
an 11 x 11 matrix). Compiled, the whole prediction of the Panda is one call. Tested against
scipy's ``expm``, an ODE solver and finite differences (tests/test_arm_dynamics.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)

#: Taylor terms of :func:`expm_taylor` after scaling to a 1-norm of at most 1/2: the
#: remainder is below 0.5¹³/13! ≈ 2e-14 of the scaled matrix's exponential.
TAYLOR_TERMS = 12


@njit(cache=True)
def norm1(a):  # type: ignore[no-untyped-def]
    """The 1-norm of a matrix (the largest column sum of |a|)."""
    best = 0.0
    for c in range(a.shape[1]):
        s = 0.0
        for r in range(a.shape[0]):
            s += abs(a[r, c])
        best = max(best, s)
    return best


@njit(cache=True)
def vnorm1(v):  # type: ignore[no-untyped-def]
    """The 1-norm of a vector (the sum of |v|)."""
    s = 0.0
    for a in v:
        s += abs(a)
    return s


@njit(cache=True)
def expm_taylor(Z):  # type: ignore[no-untyped-def]
    """e^Z of a small square matrix: scaling to a 1-norm ≤ 1/2, a Taylor series of
    :data:`TAYLOR_TERMS` terms by Horner's rule (I + Y (I + Y/2 (I + ...))), squaring back.
    Matrix products only (no linear solve, unlike Padé)."""
    N = Z.shape[0]
    nZ = norm1(Z)
    s = 0
    while nZ > 0.5:
        nZ *= 0.5
        s += 1
    Y = Z / 2.0**s
    E = Y / TAYLOR_TERMS
    for i in range(N):
        E[i, i] += 1.0
    for k in range(TAYLOR_TERMS - 1, 0, -1):
        E = np.dot(Y, E) / k
        for i in range(N):
            E[i, i] += 1.0
    for _ in range(s):
        E = np.dot(E, E)
    return E


@njit(cache=True)
def dynamics_predict(  # type: ignore[no-untyped-def]
    x, P, J, ddq, Minv, K, dtheta, Ts, tau_psd, torque_psd, theta_var
):
    """x⁻, P⁻ in place over one tick, from the model at the posterior.

    x = [q, q̇, τ_ext] (3n,), P (3n, 3n); J = ∂q̈/∂x (n, 3n), ddq = q̈ (n,), M⁻¹ (n, n) at x;
    K (n,) [N·m/rad]; dtheta = θ_now - θ_last (n,) [rad], the motor angle taken as a ramp.
    F = [[0, I, 0], [J], [0]]; the forcing f0 = (q̇, q̈, 0) and the ramp's B Δθ t / Ts
    (B = ∂f/∂θ = (0, M⁻¹ K, 0)) are integrated exactly for the linearised system by one
    exponential of the augmented matrix [[F, b/α, f0/β], [0, 0, α/β], [0, 0, 0]] (α, β bring
    the forcing columns to F's size: the exponential's scaling follows the norm, which they
    would inflate for nothing), y(Ts) = E[:S, S+1] β. Q by Van Loan,
    expm([[-F, Q_c], [0, Fᵀ]] Ts) = [[·, A⁻¹ Q], [0, Aᵀ]], with Q_c = blocks M⁻¹ σ_u² M⁻ᵀ on
    q̇ and σ_τ² on τ_ext (scaled likewise), plus the motor encoder's quantisation, white per
    tick, through G = Ts B (first order). P⁻ = A P Aᵀ + Q, symmetrised.
    """
    n = len(K)
    S = 3 * n
    F = np.zeros((S, S))
    for i in range(n):
        F[i, n + i] = 1.0
        for c in range(S):
            F[n + i, c] = J[i, c]
    f0 = np.zeros(S)
    b = np.zeros(S)
    for i in range(n):
        f0[i] = x[n + i]
        f0[n + i] = ddq[i]
        acc = 0.0
        for j in range(n):
            acc += Minv[i, j] * K[j] * dtheta[j]
        b[n + i] = acc / Ts
    nF = norm1(F)
    if nF == 0.0:
        nF = 1.0 / Ts
    alpha = vnorm1(b) / nF
    if alpha == 0.0:
        alpha = 1.0
    beta = max(vnorm1(f0) / nF, alpha / nF)
    Z = np.zeros((S + 2, S + 2))
    Z[:S, :S] = F
    for a in range(S):
        Z[a, S] = b[a] / alpha
        Z[a, S + 1] = f0[a] / beta
    Z[S, S + 1] = alpha / beta
    E = expm_taylor(Z * Ts)
    A = E[:S, :S].copy()
    for a in range(S):
        x[a] += E[a, S + 1] * beta
    Qc = np.zeros((S, S))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += Minv[i, k] * torque_psd[k] * Minv[j, k]
            Qc[n + i, n + j] = acc
        Qc[2 * n + i, 2 * n + i] = tau_psd[i]
    sq = norm1(Qc) / nF
    if sq == 0.0:
        sq = 1.0
    V = np.zeros((2 * S, 2 * S))
    V[:S, :S] = -F
    V[:S, S:] = Qc / sq
    V[S:, S:] = F.T
    EV = expm_taylor(V * Ts)
    Q = np.dot(A, np.ascontiguousarray(EV[:S, S:])) * sq
    for i in range(n):  # G = Ts B: column j is Ts M⁻¹[:, j] K_j on the q̇ rows
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += Minv[i, k] * Minv[j, k] * (K[k] * Ts) ** 2 * theta_var[k]
            Q[n + i, n + j] += acc
    P[:, :] = np.dot(np.dot(A, P), A.T)
    for a in range(S):
        for c in range(a, S):
            v = 0.5 * (P[a, c] + P[c, a]) + 0.5 * (Q[a, c] + Q[c, a])
            P[a, c] = v
            P[c, a] = v


@njit(cache=True)
def chain_rule(H4, J, H):  # type: ignore[no-untyped-def]
    """H (n, m, 3n) = ∂h/∂[q, q̇, τ_ext] from the kinematic arm filter's H4 (n, m, 4n) (its
    columns 4i + c: q, q̇, q̈, q⃛ of joint i) and J = ∂q̈/∂x (n, 3n): the q̈ columns through J,
    plus the direct q and q̇ columns (q⃛'s are 0: no jerk state here)."""
    n, m = H4.shape[0], H4.shape[1]
    S = 3 * n
    for r in range(n):
        for e in range(m):
            row = H4[r, e]
            for c in range(S):
                acc = 0.0
                for i in range(n):
                    acc += row[4 * i + 2] * J[i, c]
                H[r, e, c] = acc
            for i in range(n):
                H[r, e, i] += row[4 * i]
                H[r, e, n + i] += row[4 * i + 1]
