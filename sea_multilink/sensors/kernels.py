"""Compiled (numba) accelerometer model: the kinematic recursion over the tree and every
sensor's specific force with its Jacobian (Eq. 19-21), the one implementation that the
simulator's sensors, the estimators and calibration evaluate (:mod:`.accel_model`).

Why our own code and not Pinocchio here: the per-tick work is a few hundred flops on
3-vectors, where every Python call into Pinocchio or numpy costs about 1 µs; the same algebra
compiled costs a few µs for the whole robot, which is what a 1-2 ms control loop needs. Tested
against Pinocchio's frame kinematics (``getFrameClassicalAcceleration``, kinematic
derivatives) and finite differences (tests/test_accel_model.py, tests/test_arm_filter.py).

Conventions (see accel_model.py for the equations): joint i has parent body index
parent[i] (-1: the fixed base), placement XR[i], Xt[i] of its parent frame P in the parent
body's frame, unit axis u[i]; body i is the link joint i moves, with its frame at P's origin
rotated by R_u(q_i).
"""

from __future__ import annotations

import numpy as np
from numba import njit

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)


@njit(cache=True, inline="always")
def _cross(a, b, out):  # type: ignore[no-untyped-def]
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, inline="always")
def _mv(M, v, out):  # type: ignore[no-untyped-def]
    """out = M v for a small dense M (explicit loops: numba's @ calls BLAS, ~1 µs each)."""
    for a in range(M.shape[0]):
        acc = 0.0
        for b in range(M.shape[1]):
            acc += M[a, b] * v[b]
        out[a] = acc


@njit(cache=True, inline="always")
def _mtv(M, v, out):  # type: ignore[no-untyped-def]
    """out = Mᵀ v."""
    for a in range(M.shape[1]):
        acc = 0.0
        for b in range(M.shape[0]):
            acc += M[b, a] * v[b]
        out[a] = acc


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _rigid_point(f, dw, w, p, out, tmp, tmp2):  # type: ignore[no-untyped-def]
    """out = f + ω̇ × p + ω × (ω × p): specific force at p on a body whose origin has f."""
    _cross(dw, p, tmp)
    _cross(w, p, tmp2)
    for r in range(3):
        out[r] = f[r] + tmp[r]
    _cross(w, tmp2, tmp)
    for r in range(3):
        out[r] += tmp[r]


@njit(cache=True, inline="always")
def _rigid_point_tangent(df, ddw, dw, w, p, out, tmp, tmp2):  # type: ignore[no-untyped-def]
    """The tangent of :func:`_rigid_point`:
    out = δf + δω̇ × p + δω × (ω × p) + ω × (δω × p)."""
    _cross(ddw, p, tmp)
    for r in range(3):
        out[r] = df[r] + tmp[r]
    _cross(w, p, tmp)
    _cross(dw, tmp, tmp2)
    for r in range(3):
        out[r] += tmp2[r]
    _cross(dw, p, tmp)
    _cross(w, tmp, tmp2)
    for r in range(3):
        out[r] += tmp2[r]


@njit(cache=True)
def tree_specific_force(  # type: ignore[no-untyped-def]
    parent, XR, Xt, axis, x, body_w, body_dw, body_f, w_P, joint, p0, R0, bias, h, H, jacobian,
):  # fmt: skip
    """Every accelerometer as a function of every joint's state, and its Jacobian.

    Needs the bodies' ω, ω̇ and origin specific force in their own frames (body_*, (n, 3))
    and ω_P (n, 3) from :func:`offsets` in model mode on the same x (n, ≥3). Sensor k sits
    on body joint[k] at p0[k] with orientation R0[k]:

        h_k = R0ᵀ (f_B + ω̇_B × p0 + ω_B × (ω_B × p0)) + b_k

    If ``jacobian``, H (k, 3, 3, n): H[k, :, c, j] = ∂h_k/∂x_j,c (c = q, q̇, q̈), by forward-mode
    differentiation of the recursion of :func:`offsets`, written out by hand: for each
    variable, the tangents (δω, δω̇, δf) of body j are seeded from body j's own motion
    (∂(R_u(q)ᵀ v)/∂q = (R_u(q)ᵀ v) × u; ∂ω_j/∂q̇_j = u; ∂ω̇_j/∂q̇_j = R_u(q)ᵀ (ω_P × u);
    ∂ω̇_j/∂q̈_j = u) and carried to the bodies downstream by the linearised recursion; the
    bodies upstream of j have zero tangents. Tested against finite differences and against
    Pinocchio's kinematic derivatives (tests/test_arm_filter.py).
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
    if not jacobian:
        return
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
                # δf_O: the parent's tangent carried to this joint's origin Xt[i]
                _rigid_point_tangent(dF[bp], dDW[bp], dW[bp], body_w[bp], Xt[i], dfO, tmp, tmp2)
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
                # δf_s: the body's tangent carried to the sensor at p0[k]
                _rigid_point_tangent(dF[i], dDW[i], dW[i], body_w[i], p0[k], fs, tmp, tmp2)
                _mtv(R0[k], fs, tmp)
                for r in range(3):
                    H[k, r, var, j] = tmp[r]


@njit(cache=True)
def tree_angular_velocity(parent, XR, axis, x, body_w, joint, R0, bias, h, H, jacobian):  # type: ignore[no-untyped-def]
    """Every gyroscope as a function of every joint's state, and its Jacobian.

    Needs the bodies' ω in their own frames (body_w, (n, 3)) from :func:`offsets` on the
    same x (n, ≥3). Gyro k sits on body joint[k] with orientation R0[k] and reads

        h_k = R0ᵀ ω_B + b_k,    ω_B = Σ_{j upstream of B, B included} ᴮR_j u_j q̇_j   [rad/s]

    If ``jacobian``, H (m, 3, 3, n): H[k, :, c, j] = ∂h_k/∂x_j,c (c = q, q̇, q̈): the ω part of
    :func:`tree_specific_force`'s forward-mode recursion, seeded at body j with
    ∂ω_j/∂q_j = ω_j × u_j and ∂ω_j/∂q̇_j = u_j and carried downstream by δω_i = R_u(q_i)ᵀ
    XR_iᵀ δω_parent; the q̇ columns are the joint axes rotated into the sensor frame (h is
    linear in q̇), the q̈ columns are zero. Tested against Pinocchio's ``getFrameVelocity``
    (LOCAL) and finite differences (tests/test_gyro_model.py).
    """
    n = len(parent)
    m = len(joint)
    tmp = np.empty(3)
    a = np.empty(3)
    for k in range(m):
        _mtv(R0[k], body_w[joint[k]], tmp)
        for r in range(3):
            h[k, r] = tmp[r] + bias[k, r]
    if not jacobian:
        return
    H[:, :, :, :] = 0.0
    dW = np.zeros((n, 3))
    active = np.zeros(n, dtype=np.bool_)
    R = np.empty((3, 3))
    for j in range(n):
        u = axis[j]
        for var in range(2):
            active[:] = False
            for i in range(j, n):
                if i == j:
                    active[i] = True
                    if var == 0:
                        _cross(body_w[i], u, dW[i])
                    else:
                        dW[i] = u
                    continue
                bp = parent[i]
                if bp < 0 or not active[bp]:
                    continue
                active[i] = True
                _mtv(XR[i], dW[bp], a)
                _axis_rotation(axis[i], x[i, 0], R)
                _mtv(R, a, dW[i])
            for k in range(m):
                i = joint[k]
                if not active[i]:
                    continue
                _mtv(R0[k], dW[i], tmp)
                for r in range(3):
                    H[k, r, var, j] = tmp[r]
