"""Compiled (numba) inner loops of the joint filters: measurement layout, EKF algebra.

The accelerometer model and the kinematic recursion they evaluate are the sensors layer's
(:mod:`sea_multilink.sensors.kernels`), shared with the simulator and calibration.

Why our own code and not numpy or filterpy here: the per-tick work is a few hundred flops on
3-vectors and 4x4 matrices, where every numpy call costs about 1 µs of overhead and a
filterpy update 25-40 µs per joint; the same algebra compiled costs a few µs for the whole
robot, which is what a 1-2 ms control loop needs. Every kernel is tested against an
independent computation: the EKF against filterpy's ExtendedKalmanFilter (tests/test_ekf.py),
the arm filter's update against numpy's algebra (tests/test_arm_filter.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)
from sea_multilink.estimation.observer_kernels import differentiation_tick
from sea_multilink.sensors.kernels import (
    _mv,
    _one_sensor,
    offsets,
    tree_angular_velocity,
    tree_specific_force,
)


@njit(cache=True, inline="always")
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
def measurement_rows(joint, col, axis, p0, R0, bias, x, w_P, dw_P, a_P, h, H, Phi, group):  # type: ignore[no-untyped-def]
    """As :func:`sea_multilink.sensors.kernels.specific_force`, written straight into the
    filters' layout: sensor k fills h[joint[k], col[k]:col[k] + 3] (n, m) and those rows of
    H (n, m, 4); the encoder row (column 0) is set from the state. Sensor k is evaluated at
    its joint's state Φ x with Φ = Phi[group[k]] (its reading's delay, ``ekf.backshift``;
    Φ = I: as of now) and H = ∂h/∂(q, q̇, q̈) · Φ[:3] (the jerk column is 0 for Φ = I)."""
    hk = np.empty(3)
    Hk = np.empty((3, 3))
    xt = np.empty(4)
    S, M = np.empty((11, 3)), np.empty((2, 3, 3))
    for i in range(len(x)):
        h[i, 0] = x[i, 0]
    for k in range(len(joint)):
        j = joint[k]
        F = Phi[group[k]]
        _mv(F, x[j], xt)
        _one_sensor(
            axis[k], p0[k], R0[k], bias[k], xt[0], xt[1], xt[2], w_P[j], dw_P[j], a_P[j],
            hk, Hk, True, S, M,
        )  # fmt: skip
        for r in range(3):
            h[j, col[k] + r] = hk[r]
            for c in range(4):
                H[j, col[k] + r, c] = Hk[r, 0] * F[0, c] + Hk[r, 1] * F[1, c] + Hk[r, 2] * F[2, c]


@njit(cache=True)
def assemble(q, acc, joint, col, sat, z, used, rejected, saturated):  # type: ignore[no-untyped-def]
    """Fill the measurement vectors z (n, m) and their mask ``used`` from the encoders q (n,)
    and accelerometers acc (k, 3): non-finite inputs and axes at |acc| >= sat are left out and
    counted (NaN rows of acc are "no sample", not counted). Returns True when any entry is
    used (what ``used.any()`` would say, without its 2 µs of numpy per tick)."""
    n = len(q)
    used[:, :] = False
    measured = False
    for i in range(n):
        z[i, 0] = q[i]
        if np.isfinite(q[i]):
            used[i, 0] = True
            measured = True
        else:
            rejected[i] += 1
    return sensor_entries(acc, joint, col, sat, z, used, rejected, saturated) or measured


@njit(cache=True)
def sensor_entries(readings, row, col, sat, z, used, rejected, saturated):  # type: ignore[no-untyped-def]
    """The 3-axis readings (k, 3) into z (n, m) at row[k], columns col[k]:col[k]+3, and their
    mask: a NaN row is "no sample" (not counted); a non-finite axis is left out and counted
    in ``rejected``, an axis at |v| >= sat[k] in ``saturated`` (per row). The accelerometers'
    (:func:`assemble`) and the gyros' (:func:`gyro_entries`) masking, one implementation.
    Returns True when any of these entries is used."""
    measured = False
    for k in range(len(row)):
        j = row[k]
        if np.isnan(readings[k, 0]) and np.isnan(readings[k, 1]) and np.isnan(readings[k, 2]):
            continue  # no new sample this tick
        bad = False
        for r in range(3):
            v = readings[k, r]
            z[j, col[k] + r] = v
            if not np.isfinite(v):
                bad = True
            elif abs(v) >= sat[k, r]:
                saturated[j] += 1
            else:
                used[j, col[k] + r] = True
                measured = True
        if bad:
            rejected[j] += 1
    return measured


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
def grouped_nis(nu, S, group, n_groups, out):  # type: ignore[no-untyped-def]
    """out[g] = ν_gᵀ S_gg⁻¹ ν_g for the entries e with group[e] == g (0 where none): the NIS
    of each group of measurements with its marginal innovation covariance. By Cholesky of
    the (small) block, S_gg = L Lᵀ, NIS = |L⁻¹ ν_g|².

    A block that is not numerically positive definite (a pivot ≤ 0 or non-finite) gets NaN:
    after a long prediction without measurements H P Hᵀ is so large that R, what makes S
    positive definite, is lost to rounding (arm3 after 2 s without any sample: a pivot of
    exactly 0, tests/test_arm_filter.py); that NIS is not defined, and dividing by the
    pivot would raise in compiled code."""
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
        definite = True
        for a in range(c):
            for b in range(a + 1):
                acc = S[idx[a], idx[b]]
                for k in range(b):
                    acc -= L[a, k] * L[b, k]
                if a != b:
                    L[a, b] = acc / L[b, b]
                elif acc > 0.0 and np.isfinite(acc):
                    L[a, b] = np.sqrt(acc)
                else:
                    definite = False
                    break
            if not definite:
                break
        if not definite:
            out[g] = np.nan
            continue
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
    column 4j already) and the whole-tree model h_tree (k, 3), H_tree (k, 3, 3, n)
    (:func:`_sensor_rows`)."""
    for i in range(len(x)):
        h[i, 0] = x[i, 0]
    _sensor_rows(joint, col, h_tree, H_tree, h, H)


@njit(cache=True, inline="always")
def _sensor_rows(row, col, h_s, H_s, h, H):  # type: ignore[no-untyped-def]
    """Sensor k of a whole-tree model (h_s (k, 3), H_s (k, 3, 3, n)) into the arm filter's
    layout: row row[k], columns col[k]:col[k]+3 of h (n, m) and H (n, m, 4n); ∂/∂(q, q̇, q̈)
    of joint i go to columns 4i..4i+2 (the jerk column is not written)."""
    n = H_s.shape[3]
    for k in range(len(row)):
        j, c0 = row[k], col[k]
        for r in range(3):
            h[j, c0 + r] = h_s[k, r]
            for i in range(n):
                for c in range(3):
                    H[j, c0 + r, 4 * i + c] = H_s[k, r, c, i]


@njit(cache=True)
def joseph_update(  # type: ignore[no-untyped-def]
    x, P, z, h, H, used, R, row_joint, group, n_groups, x_out, P_out, nis_joint, nis_group
):
    """One EKF update of the arm filter on the used entries (Joseph form).

    x (N,), P (N, N) the prior; z, h, R (n, m) and used (n, m) in the layout of
    :func:`assemble`; H (n, m, N). Writes x_out, P_out (the prior stays), and the NIS of
    each joint's entries (row_joint) and of each sensor's (group), each with its marginal
    innovation covariance S_gg = H_g P H_gᵀ + R_g at the prior (:func:`grouped_nis`).
    Returns the number of entries used. A scalar step whose innovation variance s is not
    positive (P no longer positive definite after rounding) sets x_out to NaN, which the
    callers refuse as a non-finite posterior, instead of dividing by it.

    With a diagonal R the batch update (K = P Hᵀ S⁻¹ over every entry at once) equals
    processing the entries one at a time, each a scalar update of the linearisation at the
    prior (prediction h_e + H_e (x - x⁻)), as the bank's :func:`ekf_correct` does. Each step
    is the Joseph form P ← (I - k hᵀ) P (I - k hᵀ)ᵀ + r k kᵀ, expanded (comment below), with
    P h on H's nonzero columns only, summed from P's rows (P is symmetric to rounding:
    contiguous loops). Why not the batch form: on the Panda (28 states, 28 entries) this is
    about a third of the arithmetic and needs no matrix inverse (CPU time per update 42
    against 84 µs, measured with both kernels in one process); tests/test_arm_filter.py
    checks it against numpy's batch Joseph form.

    S is formed only where a NIS reads it: every group (a joint's entries, a sensor's axes)
    lies in one row i of the layout, so only the blocks of S between entries of the same
    row, from u_e = P h_e on H's nonzero columns; the dense H P Hᵀ (two BLAS products over
    all 28 entries on the Panda) cost a third of the update (23-25 -> 16 µs per update in
    a compiled loop, 2026-12-17).
    """
    n, m = z.shape
    N = len(x)
    M = 0
    for i in range(n):
        for e in range(m):
            if used[i, e]:
                M += 1
    # the used entries: H's nonzero columns and values, innovation, variance, groups
    nz = np.empty((M, N), dtype=np.int64)
    hv = np.empty((M, N))
    n_nz = np.empty(M, dtype=np.int64)
    nu = np.empty(M)
    r = np.empty(M)
    rj = np.empty(M, dtype=np.int64)
    gr = np.empty(M, dtype=np.int64)
    c = 0
    for i in range(n):
        for e in range(m):
            if not used[i, e]:
                continue
            He = H[i, e]
            t = 0
            for a in range(N):
                if He[a] != 0.0:
                    nz[c, t] = a
                    hv[c, t] = He[a]
                    t += 1
            n_nz[c] = t
            nu[c] = z[i, e] - h[i, e]
            r[c] = R[i, e]
            rj[c] = row_joint[i * m + e]
            gr[c] = group[i * m + e]
            c += 1
    # S = H P Hᵀ + R at the prior, its blocks within each row (entries are in row order)
    S = np.zeros((M, M))
    u = np.empty((M, N))
    a0 = 0
    while a0 < M:
        a1 = a0
        while a1 < M and rj[a1] == rj[a0]:
            a1 += 1
        for a in range(a0, a1):
            ua = u[a]
            ua[:] = 0.0
            for t in range(n_nz[a]):
                w, row = hv[a, t], P[nz[a, t]]
                for b in range(N):
                    ua[b] += w * row[b]
            for b in range(a0, a + 1):
                acc = 0.0
                for t in range(n_nz[b]):
                    acc += hv[b, t] * ua[nz[b, t]]
                S[a, b] = acc
                S[b, a] = acc
            S[a, a] += r[a]
        a0 = a1
    grouped_nis(nu, S, rj, n, nis_joint)
    grouped_nis(nu, S, gr, n_groups, nis_group)
    # the scalar steps
    ph = np.empty(N)
    k = np.empty(N)
    x_out[:] = x
    P_out[:, :] = P
    for e in range(M):
        idx, t = nz[e], n_nz[e]
        y = nu[e]  # innovation of the partly updated state, linearised at the prior
        for v in range(t):
            y -= hv[e, v] * (x_out[idx[v]] - x[idx[v]])
        ph[:] = 0.0
        for v in range(t):  # P h = Σ_v h_v P[idx_v, :]
            w, row = hv[e, v], P_out[idx[v]]
            for a in range(N):
                ph[a] += w * row[a]
        s = r[e]
        for v in range(t):
            s += hv[e, v] * ph[idx[v]]
        if not (s > 0.0 and np.isfinite(s)):  # P no longer positive definite (rounding):
            x_out[:] = np.nan  # a non-finite posterior, refused by the caller
            return M
        for a in range(N):
            k[a] = ph[a] / s
            x_out[a] += k[a] * y
        # Joseph, (I - k hᵀ) P (I - k hᵀ)ᵀ + r k kᵀ = P - k (Ph)ᵀ - (Ph) kᵀ + s k kᵀ for any
        # gain k (s = hᵀPh + r): symmetric term by term, and an error δk in the gain
        # enters P only at second order, as in the factored form
        for a in range(N):
            ka, w = k[a], s * k[a] - ph[a]
            row = P_out[a]
            for b in range(N):
                row[b] += w * k[b] - ka * ph[b]
    for a in range(N):
        for b in range(a):
            v = 0.5 * (P_out[a, b] + P_out[b, a])
            P_out[a, b] = v
            P_out[b, a] = v
    return M


@njit(cache=True)
def bank_tick(  # type: ignore[no-untyped-def]
    A, Q, x, P, sweeps, tree, geometry, acc, z, used, R, h, H, x_post, P_post, nis, n_used
):
    """One tick of the per-joint bank (estimator.OnlineEstimator, ``filter: joint``), in one
    compiled call: :func:`ekf_predict`, then ``sweeps`` (≥ 1) passes of the offsets
    (:func:`~sea_multilink.sensors.kernels.offsets`, from the latest states), the measurement
    rows at the prior (:func:`measurement_rows`) and the correction (:func:`ekf_correct`);
    the posterior is committed into x, P only if every entry is finite.

    tree: the offsets' arguments (parent, XR, Xt, axis, g, measured, upstream sensor, R_B_S,
    lever, upstream bias, w_P, dw_P, a_P, body ω, body ω̇, body f), as
    :class:`~sea_multilink.estimation.offsets.OffsetPropagator` holds them; geometry: the
    sensors' (joint, col, axis, p0, R0, bias), their readings' delays as Φ (G, 4, 4)
    (``ekf.backshift``), each sensor's and each joint's delay group ((k,), (n,): the group of
    the sensor on that joint's link) and a scratch (3, n, 3). With delays, each joint's
    offsets are computed from the states Φ x of its sensor's group (one recursion per group).
    Returns True when the posterior was committed.
    """
    ekf_predict(A, Q, x, P)
    parent, XR, Xt, axis_j, g, measured, up, R_BS, lever, up_bias = tree[:10]
    w_P, dw_P, a_P, bw, bdw, bf = tree[10:]
    joint, col, axis, p0, R0, bias, Phi, group, joint_group, scratch = geometry
    n, G = len(x), len(Phi)
    xs = np.empty((n, 4))
    for sweep in range(max(sweeps, 1)):
        if len(col):
            states = x if sweep == 0 else x_post
            for gi in range(G):
                for i in range(n):
                    _mv(Phi[gi], states[i], xs[i])
                if G == 1:
                    offsets(
                        parent, XR, Xt, axis_j, g, xs, measured, up, R_BS, lever, up_bias, acc,
                        w_P, dw_P, a_P, bw, bdw, bf,
                    )  # fmt: skip
                    continue
                offsets(
                    parent, XR, Xt, axis_j, g, xs, measured, up, R_BS, lever, up_bias, acc,
                    scratch[0], scratch[1], scratch[2], bw, bdw, bf,
                )  # fmt: skip
                for i in range(n):
                    if joint_group[i] == gi:
                        w_P[i], dw_P[i], a_P[i] = scratch[0, i], scratch[1, i], scratch[2, i]
        measurement_rows(joint, col, axis, p0, R0, bias, x, w_P, dw_P, a_P, h, H, Phi, group)
        ekf_correct(x, P, z, h, H, used, R, x_post, P_post, nis, n_used)
    if not (np.isfinite(x_post).all() and np.isfinite(P_post).all()):
        return False
    x[:, :] = x_post
    P[:, :, :] = P_post
    return True


@njit(cache=True)
def outputs_tick(  # type: ignore[no-untyped-def]
    x, q_meas, theta_meas, K, q, dq, ddq, theta_held, q_obs, tau_sp, diff, dq_diff, ddq_diff
):
    """What the online estimator derives from the filter's states x (n, 4) each tick, before
    the torque estimators: q̂, q̇̂, q̈̂ (into q, dq, ddq); the motor angle held at its last
    finite sample (theta_held); the observers' link angle q_obs (the encoder, or q̂ where
    the encoder gave no finite sample); the differentiation filter's tick on q_obs
    (:func:`~sea_multilink.estimation.observer_kernels.differentiation_tick`; diff: its
    ``DifferentiationFilter.kernel_state``) and its q̇, q̈ copied into dq_diff, ddq_diff;
    τ_sp = K (θ - q_obs)."""
    Ts, bq, s_v, s_a, d_q, d_dq, d_ddq, started = diff
    for i in range(len(q)):
        q[i], dq[i], ddq[i] = x[i, 0], x[i, 1], x[i, 2]
        if np.isfinite(theta_meas[i]):
            theta_held[i] = theta_meas[i]
        q_obs[i] = q_meas[i] if np.isfinite(q_meas[i]) else x[i, 0]
    differentiation_tick(q_obs, Ts, bq, s_v, s_a, d_q, d_dq, d_ddq, started)
    for i in range(len(q)):
        tau_sp[i] = K[i] * (theta_held[i] - q_obs[i])
        dq_diff[i], ddq_diff[i] = d_dq[i], d_ddq[i]


@njit(cache=True, inline="always")
def _v1(buf, layout, j):  # type: ignore[no-untyped-def]
    """Array j of a pack (``arm_ekf.pack``: layout rows offset, size, shape) as a 1-d view."""
    o = layout[j, 0]
    return buf[o : o + layout[j, 1]]


@njit(cache=True, inline="always")
def _v2(buf, layout, j):  # type: ignore[no-untyped-def]
    """Array j of a pack as a 2-d view (:func:`_v1`)."""
    return _v1(buf, layout, j).reshape((layout[j, 2], layout[j, 3]))


@njit(cache=True, inline="always")
def _v3(buf, layout, j):  # type: ignore[no-untyped-def]
    """Array j of a pack as a 3-d view (:func:`_v1`)."""
    return _v1(buf, layout, j).reshape((layout[j, 2], layout[j, 3], layout[j, 4]))


@njit(cache=True, inline="always")
def _v4(buf, layout, j):  # type: ignore[no-untyped-def]
    """Array j of a pack as a 4-d view (:func:`_v1`)."""
    return _v1(buf, layout, j).reshape((layout[j, 2], layout[j, 3], layout[j, 4], layout[j, 5]))


@njit(cache=True)
def arm_tick(f, f_layout, i, i_layout, z, used):  # type: ignore[no-untyped-def]
    """One tick of the arm filter (arm_ekf.ArmEKF, ``filter: arm``) in one compiled call:
    :func:`block_predict`, :func:`arm_correct`, then, on a committed posterior,
    :func:`match_process_noise` (the next tick's Q; a no-op with adapt_gain[0] = 0).
    Returns True unless a non-finite posterior was refused.

    The filter's arrays come packed (``ArmEKF``: every float64 array in f, every int64 one
    in i, each a view there, in the order of ``ArmEKF._packed``): a numba call costs about
    0.12 µs per array argument on a quiet core (0.2-0.5 µs at load), and the tick's 52
    arrays cost 6.5 µs per call where these 4 cost 0.7 (2026-12-17, empty kernels timed in
    one process)."""
    A, Q, x, P = _v3(f, f_layout, 0), _v3(f, f_layout, 1), _v2(f, f_layout, 2), _v2(f, f_layout, 3)
    R, h, H = _v2(f, f_layout, 4), _v2(f, f_layout, 5), _v3(f, f_layout, 6)
    x_post, P_post = _v1(f, f_layout, 7), _v2(f, f_layout, 8)
    nis, nis_groups = _v1(f, f_layout, 9), _v1(f, f_layout, 10)
    Q0, adapt, adapt_gain = _v3(f, f_layout, 11), _v2(f, f_layout, 12), _v1(f, f_layout, 13)
    row_joint, group, n_used = _v1(i, i_layout, 0), _v1(i, i_layout, 1), _v1(i, i_layout, 2)
    # the measurement model (arm_measurement's argument), its arrays in their tuple order
    tree = (
        _v1(i, i_layout, 3), _v3(f, f_layout, 14), _v2(f, f_layout, 15), _v2(f, f_layout, 16),
        _v1(f, f_layout, 17), _v1(i, i_layout, 4), _v3(f, f_layout, 18), _v2(f, f_layout, 19),
        _v2(f, f_layout, 20), _v2(f, f_layout, 21), _v2(f, f_layout, 22), _v2(f, f_layout, 23),
        _v2(f, f_layout, 24), _v2(f, f_layout, 25), _v2(f, f_layout, 26), _v1(i, i_layout, 5),
        _v2(f, f_layout, 27), _v3(f, f_layout, 28), _v2(f, f_layout, 29), _v2(f, f_layout, 30),
        _v4(f, f_layout, 31),
    )  # fmt: skip
    gyro = (
        _v1(i, i_layout, 8), _v3(f, f_layout, 35), _v2(f, f_layout, 36), _v2(f, f_layout, 37),
        _v4(f, f_layout, 38), _v1(i, i_layout, 9), _v1(i, i_layout, 10),
    )  # fmt: skip
    model = (
        *tree, _v1(i, i_layout, 6), _v3(f, f_layout, 32), _v1(i, i_layout, 7),
        _v2(f, f_layout, 33), _v4(f, f_layout, 34), gyro,
    )  # fmt: skip
    block_predict(A, Q, x, P)
    ok = arm_correct(
        x, P, model, z, used, R, row_joint, group, h, H, x_post, P_post, nis, nis_groups, n_used
    )
    if ok:
        match_process_noise(nis, n_used, Q0, Q, adapt, adapt_gain)
    return ok


@njit(cache=True)
def match_process_noise(nis, n_used, Q0, Q, adapt, adapt_gain):  # type: ignore[no-untyped-def]
    """Innovation-based scaling of each joint's process noise (covariance matching), in place.

    adapt (3, n): per joint the exponentially weighted means of its NIS (row 0) and of its
    entries used (row 1, the NIS's expected value) over the window, and the scale λ (row 2);
    adapt_gain = (a, λ_min, λ_max), a = 1 - exp(-Ts / window) (a = 0: nothing changes).
    A joint with no entry this tick keeps its means. Then λ_j = clip(mean NIS_j / mean
    n_used_j, λ_min, λ_max) and Q_j = λ_j Q0_j (the Van Loan Q is linear in the jerk
    density, so this is the jerk density λ_j σ_j² exactly)."""
    a = adapt_gain[0]
    if a <= 0.0:
        return
    for i in range(len(nis)):
        if n_used[i] == 0 or not np.isfinite(nis[i]):
            continue
        adapt[0, i] += a * (nis[i] - adapt[0, i])
        adapt[1, i] += a * (n_used[i] - adapt[1, i])
        lam = min(max(adapt[0, i] / adapt[1, i], adapt_gain[1]), adapt_gain[2])
        adapt[2, i] = lam
        for r in range(4):
            for c in range(4):
                Q[i, r, c] = lam * Q0[i, r, c]


@njit(cache=True)
def arm_correct(  # type: ignore[no-untyped-def]
    x, P, model, z, used, R, row_joint, group, h, H, x_post, P_post, nis, nis_groups, n_used
):
    """The arm filter's correction of the prior x (n, 4), P (4n, 4n), in place: the whole-tree
    accelerometer model and its Jacobian at the prior (:func:`arm_measurement`; model: its
    argument); :func:`joseph_update` on the used entries; the posterior committed into x, P
    only if every entry is finite. With no entry used the prior stays and the NIS are 0.
    Returns True unless a non-finite posterior was refused.
    """
    n = len(x)
    arm_measurement(x, model, h, H)
    for i in range(n):
        c = 0
        for e in range(used.shape[1]):
            if used[i, e]:
                c += 1
        n_used[i] = c
    if n_used.sum() == 0:  # nothing measured this tick: the posterior is the prior
        nis[:] = 0.0
        nis_groups[:] = 0.0
        return True
    joseph_update(
        x.reshape(4 * n), P, z, h, H, used, R, row_joint, group, len(nis_groups), x_post,
        P_post, nis, nis_groups,
    )  # fmt: skip
    if not (np.isfinite(x_post).all() and np.isfinite(P_post).all()):
        return False
    for i in range(n):
        for c in range(4):
            x[i, c] = x_post[4 * i + c]
    P[:, :] = P_post
    return True


@njit(cache=True)
def _cholesky_solve_scaled(P, v, out):  # type: ignore[no-untyped-def]
    """out = P⁻¹ v for a symmetric positive definite P whose diagonal spans many orders of
    magnitude (the arm filter's: 1e-9 rad² to 1e6 (rad/s³)²): Cholesky of D⁻¹ P D⁻¹
    (unit diagonal, D = diag(√P_ii)), so that it is not numerically singular."""
    N = len(v)
    d = np.empty(N)
    for a in range(N):
        d[a] = np.sqrt(P[a, a])
    L = np.zeros((N, N))
    for a in range(N):
        for b in range(a + 1):
            acc = P[a, b] / (d[a] * d[b])
            for c in range(b):
                acc -= L[a, c] * L[b, c]
            L[a, b] = np.sqrt(acc) if a == b else acc / L[b, b]
    y = np.empty(N)
    for a in range(N):  # L y = D⁻¹ v
        acc = v[a] / d[a]
        for c in range(a):
            acc -= L[a, c] * y[c]
        y[a] = acc / L[a, a]
    for a in range(N - 1, -1, -1):  # Lᵀ w = y; out = D⁻¹ w
        acc = y[a]
        for c in range(a + 1, N):
            acc -= L[c, a] * out[c]
        out[a] = acc / L[a, a]
    for a in range(N):
        out[a] /= d[a]


@njit(cache=True)
def smooth_block(  # type: ignore[no-untyped-def]
    A, Q, x, P, model, z_log, used_log, R, row_joint, group, h, H, x_post, P_post, nis,
    nis_groups, n_used, Q0, adapt, adapt_gain, priors_x, priors_P, posts_x, posts_P, after,
    after_P, has_after, out,
):  # fmt: skip
    """One block of the Rauch–Tung–Striebel smoother (``ArmEKF.smooth``), in one call.

    Replays the block's ticks from its checkpoint x (n, 4), P (4n, 4n) and process-noise
    scaling (adapt, Q) with the forward pass's own kernels (:func:`block_predict`,
    :func:`arm_correct`, :func:`match_process_noise`), keeping each tick's
    prior and posterior (priors_x, posts_x (B, 4n); priors_P, posts_P (B, 4n, 4n): scratch of
    at least the block's length B = len(z_log)), then runs back through it:

        x̂_k^s = x_k⁺ + C_k (x̂_{k+1}^s - x_{k+1}⁻),  C_k = P_k⁺ Aᵀ (P_{k+1}⁻)⁻¹,

    C_k v computed as P_k⁺ (Aᵀ w) with P_{k+1}⁻ w = v (no gain matrix is formed); P_{k+1}⁻
    is the kept prior, so a Q that changes from tick to tick (the scaling) needs nothing
    more. ``after``
    (2, 4n) and after_P (4n, 4n) hold the tick after the block: its smoothed mean, its prior
    mean and prior covariance; has_after False: the block ends its segment (x̂^s = x⁺
    there). Writes the smoothed means into out (B, 4n) and leaves the block's first tick in
    ``after``, after_P for the block before it. The filter's x, P end at the block's last
    posterior.
    """
    B = len(z_log)
    n = len(x)
    N = 4 * n
    for k in range(B):
        block_predict(A, Q, x, P)
        priors_x[k] = x.reshape(N)
        priors_P[k] = P
        if arm_correct(
            x, P, model, z_log[k], used_log[k], R, row_joint, group, h, H, x_post, P_post, nis,
            nis_groups, n_used,
        ):  # fmt: skip
            match_process_noise(nis, n_used, Q0, Q, adapt, adapt_gain)
        posts_x[k] = x.reshape(N)
        posts_P[k] = P
    v = np.empty(N)
    w = np.empty(N)
    Atw = np.empty(N)
    for k in range(B - 1, -1, -1):
        if not has_after:
            out[k] = posts_x[k]
            has_after = True
        else:
            for a in range(N):
                v[a] = after[0, a] - after[1, a]
            _cholesky_solve_scaled(after_P, v, w)
            for i in range(n):  # Aᵀ w, block diagonal
                for a in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += A[i, c, a] * w[4 * i + c]
                    Atw[4 * i + a] = acc
            for a in range(N):
                acc = posts_x[k, a]
                for b in range(N):
                    acc += posts_P[k, a, b] * Atw[b]
                out[k, a] = acc
        after[0] = out[k]
        after[1] = priors_x[k]
        after_P[:, :] = priors_P[k]


@njit(cache=True)
def arm_measurement(x, model, h, H):  # type: ignore[no-untyped-def]
    """h (n, m) and H (n, m, 4n) of the arm filter at the prior x (n, 4), in the filters'
    layout (:func:`tree_rows`): every accelerometer by the whole-tree model
    (:func:`~sea_multilink.sensors.kernels.offsets` in model mode, then
    :func:`~sea_multilink.sensors.kernels.tree_specific_force`, as
    ``TreeAccelModel.evaluate``) at the time its reading describes, x̃ = Φ_g x with
    Φ_g = ``ekf.backshift(d_g)`` for the sensor's delay group g (latency and filter,
    ``sensors.lowpass.reading_delay``; Φ = I: no delay), and H = ∂h/∂x̃ Φ_g (the jerk column
    then enters). The encoders are read now: h = q. Then the gyros' rows (:func:`gyro_rows`,
    as of now; none when the robot has no gyros).

    model: ``TreeAccelModel.kernel_args`` followed by (col, Φ (G, 4, 4), the sensors' delay
    group (k,), h and H scratch like the tree model's own, :func:`gyro_rows`'s ``gyro``).
    """
    parent, XR, Xt, axis, g, none_i, none_33, none_3, no_acc = model[:9]
    w_P, dw_P, a_P, bw, bdw, bf, joint, p0, R0, bias, h_tree, H_tree = model[9:21]
    col, Phi, delay_group, h_g, H_g, gyro = model[21:]
    n, k, G = len(x), len(joint), len(Phi)
    xs = np.empty((n, 3))
    for gi in range(G):
        for i in range(n):
            for c in range(3):
                acc = 0.0
                for c2 in range(4):
                    acc += Phi[gi, c, c2] * x[i, c2]
                xs[i, c] = acc
        offsets(
            parent, XR, Xt, axis, g, xs, False, none_i, none_33, none_3, none_3, no_acc, w_P,
            dw_P, a_P, bw, bdw, bf,
        )  # fmt: skip
        if G == 1:
            tree_specific_force(
                parent, XR, Xt, axis, xs, bw, bdw, bf, w_P, joint, p0, R0, bias, h_tree,
                H_tree, True,
            )  # fmt: skip
        else:
            tree_specific_force(
                parent, XR, Xt, axis, xs, bw, bdw, bf, w_P, joint, p0, R0, bias, h_g, H_g, True
            )
            for s in range(k):
                if delay_group[s] == gi:
                    h_tree[s] = h_g[s]
                    H_tree[s] = H_g[s]
    tree_rows(joint, col, h_tree, H_tree, x, h, H)
    for s in range(k):  # the chain rule through Φ: ∂/∂(q, q̇, q̈) of x̃ to all four of x
        F = Phi[delay_group[s]]
        j, c0 = joint[s], col[s]
        for r in range(3):
            row = H[j, c0 + r]
            for i in range(n):
                v0, v1, v2 = row[4 * i], row[4 * i + 1], row[4 * i + 2]
                for c2 in range(4):
                    row[4 * i + c2] = v0 * F[0, c2] + v1 * F[1, c2] + v2 * F[2, c2]
    gyro_rows(x, model[:15], gyro, h, H)


@njit(cache=True)
def gyro_entries(gyro, sensor, row, col, sat, z, used, rejected, saturated):  # type: ignore[no-untyped-def]
    """The gyros' readings into the arm filter's z and mask (after :func:`assemble`): gyro s
    reads row sensor[s] of ``gyro`` (n_sensors, 3) [rad/s] and fills row[s], columns
    col[s]:col[s]+3, masked as the accelerometers are (:func:`sensor_entries`). Returns True
    when any gyro entry is used."""
    readings = np.empty((len(sensor), 3))
    for s in range(len(sensor)):
        readings[s] = gyro[sensor[s]]
    return sensor_entries(readings, row, col, sat, z, used, rejected, saturated)


@njit(cache=True)
def gyro_rows(x, tree, gyro, h, H):  # type: ignore[no-untyped-def]
    """The gyros' h and H = ∂h/∂x in the arm filter's layout, at the prior x (n, 4): the
    whole-tree gyro model (:func:`~sea_multilink.sensors.kernels.offsets` in model mode,
    then :func:`~sea_multilink.sensors.kernels.tree_angular_velocity`, as
    ``TreeGyroModel.evaluate``) read as of now (no delay model); gyro s fills row[s],
    columns col[s]:col[s]+3 of h (n, m) and H (n, m, 4n), its ∂/∂(q, q̇) of joint i at
    4i, 4i+1 (the q̈ and jerk columns 0).

    tree: the kinematic recursion's arguments and scratch, shared with the accelerometers
    (parent, XR, Xt, axis, g, none_i, none_33, none_3, no_acc, w_P, dw_P, a_P, body ω, ω̇,
    f: ``TreeAccelModel.kernel_args[:15]``); gyro: the gyros' body joint, R0, bias,
    h_g (s, 3), H_g (s, 3, 3, n), row, col.
    """
    parent, XR, Xt, axis, g, none_i, none_33, none_3, no_acc = tree[:9]
    w_P, dw_P, a_P, bw, bdw, bf = tree[9:]
    joint, R0, bias, h_g, H_g, row, col = gyro
    if len(joint) == 0:
        return
    n = len(x)
    xs = np.empty((n, 3))
    for i in range(n):
        for c in range(3):
            xs[i, c] = x[i, c]
    offsets(
        parent, XR, Xt, axis, g, xs, False, none_i, none_33, none_3, none_3, no_acc, w_P,
        dw_P, a_P, bw, bdw, bf,
    )  # fmt: skip
    tree_angular_velocity(parent, XR, axis, xs, bw, joint, R0, bias, h_g, H_g, True)
    # the jerk columns of these rows stay 0: nothing else writes them (ArmEKF's H starts at 0)
    _sensor_rows(row, col, h_g, H_g, h, H)
