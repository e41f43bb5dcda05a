"""Contact force along a plate's normal at a point on a link, from joint torques.

A plate pushes the contact point with f n (f >= 0 [N], n the plate's outward unit normal, world
axes); on the links that is the generalised force J_cᵀ n f with J_c the point's linear Jacobian
(LOCAL_WORLD_ALIGNED, :meth:`SeaRobot.contact_jacobian`). The paper's τ_ext (Eq. 1, the torque
the link exerts on its environment) is its negative:

    τ_ext = -J_nᵀ f,    J_n = nᵀ J_c  (1, n) [m]

Estimate (least squares over every joint's τ̂_ext, e.g. DE's Eq. 9):

    f̂ = -J_n τ̂_ext / (J_n J_nᵀ)                                                    [N]

with its diagnostics: ‖J_n‖ [m] (a torque error δτ gives a force error up to ‖δτ‖ / ‖J_n‖:
1/‖J_n‖ is the estimate's gain on torque errors, its conditioning for one unknown) and the
residual ‖τ̂_ext + J_nᵀ f̂‖ [N·m], what of τ̂_ext a force along n at that point cannot explain
(other contacts, model error).

The commanded joint torques of a force f_d are τ_d = -J_nᵀ f_d; a force-controlled joint j
regulates its τ_ext,j to -J_n,j f_d with its own resonance-ratio loop (``force.py``).

Several force joints S (:func:`select_force_joints`, :class:`ContactForceReference`): each
j ∈ S regulates τ̂_ext,j to

    τ_d,S = -J_n,S f_d + N_Sᵀ K_post (q_post - q̂)_S,    N_S = I - J_n,Sᵀ J_n,S / ‖J_n,S‖²    [N·m]

N_S the projector onto the null space of J_n,S (plain pseudo-inverse J_n,S⁺ = J_n,Sᵀ/‖J_n,S‖²):
J_n,S N_Sᵀ = 0, so the posture term leaves the commanded force (f̂ of τ_d) unchanged. A torque
along the null space cannot be met by the plate, so the loops turn it into motion: without the
term the arm drifts along the null space; with it the null space is held at q_post. Why the
plain pseudo-inverse and K_post = K_env (the design stiffness of every j ∈ S, the same for all):
the S-block then sees the environment k J_n,Sᵀ J_n,S along the normal plus K_env N_S on the null
space, which is K_env I when K_env = k ‖J_n,S‖²: every joint's loop sees exactly the stiffness
K_env its gains are designed on (``resonance_ratio.design``), in every direction. A dynamically
consistent pseudo-inverse (M⁻¹-weighted) would not give that isotropy; it matters for a
torque-controlled arm whose τ is an acceleration command, while here τ_d is the reference of
loops that each close on their own τ̂_ext,j.
In steady state every j ∈ S has τ̂_ext,j = τ_d,j, so with DE errors δ (n,) the force error is
f - f_d = J_n,S δ_S / ‖J_n,S‖² (the least-squares projection of the force joints' errors) and
the posture error N_S (q - q_post) = -N_S δ_S / K_post.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sea_multilink.control.position import DEFAULT_KP_OVER_K
from sea_multilink.errors import InputError
from sea_multilink.robot import SeaRobot, frame_jacobian

FloatArray = NDArray[np.float64]


def normal_jacobian(robot: SeaRobot, q: FloatArray, contact: int) -> FloatArray:
    """J_n = nᵀ J_c (n,) [m] of contact ``contact`` (index in the config) at q [rad]."""
    if not 0 <= contact < len(robot.contact_names):
        raise InputError(f"contact index {contact} out of range; robot has {robot.contact_names}")
    nrm = np.asarray(robot.config.contacts[contact].plate.normal, float)
    nrm = nrm / np.linalg.norm(nrm)
    return nrm @ robot.contact_jacobian(q, contact)


@dataclass(frozen=True)
class ContactForceEstimate:
    """Least-squares normal force and its diagnostics (module docstring).

    Attributes: force f̂ [N]; jacobian_norm ‖J_n‖ [m]; residual ‖τ̂_ext + J_nᵀ f̂‖ [N·m].
    """

    force: float
    jacobian_norm: float
    residual: float


def estimate_normal_force(J_n: FloatArray, tau_ext: FloatArray) -> ContactForceEstimate:
    """f̂ from τ̂_ext [N·m] (n,) and J_n [m] (n,) (module docstring)."""
    J_n = np.asarray(J_n, float)
    tau = np.asarray(tau_ext, float)
    norm2 = float(J_n @ J_n)
    if not norm2 > 1e-12:
        raise InputError(
            f"contact Jacobian along the normal is {J_n.tolist()} m: no joint moves the point "
            "along the plate's normal, the force is not observable from joint torques"
        )
    f = -float(J_n @ tau) / norm2
    return ContactForceEstimate(f, float(np.sqrt(norm2)), float(np.linalg.norm(tau + J_n * f)))


#: A joint with |J_n,j| below this fraction of max |J_n| does not move the point along the
#: normal (J_n,j ≈ 0): it cannot be a force joint (refused when named, left out of "all").
NEGLIGIBLE_RATIO = 0.01
#: Default of the ``"auto"`` rule: the joints with |J_n,j| >= this fraction of max |J_n|.
AUTO_RATIO = 0.25
#: The ``"auto"`` rule keeps a joint only if the shared design K_env of S with it
#: (:func:`multi_joint_K_env`) stays within this factor of every force joint's spring K. Why:
#: the compensation's environment terms (compensation.py, K_D K_env q̇ / K in the motor
#: command) are met by the plate's reaction only if the plate is as stiff as designed; with a
#: plate s times as stiff the rest acts as a damping (c₃ - c₁ (1 - s) K_env / K) ω_l, negative
#: once (1 - s) K_env / K > c₃/c₁ = p² (four equal poles p). The grid's plate x0.5 at the paper's
#: p = 1 gives K_env <= 2 K. Measured: arm3's shoulder+elbow (K_env 1003, elbow K = 600) holds
#: the grid; tilt3's shoulder+elbow (1575 against 500) is unstable at p = 1 and not robust at
#: any rung; arm3's three joints (2599 against 600) unstable at the plate x0.5 (docs/control.md).
MAX_ENV_OVER_K = 2.0
#: The rules :func:`select_force_joints` takes besides joint names.
FORCE_JOINT_RULES = ("auto", "all")
#: Where J_n of :class:`ContactForceReference` is evaluated.
JACOBIAN_POSES = ("planned", "estimated")


def multi_joint_K_env(
    robot: SeaRobot, contact: int, J_n: FloatArray, joints: Sequence[int]
) -> float:
    """Design K_env [N·m/rad] shared by the force joints S (module docstring): the plate's
    k ‖J_n,S‖² in series with the compliance the held joints add at the contact point (K in
    series with the position loop's K_p = DEFAULT_KP_OVER_K K),
    1/K_env = (1/k_S)(1 + Σ_{i∉S} k J_n,i² / k_held,i); for S = {j} this is the force joint's
    K_eff of ``experiments/force_step.force_step_scenario``."""
    k = robot.config.contacts[contact].stiffness
    J = np.asarray(J_n, float)
    S = np.zeros(robot.n, bool)
    S[list(joints)] = True
    k_S = k * float(J[S] @ J[S])
    k_held = 1.0 / (1.0 / (DEFAULT_KP_OVER_K * robot.K) + 1.0 / robot.K)
    return k_S / (1.0 + float(np.sum(k * J[~S] ** 2 / k_held[~S])))


def select_force_joints(
    robot: SeaRobot,
    J_n: FloatArray,
    spec: str | Sequence[str],
    ratio: float = AUTO_RATIO,
    contact: int = 0,
) -> tuple[int, ...]:
    """The force joints S (indices, ascending) for J_n [m] (n,):

    - ``"auto"``: the joints with |J_n,j| >= ``ratio`` max |J_n|, taken by decreasing |J_n,j|,
      each kept only if the shared design K_env of S with it (:func:`multi_joint_K_env`, plate
      ``contact``) is at most :data:`MAX_ENV_OVER_K` times every kept joint's K (the joint of
      largest |J_n,j| is always kept);
    - ``"all"``: every joint with |J_n,j| >= :data:`NEGLIGIBLE_RATIO` max |J_n|;
    - joint names (a sequence, or one string with commas): those, each of which must move the
      point (|J_n,j| >= :data:`NEGLIGIBLE_RATIO` max |J_n|).

    Raises InputError naming the value and what is allowed."""
    J = np.abs(np.asarray(J_n, float))
    top = float(J.max()) if J.size else 0.0
    names = robot.joint_names
    if not top > 0:
        raise InputError(f"contact Jacobian along the normal is {J.tolist()} m: no joint moves it")
    floor = NEGLIGIBLE_RATIO * top
    if isinstance(spec, str) and spec in FORCE_JOINT_RULES:
        if spec == "auto":
            if not (np.isfinite(ratio) and 0 < ratio <= 1):
                raise InputError(f"contact-joint ratio must be in (0, 1], got {ratio}")
            kept: list[int] = []
            for i in sorted(np.flatnonzero(ratio * top <= J), key=lambda i: -J[i]):
                trial = [*kept, int(i)]
                K_env = multi_joint_K_env(robot, contact, J_n, trial)
                if not kept or K_env <= MAX_ENV_OVER_K * float(robot.K[trial].min()):
                    kept = trial
            return tuple(sorted(kept))
        return tuple(int(i) for i in np.flatnonzero(floor <= J))
    wanted = [w.strip() for w in spec.split(",")] if isinstance(spec, str) else list(spec)
    allowed = f"{list(FORCE_JOINT_RULES)} or joint names of {list(names)} (comma-separated)"
    if not wanted or any(not w for w in wanted):
        raise InputError(f"contact joints {spec!r}: give {allowed}")
    out = set()
    for w in wanted:
        if w not in names:
            raise InputError(f"contact joint {w!r} is not an SEA joint; use {allowed}")
        j = names.index(w)
        if J[j] < floor:
            moving = [names[i] for i in np.flatnonzero(floor <= J)]
            raise InputError(
                f"contact joint {w!r} has J_n = {J_n[j]:.3g} m (≈ 0, below "
                f"{NEGLIGIBLE_RATIO:g} of max |J_n| = {top:.3g} m): it does not move the contact "
                f"point along the normal; joints that do: {moving}"
            )
        out.add(j)
    return tuple(sorted(out))


class ContactForceReference:
    """τ_d (n,) [N·m] of several force joints for a normal force f_d (module docstring):
    -J_n,S f_d + N_Sᵀ K_post (q_post - q̂)_S on the joints S, 0 elsewhere.

    Args:
        robot: the robot (its model; this object owns its own ``pin.Data``).
        contact: index of the contact in the config.
        joints: the force joints S (indices).
        force_ref: t [s] -> f_d [N].
        q_posture: the posture q_post [rad] (n,) held on the null space.
        K_posture: K_post [N·m/rad], scalar or (n,) (>= 0; 0 switches the posture term off).
        J_n_planned: J_n [m] (n,) at the planned pose.
        jacobian: ``"estimated"`` (J_n(q̂) each call) or ``"planned"`` (J_n_planned
            throughout). The force the loops settle on is f_d ‖J_n‖²/(J_nᵀ J_n(q)) with J_n the
            one used, q the true pose: first order in the pose change while pressing; at q̂ it
            is exact but for the estimate's error (the steady-state errors in docs/control.md).
    """

    def __init__(
        self,
        robot: SeaRobot,
        contact: int,
        joints: Sequence[int],
        force_ref: Callable[[float], float],
        q_posture: ArrayLike,
        K_posture: ArrayLike,
        J_n_planned: ArrayLike,
        jacobian: str = "estimated",
    ):
        n = robot.n
        if jacobian not in JACOBIAN_POSES:
            raise InputError(f"contact Jacobian pose {jacobian!r} unknown; use {JACOBIAN_POSES}")
        self.mask = np.zeros(n, bool)
        self.mask[list(joints)] = True
        if not self.mask.any():
            raise InputError("ContactForceReference: no force joints given")
        self.robot, self.contact, self.force_ref, self.jacobian = (
            robot,
            contact,
            force_ref,
            jacobian,
        )
        self.q_posture = np.asarray(q_posture, float).copy()
        self.K_posture = np.broadcast_to(np.asarray(K_posture, float), (n,)).copy()
        if self.q_posture.shape != (n,) or not np.all(self.K_posture >= 0):
            raise InputError(
                f"posture: q_post must be ({n},) and K_post >= 0, got shape "
                f"{self.q_posture.shape}, K_post {self.K_posture.tolist()}"
            )
        self.J_n_planned = np.asarray(J_n_planned, float).copy()
        self._data = robot.new_data()
        self._normal = np.asarray(robot.config.contacts[contact].plate.normal, float)
        self._normal = self._normal / np.linalg.norm(self._normal)
        self._frame = robot.contact_frame_ids[contact]
        self.out = np.zeros(n)  # the last τ_d [N·m]

    def normal_jacobian(self, q: FloatArray) -> FloatArray:
        """J_n [m] (n,) the reference uses at q̂ [rad]: planned, or at q̂."""
        if self.jacobian == "planned":
            return self.J_n_planned
        J = frame_jacobian(self.robot.model, self._data, q, self._frame)[:3]
        return self._normal @ J

    def null_projector(self, q: FloatArray) -> FloatArray:
        """N_S (|S|, |S|) at q̂ [rad] (module docstring; symmetric)."""
        Js = self.normal_jacobian(q)[self.mask]
        return np.eye(Js.size) - np.outer(Js, Js) / float(Js @ Js)

    def environment_projector(self) -> FloatArray:
        """P (n, n): ĵ ĵᵀ on S (ĵ = J_n,S / ‖J_n,S‖ at the planned pose), the identity on the
        other joints: the directions in which the plate pushes, for the compensation's
        environment model (``ForceController(env_projector=...)``)."""
        n, m = self.robot.n, self.mask
        P = np.eye(n)
        Js = self.J_n_planned[m]
        P[np.ix_(m, m)] = np.outer(Js, Js) / float(Js @ Js)
        return P

    def __call__(self, t: float, q: FloatArray) -> FloatArray:
        J = self.normal_jacobian(q)
        m, out = self.mask, self.out
        out[:] = 0.0
        out[m] = -J[m] * float(self.force_ref(t))
        post = self.K_posture[m] * (self.q_posture[m] - q[m])
        Js = J[m]
        out[m] += post - Js * (float(Js @ post) / float(Js @ Js))  # N_Sᵀ post
        return out.copy()


__all__ = [
    "AUTO_RATIO",
    "FORCE_JOINT_RULES",
    "JACOBIAN_POSES",
    "MAX_ENV_OVER_K",
    "NEGLIGIBLE_RATIO",
    "ContactForceEstimate",
    "ContactForceReference",
    "estimate_normal_force",
    "multi_joint_K_env",
    "normal_jacobian",
    "select_force_joints",
]
