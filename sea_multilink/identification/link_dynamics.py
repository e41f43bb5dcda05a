"""Link-side dynamics: the paper's single-joint regressor (Eq. 6) and, for any arm,
Pinocchio's joint torque regressor reduced to base parameters with physical consistency.

Single joint (Eq. 4, 6, 8), contact-free (τ_ext = 0)::

    [q̈, sin q, -cos q, q̇] [J_link, mgl_x, mgl_y, C_link]ᵀ = τ_sp = K (θ - q)

Multi-link: Pinocchio's ``computeJointTorqueRegressor`` gives Y(q, q̇, q̈), (n, 10 n), with
M q̈ + C q̇ + g = Y π; per body, in Pinocchio's dynamic-parameter order, π_b = [m, m c_x,
m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz] with c the COM and I the rotational
inertia about the *body frame's origin*, both in the body (joint) frame
(``Inertia.toDynamicParameters``; tested against RNEA). The link viscous friction adds n
columns diag(q̇) (C_link per joint)::

    [Y(q, q̇, q̈), diag(q̇)] [π; C_link] = τ_sp

Base parameters: the columns of the stacked regressor at random states are reduced by QR
with column pivoting; the first r pivoted columns are independent, and every other column
is a fixed combination of them: Y_D = Y_I K_d, so Y π = Y_I β with β = π_I + K_d π_D
(:class:`BaseParameters` lists each β as text).

Physical consistency: each body's π is written through the log-Cholesky factor of its 4x4
pseudo-inertia (Rucker & Wensing 2022), J = U Uᵀ with U upper triangular with positive
(exp) diagonal, so every candidate has m > 0 and a positive-definite inertia about the COM
(indeed a positive-definite pseudo-inertia, which also gives the triangle inequalities).
The fit minimises ‖W (Y π(θ) + diag(q̇) C_link - τ_sp)‖² + w² ‖(π(θ) - π_prior) / s‖², where
the small prior term (the URDF's values) fixes only what the data cannot (the directions
outside the base parameters); ``scipy.optimize.least_squares`` (trf, C_link >= 0) solves
it on the QR-compressed data (R π = Qᵀ τ, p rows instead of N n).

Poorly determined combinations (issue 11, part 6): the column-scaled, weighted base
regressor Y_b D⁻¹ = U S Vᵀ is split by its singular values. Along a direction v_i the data
determine the scaled base parameters with a standard error σ̂ / s_i; when that moves more than
``max_rel_se`` of the torque's norm (σ̂ / s_i > max_rel_se ‖τ‖), or s_0 / s_i > ``max_cond``,
the direction is *left at the prior* (the URDF's value): the data term keeps only the
well-determined directions (a truncated SVD around the prior, the hard limit of a fit
regularised toward the URDF), and a strong pull holds the others at the prior. Each such
combination is reported (``MultiLinkFit.left_at_prior``: its leading base parameters and
why). ``undetermined="raise"`` restores the old behaviour, an
:class:`~sea_multilink.errors.IdentificationError` naming them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.linalg import qr
from scipy.optimize import least_squares

from sea_multilink.errors import IdentificationError
from sea_multilink.identification.lsq import (
    DEFAULT_MAX_COND,
    DEFAULT_MAX_REL_SE,
    LinearFit,
    bounded_fit,
    check_excitation,
)
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: Pinocchio's dynamic parameters of one body, in order.
BODY_PARAMS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: The paper's single-joint link-side parameters (Eq. 6) plus C_link.
RIG_PARAMS = ("J_link", "mgl_x", "mgl_y", "C_link")


# ----------------------------------------------------------------------------- single joint
def rig_regressor(q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
    """ψ = [q̈, sin q, -cos q, q̇] (Eq. 6 plus the C_link column), (N, 4); inputs (N,)."""
    return np.column_stack([ddq, np.sin(q), -np.cos(q), dq])


def fit_rig_link(
    q: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    tau_sp: FloatArray,
    *,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
    samples_per_independent: float = 1.0,
) -> LinearFit:
    """(J_link [kg·m²], mgl_x [N·m], mgl_y [N·m], C_link [N·m·s/rad]) by bounded least
    squares (J_link, C_link >= 0) from states (N,) and τ_sp [N·m] (N,) (Eq. 6, 8)."""
    return fit_rig_regressor(
        rig_regressor(q, dq, ddq), tau_sp, max_cond=max_cond, max_rel_se=max_rel_se,
        samples_per_independent=samples_per_independent,
    )  # fmt: skip


def fit_rig_regressor(
    psi: FloatArray,
    tau_sp: FloatArray,
    *,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
    samples_per_independent: float = 1.0,
) -> LinearFit:
    """:func:`fit_rig_link` from the regressor ψ (N, 4) of :func:`rig_regressor` (e.g.
    evaluated on wideband states and filtered, :func:`.states.id_states`); rows where τ_sp
    is NaN (an empty cell near) are left out."""
    ok = np.isfinite(tau_sp) & np.all(np.isfinite(psi), axis=1)
    psi, tau_sp = psi[ok], tau_sp[ok]
    return bounded_fit(
        psi,
        tau_sp,
        RIG_PARAMS,
        lower=[0.0, -np.inf, -np.inf, 0.0],
        what="link side (Eq. 6)",
        max_cond=max_cond,
        max_rel_se=max_rel_se,
        samples_per_independent=samples_per_independent,
    )


# ----------------------------------------------------------------------------- multi-link
def stacked_regressor(
    robot: SeaRobot, q: FloatArray, dq: FloatArray, ddq: FloatArray
) -> FloatArray:
    """[Y(q, q̇, q̈), diag(q̇)] of N states (N, n), stacked sample-major, (N n, 11 n):
    link-side torque = this @ [π; C_link] (``computeJointTorqueRegressor`` per state)."""
    model, data, n = robot.model, robot.new_data(), robot.n
    W = np.empty((len(q) * n, 11 * n))
    for k in range(len(q)):
        rows = W[k * n : (k + 1) * n]
        Y = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
        rows[:, : 10 * n] = np.asarray(Y).reshape(n, 10 * n)
        rows[:, 10 * n :] = np.diag(dq[k])
    return W


def regressor_function(
    robot: SeaRobot,
) -> Callable[[FloatArray, FloatArray, FloatArray], FloatArray]:
    """Y(q, q̇, q̈) of M states (M, n) as (M, n, p), for
    :func:`.states.id_states`'s ``link_regressor``: Eq. 6's ψ for one joint
    (:func:`rig_regressor`, p = 4), else [Y, diag(q̇)] (:func:`stacked_regressor`,
    p = 11 n)."""
    n = robot.n

    def regressor(q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        if n == 1:
            return rig_regressor(q[:, 0], dq[:, 0], ddq[:, 0])[:, None, :]
        return stacked_regressor(robot, q, dq, ddq).reshape(len(q), n, 11 * n)

    return regressor


def parameter_names(robot: SeaRobot) -> tuple[str, ...]:
    """Names of [π; C_link]: ``<joint>.<param>`` per body (Pinocchio order), then
    ``<joint>.C_link``."""
    body = [f"{j}.{p}" for j in robot.joint_names for p in BODY_PARAMS]
    return (*body, *(f"{j}.C_link" for j in robot.joint_names))


def nominal_parameters(robot: SeaRobot) -> FloatArray:
    """[π; C_link] of the robot's model and config, (11 n)."""
    pi = [np.asarray(robot.model.inertias[i + 1].toDynamicParameters()) for i in range(robot.n)]
    return np.concatenate([*pi, robot.C_link])


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of [π; C_link].

    Attributes:
        rank: number of base parameters r. independent: indices of the independent
            columns (r,). dependent: the other indices. K_d: (r, p - r), β = x_I + K_d x_D.
        names: text of each base parameter, e.g. ``j2.Izz + 0.09·j3.m``.
    """

    rank: int
    independent: NDArray[np.int64]
    dependent: NDArray[np.int64]
    K_d: FloatArray
    names: tuple[str, ...]

    def project(self, x: FloatArray) -> FloatArray:
        """Base parameters β of a full parameter vector x."""
        return x[self.independent] + self.K_d @ x[self.dependent]

    def columns(self, Y: FloatArray) -> FloatArray:
        """Base regressor Y_I of a full regressor."""
        return Y[:, self.independent]


def base_parameters(
    robot: SeaRobot, *, n_samples: int = 60, seed: int = 0, tol: float = 1e-8
) -> BaseParameters:
    """Base parameters from the regressor at random states (structural identifiability):
    QR with column pivoting, rank where |R_ii| < tol |R_00|."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.q_lower, -np.pi)
    hi = np.minimum(robot.q_upper, np.pi)
    q = rng.uniform(lo, hi, (n_samples, robot.n))
    dq = rng.uniform(-2, 2, (n_samples, robot.n))
    ddq = rng.uniform(-5, 5, (n_samples, robot.n))
    W = stacked_regressor(robot, q, dq, ddq)
    _, R, piv = qr(W, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    r = int(np.sum(d > tol * d[0]))
    ind, dep = np.sort(piv[:r]), np.sort(piv[r:])
    # Y_D = Y_I K_d (exact for every state): least squares on the random sample.
    K_d = np.linalg.lstsq(W[:, ind], W[:, dep], rcond=None)[0]
    K_d[np.abs(K_d) < 1e-9] = 0.0
    names_all = parameter_names(robot)
    names = []
    for a, i in enumerate(ind):
        terms = [names_all[i]]
        for b, jdx in enumerate(dep):
            c = K_d[a, b]
            if c != 0.0:
                terms.append(f"{c:+.4g}·{names_all[jdx]}")
        names.append(" ".join(terms))
    return BaseParameters(
        r, ind.astype(np.int64), dep.astype(np.int64), np.asarray(K_d, np.float64), tuple(names)
    )


# ----------------------------------------------------------------------------- consistency
def _pseudo_to_pi(J: FloatArray) -> FloatArray:
    m, h, S = J[3, 3], J[:3, 3], J[:3, :3]
    Ib = np.trace(S) * np.eye(3) - S
    return np.array([m, *h, Ib[0, 0], Ib[0, 1], Ib[1, 1], Ib[0, 2], Ib[1, 2], Ib[2, 2]])


def pi_to_pseudo(pi: FloatArray) -> FloatArray:
    """4x4 pseudo-inertia [[Σ, h], [hᵀ, m]] of one body, Σ = tr(Ī)/2 1 - Ī."""
    m, h = pi[0], pi[1:4]
    Ib = np.array([[pi[4], pi[5], pi[7]], [pi[5], pi[6], pi[8]], [pi[7], pi[8], pi[9]]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(Ib) * np.eye(3) - Ib
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def log_cholesky_to_pi(th: FloatArray) -> FloatArray:
    """π of one body from its 10 log-Cholesky parameters (α, d1..3, s12, s23, s13, t1..3)."""
    a, d1, d2, d3, s12, s23, s13, t1, t2, t3 = th
    # the exponents are clipped so that a wild trial step cannot overflow to inf / NaN
    a, d1, d2, d3 = np.clip([a, d1, d2, d3], -30.0, 10.0)
    U = np.exp(a) * np.array(
        [
            [np.exp(d1), s12, s13, t1],
            [0.0, np.exp(d2), s23, t2],
            [0.0, 0.0, np.exp(d3), t3],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return _pseudo_to_pi(U @ U.T)


def pi_to_log_cholesky(pi: FloatArray) -> FloatArray:
    """Inverse of :func:`log_cholesky_to_pi` (π must be physically consistent)."""
    J = pi_to_pseudo(pi)
    P = np.eye(4)[::-1]
    U = P @ np.linalg.cholesky(P @ J @ P) @ P  # upper triangular, J = U Uᵀ
    ea = U[3, 3]
    V = U / ea
    return np.array(
        [
            np.log(ea),
            np.log(V[0, 0]),
            np.log(V[1, 1]),
            np.log(V[2, 2]),
            V[0, 1],
            V[1, 2],
            V[0, 2],
            V[0, 3],
            V[1, 3],
            V[2, 3],
        ]
    )


def is_physically_consistent(pi: FloatArray, tol: float = 0.0) -> bool:
    """m > 0 and the rotational inertia about the COM positive definite, for each body of
    π (10 per body), and the pseudo-inertia positive definite (the full condition)."""
    for b in range(len(pi) // 10):
        p = pi[10 * b : 10 * b + 10]
        m = p[0]
        if not m > tol:
            return False
        c = p[1:4] / m
        Ib = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
        Ic = Ib - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        if np.linalg.eigvalsh(Ic)[0] <= tol or np.linalg.eigvalsh(pi_to_pseudo(p))[0] <= tol:
            return False
    return True


def _nearest_consistent(pi: FloatArray, floor: float = 1e-6) -> FloatArray:
    """A physically consistent body near π: the pseudo-inertia's eigenvalues floored at
    ``floor`` times its largest (and at least 1e-9)."""
    w, V = np.linalg.eigh(pi_to_pseudo(pi))
    w = np.maximum(w, max(floor * abs(w[-1]), 1e-9))
    return _pseudo_to_pi(V @ np.diag(w) @ V.T)


# ----------------------------------------------------------------------------- multi-link fit
@dataclass(frozen=True)
class MultiLinkFit:
    """Link-side identification of an arm.

    Attributes:
        names: names of x = [π; C_link] (:func:`parameter_names`).
        value: identified x, physically consistent (or the plain base solution mapped to x
            when ``physical=False``).
        base: the base parameters. base_value, base_std_error: β̂ and its standard errors
            (the linear fit on the base regressor's well-determined directions; 0 along the
            directions left at the prior). cond: condition number of the column-scaled base
            regressor. n_samples: states used. rms_residual: [N·m] per joint.
            consistent: whether ``value`` is physically consistent.
        left_at_prior: one text per combination of base parameters the data leave at the
            prior, with the reason (empty when the data determine all).
        held_share: per base parameter, the share (0-1) of its scaled value that lies along
            the directions left at the prior (its squared components there, which sum to 1
            over all directions): above :data:`HELD_SHARE_LIMIT` the value is the prior's
            rather than the data's, and its standard error (which counts the kept
            directions only) says nothing.
    """

    names: tuple[str, ...]
    value: FloatArray
    base: BaseParameters
    base_value: FloatArray
    base_std_error: FloatArray
    cond: float
    n_samples: int
    rms_residual: FloatArray
    consistent: bool
    left_at_prior: tuple[str, ...] = ()
    held_share: FloatArray | None = None


#: A base parameter with more than this share along directions left at the prior is reported
#: as not determined by the data (the accelerometer calibration's rule for its unobservable
#: directions, :mod:`.accel_calibration`).
HELD_SHARE_LIMIT = 0.01


def _direction_text(v: FloatArray, base: BaseParameters, min_weight: float = 0.25) -> str:
    """A singular direction over the (scaled) base parameters as text, named by each base
    parameter's leading term, e.g. ``+0.71·joint6.Ixx -0.70·joint6.Iyy``."""
    order = np.argsort(-np.abs(v))
    terms = [f"{v[i]:+.2f}·{base.names[i].split()[0]}" for i in order if abs(v[i]) >= min_weight]
    return " ".join(terms or [f"{v[order[0]]:+.2f}·{base.names[order[0]].split()[0]}"])


def fit_multilink(
    robot: SeaRobot,
    q: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    tau_sp: FloatArray,
    **options: Any,
) -> MultiLinkFit:
    """Identify [π; C_link] from states (N, n) and spring torques τ_sp (N, n) [N·m]:
    :func:`fit_multilink_regressor` of their :func:`stacked_regressor`, ``options`` its
    keywords (prior, physical, prior_weight, max_cond, max_rel_se, base,
    samples_per_independent, undetermined)."""
    return fit_multilink_regressor(robot, stacked_regressor(robot, q, dq, ddq), tau_sp, **options)


def fit_multilink_regressor(
    robot: SeaRobot,
    W: FloatArray,
    tau_sp: FloatArray,
    *,
    prior: FloatArray | None = None,
    physical: bool = True,
    prior_weight: float = 1e-3,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
    base: BaseParameters | None = None,
    samples_per_independent: float = 1.0,
    undetermined: str = "prior",
) -> MultiLinkFit:
    """Identify [π; C_link] from the stacked regressor W (N n, 11 n) of N states
    (:func:`stacked_regressor`, or its columns evaluated on wideband states and filtered,
    :func:`.states.id_states`) and spring torques τ_sp (N, n) [N·m]. A row whose τ_sp is NaN
    (joint j's θ left out near an empty cell) is left out of the fit alone.

    Args:
        prior: x the fit falls back on where the data say nothing (default: the URDF's
            inertias and the config's C_link); must be physically consistent.
        physical: enforce physical consistency (log-Cholesky); else the base solution
            with the prior's values for the non-identifiable part.
        prior_weight: weight w of the prior term relative to the data (see module).
        undetermined: "prior" (leave poorly determined combinations at the prior and name
            them) or "raise".

    Raises:
        IdentificationError: fewer samples than base parameters, a zero column, or, with
            ``undetermined="raise"``, poorly determined combinations (:mod:`.lsq`).
    """
    n = robot.n
    base = base_parameters(robot) if base is None else base
    tau_sp = np.asarray(tau_sp, float)
    n_states = len(tau_sp)
    y_all = tau_sp.reshape(-1)
    known = np.isfinite(y_all) & np.all(np.isfinite(W), axis=1)
    # Per-joint weights: every joint's torque counts equally.
    counted = np.maximum(np.isfinite(tau_sp).sum(axis=0), 1)  # a joint may have no row
    scale = np.sqrt(np.nansum(tau_sp**2, axis=0) / counted) + 1e-6
    w = np.tile(1.0 / scale, n_states)[known]
    y = y_all[known]
    Ww, yw = W[known] * w[:, None], y * w
    Yb = base.columns(Ww)
    what = f"link side of '{robot.config.name}' ({base.rank} base parameters)"
    if undetermined == "raise":
        check_excitation(
            Yb, yw, base.names, what=what, max_cond=max_cond, max_rel_se=max_rel_se,
            samples_per_independent=samples_per_independent,
        )  # fmt: skip
    elif undetermined != "prior":
        raise ValueError(f"undetermined must be 'prior' or 'raise', not {undetermined!r}")
    N, r = Yb.shape
    if r >= N:
        check_excitation(Yb, yw, base.names, what=what)  # raises: too few samples
    norms = np.linalg.norm(Yb, axis=0)
    norms[norms == 0] = 1.0  # a column the data do not move: a zero singular value
    U, S, Vt = np.linalg.svd(Yb / norms, full_matrices=False)
    cond = float(S[0] / S[-1]) if S[-1] > 0 else float("inf")
    coef = U.T @ yw
    resid2 = float(yw @ yw - coef @ coef)
    sigma = np.sqrt(max(resid2, 0.0) / (N - r) * max(samples_per_independent, 1.0))
    y_norm = float(np.linalg.norm(yw)) or 1.0
    share = sigma / np.maximum(S, 1e-300) / y_norm  # torque share of one se per direction
    keep = (share <= max_rel_se) & (S[0] / max_cond <= S)
    left: list[str] = []
    for i in np.flatnonzero(~keep):
        why = (
            "the data do not move it"
            if S[i] <= 1e-12 * S[0]
            else f"one standard error moves {100 * share[i]:.3g} % of the torque (> "
            f"{100 * max_rel_se:g} %)"
            if share[i] > max_rel_se
            else f"singular value {S[i]:.3g} below 1/{max_cond:g} of the largest"
        )
        left.append(f"{_direction_text(Vt[i], base)}: left at the URDF prior ({why})")
    x0 = nominal_parameters(robot) if prior is None else np.asarray(prior, float)
    P = np.zeros((r, len(x0)))  # β = P x
    P[np.arange(r), base.independent] = 1.0
    P[:, base.dependent] = base.K_d
    Vk, Sk, Uk = Vt[keep], S[keep], U[:, keep]
    b0 = norms * (P @ x0)  # the prior's scaled base parameters
    b = b0 + Vk.T @ ((Uk.T @ yw - Sk * (Vk @ b0)) / Sk)
    beta = b / norms
    se_b = sigma * np.sqrt(np.sum((Vk.T / Sk) ** 2, axis=1)) / norms
    names = parameter_names(robot)
    if not physical:
        # x with the base solution: x_I = β - K_d x0_D, x_D = x0_D.
        x = x0.copy()
        x[base.independent] = beta - base.K_d @ x0[base.dependent]
    else:
        # data term on the kept directions: ‖S_k V_kᵀ D P x - U_kᵀ yw‖; the others held
        A_data = (Sk[:, None] * Vk) @ (norms[:, None] * P)
        y_data = Uk.T @ yw
        A_held = Vt[~keep] @ (norms[:, None] * P)
        w_held = float(Sk.min()) if len(Sk) else 1.0  # as firm as the weakest datum
        s_prior = np.abs(x0) + np.concatenate(
            [
                np.tile([0.1, 0.01, 0.01, 0.01, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3], n),
                np.full(n, 0.01),
            ]
        )
        wp = prior_weight * np.sqrt(len(yw) / len(x0))

        def unpack(z: FloatArray) -> FloatArray:
            pis = [log_cholesky_to_pi(z[10 * b : 10 * b + 10]) for b in range(n)]
            return np.concatenate([*pis, z[10 * n :]])

        def resid(z: FloatArray) -> FloatArray:
            x = unpack(z)
            return np.concatenate(
                [A_data @ x - y_data, w_held * (A_held @ (x - x0)), wp * (x - x0) / s_prior]
            )

        start = x0.copy()
        for bi in range(n):
            if not is_physically_consistent(start[10 * bi : 10 * bi + 10]):
                start[10 * bi : 10 * bi + 10] = _nearest_consistent(start[10 * bi : 10 * bi + 10])
        z0 = np.concatenate(
            [*(pi_to_log_cholesky(start[10 * bi : 10 * bi + 10]) for bi in range(n)),
             start[10 * n :]]
        )  # fmt: skip
        lb = np.concatenate([np.full(10 * n, -np.inf), np.zeros(n)])
        z0[10 * n :] = np.maximum(z0[10 * n :], 1e-9)
        sol = least_squares(resid, z0, bounds=(lb, np.full(11 * n, np.inf)), method="trf",
                            x_scale="jac", max_nfev=200)  # fmt: skip
        x = unpack(sol.x)
        # a body the data cannot see and a prior outside the consistent set: the fit walks
        # its log-Cholesky parameters towards -inf (the set's boundary), where the
        # pseudo-inertia's smallest eigenvalue is lost to round-off (-3e-18 on arm3's yaw
        # link with scipy 1.17); floor it at 1e-6 of its largest, a change far below what
        # any torque can see
        for bi in range(n):
            body = x[10 * bi : 10 * bi + 10]
            if np.all(np.isfinite(body)) and not is_physically_consistent(body):
                x[10 * bi : 10 * bi + 10] = _nearest_consistent(body)
        if not np.all(np.isfinite(x)):
            raise IdentificationError(
                f"link side of '{robot.config.name}': the physically consistent fit diverged "
                f"({sol.message}); check the data, or use physical=False"
            )
    res = np.full(len(y_all), np.nan)
    res[known] = W[known] @ x - y
    return MultiLinkFit(
        names=names,
        value=x,
        base=base,
        base_value=beta,
        base_std_error=se_b,
        cond=cond,
        n_samples=n_states,
        rms_residual=np.sqrt(np.nansum(res.reshape(n_states, n) ** 2, axis=0) / counted),
        consistent=is_physically_consistent(x[: 10 * n]),
        left_at_prior=tuple(left),
        held_share=np.sum(Vt[~keep] ** 2, axis=0),
    )


def predict_link_torque(
    robot: SeaRobot, x: FloatArray, q: FloatArray, dq: FloatArray, ddq: FloatArray
) -> FloatArray:
    """Link-side torque Y π + C_link q̇ [N·m], (N, n), of parameters x = [π; C_link]."""
    W = stacked_regressor(robot, q, dq, ddq)
    return (W @ x).reshape(len(q), robot.n)


def predict_rig_torque(
    fit: LinearFit, q: FloatArray, dq: FloatArray, ddq: FloatArray
) -> FloatArray:
    """ψ β of the single-joint model [N·m], (N,)."""
    return rig_regressor(q, dq, ddq) @ fit.value


def check_same_robot(robot: SeaRobot, x: FloatArray) -> None:
    """x must have 11 n entries."""
    if x.shape != (11 * robot.n,):
        raise IdentificationError(
            f"link parameters have shape {x.shape}; robot '{robot.config.name}' needs "
            f"({11 * robot.n},) = 10 per body + C_link per joint"
        )
