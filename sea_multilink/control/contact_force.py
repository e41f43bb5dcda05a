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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.robot import SeaRobot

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


__all__ = ["ContactForceEstimate", "estimate_normal_force", "normal_jacobian"]
