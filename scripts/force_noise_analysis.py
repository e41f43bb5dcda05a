"""What the sensors do to a force step: the linearised loop against the simulation (docs/control.md,
"The Talos left arm").

    PYTHONPATH=. python scripts/force_noise_analysis.py [CONFIG] [POLE]

CONFIG (default tests/data/arms/talos_sea.yaml) at four equal poles POLE (default 0.9, the Talos
design). Prints, per joint at the operating pose of the torque step: K, M_jj, ω_link Ts, the
design K_env, the gravity torque and K Δq of the link encoder; the linearised loop's slowest
poles with the joint and state that carry them; the largest shares of the
linearised sensor-driven variance of τ_ext (experiments/loop_analysis.py, ``noise_variances``);
then one row per variant (the config as is, Coulomb and viscous motor friction off, link encoders
of more bits on the force joint or on every joint): the linearised step's overshoot and
sensor-driven σ, and the simulated step's metrics, σ over the last 0.5 s of the hold and the largest
motor torque over the run as a share of its joint's limit (seed 0).
A variant is a linearisation and a simulation (~20 s each on a 6-joint arm).
"""

from __future__ import annotations

import sys

import numpy as np

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import force_step_scenario, run_force_step
from sea_multilink.experiments.loop_analysis import (
    linearise_force_step,
    noise_channels,
    operating_pose,
    with_encoder_bits,
)
from sea_multilink.robot import SeaRobot


def main() -> None:
    path = sys.argv[1] if len(sys.argv) > 1 else "tests/data/arms/talos_sea.yaml"
    p = float(sys.argv[2]) if len(sys.argv) > 2 else 0.9
    robot = SeaRobot.from_yaml(path)
    settings = ForceControlSettings(poles=(p, p, p, p))
    sc = force_step_scenario(robot)
    j, Ts = sc.joint, robot.config.Ts
    q0 = operating_pose(robot, sc)
    M = robot.mass_matrix(q0)
    g = robot.gravity_torque(q0)
    print(f"{robot.config.name}: force joint {robot.joint_names[j]}, step {sc.step:g} N·m, "
          f"poles {p:g} × ω_link, Ts = {Ts} s")  # fmt: skip
    print("| joint | K [N·m/rad] | M_jj [kg·m²] | ω_link Ts | design K_env [N·m/rad] | "
          "g(q₀) [N·m] | K Δq link [N·m] | link encoder bits |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for i, name in enumerate(robot.joint_names):
        bits = robot.config.joint(name).link_encoder_bits
        wl_Ts = np.sqrt(robot.K[i] / M[i, i]) * Ts
        res = robot.K[i] * robot.link_encoder_step[i]
        print(f"| {name} | {robot.K[i]:g} | {M[i, i]:.4g} | {wl_Ts:.3f} | {sc.K_env[i]:.4g} "
              f"| {g[i]:+.3f} | {res:.4f} | {bits} |")  # fmt: skip
    lin = linearise_force_step(robot, settings=settings)
    z, V = np.linalg.eig(lin.A)
    slow = [k for k in np.argsort(-np.abs(z)) if z[k].imag >= 0][:6]
    cells = []
    for k in slow:
        s = np.log(complex(z[k])) / Ts
        v = np.abs(V[: 4 * robot.n, k]).reshape(4, robot.n) * np.array([1, Ts, 1, Ts])[:, None]
        state, jj = np.unravel_index(int(np.argmax(v)), v.shape)
        cells.append(f"{s.real:.1f}{s.imag:+.1f}j ({robot.joint_names[jj]}, "
                     f"{('q', 'dq', 'theta', 'dtheta')[state]})")  # fmt: skip
    print("linearised loop, slowest poles s [rad/s] (joint, state of their eigenvector): "
          + ", ".join(cells))  # fmt: skip
    var = lin.noise_variances(j)
    names = noise_channels(robot)
    print(f"linearised sensor-driven σ(τ_ext) = {np.sqrt(var.sum()):.4f} N·m; largest shares: "
          + ", ".join(f"{names[k]} {var[k] / var.sum() * 100:.1f} %"
                      for k in np.argsort(-var)[:4]))  # fmt: skip
    bits = robot.config.joint(robot.joint_names[j]).link_encoder_bits
    variants = [
        ("as configured", robot, 1.0),
        ("motor friction off", robot, 0.0),
        (f"{bits + 1}-bit link encoder on the force joint",
         with_encoder_bits(robot, "link", bits + 1, [j]), 1.0),
        (f"{bits + 1}-bit link encoders on every joint",
         with_encoder_bits(robot, "link", bits + 1), 1.0),
        ("24-bit link encoder on the force joint", with_encoder_bits(robot, "link", 24, [j]), 1.0),
        ("24-bit link encoder on the force joint, friction off",
         with_encoder_bits(robot, "link", 24, [j]), 0.0),
    ]  # fmt: skip
    print("| variant | lin. overshoot [%] | lin. σ [N·m] | sim. overshoot [%] | settling 2% [s] "
          "| steady-state err [%] | residual osc. [N·m] | sim. σ [N·m] "
          "| max ‖τ_m‖ / limit |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for label, r, friction in variants:
        lv = linearise_force_step(r, settings=settings, friction_scale=friction)
        run = run_force_step(r, settings=settings, seed=0, friction_scale=friction)
        m, log = run.metrics, run.result.log
        assert log.truth is not None
        last = (log.t >= sc.t_release - 0.5) & (log.t < sc.t_release)
        sim_sigma = float(np.std(log.truth.tau_ext[last, j]))
        use = np.abs(run.result.tau_m_applied).max(axis=0) / r.torque_limit
        print(f"| {label} | {lv.step_overshoot(j):.2f} | {lv.noise_rms(j):.4f} | "
              f"{m.overshoot:.2f} | {m.settling_time:.3f} | {m.steady_state_error:.2f} | "
              f"{m.oscillation:.4f} | {sim_sigma:.4f} | {use.max():.2f} "
              f"({r.joint_names[int(np.argmax(use))]}) |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
