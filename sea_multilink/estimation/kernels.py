"""Compiled (numba) inner loops of the joint filters: offsets, accelerometer model, EKF.

Why our own code and not numpy or filterpy here: the per-tick work is a few hundred flops on
3-vectors and 4x4 matrices, where every numpy call costs about 1 µs of overhead and a
filterpy update 25-40 µs per joint; the same algebra compiled costs a few µs for the whole
robot, which is what a 1-2 ms control loop needs. Every kernel is tested against an
independent computation: the offsets and the accelerometer model against Pinocchio's frame
kinematics (tests/test_accel_model.py), the Jacobian against finite differences, the EKF
against filterpy's ExtendedKalmanFilter (tests/test_ekf.py).

Conventions (see accel_model.py and offsets.py for the equations): joint i has parent
body index parent[i] (-1: the fixed base), placement XR[i], Xt[i] of its parent frame P in
the parent body's frame, unit axis u[i]; body i is the link joint i moves, with its frame at
P's origin rotated by R_u(q_i).
"""

from __future__ import annotations

import numpy as np
from numba import njit

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)


@njit(cache=True)
def _cross(a, b, out):  # type: ignore[no-untyped-def]
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _mv(M, v, out):  # type: ignore[no-untyped-def]
    """out = M v for a small dense M (explicit loops: numba's @ calls BLAS, ~1 µs each)."""
    for a in range(M.shape[0]):
        acc = 0.0
        for b in range(M.shape[1]):
            acc += M[a, b] * v[b]
        out[a] = acc


@njit(cache=True)
def _mtv(M, v, out):  # type: ignore[no-untyped-def]
    """out = Mᵀ v."""
    for a in range(M.shape[1]):
        acc = 0.0
        for b in range(M.shape[0]):
            acc += M[b, a] * v[b]
        out[a] = acc


@njit(cache=True)
def _congruence(A, P, out):  # type: ignore[no-untyped-def]
    """out = A P Aᵀ for 4 x 4 matrices."""
    T = np.empty((4, 4))
    for a in range(4):
        for b in range(4):
            acc = 0.0
            for c in range(4):
                acc += A[a, c] * P[c, b]
            T[a, b] = acc
    for a in range(4):
        for b in range(4):
            acc = 0.0
            for c in range(4):
                acc += T[a, c] * A[b, c]
            out[a, b] = acc


@njit(cache=True)
def _axis_rotation(u, q, R):  # type: ignore[no-untyped-def]
    s, c = np.sin(q), np.cos(q)
    C = 1.0 - c
    ux, uy, uz = u[0], u[1], u[2]
    R[0, 0] = c + ux * ux * C
    R[0, 1] = ux * uy * C - uz * s
    R[0, 2] = ux * uz * C + uy * s
    R[1, 0] = uy * ux * C + uz * s
    R[1, 1] = c + uy * uy * C
    R[1, 2] = uy * uz * C - ux * s
    R[2, 0] = uz * ux * C - uy * s
    R[2, 1] = uz * uy * C + ux * s
    R[2, 2] = c + uz * uz * C


@njit(cache=True)
def offsets(  # type: ignore[no-untyped-def]
    parent, XR, Xt, axis, g_world, x, measured, up_sensor, R_BS, lever, up_bias, acc,
    w_P, dw_P, a_P, body_w, body_dw, body_f,
):  # fmt: skip
    """Forward recursion, base to tip: (ω_P, ω̇_P, a_P) of every joint's parent frame.

    x: (n, ≥3) joint states; acc: (n_sensors, 3) readings (NaN: no sample). Writes w_P,
    dw_P, a_P (n, 3) in P, and the bodies' ω, ω̇ and origin specific force in their own
    frames (body_*). Returns how many joints took their a_P from an accelerometer.
    """
    n = len(parent)
    scratch = np.empty((5, 3))
    tmp, tmp2, fO, wB, dwB = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    R = np.empty((3, 3))
    used = 0
    for i in range(n):
        b = parent[i]
        if b < 0:  # fixed base: the world frame
            wB[:] = 0.0
            dwB[:] = 0.0
            for r in range(3):
                fO[r] = -g_world[r]
        else:
            wB[:] = body_w[b]
            dwB[:] = body_dw[b]
            t = Xt[i]
            k = up_sensor[i]
            if (
                measured
                and k >= 0
                and np.isfinite(acc[k, 0])
                and np.isfinite(acc[k, 1])
                and np.isfinite(acc[k, 2])
            ):
                d = lever[i]
                for r in range(3):
                    tmp[r] = acc[k, r] - up_bias[i, r]
                _mv(R_BS[i], tmp, fO)
                used += 1
            else:
                d = t
                fO[:] = body_f[b]
            # carry the specific force rigidly from the reference point to P's origin
            _cross(dwB, d, tmp)
            fO += tmp
            _cross(wB, d, tmp)
            _cross(wB, tmp, tmp2)
            fO += tmp2
        _mtv(XR[i], wB, w_P[i])
        _mtv(XR[i], dwB, dw_P[i])
        _mtv(XR[i], fO, a_P[i])
        # body i, in its own frame: R_u(q)ᵀ (ω_P + u q̇), R_u(q)ᵀ (ω̇_P + u q̈ + (ω_P × u) q̇)
        u = axis[i]
        _axis_rotation(u, x[i, 0], R)
        _cross(w_P[i], u, tmp)
        for r in range(3):
            tmp2[r] = w_P[i, r] + u[r] * x[i, 1]
        _mtv(R, tmp2, body_w[i])
        for r in range(3):
            tmp2[r] = dw_P[i, r] + u[r] * x[i, 2] + tmp[r] * x[i, 1]
        _mtv(R, tmp2, body_dw[i])
        _mtv(R, a_P[i], body_f[i])
    return used


@njit(cache=True)
def _one_sensor(u, p0, R0, bias, q, dq, ddq, wP, dwP, aP, h, H, jacobian, S, M):  # type: ignore[no-untyped-def]
    """h (3,) and, if ``jacobian``, H (3, 3) = ∂h/∂(q, q̇, q̈) of one sensor (Eq. 19-20).

    S (11, 3) and M (2, 3, 3) are scratch space (no allocation per call: this runs many
    times per tick)."""
    w, wPxu, dw, p, wxp, t1, t2, uxp, a, da_dq, da_ddq = (
        S[0], S[1], S[2], S[3], S[4], S[5], S[6], S[7], S[8], S[9], S[10]
    )  # fmt: skip
    R, RtT = M[0], M[1]
    _cross(wP, u, wPxu)
    for r in range(3):
        w[r] = wP[r] + u[r] * dq
        dw[r] = dwP[r] + u[r] * ddq + wPxu[r] * dq
    _axis_rotation(u, q, R)
    _mv(R, p0, p)
    _cross(w, p, wxp)
    _cross(dw, p, t1)
    _cross(w, wxp, t2)
    for r in range(3):
        a[r] = aP[r] + t1[r] + t2[r]
    for r in range(3):  # R0ᵀ R_uᵀ: parent frame -> sensor frame
        for c in range(3):
            RtT[r, c] = R0[0, r] * R[c, 0] + R0[1, r] * R[c, 1] + R0[2, r] * R[c, 2]
    _mv(RtT, a, t1)
    for r in range(3):
        h[r] = t1[r] + bias[r]
    if not jacobian:
        return
    _cross(u, p, uxp)
    # ∂a/∂q, with the rotation of the sensor frame (- u × a)
    _cross(dw, uxp, da_dq)
    _cross(w, uxp, t1)  # t1 = ω × (u × p), used again below
    _cross(w, t1, t2)
    for r in range(3):
        da_dq[r] += t2[r]
    _cross(u, a, t2)
    for r in range(3):
        da_dq[r] -= t2[r]
    # ∂a/∂q̇ = (ω_P × u) × p + u × (ω × p) + ω × (u × p)
    _cross(wPxu, p, da_ddq)
    _cross(u, wxp, t2)
    for r in range(3):
        da_ddq[r] += t2[r] + t1[r]
    for r in range(3):
        H[r, 0] = RtT[r, 0] * da_dq[0] + RtT[r, 1] * da_dq[1] + RtT[r, 2] * da_dq[2]
        H[r, 1] = RtT[r, 0] * da_ddq[0] + RtT[r, 1] * da_ddq[1] + RtT[r, 2] * da_ddq[2]
        H[r, 2] = RtT[r, 0] * uxp[0] + RtT[r, 1] * uxp[1] + RtT[r, 2] * uxp[2]


@njit(cache=True)
def specific_force(joint, axis, p0, R0, bias, x, w_P, dw_P, a_P, h, H, jacobian):  # type: ignore[no-untyped-def]
    """h (m, 3) and, if ``jacobian``, H (m, 3, 3) of every sensor k, for joint joint[k]."""
    S, M = np.empty((11, 3)), np.empty((2, 3, 3))
    for k in range(len(joint)):
        j = joint[k]
        _one_sensor(
            axis[k], p0[k], R0[k], bias[k], x[j, 0], x[j, 1], x[j, 2], w_P[j], dw_P[j], a_P[j],
            h[k], H[k], jacobian, S, M,
        )  # fmt: skip


@njit(cache=True)
def measurement_rows(joint, col, axis, p0, R0, bias, x, w_P, dw_P, a_P, h, H):  # type: ignore[no-untyped-def]
    """As :func:`specific_force`, written straight into the filters' layout: sensor k fills
    h[joint[k], col[k]:col[k] + 3] (n, m) and the first three columns of those rows of H
    (n, m, 4); the encoder row (column 0) is set from the state."""
    hk = np.empty(3)
    Hk = np.empty((3, 3))
    S, M = np.empty((11, 3)), np.empty((2, 3, 3))
    for i in range(len(x)):
        h[i, 0] = x[i, 0]
    for k in range(len(joint)):
        j = joint[k]
        _one_sensor(
            axis[k], p0[k], R0[k], bias[k], x[j, 0], x[j, 1], x[j, 2], w_P[j], dw_P[j], a_P[j],
            hk, Hk, True, S, M,
        )  # fmt: skip
        for r in range(3):
            h[j, col[k] + r] = hk[r]
            for c in range(3):
                H[j, col[k] + r, c] = Hk[r, c]


@njit(cache=True)
def assemble(q, acc, joint, col, sat, z, used, rejected, saturated):  # type: ignore[no-untyped-def]
    """Fill the measurement vectors z (n, m) and their mask ``used`` from the encoders q (n,)
    and accelerometers acc (k, 3): non-finite inputs and axes at |acc| >= sat are left out and
    counted (NaN rows of acc are "no sample", not counted)."""
    n = len(q)
    used[:, :] = False
    for i in range(n):
        z[i, 0] = q[i]
        if np.isfinite(q[i]):
            used[i, 0] = True
        else:
            rejected[i] += 1
    for k in range(len(joint)):
        j = joint[k]
        if np.isnan(acc[k, 0]) and np.isnan(acc[k, 1]) and np.isnan(acc[k, 2]):
            continue  # no new sample this tick
        bad = False
        for r in range(3):
            v = acc[k, r]
            z[j, col[k] + r] = v
            if not np.isfinite(v):
                bad = True
            elif abs(v) >= sat[k, r]:
                saturated[j] += 1
            else:
                used[j, col[k] + r] = True
        if bad:
            rejected[j] += 1


@njit(cache=True)
def ekf_predict(A, Q, x, P):  # type: ignore[no-untyped-def]
    """x⁻ = A x, P⁻ = A P Aᵀ + Q for every joint, in place (Eq. 22)."""
    xi = np.empty(4)
    for i in range(len(x)):
        _mv(A[i], x[i], xi)
        x[i] = xi
        _congruence(A[i], P[i], P[i])
        P[i] += Q[i]


@njit(cache=True)
def ekf_correct(x, P, z, h, H, used, R, x_out, P_out, nis, n_used):  # type: ignore[no-untyped-def]
    """Posterior of every joint from its used measurements (Joseph form, as filterpy).

    x (n, 4), P (n, 4, 4) the priors; z, h (n, m); H (n, m, 4); used (n, m) bool; R (n, m)
    variances (diagonal R). Writes x_out, P_out, nis (νᵀ S⁻¹ ν) and n_used; the priors stay.

    With a diagonal R the joint update equals processing the entries one at a time, each a
    scalar update of the linearisation at the prior (prediction h_e + H_e (x - x⁻)); this
    needs no matrix inverse and no allocation. The normalised innovations of the scalar
    steps are uncorrelated, so their squares add up to the NIS of the joint update.
    """
    n, m = z.shape
    PHt = np.empty(4)
    Kg = np.empty(4)
    A = np.empty((4, 4))
    Pn = np.empty((4, 4))
    for i in range(n):
        x_out[i] = x[i]
        P_out[i] = P[i]
        Pi = P_out[i]
        xi = x_out[i]
        acc_nis = 0.0
        c = 0
        for e in range(m):
            if not used[i, e]:
                continue
            c += 1
            He = H[i, e]
            # innovation of this entry with the current (partly updated) state
            y = z[i, e] - h[i, e]
            for a in range(4):
                y -= He[a] * (xi[a] - x[i, a])
            for a in range(4):
                PHt[a] = Pi[a, 0] * He[0] + Pi[a, 1] * He[1] + Pi[a, 2] * He[2] + Pi[a, 3] * He[3]
            S = He[0] * PHt[0] + He[1] * PHt[1] + He[2] * PHt[2] + He[3] * PHt[3] + R[i, e]
            for a in range(4):
                Kg[a] = PHt[a] / S
                xi[a] += Kg[a] * y
            acc_nis += y * y / S
            # Joseph: P ← (I - K H) P (I - K H)ᵀ + K r Kᵀ
            for a in range(4):
                for b in range(4):
                    A[a, b] = (1.0 if a == b else 0.0) - Kg[a] * He[b]
            _congruence(A, Pi, Pn)
            for a in range(4):
                for b in range(4):
                    Pi[a, b] = 0.5 * (Pn[a, b] + Pn[b, a]) + Kg[a] * R[i, e] * Kg[b]
        nis[i] = acc_nis
        n_used[i] = c


@njit(cache=True)
def _rigid_point(f, dw, w, p, out, tmp, tmp2):  # type: ignore[no-untyped-def]
    """out = f + ω̇ × p + ω × (ω × p): specific force at p on a body whose origin has f."""
    _cross(dw, p, tmp)
    _cross(w, p, tmp2)
    for r in range(3):
        out[r] = f[r] + tmp[r]
    _cross(w, tmp2, tmp)
    for r in range(3):
        out[r] += tmp[r]


@njit(cache=True)
def tree_specific_force(  # type: ignore[no-untyped-def]
    parent, XR, Xt, axis, x, body_w, body_dw, body_f, w_P, joint, p0, R0, bias, h, H,
):  # fmt: skip
    """Every accelerometer as a function of every joint's state, and its Jacobian.

    Needs the bodies' ω, ω̇ and origin specific force in their own frames (body_*, (n, 3))
    and ω_P (n, 3) from :func:`offsets` in model mode on the same x (n, ≥3). Sensor k sits
    on body joint[k] at p0[k] with orientation R0[k]:

        h_k = R0ᵀ (f_B + ω̇_B × p0 + ω_B × (ω_B × p0)) + b_k

    H (k, 3, 3, n): H[k, :, c, j] = ∂h_k/∂x_j,c (c = q, q̇, q̈), by forward-mode
    differentiation of the recursion of :func:`offsets`, written out by hand: for each
    variable, the tangents (δω, δω̇, δf) of body j are seeded from body j's own motion
    (∂(R_u(q)ᵀ v)/∂q = (R_u(q)ᵀ v) × u; ∂ω_j/∂q̇_j = u; ∂ω̇_j/∂q̇_j = R_u(q)ᵀ (ω_P × u);
    ∂ω̇_j/∂q̈_j = u) and carried to the bodies downstream by the linearised recursion; the
    bodies upstream of j have zero tangents. Tested against finite differences and against
    Pinocchio's kinematic derivatives (tests/test_tree_model.py).
    """
    n = len(parent)
    m = len(joint)
    dW = np.zeros((n, 3))
    dDW = np.zeros((n, 3))
    dF = np.zeros((n, 3))
    active = np.zeros(n, dtype=np.bool_)
    S = np.empty((8, 3))
    fs, tmp, tmp2, a, b, c3, dwP, dfO = S[0], S[1], S[2], S[3], S[4], S[5], S[6], S[7]
    R = np.empty((3, 3))
    Rs = np.empty((n, 3, 3))
    for i in range(n):
        _axis_rotation(axis[i], x[i, 0], Rs[i])
    for k in range(m):
        i = joint[k]
        _rigid_point(body_f[i], body_dw[i], body_w[i], p0[k], fs, tmp, tmp2)
        _mtv(R0[k], fs, tmp)
        for r in range(3):
            h[k, r] = tmp[r] + bias[k, r]
    H[:, :, :, :] = 0.0
    for j in range(n):
        u = axis[j]
        for var in range(3):
            active[:] = False
            for i in range(j, n):
                if i == j:
                    active[i] = True
                    if var == 0:  # q: the body frame turns about u
                        _cross(body_w[i], u, dW[i])
                        _cross(body_dw[i], u, dDW[i])
                        _cross(body_f[i], u, dF[i])
                    elif var == 1:  # q̇
                        dW[i] = u
                        _cross(w_P[i], u, tmp)
                        _mtv(Rs[i], tmp, dDW[i])
                        dF[i] = 0.0
                    else:  # q̈
                        dW[i] = 0.0
                        dDW[i] = u
                        dF[i] = 0.0
                    continue
                bp = parent[i]
                if bp < 0 or not active[bp]:
                    continue
                active[i] = True
                t = Xt[i]
                # δf_O = δf_B + δω̇_B × t + δω_B × (ω_B × t) + ω_B × (δω_B × t)
                _cross(dDW[bp], t, tmp)
                for r in range(3):
                    dfO[r] = dF[bp, r] + tmp[r]
                _cross(body_w[bp], t, tmp)
                _cross(dW[bp], tmp, tmp2)
                for r in range(3):
                    dfO[r] += tmp2[r]
                _cross(dW[bp], t, tmp)
                _cross(body_w[bp], tmp, tmp2)
                for r in range(3):
                    dfO[r] += tmp2[r]
                _mtv(XR[i], dW[bp], a)  # δω_P
                _mtv(XR[i], dDW[bp], dwP)  # δω̇_P
                _mtv(XR[i], dfO, b)  # δa_P
                R[:, :] = Rs[i]
                _mtv(R, a, dW[i])
                _cross(a, axis[i], tmp)
                for r in range(3):
                    c3[r] = dwP[r] + tmp[r] * x[i, 1]
                _mtv(R, c3, dDW[i])
                _mtv(R, b, dF[i])
            for k in range(m):
                i = joint[k]
                if not active[i]:
                    continue
                # δf_s = δf + δω̇ × p + δω × (ω × p) + ω × (δω × p)
                p = p0[k]
                _cross(dDW[i], p, tmp)
                for r in range(3):
                    fs[r] = dF[i, r] + tmp[r]
                _cross(body_w[i], p, tmp)
                _cross(dW[i], tmp, tmp2)
                for r in range(3):
                    fs[r] += tmp2[r]
                _cross(dW[i], p, tmp)
                _cross(body_w[i], tmp, tmp2)
                for r in range(3):
                    fs[r] += tmp2[r]
                _mtv(R0[k], fs, tmp)
                for r in range(3):
                    H[k, r, var, j] = tmp[r]


@njit(cache=True)
def grouped_nis(nu, S, group, n_groups, out):  # type: ignore[no-untyped-def]
    """out[g] = ν_gᵀ S_gg⁻¹ ν_g for the entries e with group[e] == g (0 where none): the NIS
    of each group of measurements with its marginal innovation covariance. By Cholesky of
    the (small) block, S_gg = L Lᵀ, NIS = |L⁻¹ ν_g|²."""
    M = len(nu)
    idx = np.empty(M, dtype=np.int64)
    L = np.empty((M, M))
    y = np.empty(M)
    for g in range(n_groups):
        c = 0
        for e in range(M):
            if group[e] == g:
                idx[c] = e
                c += 1
        out[g] = 0.0
        for a in range(c):
            for b in range(a + 1):
                acc = S[idx[a], idx[b]]
                for k in range(b):
                    acc -= L[a, k] * L[b, k]
                L[a, b] = np.sqrt(acc) if a == b else acc / L[b, b]
        for a in range(c):
            acc = nu[idx[a]]
            for k in range(a):
                acc -= L[a, k] * y[k]
            y[a] = acc / L[a, a]
            out[g] += y[a] * y[a]


@njit(cache=True)
def block_predict(A, Q, x, P):  # type: ignore[no-untyped-def]
    """Arm filter prediction in place: x_i ← A_i x_i, P_ij ← A_i P_ij A_jᵀ (+ Q_i if i = j)
    for the 4 x 4 blocks of a block-diagonal process model (A, Q: (n, 4, 4); x (n, 4);
    P (4n, 4n)); P symmetrised. The same algebra as A P Aᵀ + Q with the zeros skipped."""
    n = len(x)
    xi = np.empty(4)
    T = np.empty((4, 4))
    for i in range(n):
        _mv(A[i], x[i], xi)
        x[i] = xi
    for i in range(n):
        for j in range(i, n):
            blk = P[4 * i : 4 * i + 4, 4 * j : 4 * j + 4]
            for a in range(4):
                for b in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += A[i, a, c] * blk[c, b]
                    T[a, b] = acc
            for a in range(4):
                for b in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += T[a, c] * A[j, b, c]
                    if i == j:
                        acc += Q[i, a, b]
                    P[4 * i + a, 4 * j + b] = acc
    for r in range(4 * n):
        for c in range(r):
            v = 0.5 * (P[r, c] + P[c, r]) if (r // 4) == (c // 4) else P[c, r]
            P[r, c] = v
            P[c, r] = v


@njit(cache=True)
def tree_rows(joint, col, h_tree, H_tree, x, h, H):  # type: ignore[no-untyped-def]
    """The arm filter's layout: h (n, m), H (n, m, 4n) from the encoders (h = q, in H's
    column 4j already) and the whole-tree model h_tree (k, 3), H_tree (k, 3, 3, n): sensor k
    fills row joint[k], columns col[k]:col[k]+3; ∂/∂(q, q̇, q̈) of joint j go to 4j..4j+2."""
    n = len(x)
    for i in range(n):
        h[i, 0] = x[i, 0]
    for k in range(len(joint)):
        j, c0 = joint[k], col[k]
        for r in range(3):
            h[j, c0 + r] = h_tree[k, r]
            for i in range(n):
                for c in range(3):
                    H[j, c0 + r, 4 * i + c] = H_tree[k, r, c, i]


@njit(cache=True)
def joseph_update(  # type: ignore[no-untyped-def]
    x, P, z, h, H, used, R, row_joint, group, n_groups, x_out, P_out, nis_joint, nis_group
):
    """One batch EKF update of the arm filter on the used entries (Joseph form).

    x (N,), P (N, N) the prior; z, h, R (n, m) and used (n, m) in the layout of
    :func:`assemble`; H (n, m, N). K = P Hᵀ S⁻¹ with S = H P Hᵀ + R by Cholesky;
    x⁺ = x + K ν; P⁺ = (I - K H) P (I - K H)ᵀ + K R Kᵀ, symmetrised. Writes x_out, P_out and
    the NIS of each joint's entries (row_joint) and of each sensor's (group), each with its
    marginal innovation covariance (:func:`grouped_nis`). Returns the number of entries used.
    """
    n, m = z.shape
    N = len(x)
    M = 0
    for i in range(n):
        for e in range(m):
            if used[i, e]:
                M += 1
    Hs = np.empty((M, N))
    nu = np.empty(M)
    r = np.empty(M)
    rj = np.empty(M, dtype=np.int64)
    gr = np.empty(M, dtype=np.int64)
    c = 0
    for i in range(n):
        for e in range(m):
            if used[i, e]:
                Hs[c] = H[i, e]
                nu[c] = z[i, e] - h[i, e]
                r[c] = R[i, e]
                rj[c] = row_joint[i * m + e]
                gr[c] = group[i * m + e]
                c += 1
    PHt = np.dot(P, Hs.T)  # (N, M)
    S = np.dot(Hs, PHt)
    for a in range(M):
        S[a, a] += r[a]
    L = np.linalg.cholesky(S)
    # K = PHt S⁻¹: solve L Lᵀ Kᵀ = PHtᵀ
    Kt = np.empty((M, N))
    for col_ in range(N):
        for a in range(M):
            acc = PHt[col_, a]
            for b in range(a):
                acc -= L[a, b] * Kt[b, col_]
            Kt[a, col_] = acc / L[a, a]
        for a in range(M - 1, -1, -1):
            acc = Kt[a, col_]
            for b in range(a + 1, M):
                acc -= L[b, a] * Kt[b, col_]
            Kt[a, col_] = acc / L[a, a]
    K = Kt.T.copy()
    for a in range(N):
        acc = x[a]
        for b in range(M):
            acc += K[a, b] * nu[b]
        x_out[a] = acc
    IKH = -np.dot(K, Hs)
    for a in range(N):
        IKH[a, a] += 1.0
    Pn = np.dot(np.dot(IKH, P), IKH.T)
    KR = K.copy()
    for a in range(N):
        for b in range(M):
            KR[a, b] *= r[b]
    Pn += np.dot(KR, Kt)
    for a in range(N):
        for b in range(N):
            P_out[a, b] = 0.5 * (Pn[a, b] + Pn[b, a])
    grouped_nis(nu, S, rj, n, nis_joint)
    grouped_nis(nu, S, gr, n_groups, nis_group)
    return M
