"""Why a user's iiwa14 grows under position control alone, and what its force step does once it
holds (docs/control.md, "Soft environments").

    PYTHONPATH=. python scripts/held_loop.py [--simulate]

First table: the force step's loop before the switch to force control (every joint held by the
motor PD, ``loop_analysis.held_loop``), linearised at its operating pose, on the iiwa14 of
tests/data/arms/iiwa_workspace_sea.yaml (init's placeholders of 2026-12-16, link_viscous =
0.01 J_m), one part changed at a time: the PD's derivative gain K_d, the cutoff of its motor
velocity filter, Ts, every joint's link damping (``loop_analysis.with_link_damping``). Each row:
the largest Re s [rad/s], its frequency and the joint and state that carry it.

With ``--simulate``, second, the simulator on the same held loop (frictionless, sensor noise
x0.01, the encoders as configured): the peak-to-peak of joint 3's link angle in a 100-135 Hz band
per 0.5 s while the arm presses the plate, where the linearisation has the mode grow at
+0.75 rad/s; third, the force step at poles 0.5 on the iiwa as `init` configures it now
(link_viscous at 1 % of each joint's lowest link mode), one source of what the linearisation
leaves out removed at a time: Coulomb and viscous motor friction, sensor noise, the encoders'
quantisation.
"""

from __future__ import annotations

import functools
import math
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from sea_multilink.config import RobotConfig
from sea_multilink.control.force import ForceController, ForceControlSettings
from sea_multilink.control.position import MotorPositionPD, MotorVelocity
from sea_multilink.experiments.force_step import (
    build_force_step,
    force_step_scenario,
    noisier,
    run_force_step,
    simulated_stable,
)
from sea_multilink.experiments.loop_analysis import (
    linearise_force_step,
    linearise_loop,
    operating_pose,
    residual_is_noise,
    with_link_damping,
)
from sea_multilink.robot import SeaRobot
from sea_multilink.scaffold import init_robot
from sea_multilink.sim import Simulator

ARMS = Path(__file__).resolve().parent.parent / "tests" / "data" / "arms"


def held(robot: SeaRobot, change: Callable[[ForceController], None] = lambda c: None) -> str:
    """The held loop's largest Re s, its frequency, joint and state, with ``change`` applied to
    the controller (its position law) before linearising."""
    sc = force_step_scenario(robot)
    _, ctrl, sim = build_force_step(robot)
    change(ctrl)
    lin = linearise_loop(ctrl, sim, operating_pose(sim, sc), 0.5 * (sc.t_touch + sc.t_switch))
    s = lin.dominant_pole
    return (
        f"{s.real:+.2f} | {abs(s.imag) / (2 * math.pi):.1f} | "
        f"{robot.joint_names[lin.dominant_joint]}, {lin.dominant_state}"
    )


def with_ts(cfg: RobotConfig, Ts: float) -> SeaRobot:
    """The robot at period Ts [s], its accelerometers sampled every tick."""
    accs = [a.model_copy(update={"rate": 1.0 / Ts}) for a in cfg.accelerometers]
    return SeaRobot(cfg.model_copy(update={"Ts": Ts, "accelerometers": accs}))


def held_table(robot: SeaRobot) -> None:
    q0 = operating_pose(robot, force_step_scenario(robot))
    kd = MotorPositionPD(robot, lambda t: np.zeros(robot.n)).kd.copy()
    Ts = robot.config.Ts

    def gain(scale: float) -> Callable[[ForceController], None]:
        return lambda c: setattr(c.position, "kd", kd * scale)

    def cutoff(hz: float) -> Callable[[ForceController], None]:
        return lambda c: setattr(c.position, "velocity", MotorVelocity(Ts, hz, robot.n))

    rows: list[tuple[str, Callable[[], str]]] = [
        ("as configured (K_d from ζ = 0.8, θ̇ low-passed at 60 Hz, Ts = 2 ms)", lambda: held(robot)),
        ("K_d x0 (P alone)", lambda: held(robot, gain(0.0))),
        ("K_d x0.5", lambda: held(robot, gain(0.5))),
        ("K_d x2", lambda: held(robot, gain(2.0))),
        ("θ̇ filter 120 Hz", lambda: held(robot, cutoff(120.0))),
        ("θ̇ filter 240 Hz (Nyquist 250)", lambda: held(robot, cutoff(240.0))),
        ("Ts = 1 ms", lambda: held(with_ts(robot.config, 0.001))),
    ]
    rows += [
        (
            f"every joint's link damping ζ ≥ {z * 100:g} %",
            lambda z=z: held(with_link_damping(robot, z, q0)),  # type: ignore[misc]
        )
        for z in (0.001, 0.003, 0.01)
    ]
    print("| held loop, one part changed | max Re s [rad/s] | [Hz] | joint, state |")
    print("|---|---|---|---|")
    for label, f in rows:
        print(f"| {label} | {f()} |", flush=True)


def never(n: int, t: float) -> NDArray[np.bool_]:
    """A force mask that never switches a joint to force control."""
    return np.zeros(n, bool)


def simulated_hold(robot: SeaRobot) -> None:
    """Joint 3's 100-135 Hz band per 0.5 s while the held arm presses the plate, with the
    encoders as configured and 24-bit."""
    for label, r in (("encoders as configured", robot),
                     ("24-bit encoders", SeaRobot(fine_encoders(robot.config)))):  # fmt: skip
        sc, ctrl, plant = build_force_step(r, friction_scale=0.0)
        ctrl.force_mask = functools.partial(never, r.n)  # position-held throughout
        sim = Simulator(noisier(plant, 0.01), seed=0)
        sim.reset(q0=sc.q_start)
        log = sim.run(ctrl, sc.t_release).log
        assert log.truth is not None
        b, a = signal.butter(2, [100.0, 135.0], btype="band", fs=1.0 / r.config.Ts)
        band = signal.filtfilt(b, a, log.truth.q[:, 2])
        starts = np.arange(sc.t_touch + 0.5, sc.t_release - 0.49, 0.5)
        cells = [np.ptp(band[(log.t >= s) & (log.t < s + 0.5)]) * 1e6 for s in starts]
        print(
            f"\nsimulated held loop, {label} (frictionless, noise x0.01), iiwa_joint_3 100-135 Hz "
            f"peak-to-peak [µrad] per 0.5 s from t = {starts[0]:.2f} s (in contact): "
            + ", ".join(f"{c:.3g}" for c in cells)
            + f"; a growth of +0.75 rad/s multiplies it by {math.exp(0.75 * 0.5):.2f} per cell",
            flush=True,
        )


def fine_encoders(cfg: RobotConfig, bits: int = 24) -> RobotConfig:
    joints = [
        j.model_copy(update={"link_encoder_bits": bits, "motor_encoder_bits": bits})
        for j in cfg.joints
    ]
    return cfg.model_copy(update={"joints": joints})


def force_table(robot: SeaRobot) -> None:
    settings = ForceControlSettings(poles=(0.5, 0.5, 0.5, 0.5))
    lin = linearise_force_step(robot, settings=settings)
    j = force_step_scenario(robot).joint
    print(
        f"\ninit's iiwa14 now, force step at poles 0.5: linearised max Re s "
        f"{lin.dominant_pole.real:+.1f} rad/s, step overshoot {lin.step_overshoot(j):.2f} %, "
        f"sensor-driven σ {lin.noise_rms(j):.4f} N·m; its held loop (max Re s [rad/s], Hz, "
        f"joint, state): {held(robot)}"
    )
    print(
        "\n| simulated, one source removed | overshoot [%] | steady-state err [%] | "
        "residual osc. [N·m] | σ last 0.5 s [N·m] | simulated |"
    )
    print("|---|---|---|---|---|---|")
    fine = SeaRobot(fine_encoders(robot.config))
    cases = [
        ("as configured", robot, 1.0, 1.0),
        ("motor friction x0", robot, 0.0, 1.0),
        ("sensor noise x0.01", robot, 1.0, 0.01),
        ("friction x0, noise x0.01", robot, 0.0, 0.01),
        ("friction x0, noise x0.01, 24-bit encoders", fine, 0.0, 0.01),
        ("24-bit encoders", fine, 1.0, 1.0),
        ("24-bit encoders, friction x0", fine, 0.0, 1.0),
    ]
    for label, r, fric, noise in cases:
        run = run_force_step(r, settings=settings, friction_scale=fric, noise_scale=noise)
        m = run.metrics
        t, sc = run.result.log.t, run.scenario
        assert run.result.log.truth is not None
        last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
        sigma = float(np.std(run.result.log.truth.tau_ext[last, j]))
        verdict = "stable" if simulated_stable(run) else "UNSTABLE"
        verdict = "noise" if residual_is_noise(run, lin, noise) else verdict
        print(
            f"| {label} | {m.overshoot:.2f} | {m.steady_state_error:.2f} | {m.oscillation:.4f} | "
            f"{sigma:.4f} | {verdict} |",
            flush=True,
        )


def main() -> None:
    held_table(SeaRobot.from_yaml(ARMS / "iiwa_workspace_sea.yaml"))
    if "--simulate" in sys.argv[1:]:
        simulated_hold(SeaRobot.from_yaml(ARMS / "iiwa_workspace_sea.yaml"))
        with tempfile.TemporaryDirectory() as tmp:
            config = init_robot("iiwa", str(ARMS / "iiwa14.urdf"), Path(tmp)).config
            force_table(SeaRobot.from_yaml(config))


if __name__ == "__main__":
    main()
