"""Which part of the sampled arm loop makes the paper's poles unstable (docs/control.md).

    PYTHONPATH=. python scripts/arm_loop_analysis.py [ROBOT] [POLE] [coupling]

Prints the linearised loop's dominant pole (experiments/loop_analysis.py) for the force step of
ROBOT (default arm3) at four equal poles POLE (default 1, the paper's), first as the loop is,
then with one part changed at a time, and the single-joint loop with exact states
(control/analysis.py) for comparison. A row is one linearisation (a few seconds each).
The rows are those of arm3's 60 Hz study (the force law's motor velocity filter, 60 Hz before
the fix, and the inertial coupling in the compensation's τ_dis, before the second fix, each
alone and together, then the parts of the loop before both fixes); with ``coupling`` they
are the parts that matter on the Z1 (its held wrist's elastic mode): the loop as it is (the
inertial coupling taken out of the compensation's τ_dis), the former design with the coupling
in τ_dis, and, on that former design, the inertial coupling, the compensation, the DOB, the
position loops' velocity filter and the disturbance filter's cutoff, each changed alone; then
the dynamic stiffness the force joint sees through the plate and the held joints.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from sea_multilink.control.analysis import linear_loop
from sea_multilink.control.force import ForceControlSettings
from sea_multilink.control.position import DEFAULT_KP_OVER_K
from sea_multilink.experiments.force_step import force_step_scenario
from sea_multilink.experiments.loop_analysis import (
    linearise_force_step,
    operating_pose,
    plant_matrices,
)
from sea_multilink.robot import SeaRobot
from sea_multilink.sim.environment import SpringPlates


def _with_jerk_psd(robot: SeaRobot, factor: float) -> SeaRobot:
    cfg = robot.config
    est = cfg.estimation.model_copy(update={"jerk_psd": cfg.estimation.jerk_psd * factor})
    return SeaRobot(cfg.model_copy(update={"estimation": est}))


def seen_stiffness(robot: SeaRobot, j: int, q0: np.ndarray, omega: float) -> float:
    """Dynamic stiffness [N·m/rad] the force joint j sees at frequency omega [rad/s] through the
    plate and the held joints (each held by its spring in series with the position loop's
    K_p = DEFAULT_KP_OVER_K · K, undamped), its own inertia M_jj left out: the Schur complement
    on j of Z(ω) = S - ω² M(q₀), S the link-side stiffness (gravity, plate) with the held
    springs, plus ω² M_jj. At ω = 0 it is the series K_eff of ``force_step_scenario``."""
    n = robot.n
    tau_env = SpringPlates(robot).generalized_force(q0, np.zeros(n), np.zeros(n))
    theta0 = q0 + (robot.gravity_torque(q0) - tau_env) / robot.K
    F, _ = plant_matrices(robot, q0, theta0)
    M = robot.mass_matrix(q0)
    k_held = 1.0 / (1.0 / (DEFAULT_KP_OVER_K * robot.K) + 1.0 / robot.K)
    held = np.arange(n) != j
    S = -M @ F[n : 2 * n, :n] - np.diag(robot.K) + np.diag(np.where(held, k_held, 0.0))
    Z = S - omega**2 * M
    r = np.flatnonzero(held)
    schur = Z[j, r] @ np.linalg.solve(Z[np.ix_(r, r)], Z[r, j]) if r.size else 0.0
    return float(Z[j, j] - schur + omega**2 * M[j, j])


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "arm3"
    p = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    robot = SeaRobot.from_yaml(name)
    base = ForceControlSettings(poles=(p, p, p, p))
    sc = force_step_scenario(robot)
    j = sc.joint
    q0 = operating_pose(robot, sc)
    M = robot.mass_matrix(q0)
    J_free = 1.0 / np.linalg.inv(M)[j, j]
    print(f"{name}, force joint {robot.joint_names[j]}, poles {p:g} × ω_link, Ts = "
          f"{robot.config.Ts} s")  # fmt: skip
    print(f"M_jj = {M[j, j]:.4f} kg·m², 1/(M⁻¹)_jj = {J_free:.4f} kg·m² (the other links free); "
          f"ω_link = {np.sqrt(robot.K[j] / M[j, j]):.1f} rad/s")  # fmt: skip
    rep = dataclasses.replace
    former = rep(base, coupling_in_disturbance=True)  # τ_dis with Σ M_ji q̈_i (before)
    old = rep(former, force_velocity_cutoff=60.0)  # before both fixes
    rows: list[tuple[str, SeaRobot, ForceControlSettings, bool]] = [
        ("the loop as simulated (θ̇ filter 200 Hz, coupling out of τ_dis)", robot, base, True),
        ("200 Hz, coupling in τ_dis (the θ̇ fix alone)", robot, former, True),
        ("θ̇ filter 60 Hz, coupling in τ_dis (before both fixes)", robot, old, True),
        ("60 Hz, coupling out of τ_dis (the coupling fix alone)", robot,
         rep(base, force_velocity_cutoff=60.0), True),
        ("60 Hz, coupling in, M(q) diagonal in the plant", robot, old, False),
        ("60 Hz, coupling in, no compensation (rr)", robot, rep(old, kind="rr"), True),
        ("60 Hz, coupling in, disturbance filter 3 ω_link (20)", robot,
         rep(old, dis_cutoff_ratio=3.0), True),
        ("60 Hz, coupling in, DOB cutoff 600 rad/s (250)", robot, rep(old, dob_cutoff=600.0), True),
        ("60 Hz, coupling in, no DOB", robot, rep(old, dob=False), True),
        ("60 Hz, coupling in, EKF jerk PSD x100 (faster q̈)", _with_jerk_psd(robot, 100.0), old,
         True),
        ("60 Hz, coupling in, EKF jerk PSD x0.1 (slower q̈)", _with_jerk_psd(robot, 0.1), old,
         True),
        ("coupling in, θ̇ filter 120 Hz", robot, rep(former, force_velocity_cutoff=120.0), True),
        ("coupling in, θ̇ filter 240 Hz", robot, rep(former, force_velocity_cutoff=240.0), True),
    ]  # fmt: skip
    if sys.argv[3:4] == ["coupling"]:
        rows = [
            ("the loop as simulated (coupling out of τ_dis)", robot, base, True),
            ("former design: coupling Σ M_ji q̈_i in τ_dis", robot, former, True),
            ("former, M(q) diagonal in the plant (no inertial coupling)", robot, former, False),
            ("former, no compensation (rr)", robot, rep(former, kind="rr"), True),
            ("former, no DOB", robot, rep(former, dob=False), True),
            ("former, position loops' θ̇ filter 200 Hz (60)", robot,
             rep(former, velocity_cutoff=200.0), True),
            ("former, position loops' θ̇ filter 30 Hz (60)", robot,
             rep(former, velocity_cutoff=30.0), True),
            ("former, disturbance filter 2 ω_link (20)", robot,
             rep(former, dis_cutoff_ratio=2.0), True),
            ("former, disturbance filter 40 ω_link (20)", robot,
             rep(former, dis_cutoff_ratio=40.0), True),
            ("M(q) diagonal in the plant", robot, base, False),
            ("J_link x1.1 (design and τ_dis)", robot, rep(base, J_link_scale=1.1), True),
        ]  # fmt: skip
    print("| variant | dominant pole s [rad/s] | |z| | joint, state | predicted | "
          "linearised overshoot [%] |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for label, r, s, coupled in rows:
        lin = linearise_force_step(r, settings=s, coupled=coupled)
        d = lin.dominant_pole
        print(f"| {label} | {d.real:+.1f} {d.imag:+.1f}j | {lin.spectral_radius:.4f} | "
              f"{robot.joint_names[lin.dominant_joint]}, {lin.dominant_state} | "
              f"{'stable' if lin.stable else 'UNSTABLE'} | {lin.step_overshoot(j):.2f} |",
              flush=True)  # fmt: skip
    if sys.argv[3:4] == ["coupling"]:
        wl = np.sqrt(robot.K[j] / M[j, j])
        k0 = seen_stiffness(robot, j, q0, 0.0)
        ratios = ", ".join(
            f"{f:g}: {seen_stiffness(robot, j, q0, f * wl) / k0:.3f}" for f in (0.2, 0.3, 0.4, 0.5)
        )
        print(f"stiffness joint {robot.joint_names[j]} sees through the plate and the held joints: "
              f"K_seen(0) = {k0:.1f} N·m/rad (design K_env {sc.K_env[j]:.1f}); "
              f"K_seen(ω)/K_seen(0) at ω/ω_link = {ratios}")  # fmt: skip
    for label, J in (("M_jj", M[j, j]), ("1/(M⁻¹)_jj", J_free)):
        loop = linear_loop(robot.K[j], J, robot.J_m[j], sc.K_env[j], robot.config.Ts,
                           poles=base.poles)  # fmt: skip
        z = np.exp(loop.all_poles * robot.config.Ts)
        k = int(np.argmax(np.abs(z)))
        print(f"| single joint, exact states, J_link = {label} | "
              f"{loop.all_poles[k].real:+.1f} {loop.all_poles[k].imag:+.1f}j | "
              f"{np.abs(z).max():.4f} | {robot.joint_names[j]} | "
              f"{'stable' if np.abs(z).max() < 1 else 'UNSTABLE'} | |")  # fmt: skip


if __name__ == "__main__":
    main()
