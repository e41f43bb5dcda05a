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
