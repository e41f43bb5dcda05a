"""The identification and calibration figures of docs/identification.md (issue 4, section 6).

Simulated data with the configs' sensor specs and noise (the paper's for the rig), seeded.
Run: python benchmarks/bench_identification.py   (a few minutes on one core)
     python benchmarks/bench_identification.py arms [NAME ...]   (issue 11: the bundled UR5 and
         Z1 (ur5, z1), the SEA arms of tests/data/arms/ (ur5_sea, z1_sea, double_pendulum_sea:
         example-robot-data URDFs without sensors; rot3_sea, an arm with rotated joint
         origins) and arm3; longer; exit 1 if one fails)
     python benchmarks/bench_identification.py stuck [CONFIG ...]   (the motor side over 8 noise
         seeds of one excitation, without and with the stick margin: bias, spread against the
         standard error, share within 2 standard errors; default paper_rig and arm3)
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from sea_multilink.config import DhMount, load_config
from sea_multilink.errors import IdentificationError
from sea_multilink.experiments.identification_runs import (
    as_recorded,
    rig_truth,
    run_excitation,
    run_stiffness,
    uncalibrated,
)
from sea_multilink.experiments.scenarios import calibration, run_scenario
from sea_multilink.identification.accel_calibration import calibrate_accelerometer
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.motor_dynamics import MOTOR_PARAMS, fit_motor
from sea_multilink.identification.pipeline import identify_dynamics
from sea_multilink.identification.states import id_states
from sea_multilink.motion.scenario import Scenario
from sea_multilink.motion.trajectory import FourierTrajectory
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry

ARMS = Path(__file__).resolve().parents[1] / "tests" / "data" / "arms"


def rig_table() -> None:
    rig = SeaRobot.from_yaml("paper_rig", calibrated=False)
    exc = optimize_excitation(rig, maxiter=15, seed=0)
    val = optimize_excitation(rig, maxiter=5, seed=4)
    stiff = run_stiffness(rig, seed=11).log
    L1 = run_excitation(rig, exc.scenario(), seed=12).log
    L2 = run_excitation(rig, val.scenario(), seed=13).log
    res = identify_dynamics(rig, L1, validate=L2, stiffness_log=stiff)
    p = res.joints[0].params
    print("| parameter | truth | identified | std error | error | allowed |")
    print("|---|---|---|---|---|---|")
    allowed = {"K": 1, "J_link": 2, "mgl_x": 2, "mgl_y": 2, "C_link": 20}
    for k, truth in rig_truth(rig).items():
        v = p[k]
        err = 100 * (v.value / truth - 1)
        print(
            f"| {k} | {truth:g} | {v.value:.5g} | {v.std_error:.2g} | {err:+.2f} % | "
            f"{allowed.get(k, 10)} % |"
        )
    vv = res.validation["joint"]
    print(
        f"\nrig validation: link RMS {vv['link']['rms_error']:.4f} N·m "
        f"({100 * vv['link']['relative_rms']:.2f} %), max {vv['link']['max_error']:.4f}; "
        f"motor RMS {vv['motor']['rms_error']:.4f} N·m "
        f"({100 * vv['motor']['relative_rms']:.2f} %), max {vv['motor']['max_error']:.4f}; "
        f"cond {res.base['cond']:.3g}"
    )


def arm_table(name: str, maxiter: int, **kw: float) -> None:
    robot = SeaRobot.from_yaml(name, calibrated=False)
    e1 = optimize_excitation(robot, maxiter=maxiter, seed=0, **kw)  # type: ignore[arg-type]
    e2 = optimize_excitation(robot, maxiter=maxiter, seed=1, **kw)  # type: ignore[arg-type]
    L1 = run_excitation(robot, e1.scenario(), seed=1).log
    L2 = run_excitation(robot, e2.scenario(), seed=2).log
    try:
        res = identify_dynamics(robot, L1, validate=L2)
    except IdentificationError as e:
        print(f"\n{name} {kw or ''}: excitation cond {e1.cond:.3g}: IdentificationError: {e}")
        return
    print(
        f"\n{name} {kw or ''}: excitation cond {e1.cond_start:.3g} (random) -> {e1.cond:.3g}; "
        f"{res.base['rank']} base parameters, base regressor cond {res.base['cond']:.3g}, "
        f"consistent {res.base['consistent']}"
    )
    print(
        "| joint | torque RMS [N·m] | link RMS err [N·m] | link max | link rel. RMS | "
        "rel. RMS vs true torque | motor RMS err | motor rel. RMS |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for j, v in res.validation.items():
        lk, mt, lt = v["link"], v["motor"], v["link_vs_truth"]
        print(
            f"| {j} | {lk['rms_torque']:.3f} | {lk['rms_error']:.4f} | {lk['max_error']:.4f} | "
            f"{100 * lk['relative_rms']:.2f} % | {100 * lt['relative_rms']:.2f} % | "
            f"{mt['rms_error']:.4f} | {100 * mt['relative_rms']:.2f} % |"
        )


def accel_table() -> None:
    print(
        "\n| robot | sensor | mode | position error [mm] | orientation error [°] | "
        "bias error (max axis) [m/s²] | unobservable (kept at the prior) | "
        "used / saturated / missing |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in ("paper_rig", "arm3"):
        true = SeaRobot.from_yaml(name, calibrated=False)
        cfg = load_config(name)
        nominal = SeaRobot(uncalibrated(cfg))
        gt = SensorGeometry.from_robot(true)
        for k, s in enumerate(true.sensor_names):
            j = true.joint_names[true.sensor_joint_index[k]]
            sc = calibration(true, joint=j, seconds_per_joint=10.0)
            log = run_scenario(true, sc, seed=5 + k).log
            est = calibrate_accelerometer(nominal, log, s)
            ok = dict(zip(est.names, est.observable, strict=True))
            db = max(abs(est.bias[i] - gt.bias[k][i]) for i, a in enumerate("xyz") if ok[f"b_{a}"])
            mount = cfg.accelerometers[k].mount
            if isinstance(mount, DhMount) and not all(est.observable):
                # errors of the observable DH parameters only
                truth = dict(theta_S=mount.theta_S, r_S=mount.r_S, alpha_S=mount.alpha_S)
                val = est.as_dict()
                pos = 1e3 * abs(val["r_S"] - truth["r_S"]) if ok["r_S"] else float("nan")
                ang = max(
                    math.degrees(abs(val[p] - truth[p])) for p in ("theta_S", "alpha_S") if ok[p]
                )
                note = " (r_S; α_S)" if not ok["theta_S"] else ""
            else:
                u = gt.axis[k]
                dp = est.p0 - gt.p0[k]
                dp = dp - u * (u @ dp)
                pos = 1e3 * float(np.linalg.norm(dp))
                c = (np.trace(est.R0.T @ gt.R0[k]) - 1) / 2
                ang = math.degrees(math.acos(min(1.0, max(-1.0, c))))
                note = ""
            print(
                f"| {name} | {s} | {est.mode} | {pos:.3f}{note} | {ang:.3f} | {db:.4f} | "
                f"{'; '.join(est.unobservable) or '-'} | "
                f"{est.n_used} / {est.n_saturated} / {est.n_missing} |"
            )


def edge_table() -> None:
    """q̈ of arm3's excitation log cut 3 s after its start and before its end (mid-swing),
    against the uncut log's q̈ at the same ticks, by distance from the cut (issue 11, part 0)."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    exc = optimize_excitation(robot, maxiter=1, seed=0)
    log = run_excitation(robot, exc.scenario(), seed=1).log
    full = id_states(log, edge_s=0.0)
    a = round(3.0 / log.Ts)
    cut = id_states(as_recorded(log, log.t[a], log.t[-a]), edge_s=0.0)
    ref = full.ddq[a : a + len(cut.t)]
    err = np.abs(cut.ddq - ref) / np.sqrt(np.mean(ref**2, axis=0))
    print("\n| distance from the cut [s] | max abs q̈ error / q̈ RMS, per joint |")
    print("|---|---|")
    for d in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5):
        k = round(d / log.Ts)
        w = slice(k, k + 25), slice(len(err) - k - 25, len(err) - k)
        e = np.maximum(err[w[0]].max(axis=0), err[w[1]].max(axis=0))
        print(f"| {d:.1f} | {', '.join(f'{100 * v:.3g} %' for v in e)} |")


def real_arm_table(name: str, maxiter: int, *, stiffness: bool = False, **kw: float) -> bool:
    """K, validation and everything left out for an arm of tests/data/arms or a bundled one
    (issue 11, part 6), from a training log cut mid-motion with a 0.3 s dropout; True when K
    (where identified) and the link side vs the true torque are within 1 %."""
    path = ARMS / f"{name}.yaml"
    robot = SeaRobot.from_yaml(path if path.exists() else name, calibrated=False)
    # 22 s: 2 or 4 periods of the excitation plus its ramps
    e1 = optimize_excitation(robot, maxiter=maxiter, seed=0, duration=22.0, **kw)  # type: ignore[arg-type]
    e2 = optimize_excitation(robot, maxiter=maxiter, seed=1, duration=22.0, **kw)  # type: ignore[arg-type]
    L1 = run_excitation(robot, e1.scenario(), seed=1).log
    L2 = run_excitation(robot, e2.scenario(), seed=2).log
    st = run_stiffness(robot, seed=11).log if stiffness else None
    # the training log as recorded: started and stopped mid-motion, a 0.3 s dropout
    L1 = as_recorded(L1, 2.0, L1.t[-1] - 2.0, dropout=(6.0, 6.3))
    res = identify_dynamics(robot, L1, validate=L2, stiffness_log=st)
    print(
        f"\n{name} {kw or ''}{' + static holds' if stiffness else ''}: excitation cond "
        f"{e1.cond_start:.3g} (random) -> {e1.cond:.3g}; {res.base['rank']} base parameters, "
        f"base regressor cond {res.base['cond']:.3g}, consistent {res.base['consistent']}; "
        f"training samples left out near the cuts and the gap: {res.samples['training_edge']}"
        f", missing {res.samples['training_missing']}"
    )
    print(
        "| joint | K true | K identified | std error | K error | K from | torque RMS [N·m] | "
        "link RMS err | link rel. RMS | noise floor | rel. RMS vs true torque | motor rel. RMS |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ok = True
    for j, jd in enumerate(res.joints):
        v = res.validation[jd.name]
        lk, lt = v["link"], v["link_vs_truth"]
        k = jd.params.get("K")
        st_diag = jd.diagnostics["stiffness"]
        if k is None:
            ks, src = "left out", "-"
        else:
            err = k.value / robot.K[j] - 1
            ok &= abs(err) < 0.01
            ks = f"{k.value:.5g} | {k.std_error:.2g} | {100 * err:+.2f} %"
            src = "static holds" if st_diag["source"] == "static holds" else "dynamic"
        if k is None:
            ks += " | - | -"
        ok &= lt["relative_rms"] < 0.01
        print(
            f"| {jd.name} | {robot.K[j]:g} | {ks} | {src} | {lk['rms_torque']:.4g} | "
            f"{lk['rms_error']:.3g} | {100 * lk['relative_rms']:.2f} % | "
            f"{lk['noise_floor']:.2g} | {100 * lt['relative_rms']:.2f} % | "
            f"{100 * v['motor']['relative_rms']:.2f} % |"
        )
    for t in res.left_out:
        print(f"left out: {t}")
    for jd in res.joints:
        d = jd.diagnostics["stiffness"]
        if isinstance(d, dict) and "static" in d:
            print(f"{jd.name}: K from the dynamic data; {d['static']}")
    print(f"{name}: {'PASS' if ok else 'FAIL'} (K and link side vs true torque within 1 %)")
    return ok


def undetermined() -> None:
    rig = SeaRobot.from_yaml("paper_rig", calibrated=False)
    traj = FourierTrajectory(np.zeros(1), np.array([[0.05]]), np.array([[0.0]]), 0.2, 0.2, 2.4)
    log = run_excitation(rig, Scenario("short", traj, np.zeros(1), 2.4, False), seed=0).log
    try:
        identify_dynamics(rig, log)
    except IdentificationError as e:
        print(f"\ntoo short / too gentle (2.4 s, 0.04 rad): IdentificationError: {e}")


def stuck_table(config: str, n_seeds: int = 8) -> None:
    """The motor side (true K) of one optimised excitation (seed 0) simulated with
    ``n_seeds`` noise seeds, with the stick margin 0 (as before 2026-12-17) and the default."""
    robot = SeaRobot.from_yaml(config, calibrated=False)
    exc = optimize_excitation(robot, seed=0)
    fits: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {"0": [], "default": []}
    stuck = np.zeros(robot.n)
    for s in range(n_seeds):
        r = run_excitation(robot, exc.scenario(), seed=100 + s)
        stuck += np.mean(r.dtheta == 0.0, axis=0) / n_seeds
        S = id_states(r.log, encoder_steps=(robot.link_encoder_step, robot.motor_encoder_step))
        for margin, out in fits.items():
            m = [
                fit_motor(
                    S,
                    robot.K,
                    j,
                    joint=name,
                    Ts=r.log.Ts,
                    stick_margin_s=0.0 if margin == "0" else None,
                )
                for j, name in enumerate(robot.joint_names)
            ]
            out.append(
                (np.array([f.fit.value[:3] for f in m]), np.array([f.fit.std_error[:3] for f in m]))
            )
    truth = np.column_stack([robot.J_m, robot.f_v, robot.f_c])
    print(f"\n{config}: {exc.duration:.0f} s excitation, {n_seeds} noise seeds")
    print(
        "| joint | stuck | parameter | truth | margin | mean error | spread / SE | max abs z "
        "| within 2 SE |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for j, name in enumerate(robot.joint_names):
        for p, par in enumerate(MOTOR_PARAMS):
            for margin, out in fits.items():
                val = np.array([v[j, p] for v, _ in out])
                se = np.array([e[j, p] for _, e in out])
                z = (val - truth[j, p]) / se
                print(
                    f"| {name} | {100 * stuck[j]:.0f} % | {par} | {truth[j, p]:g} | {margin} | "
                    f"{100 * (val.mean() / truth[j, p] - 1):+.2f} % | "
                    f"{val.std(ddof=1) / se.mean():.2f} | {np.abs(z).max():.1f} | "
                    f"{np.mean(np.abs(z) < 2):.0%} |"
                )
    for margin, out in fits.items():
        z_all = (np.array([v for v, _ in out]) - truth) / np.array([e for _, e in out])
        print(f"margin {margin}: {np.mean(np.abs(z_all) < 2):.0%} of the estimates within 2 SE")


if __name__ == "__main__":
    import sys

    start = time.perf_counter()
    if sys.argv[1:] == ["panda"]:
        arm_table("panda", 10, f0=0.2, v_max=2.6, a_max=25.0)
        raise SystemExit
    if sys.argv[1:2] == ["arms"]:
        runs = {
            "ur5": lambda: real_arm_table("ur5", 3, stiffness=True),  # the bundled ones
            "z1": lambda: real_arm_table("z1", 3, stiffness=True),
            "ur5_sea": lambda: real_arm_table("ur5_sea", 3, stiffness=True),
            "z1_sea": lambda: real_arm_table("z1_sea", 3),
            "double_pendulum_sea": lambda: real_arm_table("double_pendulum_sea", 3, stiffness=True),
            "rot3_sea": lambda: real_arm_table("rot3_sea", 3),
            "arm3": lambda: real_arm_table("arm3", 3, stiffness=True),
            "tilt3": lambda: real_arm_table("tilt3", 3, stiffness=True),
        }
        good = [runs[k]() for k in (sys.argv[2:] or runs)]
        print(f"\n({time.perf_counter() - start:.0f} s)")
        raise SystemExit(0 if all(good) else 1)
    if sys.argv[1:2] == ["stuck"]:
        for config in sys.argv[2:] or ["paper_rig", "arm3"]:
            stuck_table(config)
        print(f"\n({time.perf_counter() - start:.0f} s)")
        raise SystemExit
    rig_table()
    arm_table("arm3", 20)
    arm_table("panda", 10)  # the defaults: joint 7 barely loaded (0.02 N·m RMS): rejected
    arm_table("panda", 10, f0=0.2, v_max=2.6, a_max=25.0)  # faster: joint 7 loaded 3x more
    accel_table()
    edge_table()
    undetermined()
    print(f"\n({time.perf_counter() - start:.0f} s)")
